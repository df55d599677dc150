"""One activation of a (composite) controller: run to the dominant's convergence or a time-out.

The loop, at the control rate:

1. every controller computes its gradient and Gauss–Newton step on the model (``Reference``);
2. the dominant's step is taken as is; each subordinate's step is projected into the
   nullspace of the gradients of all controllers above it (restricted to the coordinates
   that can move now), so to first order it cannot increase their objectives;
3. body steps are scaled back until every supporting foot stays inside its reach region;
   foot targets are clamped into theirs;
4. a leg output is a swing: lift to the clearance, transfer along the descent, lower until
   the foot touches the ground (contact is *measured*);
5. the reference is sent to the backend (physics or the ideal kinematic robot), which
   returns a measurement for the safety monitor and the caller's tick callback.

The activation ends when the dominant has converged (its step is below tolerance, at a limit
or its swing is down) and no foot is in the air, followed by a short settling hold. A
subordinate body motion stops with the dominant; a subordinate swing is completed.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import ClassVar, Protocol

import numpy as np

from sim.controllers import (
    LEG_IDX,
    N_COORDS,
    PHI_IDX,
    STANCES,
    Controller,
    direction,
    nullspace_project,
    objective,
)
from sim.geometry import stability_margin, wrap_angle
from sim.kinematics import Measurement, Reach, Reference
from sim.robot import N_LEGS, IKError, RobotParams
from supervisor.errors import DedsError

#: ``--hold-yaw``'s yaw-servo gain (``ControlParams.yaw_servo_gain``): the fraction of the
#: measured yaw drift corrected per tick
HOLD_YAW_GAIN = 0.5


class ControlParamsError(DedsError, ValueError):
    """A control-loop setting outside its valid range."""


@dataclass(frozen=True)
class MotionOptions:
    """The control loop's run options and ablations, apart from its tuned constants.

    ``yaw_servo_gain``: the fraction of the measured yaw drift corrected per tick in
    activations where no controller turns the body (0: off; ``--hold-yaw`` sets
    ``HOLD_YAW_GAIN``). Ablations: ``lift_guard`` off lets a swing lift a foot although the
    COM is closer than ``support_margin`` to the edge of the other feet;
    ``placement_reach`` (None: ``ControlParams.reach``) is where a swing may put a foot —
    a smaller region leaves every placed foot room for the body to move before the foot
    reaches the edge of ``reach``, which still bounds the body's motion;
    ``viable_margin`` (m, None: no check) stops a swing foot before a placement that would
    leave no support triangle the body can be moved into with this margin (see ``viable``).
    """

    lift_guard: bool = True
    yaw_servo_gain: float = 0.0
    placement_reach: Reach | None = None
    viable_margin: float | None = None

    def __post_init__(self) -> None:
        if not 0.0 <= self.yaw_servo_gain <= 1.0:
            raise ControlParamsError(
                "yaw_servo_gain must be in [0, 1] (the fraction of the measured yaw drift "
                f"corrected per tick), not {self.yaw_servo_gain!r}")
        if self.viable_margin is not None and not self.viable_margin >= 0.0:
            raise ControlParamsError(f"viable_margin must be >= 0 (m), not {self.viable_margin!r}")


@dataclass(frozen=True)
class ControlParams:
    """Gains, speeds, tolerances and time limits of the control loop (SI units)."""

    gain: float = 25.0  # 1/s: fraction gain·dt of the remaining Gauss-Newton step per tick
    body_speed: float = 0.25  # m/s
    body_rate: float = 1.2  # rad/s
    body_accel: float = 1.5  # m/s², quasi-static ramp of body translation
    body_ang_accel: float = 8.0  # rad/s², ramp of body rotation
    foot_speed: float = 0.9  # m/s, planar swing speed
    lift_speed: float = 0.6  # m/s, vertical swing speed
    touchdown_speed: float = 0.12  # m/s, lowering speed in the last ``approach`` metres
    approach: float = 0.008  # m above the contact height
    clearance: float = 0.025  # m, swing height of the foot above the ground
    tol_body: float = 0.002  # m, body translation converged
    tol_phi: float = 0.004  # rad, body rotation converged
    tol_foot: float = 0.005  # m, a foot that would move less is not lifted / stops
    max_time: float = 2.5  # s of simulated time before a time-out
    recover_time: float = 1.0  # s allowed to put lifted feet down after a time-out
    settle_time: float = 0.05  # s hold after convergence before the predicates are read
    settle_max_time: float = 0.3  # s at most, pressing rocked-up feet back onto the ground
    settle_press: float = 0.006  # m, at most this far below the preload depth
    preload: float = 0.001  # m, a placed foot is commanded this far below the contact height
    lower_limit: float = 0.02  # m below the contact height at which lowering gives up
    backtrack: int = 6  # halvings of an infeasible body step / of a disturbing subordinate step
    priority_slack: float = 1e-7  # allowed rise of the dominant's objective per tick
    blocked_ticks: int = 3  # ticks of fully rejected subordinate steps = subordinate converged
    support_margin: float = 0.016  # m, a foot in the air may not bring the COM closer to the
    # edge of the supporting feet than this (the leg's own mass moves the COM)
    com_servo_gain: float = 0.5  # fraction of the measured COM drift corrected per tick
    com_servo_step: float = 0.001  # m, at most this body correction per tick
    com_servo_range: float = 0.005  # m, at most this correction in one activation
    yaw_servo_step: float = 0.002  # rad, at most this correction per tick
    yaw_servo_range: float = 0.05  # rad, at most this correction in one activation
    resync_tol: float = 0.005  # m: a foot or body this far from its command is re-read
    critical_margins: tuple[float, ...] = (0.01, 0.02)  # m: the stance predicates'
    # thresholds (the env passes its Thresholds): the rotation servo protects the margins
    # nearest to them first
    reach: Reach = field(default_factory=Reach)
    options: MotionOptions = field(default_factory=MotionOptions)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.foot_speed) and self.foot_speed > 0.0):
            raise ControlParamsError(
                f"foot_speed must be a speed > 0 (m/s), not {self.foot_speed!r}")
        if not (self.yaw_servo_step >= 0.0 and self.yaw_servo_range >= 0.0):
            raise ControlParamsError("yaw_servo_step and yaw_servo_range must be >= 0 (rad), "
                                     f"not {self.yaw_servo_step!r} and {self.yaw_servo_range!r}")

    @property
    def lift_guard(self) -> bool:
        return self.options.lift_guard

    @property
    def yaw_servo_gain(self) -> float:
        return self.options.yaw_servo_gain

    @property
    def placement_reach(self) -> Reach | None:
        return self.options.placement_reach

    @property
    def viable_margin(self) -> float | None:
        return self.options.viable_margin


class Backend(Protocol):
    """Executes a reference for one control tick and reports a measurement."""

    @property
    def control_dt(self) -> float: ...

    @property
    def physics_steps(self) -> int: ...

    @property
    def time(self) -> float: ...

    def command(self, ref: Reference) -> Measurement: ...

    def measure(self) -> Measurement: ...


class KinematicBackend:
    """The ideal robot: the measurement is the reference itself (for planning and tests)."""

    def __init__(self, ref: Reference, control_dt: float = 1.0 / 60.0) -> None:
        self._dt = control_dt
        self._ticks = 0
        self._last = ref.measurement(0.0)

    @property
    def control_dt(self) -> float:
        return self._dt

    @property
    def physics_steps(self) -> int:
        return self._ticks

    @property
    def time(self) -> float:
        return self._ticks * self._dt

    def command(self, ref: Reference) -> Measurement:
        self._ticks += 1
        self._last = ref.measurement(self.time)
        return self._last

    def measure(self) -> Measurement:
        return self._last

    def save(self) -> tuple[int, Measurement]:
        """All the state this backend has (the measurement is immutable)."""
        return (self._ticks, self._last)

    def restore(self, saved: tuple[int, Measurement]) -> None:
        self._ticks, self._last = saved


STANCE, LIFT, TRANSFER, LOWER, PLACED = "stance", "lift", "transfer", "lower", "placed"


@dataclass(frozen=True)
class ActivationResult:
    """What one activation did. Objectives are model values at start and end."""

    converged: bool
    timed_out: bool
    at_limit: bool
    fell: bool
    ticks: int
    physics_steps: int
    sim_time: float
    lifted: tuple[int, ...]
    objective_start: tuple[float, ...]
    objective_end: tuple[float, ...]
    final: Measurement
    lost_contact: tuple[int, ...] = ()


@dataclass
class _Leg:
    phase: str = STANCE
    lifted: bool = False


TickCallback = Callable[[Measurement], bool]


def run_activation(
    backend: Backend,
    ctrls: Sequence[Controller],
    ref: Reference,
    cp: ControlParams,
    on_tick: TickCallback | None = None,
) -> ActivationResult:
    """Run controllers ``ctrls`` (dominant first) from ``ref`` to convergence or time-out.

    ``on_tick`` sees every measurement; returning True aborts the activation (a fall).
    ``ref`` is updated in place and ends as the final command.
    """
    dt = backend.control_dt
    steps0 = backend.physics_steps
    t0 = backend.time
    p = ref.params
    obj_start = tuple(objective(ref, c) for c in ctrls)
    legs = [_Leg() for _ in range(N_LEGS)]
    frac = min(1.0, cp.gain * dt)
    ground = p.foot_height()

    # decide which swings start: a foot that would move less than tol_foot stays down, and
    # so does one whose lift would leave the COM closer than support_margin to the edge of
    # the other feet (the swing guard below can only keep a margin it starts with)
    at_limit = False
    for c in ctrls:
        if c.output.kind == "leg":
            st = direction(ref, c).step
            a, b = LEG_IDX[c.output.leg]
            target = _clamp_foot(
                ref,
                c.output.leg,
                cp,
                ref.feet[c.output.leg][0] + st[a],
                ref.feet[c.output.leg][1] + st[b],
            )
            move = math.hypot(
                target[0] - ref.feet[c.output.leg][0], target[1] - ref.feet[c.output.leg][1]
            )
            if move < cp.tol_foot:
                continue
            others = [(ref.feet[i][0], ref.feet[i][1]) for i in range(N_LEGS) if i != c.output.leg]
            if cp.lift_guard and stability_margin(ref.com_xy(), others) < cp.support_margin:
                at_limit = True
                continue
            legs[c.output.leg] = _Leg(LIFT, True)

    fell = False
    timed_out = False
    body_converged = [False] * len(ctrls)
    blocked_ticks = 0
    prev_rate = (0.0, 0.0)  # body speed (m/s) and yaw rate (rad/s) of the previous tick
    lost: list[int] = []
    ticks = 0
    m = backend.measure()
    # a rotation about the COM must leave every stance as it was: besides the model
    # correction in _moved_body, the body is servoed back onto the *measured* start COM
    # (the compliant legs shift the load, and with it the COM, by a fraction of a mm) in
    # every tick with all feet down, whenever the body rotates and nothing translates it
    kinds = {c.output.kind for c in ctrls}
    com_hold = m.com_xy if "phi" in kinds and "xy" not in kinds else None
    # ... and, more exactly, onto the start *margins* of the stances near stability: the
    # feet roll a fraction of a mm as the legs re-pose, and the COM is moved with them
    hold = _MarginHold.start(m, cp.critical_margins) if com_hold is not None else None
    servo = [0.0, 0.0]  # body correction applied so far by the COM servo
    # an activation that does not turn the body holds its *measured* start yaw: the
    # compliant stance lets it rock as the load moves, and the commanded yaw is servoed
    # against that
    yaw_hold = m.yaw if cp.yaw_servo_gain > 0.0 and "phi" not in kinds else None
    yaw_servo = 0.0
    while True:
        elapsed = backend.time - t0
        if elapsed > cp.max_time:
            timed_out = True
            break
        # (every change of ``ref`` below invalidates its kinematics: the cache is current)
        dirs = [direction(ref, c) for c in ctrls]
        movable = np.zeros(N_COORDS)
        for c in ctrls:
            if c.output.kind != "leg" or legs[c.output.leg].phase == TRANSFER:
                movable[list(c.output.coords)] = 1.0
        steps: list[np.ndarray] = []
        basis: list[np.ndarray] = []
        for k, (c, d) in enumerate(zip(ctrls, dirs, strict=True)):
            s, clamped = _own_step(ref, c, d.step, cp)
            s = s * movable
            for g in basis:  # nullspace of every higher-priority controller
                s = nullspace_project(s, g, movable)
            body_converged[k] = _step_small(c, s, cp)
            if clamped and body_converged[k] and movable[c.output.coords[0]]:
                at_limit = True  # a swing foot converged on the boundary of its reach
            steps.append(_saturate(c, s * frac, cp, dt))
            if k == len(ctrls) - 1:
                break  # no controller below this one needs its nullspace
            gm = d.gradient * movable
            for g in basis:
                gm = gm - g * float(g @ gm)
            nrm = float(np.linalg.norm(gm))
            if nrm > 1e-12:
                basis.append(gm / nrm)
        total, blocked = _prioritise(ref, ctrls[0], steps, cp)
        blocked_ticks = blocked_ticks + 1 if blocked else 0
        if blocked_ticks >= cp.blocked_ticks:
            # the dominant admits no subordinate motion: the subordinates have converged on
            # the boundary of the dominant's nullspace (a swing is then put down)
            for k in range(1, len(ctrls)):
                body_converged[k] = True
        prev_rate = _ramp(total, prev_rate, cp, dt)
        airborne = any(lg.phase in (LIFT, TRANSFER, LOWER) for lg in legs)
        before = _planar(ref) if airborne else None
        margin0 = _support_margin(ref, legs) if airborne else 0.0
        limited = _apply_body(ref, total, cp)
        if limited:
            at_limit = True
            for k, c in enumerate(ctrls):
                if c.output.kind != "leg":
                    body_converged[k] = True
        _apply_legs(ref, total, legs, cp, dt, ctrls, body_converged)
        if before is not None:
            margin1 = _support_margin(ref, legs)
            if margin1 < cp.support_margin and margin1 < margin0 - 1e-6:
                # the motion would tip the COM towards the edge of the tripod: undo the planar
                # part of this tick; every controller has converged at this limit
                _restore_planar(ref, before)
                at_limit = True
                body_converged = [True] * len(ctrls)
                for lg in legs:
                    if lg.phase == TRANSFER:
                        lg.phase = LOWER
        m = backend.command(ref)
        ticks += 1
        if com_hold is not None and not any(lg.lifted for lg in legs):
            # bounded (no wind-up if the robot cannot follow) and through _apply_body, so
            # no foot leaves its reach region; not once a leg has been lifted (the swing
            # moves the COM on purpose, and the swing guard keeps its support)
            lim = cp.com_servo_step
            ex, ey = com_hold[0] - m.com_xy[0], com_hold[1] - m.com_xy[1]
            if hold is not None:
                ex, ey = hold.correction(m, (ex, ey))
            cx = max(-lim, min(lim, cp.com_servo_gain * ex))
            cy = max(-lim, min(lim, cp.com_servo_gain * ey))
            room = cp.com_servo_range - math.hypot(servo[0] + cx, servo[1] + cy)
            if room >= 0.0 and (cx or cy):
                corr = np.zeros(N_COORDS)
                corr[0], corr[1] = cx, cy
                if not _apply_body(ref, corr, cp):
                    servo[0] += cx
                    servo[1] += cy
        if yaw_hold is not None:
            e = wrap_angle(yaw_hold - m.yaw)
            lim = cp.yaw_servo_step
            cphi = max(-lim, min(lim, cp.yaw_servo_gain * e)) if abs(e) > 1e-9 else 0.0
            if cphi and abs(yaw_servo + cphi) <= cp.yaw_servo_range:
                corr = np.zeros(N_COORDS)
                corr[PHI_IDX] = cphi
                if not _apply_body(ref, corr, cp):
                    yaw_servo += cphi
        _touchdown(ref, m, legs, cp, ground, lost)
        if on_tick is not None and on_tick(m):
            fell = True
            break
        if _dominant_done(ctrls[0], legs, body_converged[0]) and all(
            lg.phase in (STANCE, PLACED) for lg in legs
        ):
            break

    if timed_out and not fell:
        fell = _recover(backend, ref, legs, cp, ground, lost, on_tick)
    if not fell:
        # settle: hold, and press down any foot the stance rocked off the ground (a rigid
        # four-legged stance is statically indeterminate: a placed foot's preload can tip
        # the body onto a triangle) until all four touch or settle_max_time has passed
        n_settle = max(1, round(cp.settle_time / dt))
        n_max = max(n_settle, round(cp.settle_max_time / dt))
        for k in range(n_max):
            m = backend.command(ref)
            ticks += 1
            if on_tick is not None and on_tick(m):
                fell = True
                break
            if k + 1 >= n_settle and all(m.contacts):
                break
            for leg in range(N_LEGS):
                f = ref.feet[leg]
                if not m.contacts[leg] and f[2] > ground - cp.preload - cp.settle_press:
                    f[2] -= cp.touchdown_speed * dt / 4
                    ref.invalidate()
                    if not ref.feasible():  # a stretched leg cannot press further
                        f[2] += cp.touchdown_speed * dt / 4
                        ref.invalidate()
    ref.invalidate()
    obj_end = (
        tuple(objective(ref, c) for c in ctrls)
        if ref.feasible()
        else tuple(math.nan for _ in ctrls)
    )
    return ActivationResult(
        converged=not timed_out and not fell,
        timed_out=timed_out,
        at_limit=at_limit,
        fell=fell,
        ticks=ticks,
        physics_steps=backend.physics_steps - steps0,
        sim_time=backend.time - t0,
        lifted=tuple(i for i, lg in enumerate(legs) if lg.lifted),
        objective_start=obj_start,
        objective_end=obj_end,
        final=m,
        lost_contact=tuple(lost),
    )


_STANCES = (*itertools.combinations(range(N_LEGS), 3), tuple(range(N_LEGS)))


@dataclass(frozen=True)
class _MarginHold:
    """The stance margins a rotation must keep: those of the stances (all feet in contact)
    whose margin at the start is above ``floor`` - the ones a stance predicate can depend
    on - each weighted by its closeness to a predicate threshold (a margin 0.4 mm above
    the hold threshold matters, one 10 cm inside its polygon hardly)."""

    stances: tuple[tuple[int, ...], ...]
    margins: tuple[float, ...]
    weights: tuple[float, ...]
    floor: ClassVar[float] = -0.01
    near: ClassVar[float] = 0.001  # m: weight 1 / (distance to the nearest threshold + near)

    @classmethod
    def start(cls, m: Measurement, critical: tuple[float, ...]) -> _MarginHold | None:
        keep = []
        for legs in _STANCES:
            if all(m.contacts[i] for i in legs):
                v = stability_margin(m.com_xy, m.feet_xy(legs))
                if v > cls.floor:
                    gap = min((abs(v - t) for t in critical), default=0.0)
                    keep.append((legs, v, 1.0 / (gap + cls.near)))
        if not keep:
            return None
        return cls(tuple(k[0] for k in keep), tuple(k[1] for k in keep),
                   tuple(k[2] for k in keep))

    def correction(self, m: Measurement, hold: tuple[float, float]) -> tuple[float, float]:
        """The COM shift that restores the margins (weighted least squares, linearised by
        finite differences), regularised towards ``hold`` (the shift back onto the start
        COM), which decides the directions the margins leave free."""
        c = m.com_xy
        h = 1e-4
        w = 0.1
        rows: list[tuple[float, float]] = [(w, 0.0), (0.0, w)]
        err: list[float] = [w * hold[0], w * hold[1]]
        for legs, want, k in zip(self.stances, self.margins, self.weights, strict=True):
            feet = m.feet_xy(legs)
            v = stability_margin(c, feet)
            rows.append((k * (stability_margin((c[0] + h, c[1]), feet) - v) / h,
                         k * (stability_margin((c[0], c[1] + h), feet) - v) / h))
            err.append(k * (want - v))
        sol = np.linalg.lstsq(np.asarray(rows), np.asarray(err), rcond=None)[0]
        return float(sol[0]), float(sol[1])


def _prioritise(
    ref: Reference, dom: Controller, steps: Sequence[np.ndarray], cp: ControlParams
) -> tuple[np.ndarray, bool]:
    """Sum the dominant's step and the (already projected) subordinate steps, halving the
    subordinate part while it would still raise the dominant's objective (the projection
    removes the first-order effect; this removes the higher-order rest). Second value: the
    subordinate part had to be dropped entirely."""
    total = steps[0].copy()
    if len(steps) == 1:
        return total, False
    sub = steps[1]  # the subordinates summed row by row, as np.sum(axis=0) does, but cheaper
    for extra in steps[2:]:
        sub = sub + extra
    if all(abs(v) < 1e-7 for v in sub.tolist()):
        return np.asarray(total + sub), False
    base = ref.copy()
    apply_step(base, total)
    j_base = _feasible_objective(base, dom)
    if math.isinf(j_base):  # the dominant's own step leaves reach: _apply_body scales it
        return total, False
    scale = 1.0
    for _ in range(cp.backtrack):
        trial = ref.copy()
        cand = total + scale * sub
        apply_step(trial, cand)
        if _feasible_objective(trial, dom) <= j_base + cp.priority_slack:
            return cand, False
        scale *= 0.5
    return total, True


def _feasible_objective(ref: Reference, ctrl: Controller) -> float:
    """The objective, or +inf where a foot is out of the leg's reach (an infeasible trial)."""
    try:
        return objective(ref, ctrl)
    except IKError:
        return math.inf


