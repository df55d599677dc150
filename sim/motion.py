"""One tick's body and foot steps: priorities between controllers, saturation, and keeping every
supporting foot inside its reach region (used by :func:`sim.activation.run_activation`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from sim.control_params import ControlParams
from sim.controllers import (
    LEG_IDX,
    N_COORDS,
    PHI_IDX,
    STANCES,
    Controller,
    objective,
)
from sim.errors import IKError
from sim.geometry import stability_margin
from sim.kinematics import Reach, Reference
from sim.robot import N_LEGS, RobotParams


def prioritise(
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
    j_base = feasible_objective(base, dom)
    if math.isinf(j_base):  # the dominant's own step leaves reach: apply_body scales it
        return total, False
    scale = 1.0
    for _ in range(cp.backtrack):
        trial = ref.copy()
        cand = total + scale * sub
        apply_step(trial, cand)
        if feasible_objective(trial, dom) <= j_base + cp.priority_slack:
            return cand, False
        scale *= 0.5
    return total, True


def feasible_objective(ref: Reference, ctrl: Controller) -> float:
    """The objective, or +inf where a foot is out of the leg's reach (an infeasible trial)."""
    try:
        return objective(ref, ctrl)
    except IKError:
        return math.inf


def clamp_foot(
    ref: Reference, leg: int, cp: ControlParams, wx: float, wy: float
) -> tuple[float, float]:
    bxy = ref.world_to_body((wx, wy))
    reach = cp.reach if cp.placement_reach is None else cp.placement_reach
    return ref.body_to_world(reach.project(ref.params, leg, bxy))


def own_step(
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
    tx, ty = clamp_foot(ref, leg, cp, ux, uy)
    out = np.zeros(N_COORDS)
    out[a], out[b] = tx - fx, ty - fy
    return out, math.hypot(tx - ux, ty - uy) > 1e-4


def step_small(c: Controller, s: np.ndarray, cp: ControlParams) -> bool:
    if c.output.kind == "xy":
        return math.hypot(s[0], s[1]) < cp.tol_body
    if c.output.kind == "phi":
        return bool(abs(s[PHI_IDX]) < cp.tol_phi)
    a, b = LEG_IDX[c.output.leg]
    return bool(math.hypot(s[a], s[b]) < cp.tol_foot)


def saturate(c: Controller, s: np.ndarray, cp: ControlParams, dt: float) -> np.ndarray:
    if c.output.kind == "xy":
        lim, mag = cp.body_speed * dt, math.hypot(s[0], s[1])
    elif c.output.kind == "phi":
        lim, mag = cp.body_rate * dt, abs(s[PHI_IDX])
    else:
        a, b = LEG_IDX[c.output.leg]
        lim, mag = cp.foot_speed * dt, math.hypot(s[a], s[b])
    return s * (lim / mag) if mag > lim else s


MOVED: dict[tuple[float, ...], tuple[object, float, float, float]] = {}


def moved_body(ref: Reference, d: np.ndarray) -> tuple[float, float, float]:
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
        hit = MOVED.get(key)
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
        if len(MOVED) >= 16:
            MOVED.clear()
        MOVED[key] = (ref.params, x, y, phi)  # the params keep their id() valid
    return x + float(d[0]), y + float(d[1]), phi


def apply_step(ref: Reference, d: np.ndarray) -> None:
    """Apply an 11-vector step to a reference without any limits: body translation, body
    rotation about the COM (feet fixed) and planar foot displacements."""
    body = float(d[0]) != 0.0 or float(d[1]) != 0.0 or float(d[PHI_IDX]) != 0.0
    if body:
        ref.x, ref.y, ref.phi = moved_body(ref, d)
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


def planar(ref: Reference) -> tuple[float, ...]:
    return (ref.x, ref.y, ref.phi, *(v for f in ref.feet for v in f[:2]))


def restore_planar(ref: Reference, s: tuple[float, ...]) -> None:
    ref.x, ref.y, ref.phi = s[0], s[1], s[2]
    for leg in range(N_LEGS):
        ref.feet[leg][0], ref.feet[leg][1] = s[3 + 2 * leg], s[4 + 2 * leg]
    ref.invalidate()


def ramp(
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


def foot_violations(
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


def apply_body(ref: Reference, total: np.ndarray, cp: ControlParams) -> bool:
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
        return foot_violations(cp.reach, p, ref.feet, x, y, phi)

    # per foot and per component (radial, angular): a foot already outside its region (a
    # measured pose) may not go further out, and no other foot may leave its region - a
    # bound on the largest violation alone would let every foot drift out to the worst
    # one's, and a bound on the sum would let a foot trade angle for radius
    allowed = [max(v, 0.0) + 1e-9 for v in violations(ref.x, ref.y, ref.phi)]
    scale = 1.0
    for _ in range(cp.backtrack + 1):
        x, y, phi = moved_body(ref, d * scale)
        if all(v <= a for v, a in zip(violations(x, y, phi), allowed, strict=True)):
            ref.x, ref.y, ref.phi = x, y, phi
            ref.invalidate()
            return scale < 1.0
        scale *= 0.5
    return True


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
            v = foot_violations(cp.reach, ref.params, ref.feet, px - ox, py - oy, ref.phi)
            if max(v) <= 1e-9:
                return True
    return False
