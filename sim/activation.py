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

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from sim.backend import Backend, TickCallback
from sim.control_params import ControlParams
from sim.controllers import (
    LEG_IDX,
    N_COORDS,
    PHI_IDX,
    Controller,
    direction,
    nullspace_project,
    objective,
)
from sim.geometry import stability_margin, wrap_angle
from sim.kinematics import Measurement, Reference
from sim.motion import (
    apply_body,
    clamp_foot,
    own_step,
    planar,
    prioritise,
    ramp,
    restore_planar,
    saturate,
    step_small,
)
from sim.robot import N_LEGS
from sim.swing import (
    LIFT,
    LOWER,
    PLACED,
    STANCE,
    TRANSFER,
    Leg,
    MarginHold,
    apply_legs,
    dominant_done,
    recover,
    support_margin,
    touchdown,
)

#: an exact body shift (``Controller.exact``) takes its remainder at most this many times,
#: until its step is below EXACT_TOL (m)
EXACT_ITERATIONS = 8
EXACT_TOL = 1e-7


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


def _on_model(ref: Reference, ctrl: Controller, cp: ControlParams, dt: float) -> Reference:
    """Where the activation of ``ctrl`` alone leaves the model (the ideal robot, the
    controllers' own kinematics) started from a copy of ``ref``."""
    from sim.backend import KinematicBackend

    model = ref.copy()
    run_activation(KinematicBackend(model, control_dt=dt), [ctrl], model, cp)
    return model


def shift_makes_stance(ref: Reference, ctrl: Controller, cp: ControlParams,
                       dt: float) -> bool:
    """Whether the body shift ``ctrl``, run on the model (the ideal robot from ``ref``, the
    controllers' own kinematics), ends with the COM inside its stance by the goal's margin
    (``Goals.shift_margin``, the margin at which the stance's predicate becomes true). The
    shift guard (``MotionOptions.shift_guard``) starts a shift only where it does: a shift
    then makes its stance or does not move, instead of stopping short of it at a foot's
    reach limit, at a place that depends on where the body came from."""
    if ctrl.shift_margin is None:
        raise AssertionError("the shift guard needs a shift with a margin goal")
    free = dataclasses.replace(cp, options=dataclasses.replace(cp.options, shift_guard=False))
    model = _on_model(ref, ctrl, free, dt)
    tri = [(model.feet[i][0], model.feet[i][1]) for i in ctrl.legs]
    return stability_margin(model.com_xy(), tri) >= ctrl.shift_margin