def _clamp_foot(
    ref: Reference, leg: int, cp: ControlParams, wx: float, wy: float
) -> tuple[float, float]:
    bxy = ref.world_to_body((wx, wy))
    reach = cp.reach if cp.placement_reach is None else cp.placement_reach
    return ref.body_to_world(reach.project(ref.params, leg, bxy))


def _own_step(
    ref: Reference, c: Controller, step: np.ndarray, cp: ControlParams
) -> tuple[np.ndarray, bool]:
    """The controller's full step, a swing foot's target clamped into its reach region
    (second value: the clamp was active)."""
    if c.output.kind != "leg":
        return step, False
    leg = c.output.leg
    a, b = LEG_IDX[leg]
    fx, fy = ref.feet[leg][0], ref.feet[leg][1]
    ux, uy = fx + step[a], fy + step[b]
    tx, ty = _clamp_foot(ref, leg, cp, ux, uy)
    out = np.zeros(N_COORDS)
    out[a], out[b] = tx - fx, ty - fy
    return out, math.hypot(tx - ux, ty - uy) > 1e-4


def _step_small(c: Controller, s: np.ndarray, cp: ControlParams) -> bool:
    if c.output.kind == "xy":
        return math.hypot(s[0], s[1]) < cp.tol_body
    if c.output.kind == "phi":
        return bool(abs(s[PHI_IDX]) < cp.tol_phi)
    a, b = LEG_IDX[c.output.leg]
    return bool(math.hypot(s[a], s[b]) < cp.tol_foot)


