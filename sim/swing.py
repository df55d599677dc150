"""Swings: a leg output lifts its foot, transfers it and lowers it until contact is measured;
the support-margin hold and the recovery after a time-out (used by
:func:`sim.activation.run_activation`).
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from sim.backend import Backend, TickCallback
from sim.control_params import ControlParams
from sim.controllers import (
    LEG_IDX,
    Controller,
)
from sim.geometry import stability_margin
from sim.kinematics import Measurement, Reference
from sim.motion import clamp_foot, viable
from sim.robot import N_LEGS

#: a leg's phase in an activation
STANCE, LIFT, TRANSFER, LOWER, PLACED = "stance", "lift", "transfer", "lower", "placed"


@dataclass
class Leg:
    phase: str = STANCE
    lifted: bool = False


#: every stance the margin hold may keep: the four triangles and the full stance
SUPPORT_STANCES = (*itertools.combinations(range(N_LEGS), 3), tuple(range(N_LEGS)))


@dataclass(frozen=True)
class MarginHold:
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
    def start(cls, m: Measurement, critical: tuple[float, ...]) -> MarginHold | None:
        keep = []
        for legs in SUPPORT_STANCES:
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


def support_margin(ref: Reference, legs: list[Leg]) -> float:
    """Stability margin of the model COM w.r.t. the feet that are down."""
    support = [
        (ref.feet[i][0], ref.feet[i][1]) for i in range(N_LEGS) if legs[i].phase in (STANCE, PLACED)
    ]
    return stability_margin(ref.com_xy(), support)


def apply_legs(
    ref: Reference,
    total: np.ndarray,
    legs: list[Leg],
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
            f[2] = min(top, f[2] + lowering(f[2] - ground, cp) * dt)
            if f[2] >= top - 1e-9:
                st.phase = TRANSFER
        elif st.phase == TRANSFER:
            a, b = LEG_IDX[leg]
            tx, ty = clamp_foot(ref, leg, cp, f[0] + total[a], f[1] + total[b])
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
            f[2] -= lowering(f[2] - ground, cp) * dt
    # the body may have moved: keep lifted feet inside their reach regions
    for leg in range(N_LEGS):
        if legs[leg].phase in (LIFT, TRANSFER, LOWER):
            f = ref.feet[leg]
            f[0], f[1] = clamp_foot(ref, leg, cp, f[0], f[1])
    ref.invalidate()


def lowering(height: float, cp: ControlParams) -> float:
    """Vertical swing speed: fast in the air, slow within ``approach`` of the ground."""
    return cp.lift_speed if height > cp.approach else cp.touchdown_speed


def touchdown(
    ref: Reference,
    m: Measurement,
    legs: list[Leg],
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


def dominant_done(dom: Controller, legs: list[Leg], converged: bool) -> bool:
    if dom.output.kind == "leg":
        return legs[dom.output.leg].phase in (STANCE, PLACED)
    return converged


def recover(
    backend: Backend,
    ref: Reference,
    legs: list[Leg],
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
                ref.feet[leg][2] -= lowering(ref.feet[leg][2] - ground, cp) * dt
        ref.invalidate()
        m = backend.command(ref)
        touchdown(ref, m, legs, cp, ground, lost)
        if on_tick is not None and on_tick(m):
            return True
    return False
