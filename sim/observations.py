"""What the environment reports about an activation beyond the DEDS state: how far the stance
feet slipped (``info["stance_slip"]``) and where the feet stand relative to the body
(``info["foot_bands"]``, the learner's ``feet`` feature, :mod:`sim.features`).
"""

from __future__ import annotations

import bisect
import math

from sim.kinematics import Measurement
from sim.robot import RobotParams

#: m: the fore-aft bands of :func:`foot_bands` - a foot's offset from its neutral position
#: along the body's x axis below −65 mm, −65..−25, −25..+25 or above +25 mm
FOOT_BANDS: tuple[float, float, float] = (-0.065, -0.025, 0.025)


def stance_slip(before: Measurement, after: Measurement, lifted: tuple[int, ...]) -> float:
    """How far (m) the feet that stayed on the ground moved over an activation: the largest
    planar displacement of a foot in contact before and after it and not lifted in between.
    A stance foot does not move on the ideal robot; on PyBullet this is the feet's slip (and
    the rolling of their spheres, whose centres are measured)."""
    out = 0.0
    for leg in range(len(before.feet)):
        if leg in lifted or not (before.contacts[leg] and after.contacts[leg]):
            continue
        (x0, y0, _), (x1, y1, _) = before.feet[leg], after.feet[leg]
        out = max(out, math.hypot(x1 - x0, y1 - y0))
    return out


def stance_shift(before: Measurement, after: Measurement) -> tuple[float, float]:
    """How far (world x, y, m) the centroid of all the feet moved over an activation: the
    stance's progress. It differs from the body's by the change of the body's offset from
    its feet, which the legs' reach bounds, so over a long run both progress alike."""
    n = len(before.feet)
    dx = sum(a[0] - b[0] for a, b in zip(after.feet, before.feet, strict=True)) / n
    dy = sum(a[1] - b[1] for a, b in zip(after.feet, before.feet, strict=True)) / n
    return dx, dy


def foot_bands(robot: RobotParams, m: Measurement) -> int:
    """Where the feet stand relative to the body, which the DEDS state does not say: each
    foot's fore-aft band (0..3 of ``FOOT_BANDS``) relative to its neutral position in the
    body frame, leg 0 in the highest two bits (256 values)."""
    c, s = math.cos(m.yaw), math.sin(m.yaw)
    bx, by = m.body[0], m.body[1]
    v = 0
    for leg, f in enumerate(m.feet):
        ex = c * (f[0] - bx) + s * (f[1] - by) - robot.neutral_foot_body(leg)[0]
        v = 4 * v + bisect.bisect_right(FOOT_BANDS, ex)
    return v