def _saturate(c: Controller, s: np.ndarray, cp: ControlParams, dt: float) -> np.ndarray:
    if c.output.kind == "xy":
        lim, mag = cp.body_speed * dt, math.hypot(s[0], s[1])
    elif c.output.kind == "phi":
        lim, mag = cp.body_rate * dt, abs(s[PHI_IDX])
    else:
        a, b = LEG_IDX[c.output.leg]
        lim, mag = cp.foot_speed * dt, math.hypot(s[a], s[b])
    return s * (lim / mag) if mag > lim else s


_MOVED: dict[tuple[float, ...], tuple[object, float, float, float]] = {}


def _moved_body(ref: Reference, d: np.ndarray) -> tuple[float, float, float]:
    """Body pose after translating by d[0:2] and rotating by d[2] about the COM.

    With the feet fixed a rotation re-poses the legs, and their mass moves the whole-body
    COM; the body is shifted to cancel that (two fixed-point corrections), so a rotation
    leaves the COM - and with it every stance predicate - where it was.
    """
    x, y, phi = ref.x, ref.y, ref.phi
    dphi = float(d[PHI_IDX])
    if dphi != 0.0:
        # a tick asks for the same move several times (the priority check's trial, then
        # the body update): the result is a function of the pose and the step alone
        f0, f1, f2, f3 = ref.feet
        key = (id(ref.params), x, y, phi, ref.z, dphi, *f0, *f1, *f2, *f3)
        hit = _MOVED.get(key)
        if hit is not None:
            return hit[1] + float(d[0]), hit[2] + float(d[1]), hit[3]
        px, py = ref.com_xy()
        c, s = math.cos(dphi), math.sin(dphi)
        rx, ry = x - px, y - py
        x, y = px + c * rx - s * ry, py + s * rx + c * ry
        phi += dphi
        for _ in range(2):
            try:
                cx, cy = ref.com_xy_at(x, y, phi)
            except IKError:
                break
            x, y = x + px - cx, y + py - cy
        if len(_MOVED) >= 16:
            _MOVED.clear()
        _MOVED[key] = (ref.params, x, y, phi)  # the params keep their id() valid
    return x + float(d[0]), y + float(d[1]), phi


