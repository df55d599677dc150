"""Predicate evaluation on measurements, with every threshold in one place.

* ``p(contact, S)``: every foot of S touches the ground and the COM's ground projection lies
  inside the convex hull of S's feet with a margin of at least ``Thresholds.contact_margin``.
* ``p(posture, L)``: ``Σ_{l∈L} ½ (q_l − q*)ᵀ W (q_l − q*)`` (measured joint angles) is at
  most ``posture_tol_leg`` for one leg, ``posture_tol_all`` for several.

Predicates never look at the commanded reference, only at the measurement.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from supervisor.ir import Predicate

from .control_basis import CONTACT, POSTURE, _parse_legs, posture_cost
from .geometry import stability_margin
from .model import Measurement
from .robot import RobotParams


@dataclass(frozen=True)
class Thresholds:
    """Every threshold of predicates and of the physical safety monitor.

    contact_margin
        min. distance (m) of the COM projection inside the support polygon for p(contact, S).
        Larger than 0, so two opposing triangles (sharing a diagonal) are never both stable.
    contact_margin_hold
        hysteresis: while an activation runs, a contact predicate keeps holding down to this
        margin (m), so millimetre wobble of a stance near the threshold is not an event.
    contact_force, contact_height
        a foot touches the ground when its contact normal force is at least ``contact_force``
        (N) or its centre is within ``contact_height`` (m) of its resting height on the plane
        (PyBullet occasionally drops a resting contact point for a step).
    posture_tol_leg, posture_tol_all
        max. posture cost ½ Σ w (q − q*)² (rad²) of one leg / summed over several legs.
    tilt_max
        safety: a fall when the body's z axis tilts more than this (rad) from vertical.
    com_outside_tol, com_outside_time
        safety: a fall when the COM projects more than ``com_outside_tol`` (m) outside the
        hull of the feet actually in contact for ``com_outside_time`` (s) without a break.
    """

    contact_margin: float = 0.02
    contact_margin_hold: float = 0.01
    contact_force: float = 0.2
    contact_height: float = 0.003
    posture_tol_leg: float = 0.02
    posture_tol_all: float = 0.05
    tilt_max: float = 0.10
    com_outside_tol: float = 0.005
    com_outside_time: float = 0.10


@dataclass(frozen=True)
class PredicateRule:
    """How one spec predicate is evaluated."""

    name: str
    controller: str
    legs: tuple[int, ...]

    @classmethod
    def from_predicate(cls, pred: Predicate) -> PredicateRule:
        if pred.controller not in (CONTACT, POSTURE):
            raise ValueError(
                f"predicate {pred.name!r}: the simulator evaluates only predicates of the "
                f"'contact' and 'posture' controllers, not {pred.controller!r}"
            )
        legs = _parse_legs(pred.inputs)
        if pred.controller == CONTACT and len(legs) < 3:
            raise ValueError(f"predicate {pred.name!r}: a contact stance needs 3 or 4 legs")
        return cls(pred.name, pred.controller, legs)


def contact_margin_of(m: Measurement, legs: Sequence[int]) -> float:
    """Stability margin (m) of the COM w.r.t. the hull of the given feet (contact ignored)."""
    return stability_margin(m.com_xy, m.feet_xy(tuple(legs)))


def posture_of(params: RobotParams, m: Measurement, legs: Sequence[int]) -> float:
    return sum(posture_cost(params, m.joints[leg]) for leg in legs)


def holds(
    rule: PredicateRule, m: Measurement, params: RobotParams, th: Thresholds, during: bool = False
) -> bool:
    """The predicate's value; ``during`` an activation the contact margin is the (lower)
    hold margin (hysteresis)."""
    if rule.controller == CONTACT:
        if not all(m.contacts[i] for i in rule.legs):
            return False
        margin = th.contact_margin_hold if during else th.contact_margin
        return contact_margin_of(m, rule.legs) >= margin
    tol = th.posture_tol_leg if len(rule.legs) == 1 else th.posture_tol_all
    return posture_of(params, m, rule.legs) <= tol


class PredicateEvaluator:
    """Evaluates a spec's predicates (in declaration order) on measurements."""

    def __init__(
        self, predicates: Sequence[Predicate], params: RobotParams, thresholds: Thresholds
    ) -> None:
        self.rules = tuple(PredicateRule.from_predicate(p) for p in predicates)
        self.params = params
        self.thresholds = thresholds

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(r.name for r in self.rules)

    def values(self, m: Measurement, during: bool = False) -> tuple[bool, ...]:
        return tuple(holds(r, m, self.params, self.thresholds, during) for r in self.rules)

    def state(self, m: Measurement, during: bool = False) -> int:
        """Bitmask of the predicates; ``during=True`` for ticks inside an activation."""
        return encode(self.values(m, during))


def encode(values: Sequence[bool]) -> int:
    """Bitmask: bit i is predicate i."""
    s = 0
    for i, v in enumerate(values):
        if v:
            s |= 1 << i
    return s


def decode(state: int, n: int) -> tuple[bool, ...]:
    return tuple(bool(state >> i & 1) for i in range(n))
