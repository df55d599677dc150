"""Predicate evaluation on measurements, with every threshold in one place.

* ``p(contact, S)``: every foot of S touches the ground and the COM's ground projection lies
  inside the convex hull of S's feet with a margin of at least ``Thresholds.contact_margin``
  (three legs; ``contact_margin_all`` for four).
* ``p(posture, L)``: ``Σ_{l∈L} ½ (q_l − q*)ᵀ W (q_l − q*)`` (measured joint angles) is at
  most ``posture_tol_leg`` for one leg, ``posture_tol_all`` for several. With stride goals
  (:class:`sim.controllers.Goals`) a single leg's instead means: its foot is on the ground
  within ``stride_tol`` of its stride foothold.
* ``p(reach, {l})``: foot ``l`` is on the ground within ``reach_tol`` (m) of its posture
  goal in the body frame (its stride foothold, or its neutral place without stride goals):
  the posture controller's convergence with a loose goal. It says where a foot stands
  relative to the body once the body has moved on from it, which the stance and posture
  predicates do not.

* ``p(limit, S)``: a body shift onto the three legs S, run on the model from the command
  the next activation starts from, would move the body less than ``Thresholds.limit_move``:
  the contact controller ``Φ1[xy|S]`` is at a fixed point, at its goal or at a foot's reach
  limit short of it. The stance predicate says whether the objective holds; this one says
  whether running the controller again would change anything. It is evaluated by the env
  at the end of each activation (:meth:`sim.env.QuadrupedDedsEnv.limit_state`); during an
  activation it keeps its value.

The first three are Schmitt triggers (hold thresholds while true), see :class:`Thresholds`.

Except the limit predicates, predicates never look at the commanded reference, only at
the measurement.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from sim.controllers import (
    CONTACT,
    LIMIT,
    PAPER_GOALS,
    POSTURE,
    REACH,
    Follow,
    Goals,
    _parse_legs,
    posture_cost,
)
from sim.geometry import stability_margin
from sim.kinematics import Measurement
from sim.robot import RobotParams
from supervisor.ir import Predicate


@dataclass(frozen=True)
class Thresholds:
    """Every threshold of predicates and of the physical safety monitor.

    Predicates are Schmitt triggers: a predicate that was true at the previous control
    tick (or, at the start of an activation, in the start state) stays true down to its
    *hold* threshold, one that was false becomes true only at the strict threshold. So a
    stance or posture near its threshold does not chatter, and what an action does not
    drive (the support triangle of a swinging leg, the stances during a rotation about
    the COM) does not flip from millimetre disturbances.

    contact_margin
        min. distance (m) of the COM projection inside a three-leg support triangle for
        p(contact, S) to become true. Larger than 0, so two opposing triangles (sharing a
        diagonal) are never both stable.
    contact_margin_hold
        a contact predicate that holds keeps holding down to this margin (m).
    contact_margin_all
        the margin of a four-leg stance (both thresholds). At most ``contact_margin_hold``,
        so that with all feet down a stable triangle always implies the four-leg stance
        (the four-leg hull contains each triangle): the paper's domain ``(p1|..|p4) -> p5``.
    contact_force, contact_height
        a foot touches the ground when its contact normal force is at least ``contact_force``
        (N) or its centre is within ``contact_height`` (m) of its resting height on the plane
        (PyBullet occasionally drops a resting contact point for a step).
    contact_height_hold
        while a contact predicate holds, its feet count as down up to this height (m) above
        rest: a stance foot rocks up by ~3 mm when another foot is put down.
    posture_tol_leg, posture_tol_all
        max. posture cost ½ Σ w (q − q*)² (rad²) of one leg / summed over several legs for
        p(posture, L) to become true.
    posture_hold
        factor on the posture tolerances while a posture predicate holds.
    stride_tol
        with stride goals (:class:`sim.controllers.Goals`), max. distance (m) of a foot on
        the ground from its stride foothold for its single-leg posture predicate to become
        true (while it holds: ``stride_tol * posture_hold``).
    reach_tol, reach_hold
        max. distance (m) of a foot on the ground from its posture goal for its reach
        predicate to become true / to keep holding.
    limit_move
        a limit predicate holds when the shift onto its stance, run on the model, would
        move the body less than this (m).
    frame_drift
        at the end of an activation, a three-leg stance the action does not drive (not in
        its frame: no foot of the stance moves and the body does not translate) becomes
        true only at ``contact_margin + frame_drift`` and false only below
        ``contact_margin_hold - frame_drift`` (m): the compliant body creeps by a fraction
        of a millimetre when it turns about the COM or a leg swings, which must not flip a
        stance the model says the action leaves alone (see
        :meth:`PredicateEvaluator.latch`). ``contact_margin_all`` is at most
        ``contact_margin_hold - frame_drift``, so a triangle kept true this way still
        implies the four-leg stance.
    contact_margin_lift
        None, or the margin (m) a three-leg stance needs *at the end of an activation that
        drives it* (in its frame) to stay true: the margin at which the swing of its free
        leg may start (the env sets ``ControlParams.support_margin`` to it). Between the
        hold threshold and the swing's margin a stance would be true while the one action
        it enables, lifting its free leg, is refused: a difference the state does not show.
        During the activation the hold threshold still applies, and a stance outside the
        frame keeps the frame-drift rule (the swing of its own free leg may take the COM
        a few mm towards its edge).
    tilt_max
        safety: a fall when the body's z axis tilts more than this (rad) from vertical.
    com_outside_tol, com_outside_time
        safety: a fall when the COM projects more than ``com_outside_tol`` (m) outside the
        hull of the feet actually in contact for ``com_outside_time`` (s) without a break.
    """

    contact_margin: float = 0.02
    contact_margin_hold: float = 0.011
    contact_margin_all: float = 0.01
    contact_force: float = 0.2
    contact_height: float = 0.003
    contact_height_hold: float = 0.006
    posture_tol_leg: float = 0.02
    posture_tol_all: float = 0.05
    posture_hold: float = 1.5
    stride_tol: float = 0.01
    reach_tol: float = 0.08
    reach_hold: float = 0.09
    limit_move: float = 0.002
    frame_drift: float = 0.001
    contact_margin_lift: float | None = None
    tilt_max: float = 0.10
    com_outside_tol: float = 0.005
    com_outside_time: float = 0.10

    def __post_init__(self) -> None:
        if not self.limit_move > 0.0:
            raise ValueError(f"Thresholds: need limit_move > 0, got {self.limit_move}")
        if not 0.0 < self.contact_margin_hold <= self.contact_margin:
            raise ValueError("Thresholds: need 0 < contact_margin_hold <= contact_margin, got "
                             f"{self.contact_margin_hold} and {self.contact_margin}")
        if not 0.0 < self.contact_margin_all <= self.contact_margin_hold:
            raise ValueError("Thresholds: need 0 < contact_margin_all <= contact_margin_hold "
                             "(else a stable triangle need not imply the four-leg stance), got "
                             f"{self.contact_margin_all} and {self.contact_margin_hold}")
        if self.contact_height_hold < self.contact_height:
            raise ValueError("Thresholds: need contact_height_hold >= contact_height, got "
                             f"{self.contact_height_hold} and {self.contact_height}")
        if not 0.0 <= self.frame_drift < self.contact_margin_hold:
            raise ValueError("Thresholds: need 0 <= frame_drift < contact_margin_hold, got "
                             f"{self.frame_drift} and {self.contact_margin_hold}")
        if self.contact_margin_all > self.contact_margin_hold - self.frame_drift + 1e-12:
            raise ValueError("Thresholds: need contact_margin_all <= contact_margin_hold - "
                             "frame_drift (else a triangle kept through an activation that "
                             "does not drive it need not imply the four-leg stance), got "
                             f"{self.contact_margin_all}, {self.contact_margin_hold} and "
                             f"{self.frame_drift}")
        lift = self.contact_margin_lift
        if lift is not None and not self.contact_margin_hold <= lift <= self.contact_margin:
            raise ValueError("Thresholds: need contact_margin_hold <= contact_margin_lift <= "
                             f"contact_margin, got {self.contact_margin_hold}, {lift} and "
                             f"{self.contact_margin}")
        if self.posture_hold < 1.0:
            raise ValueError(f"Thresholds: posture_hold must be >= 1, got {self.posture_hold}")
        if not self.stride_tol > 0.0:
            raise ValueError(f"Thresholds: stride_tol must be > 0 (m), got {self.stride_tol}")
        if not self.reach_tol >= self.stride_tol * self.posture_hold:
            raise ValueError("Thresholds: need reach_tol >= stride_tol * posture_hold (a foot "
                             "at its stride foothold is within reach of it), got "
                             f"{self.reach_tol} and {self.stride_tol * self.posture_hold}")
        if not self.reach_hold >= self.reach_tol:
            raise ValueError("Thresholds: need reach_hold >= reach_tol, got "
                             f"{self.reach_hold} and {self.reach_tol}")


@dataclass(frozen=True)
class PredicateRule:
    """How one spec predicate is evaluated."""

    name: str
    controller: str
    legs: tuple[int, ...]

    @classmethod
    def from_predicate(cls, pred: Predicate) -> PredicateRule:
        if pred.controller not in (CONTACT, POSTURE, REACH, LIMIT):
            raise ValueError(
                f"predicate {pred.name!r}: the simulator evaluates only predicates of the "
                f"'contact', 'posture', 'reach' and 'limit' controllers, not "
                f"{pred.controller!r}"
            )
        legs = _parse_legs(pred.inputs)
        if pred.controller == CONTACT and len(legs) < 3:
            raise ValueError(f"predicate {pred.name!r}: a contact stance needs 3 or 4 legs")
        if pred.controller == LIMIT and len(legs) != 3:
            raise ValueError(f"predicate {pred.name!r}: a limit predicate is of a body shift "
                             f"onto three legs, not {len(legs)}")
        if pred.controller == REACH and len(legs) != 1:
            raise ValueError(f"predicate {pred.name!r}: a reach predicate is of one leg, "
                             f"not {len(legs)}")
        return cls(pred.name, pred.controller, legs)


def contact_margin_of(m: Measurement, legs: Sequence[int]) -> float:
    """Stability margin (m) of the COM w.r.t. the hull of the given feet (contact ignored)."""
    return stability_margin(m.com_xy, m.feet_xy(tuple(legs)))


def posture_of(params: RobotParams, m: Measurement, legs: Sequence[int]) -> float:
    return sum(posture_cost(params, m.joints[leg]) for leg in legs)


def goal_offset(params: RobotParams, m: Measurement, leg: int,
                stride: float = 0.0) -> tuple[float, float]:
    """(forward, left) offset (m, body frame) of leg ``leg``'s measured foot from its stride
    foothold ``stride`` ahead of its neutral place (0: from the neutral place)."""
    c, s = math.cos(m.yaw), math.sin(m.yaw)
    dx, dy = m.feet[leg][0] - m.body[0], m.feet[leg][1] - m.body[1]
    nx, ny, _ = params.neutral_foot_body(leg)
    return c * dx + s * dy - nx - stride, -s * dx + c * dy - ny


def stride_error(params: RobotParams, m: Measurement, leg: int, stride: float) -> float:
    """Distance (m) of leg ``leg``'s measured foot from its stride foothold (``stride`` 0:
    from its neutral place)."""
    return math.hypot(*goal_offset(params, m, leg, stride))


def follow_offset(m: Measurement, leg: int, fol: Follow) -> tuple[float, float]:
    """(forward, left) offset (m, body frame) of leg ``leg``'s measured foot from its
    foothold fixed by foot ``fol.lead`` (:attr:`sim.controllers.Goals.follow`)."""
    c, s = math.cos(m.yaw), math.sin(m.yaw)
    dx, dy = m.feet[leg][0] - m.feet[fol.lead][0], m.feet[leg][1] - m.feet[fol.lead][1]
    return c * dx + s * dy - fol.dx, -s * dx + c * dy - fol.dy


def follow_error(m: Measurement, leg: int, fol: Follow) -> float:
    """Distance (m) of leg ``leg``'s measured foot from its foothold fixed by foot
    ``fol.lead``."""
    return math.hypot(*follow_offset(m, leg, fol))


def holds(
    rule: PredicateRule, m: Measurement, params: RobotParams, th: Thresholds, was: bool = False,
    goals: Goals = PAPER_GOALS,
) -> bool:
    """The predicate's value on ``m``; ``was`` is its previous value (hysteresis). A limit
    predicate keeps ``was``: it is not a function of the measurement (module doc)."""
    if rule.controller == LIMIT:
        return was
    if rule.controller == REACH:
        leg = rule.legs[0]
        tol = th.reach_hold if was else th.reach_tol
        return m.contacts[leg] and stride_error(params, m, leg, goals.stride_of(leg) or 0.0) <= tol
    fol = goals.follow_of(rule.legs[0], params) if rule.controller == POSTURE else None
    if fol is not None and len(rule.legs) == 1:
        tol = th.stride_tol * th.posture_hold if was else th.stride_tol
        leg = rule.legs[0]
        return m.contacts[leg] and m.contacts[fol.lead] and follow_error(m, leg, fol) <= tol
    stride = goals.stride_of(rule.legs[0]) if rule.controller == POSTURE else None
    if stride is not None and len(rule.legs) == 1:
        tol = th.stride_tol * th.posture_hold if was else th.stride_tol
        leg = rule.legs[0]
        return m.contacts[leg] and stride_error(params, m, leg, stride) <= tol
    if rule.controller == CONTACT:
        if was:
            lift = params.foot_height() + th.contact_height_hold
            if not all(m.contacts[i] or m.feet[i][2] <= lift for i in rule.legs):
                return False
        elif not all(m.contacts[i] for i in rule.legs):
            return False
        if len(rule.legs) > 3:
            margin = th.contact_margin_all
        else:
            margin = th.contact_margin_hold if was else th.contact_margin
        return contact_margin_of(m, rule.legs) >= margin
    tol = th.posture_tol_leg if len(rule.legs) == 1 else th.posture_tol_all
    return posture_of(params, m, rule.legs) <= (tol * th.posture_hold if was else tol)


class PredicateEvaluator:
    """Evaluates a spec's predicates (in declaration order) on measurements."""

    def __init__(
        self, predicates: Sequence[Predicate], params: RobotParams, thresholds: Thresholds,
        goals: Goals = PAPER_GOALS,
    ) -> None:
        self.rules = tuple(PredicateRule.from_predicate(p) for p in predicates)
        self.params = params
        self.thresholds = thresholds
        self.goals = goals
        th = thresholds
        #: with stride goals, the single-leg posture rules: (bit, leg, stride, strict, hold)
        self._stride: tuple[tuple[int, int, float, float, float], ...] = tuple(
            (i, r.legs[0], d, th.stride_tol, th.stride_tol * th.posture_hold)
            for i, r in enumerate(self.rules)
            if r.controller == POSTURE and len(r.legs) == 1
            for d in (goals.stride_of(r.legs[0]),) if d is not None
        )
        #: with follow goals, the single-leg posture rules: (bit, leg, foothold, strict, hold)
        self._follow: tuple[tuple[int, int, Follow, float, float], ...] = tuple(
            (i, r.legs[0], f, th.stride_tol, th.stride_tol * th.posture_hold)
            for i, r in enumerate(self.rules)
            if r.controller == POSTURE and len(r.legs) == 1
            for f in (goals.follow_of(r.legs[0], params),) if f is not None
        )
        if goals.follow is not None and any(r.controller == REACH for r in self.rules):
            raise ValueError("reach predicates measure a foot from its posture goal in the "
                             "body frame; with follow goals a foothold is fixed by another "
                             "foot, so there is none (use stride goals)")
        strided = {i for i, *_ in self._stride} | {i for i, *_ in self._follow}
        # per rule, what :meth:`state` needs (the thresholds exactly as :func:`holds` forms
        # them): contact (legs, strict margin, hold margin), posture (legs, strict, hold)
        self._contact: tuple[tuple[int, tuple[int, ...], float, float], ...] = tuple(
            (i, r.legs, th.contact_margin_all if len(r.legs) > 3 else th.contact_margin,
             th.contact_margin_all if len(r.legs) > 3 else th.contact_margin_hold)
            for i, r in enumerate(self.rules) if r.controller == CONTACT
        )
        self._posture: tuple[tuple[int, tuple[int, ...], float, float], ...] = tuple(
            (i, r.legs, tol, tol * th.posture_hold)
            for i, r in enumerate(self.rules) if r.controller == POSTURE and i not in strided
            for tol in (th.posture_tol_leg if len(r.legs) == 1 else th.posture_tol_all,)
        )
        #: the reach rules, in the stride rules' form (stride 0: the neutral place)
        self._reach: tuple[tuple[int, int, float, float, float], ...] = tuple(
            (i, r.legs[0], goals.stride_of(r.legs[0]) or 0.0, th.reach_tol, th.reach_hold)
            for i, r in enumerate(self.rules) if r.controller == REACH
        )

        #: the limit rules (bit, stance legs), set by the env at an activation's end
        self.limit_rules: tuple[tuple[int, tuple[int, ...]], ...] = tuple(
            (i, r.legs) for i, r in enumerate(self.rules) if r.controller == LIMIT)
        self.limit_mask = sum(1 << i for i, _legs in self.limit_rules)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(r.name for r in self.rules)

    def values(self, m: Measurement, previous: int | None = None) -> tuple[bool, ...]:
        """Predicate values; ``previous`` is the state at the previous tick (``None``: no
        history, strict thresholds)."""
        prev = 0 if previous is None else previous
        return tuple(holds(r, m, self.params, self.thresholds, bool(prev >> i & 1), self.goals)
                     for i, r in enumerate(self.rules))

    def state(self, m: Measurement, previous: int | None = None) -> int:
        """Bitmask of the predicates, updated from ``previous`` (see :class:`Thresholds`).

        The same values as :func:`holds` on every rule (a test compares them), computed in
        one pass: every control tick evaluates all predicates, so each leg's posture cost
        is computed once and shared by the rules that contain the leg.
        """
        prev = 0 if previous is None else previous
        contacts, feet = m.contacts, m.feet
        lift = self.params.foot_height() + self.thresholds.contact_height_hold
        com = (m.com[0], m.com[1])
        out = 0
        for i, legs, strict, hold in self._contact:
            if prev >> i & 1:
                if not all(contacts[k] or feet[k][2] <= lift for k in legs):
                    continue
                margin = hold
            else:
                if not all(contacts[k] for k in legs):
                    continue
                margin = strict
            if stability_margin(com, [(feet[k][0], feet[k][1]) for k in legs]) >= margin:
                out |= 1 << i
        if self._posture:
            params, joints = self.params, m.joints
            cost: dict[int, float] = {}
            for i, legs, strict, hold in self._posture:
                total: float = 0  # an int, as sum() starts: the same bits
                for k in legs:
                    c = cost.get(k)
                    if c is None:
                        c = cost[k] = posture_cost(params, joints[k])
                    total += c
                if total <= (hold if prev >> i & 1 else strict):
                    out |= 1 << i
        for i, leg, d, strict, hold in self._stride + self._reach:
            if contacts[leg] and stride_error(self.params, m, leg, d) <= (
                    hold if prev >> i & 1 else strict):
                out |= 1 << i
        for i, leg, fol, strict, hold in self._follow:
            if contacts[leg] and contacts[fol.lead] and follow_error(m, leg, fol) <= (
                    hold if prev >> i & 1 else strict):
                out |= 1 << i
        return out | prev & self.limit_mask


    def latch(self, m: Measurement, start: int, last: int, frame: int) -> int:
        """The outcome of an activation: the state read from the settled robot ``m``.

        ``start`` is the state the activation started in, ``last`` the state at its last
        control tick and ``frame`` the bitmask of the predicates the action may change
        (its ``modifies``). A predicate in the frame continues the Schmitt trigger of the
        ticks: one that went false during the motion (a lifted foot) is true at the end
        only at its strict threshold, so a stance is never latched true on the narrow band
        between its two thresholds, where the next activation's creep would flip it. A
        predicate outside the frame keeps the hysteresis of ``start`` (a threshold crossed
        only in passing does not latch), and a three-leg stance outside the frame changes
        only ``frame_drift`` past its threshold (the body's creep). With
        ``contact_margin_lift``, a three-leg stance in the frame that holds at the last tick
        stays true only at that margin.
        """
        out = self.state(m, (last & frame) | (start & ~frame))
        th = self.thresholds
        com = (m.com[0], m.com[1])
        if th.contact_margin_lift is not None:
            for i, legs, _strict, _hold in self._contact:
                bit = 1 << i
                if (out & bit & frame & last and len(legs) == 3
                        and stability_margin(com, [(m.feet[k][0], m.feet[k][1]) for k in legs])
                        < th.contact_margin_lift):
                    out &= ~bit
        changed = (out ^ start) & ~frame
        if changed:
            lift = self.params.foot_height() + th.contact_height_hold
            for i, legs, _strict, hold in self._contact:
                bit = 1 << i
                if not changed & bit or len(legs) != 3:
                    continue
                margin = stability_margin(com, [(m.feet[k][0], m.feet[k][1]) for k in legs])
                if out & bit:  # a rise: needs the creep allowance past the strict threshold
                    if margin < th.contact_margin + th.frame_drift:
                        out &= ~bit
                elif margin >= hold - th.frame_drift and all(
                        m.contacts[k] or m.feet[k][2] <= lift for k in legs):
                    out |= bit  # a fall by creep alone: kept
        return out


def encode(values: Sequence[bool]) -> int:
    """Bitmask: bit i is predicate i."""
    s = 0
    for i, v in enumerate(values):
        if v:
            s |= 1 << i
    return s


def decode(state: int, n: int) -> tuple[bool, ...]:
    return tuple(bool(state >> i & 1) for i in range(n))