def apply_step(ref: Reference, d: np.ndarray) -> None:
    """Apply an 11-vector step to a reference without any limits: body translation, body
    rotation about the COM (feet fixed) and planar foot displacements."""
    body = float(d[0]) != 0.0 or float(d[1]) != 0.0 or float(d[PHI_IDX]) != 0.0
    if body:
        ref.x, ref.y, ref.phi = _moved_body(ref, d)
    moved = []
    for leg in range(N_LEGS):
        a, b = LEG_IDX[leg]
        da, db = float(d[a]), float(d[b])
        if da != 0.0 or db != 0.0:
            ref.feet[leg][0] += da
            ref.feet[leg][1] += db
            moved.append(leg)
    if body:
        ref.invalidate()
    elif moved:  # the kinematics of the legs that did not move still hold
        ref.invalidate_legs(moved)
    # (a zero step changes nothing: every cached value still holds)


def _planar(ref: Reference) -> tuple[float, ...]:
    return (ref.x, ref.y, ref.phi, *(v for f in ref.feet for v in f[:2]))


def _restore_planar(ref: Reference, s: tuple[float, ...]) -> None:
    ref.x, ref.y, ref.phi = s[0], s[1], s[2]
    for leg in range(N_LEGS):
        ref.feet[leg][0], ref.feet[leg][1] = s[3 + 2 * leg], s[4 + 2 * leg]
    ref.invalidate()