def shift_distance(ref: Reference, ctrl: Controller, cp: ControlParams, dt: float) -> float:
    """How far (m) the body shift ``ctrl``, run on the model (the ideal robot from ``ref``),
    moves the body: below a few mm, the contact controller is at a fixed point (at its goal,
    or at a foot's reach limit short of it). The limit predicates read it
    (:mod:`sim.predicates`)."""
    if ctrl.output.kind != "xy":
        raise AssertionError("shift_distance needs a body shift")
    model = _on_model(ref, ctrl, cp, dt)
    return math.hypot(model.x - ref.x, model.y - ref.y)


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
    legs = [Leg() for _ in range(N_LEGS)]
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
            target = clamp_foot(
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
            legs[c.output.leg] = Leg(LIFT, True)
    # ... and which body shifts: with the shift guard, a shift onto a stance that, run first on
    # the model, would stop short of making its stance does not start
    refused = [
        cp.shift_guard and c.output.kind == "xy" and c.shift_from == "stance"
        and c.shift_margin is not None and not shift_makes_stance(ref, c, cp, dt)
        for c in ctrls
    ]
    if any(refused):
        at_limit = True

    fell = False
    timed_out = False
    body_converged = [False] * len(ctrls)
    blocked_ticks = 0
    prev_rate = (0.0, 0.0)  # body speed (m/s) and yaw rate (rad/s) of the previous tick
    lost: list[int] = []
    ticks = 0
    m = backend.measure()
    # a rotation about the COM must leave every stance as it was: besides the model
    # correction in moved_body, the body is servoed back onto the *measured* start COM
    # (the compliant legs shift the load, and with it the COM, by a fraction of a mm) in
    # every tick with all feet down, whenever the body rotates and nothing translates it
    kinds = {c.output.kind for c in ctrls}
    com_hold = m.com_xy if "phi" in kinds and "xy" not in kinds else None
    # ... and, more exactly, onto the start *margins* of the stances near stability: the
    # feet roll a fraction of a mm as the legs re-pose, and the COM is moved with them
    hold = MarginHold.start(m, cp.critical_margins) if com_hold is not None else None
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
        for c, no in zip(ctrls, refused, strict=True):
            if no:
                continue
            if c.output.kind != "leg" or legs[c.output.leg].phase == TRANSFER:
                movable[list(c.output.coords)] = 1.0
        steps: list[np.ndarray] = []
        basis: list[np.ndarray] = []
        for k, (c, d) in enumerate(zip(ctrls, dirs, strict=True)):
            s, clamped = own_step(ref, c, d.step, cp)
            s = s * movable
            for g in basis:  # nullspace of every higher-priority controller
                s = nullspace_project(s, g, movable)
            body_converged[k] = step_small(c, s, cp)
            if clamped and body_converged[k] and movable[c.output.coords[0]]:
                at_limit = True  # a swing foot converged on the boundary of its reach
            # an exact controller's last tick takes the whole remainder (Controller.exact)
            steps.append(saturate(c, s if c.exact and body_converged[k] else s * frac, cp, dt))
            if k == len(ctrls) - 1:
                break  # no controller below this one needs its nullspace
            gm = d.gradient * movable
            for g in basis:
                gm = gm - g * float(g @ gm)
            nrm = float(np.linalg.norm(gm))
            if nrm > 1e-12:
                basis.append(gm / nrm)
        total, blocked = prioritise(ref, ctrls[0], steps, cp)
        blocked_ticks = blocked_ticks + 1 if blocked else 0
        if blocked_ticks >= cp.blocked_ticks:
            # the dominant admits no subordinate motion: the subordinates have converged on
            # the boundary of the dominant's nullspace (a swing is then put down)
            for k in range(1, len(ctrls)):
                body_converged[k] = True
        prev_rate = ramp(total, prev_rate, cp, dt)
        airborne = any(lg.phase in (LIFT, TRANSFER, LOWER) for lg in legs)
        before = planar(ref) if airborne else None
        margin0 = support_margin(ref, legs) if airborne else 0.0
        limited = apply_body(ref, total, cp)
        if not limited and ctrls[0].exact and body_converged[0] and ctrls[0].output.kind == "xy":
            # the COM is not rigid with the body (the legs re-pose as it moves), so the
            # last step leaves a remainder of a few percent: take it until the COM is on
            # its goal
            for _ in range(EXACT_ITERATIONS):
                rest = direction(ref, ctrls[0]).step
                if math.hypot(rest[0], rest[1]) < EXACT_TOL or apply_body(ref, rest, cp):
                    break
        if limited:
            at_limit = True
            for k, c in enumerate(ctrls):
                if c.output.kind != "leg":
                    body_converged[k] = True
        apply_legs(ref, total, legs, cp, dt, ctrls, body_converged)
        if before is not None:
            margin1 = support_margin(ref, legs)
            if margin1 < cp.support_margin and margin1 < margin0 - 1e-6:
                # the motion would tip the COM towards the edge of the tripod: undo the planar
                # part of this tick; every controller has converged at this limit
                restore_planar(ref, before)
                at_limit = True
                body_converged = [True] * len(ctrls)
                for lg in legs:
                    if lg.phase == TRANSFER:
                        lg.phase = LOWER
        m = backend.command(ref)
        ticks += 1
        if com_hold is not None and not any(lg.lifted for lg in legs):
            # bounded (no wind-up if the robot cannot follow) and through apply_body, so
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
                if not apply_body(ref, corr, cp):
                    servo[0] += cx
                    servo[1] += cy
        if yaw_hold is not None:
            e = wrap_angle(yaw_hold - m.yaw)
            lim = cp.yaw_servo_step
            cphi = max(-lim, min(lim, cp.yaw_servo_gain * e)) if abs(e) > 1e-9 else 0.0
            if cphi and abs(yaw_servo + cphi) <= cp.yaw_servo_range:
                corr = np.zeros(N_COORDS)
                corr[PHI_IDX] = cphi
                if not apply_body(ref, corr, cp):
                    yaw_servo += cphi
        touchdown(ref, m, legs, cp, ground, lost)
        if on_tick is not None and on_tick(m):
            fell = True
            break
        if dominant_done(ctrls[0], legs, body_converged[0]) and all(
            lg.phase in (STANCE, PLACED) for lg in legs
        ):
            break

    if timed_out and not fell:
        fell = recover(backend, ref, legs, cp, ground, lost, on_tick)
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