def _support_margin(ref: Reference, legs: list[_Leg]) -> float:
    """Stability margin of the model COM w.r.t. the feet that are down."""
    support = [
        (ref.feet[i][0], ref.feet[i][1]) for i in range(N_LEGS) if legs[i].phase in (STANCE, PLACED)
    ]
    return stability_margin(ref.com_xy(), support)


def _ramp(
    total: np.ndarray, prev: tuple[float, float], cp: ControlParams, dt: float
) -> tuple[float, float]:
    """Limit the body's acceleration (in place) so the motion stays quasi-static: the
    zero-moment point moves at most ``h·a/g`` (~1.5 cm at 1.5 m/s²) from the COM."""
    v = math.hypot(total[0], total[1]) / dt
    w = abs(total[PHI_IDX]) / dt
    v_max = prev[0] + cp.body_accel * dt
    w_max = prev[1] + cp.body_ang_accel * dt
    if v > v_max:
        total[0] *= v_max / v
        total[1] *= v_max / v
        v = v_max
    if w > w_max:
        total[PHI_IDX] *= w_max / w
        w = w_max
    return v, w


def _foot_violations(
    reach: Reach, p: RobotParams, feet: Sequence[Sequence[float]], x: float, y: float,
    phi: float,
) -> list[float]:
    """``reach.violations`` (radial, angular) of every foot for a body at (x, y, phi), in
    leg order: the frame change and :class:`~sim.kinematics.Reach`'s polar form written out (the
    body update tries every step with it; a test compares the two)."""
    c, s = math.cos(phi), math.sin(phi)
    out: list[float] = []
    if type(reach) is not Reach:  # a subclass may define its own region
        for i in range(N_LEGS):
            dx, dy = feet[i][0] - x, feet[i][1] - y
            out.extend(reach.violations(p, i, (c * dx + s * dy, -s * dx + c * dy)))
        return out
    r_min, r_max, yaw_max = reach.r_min, reach.r_max, reach.yaw_max
    hips, mounts = p._hips, p._mounts
    atan2, hypot = math.atan2, math.hypot
    for i in range(N_LEGS):
        dx, dy = feet[i][0] - x, feet[i][1] - y
        bx, by = c * dx + s * dy, -s * dx + c * dy
        hx, hy = hips[i]
        ux, uy = bx - hx, by - hy
        a = atan2(uy, ux) - mounts[i]
        r, a = hypot(ux, uy), atan2(math.sin(a), math.cos(a))
        out.append(max(0.0, r_min - r, r - r_max))
        out.append(max(0.0, abs(a) - yaw_max) * r)
    return out


def _apply_body(ref: Reference, total: np.ndarray, cp: ControlParams) -> bool:
    """Move the body by the (scaled-back if needed) step; True when it had to be limited."""
    dx, dy, dphi = float(total[0]), float(total[1]), float(total[PHI_IDX])
    if dx == 0.0 and dy == 0.0 and dphi == 0.0:  # (NaN counts as a move, as in ndarray.any)
        return False
    d = np.zeros(N_COORDS)
    d[0], d[1], d[PHI_IDX] = dx, dy, dphi
    p = ref.params
    # every foot, the airborne ones too: a body moving away from a lifted foot would leave
    # it out of the leg's reach (an infeasible command) before it is put down

    def violations(x: float, y: float, phi: float) -> list[float]:
        return _foot_violations(cp.reach, p, ref.feet, x, y, phi)

    # per foot and per component (radial, angular): a foot already outside its region (a
    # measured pose) may not go further out, and no other foot may leave its region - a
    # bound on the largest violation alone would let every foot drift out to the worst
    # one's, and a bound on the sum would let a foot trade angle for radius
    allowed = [max(v, 0.0) + 1e-9 for v in violations(ref.x, ref.y, ref.phi)]
    scale = 1.0
    for _ in range(cp.backtrack + 1):
        x, y, phi = _moved_body(ref, d * scale)
        if all(v <= a for v, a in zip(violations(x, y, phi), allowed, strict=True)):
            ref.x, ref.y, ref.phi = x, y, phi
            ref.invalidate()
            return scale < 1.0
        scale *= 0.5
    return True


def _apply_legs(
    ref: Reference,
    total: np.ndarray,
    legs: list[_Leg],
    cp: ControlParams,
    dt: float,
    ctrls: Sequence[Controller],
    converged: list[bool],
) -> None:
    ground = ref.params.foot_height()
    top = ground + cp.clearance
    for k, c in enumerate(ctrls):
        if c.output.kind != "leg":
            continue
        leg = c.output.leg
        st = legs[leg]
        f = ref.feet[leg]
        if st.phase == LIFT:  # unload gently, then lift fast (symmetric to the touchdown)
            f[2] = min(top, f[2] + _lowering(f[2] - ground, cp) * dt)
            if f[2] >= top - 1e-9:
                st.phase = TRANSFER
        elif st.phase == TRANSFER:
            a, b = LEG_IDX[leg]
            tx, ty = _clamp_foot(ref, leg, cp, f[0] + total[a], f[1] + total[b])
            if cp.viable_margin is not None:
                px, py = f[0], f[1]
                f[0], f[1] = tx, ty
                ref.invalidate()
                if not viable(ref, cp, cp.viable_margin):
                    f[0], f[1] = px, py
                    ref.invalidate()
                    if viable(ref, cp, cp.viable_margin):  # the last viable position:
                        st.phase = LOWER  # the foot is put down there
                        continue
            f[0], f[1] = tx, ty
            if converged[k]:
                st.phase = LOWER
        elif st.phase == LOWER:
            f[2] -= _lowering(f[2] - ground, cp) * dt
    # the body may have moved: keep lifted feet inside their reach regions
    for leg in range(N_LEGS):
        if legs[leg].phase in (LIFT, TRANSFER, LOWER):
            f = ref.feet[leg]
            f[0], f[1] = _clamp_foot(ref, leg, cp, f[0], f[1])
    ref.invalidate()


def viable(ref: Reference, cp: ControlParams, margin: float) -> bool:
    """Whether, with every foot on the ground where it is, some support triangle can hold
    the COM with ``margin``: a body position (same yaw, the COM's offset from the body as
    now) inside every foot's reach puts the COM there. Sampled at the COM as it is, the
    triangle's incentre and halfway and a quarter of the way from it to each corner."""
    cx, cy = ref.com_xy()
    ox, oy = cx - ref.x, cy - ref.y
    feet = [(f[0], f[1]) for f in ref.feet]
    for tri in STANCES:
        if len(tri) != 3:
            continue
        pts = [feet[i] for i in tri]
        (ax, ay), (bx, by), (qx, qy) = pts
        la = math.hypot(bx - qx, by - qy)
        lb = math.hypot(ax - qx, ay - qy)
        lc = math.hypot(ax - bx, ay - by)
        per = la + lb + lc
        if per <= 0.0:
            continue
        ix, iy = (la * ax + lb * bx + lc * qx) / per, (la * ay + lb * by + lc * qy) / per
        cands = [(cx, cy), (ix, iy)] + [(ix + t * (vx - ix), iy + t * (vy - iy))
                                        for vx, vy in pts for t in (0.25, 0.5)]
        for px, py in cands:
            if stability_margin((px, py), pts) < margin:
                continue
            v = _foot_violations(cp.reach, ref.params, ref.feet, px - ox, py - oy, ref.phi)
            if max(v) <= 1e-9:
                return True
    return False


def _lowering(height: float, cp: ControlParams) -> float:
    """Vertical swing speed: fast in the air, slow within ``approach`` of the ground."""
    return cp.lift_speed if height > cp.approach else cp.touchdown_speed


def _touchdown(
    ref: Reference,
    m: Measurement,
    legs: list[_Leg],
    cp: ControlParams,
    ground: float,
    lost: list[int],
) -> None:
    for leg in range(N_LEGS):
        st = legs[leg]
        if st.phase != LOWER:
            continue
        f = ref.feet[leg]
        if m.contacts[leg] or f[2] <= ground - cp.lower_limit:
            if not m.contacts[leg]:
                lost.append(leg)
            f[2] = ground - cp.preload
            st.phase = PLACED
            ref.invalidate()


def _dominant_done(dom: Controller, legs: list[_Leg], converged: bool) -> bool:
    if dom.output.kind == "leg":
        return legs[dom.output.leg].phase in (STANCE, PLACED)
    return converged


def _recover(
    backend: Backend,
    ref: Reference,
    legs: list[_Leg],
    cp: ControlParams,
    ground: float,
    lost: list[int],
    on_tick: TickCallback | None,
) -> bool:
    """After a time-out: put every lifted foot down where it is. True on a fall."""
    for st in legs:
        if st.phase in (LIFT, TRANSFER):
            st.phase = LOWER
    t0 = backend.time
    dt = backend.control_dt
    while any(st.phase == LOWER for st in legs) and backend.time - t0 < cp.recover_time:
        for leg in range(N_LEGS):
            if legs[leg].phase == LOWER:
                ref.feet[leg][2] -= _lowering(ref.feet[leg][2] - ground, cp) * dt
        ref.invalidate()
        m = backend.command(ref)
        _touchdown(ref, m, legs, cp, ground, lost)
        if on_tick is not None and on_tick(m):
            return True
    return False
