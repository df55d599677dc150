"""Small planar geometry helpers: convex hulls, stability margins, angles."""

from __future__ import annotations

import math
from collections.abc import Sequence

Point = tuple[float, float]


def _cross(o: Point, a: Point, b: Point) -> float:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def convex_hull(points: Sequence[Point]) -> list[Point]:
    """Counter-clockwise convex hull (Andrew's monotone chain); collinear points dropped."""
    pts = sorted(set(points))
    if len(pts) <= 2:
        return list(pts)
    if len(pts) == 3:  # a support triangle: the chain below, unrolled (the common case)
        p0, p1, p2 = pts
        lower_keeps = _cross(p0, p1, p2) > 1e-15
        upper_keeps = _cross(p2, p1, p0) > 1e-15
        return [p0, *([p1] if lower_keeps else []), p2, *([p1] if upper_keeps else [])]
    return _monotone_chain(pts)


def _monotone_chain(pts: list[Point]) -> list[Point]:
    """Andrew's monotone chain over sorted, distinct points."""
    cross = _cross
    lower: list[Point] = []
    for q in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], q) <= 1e-15:
            lower.pop()
        lower.append(q)
    upper: list[Point] = []
    for q in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], q) <= 1e-15:
            upper.pop()
        upper.append(q)
    return lower[:-1] + upper[:-1]


def _segment_distance(p: Point, a: Point, b: Point) -> float:
    ax, ay = b[0] - a[0], b[1] - a[1]
    l2 = ax * ax + ay * ay
    if l2 <= 0.0:
        return math.hypot(p[0] - a[0], p[1] - a[1])
    t = max(0.0, min(1.0, ((p[0] - a[0]) * ax + (p[1] - a[1]) * ay) / l2))
    return math.hypot(p[0] - a[0] - t * ax, p[1] - a[1] - t * ay)


def stability_margin(p: Point, support: Sequence[Point]) -> float:
    """Signed distance from ``p`` to the boundary of the convex hull of ``support``.

    Positive inside (the distance to the nearest edge), negative outside (minus the distance
    to the hull). With fewer than three non-collinear points the hull has no interior and
    the margin is minus the distance to the segment or point.
    """
    return hull_margin(p, convex_hull(support))


def hull_margin(p: Point, hull: list[Point]) -> float:
    """Signed distance from ``p`` to the boundary of a counter-clockwise convex hull
    (:func:`convex_hull`'s): :func:`stability_margin` with the hull computed once, for
    many points of one support."""
    if not hull:
        return -math.inf
    if len(hull) == 1:
        return -math.hypot(p[0] - hull[0][0], p[1] - hull[0][1])
    if len(hull) == 2:
        return -_segment_distance(p, hull[0], hull[1])
    inside = True
    best = math.inf
    px, py = p
    hypot = math.hypot
    a = hull[-1]
    for b in hull:  # the edges (a, b), the closing one first (min is order-free)
        ax, ay = a
        ex, ey = b[0] - ax, b[1] - ay
        if ex * (py - ay) - ey * (px - ax) < 0.0:
            inside = False
        # = _segment_distance(p, a, b), inlined (every predicate evaluates this)
        l2 = ex * ex + ey * ey
        if l2 <= 0.0:
            d = hypot(px - ax, py - ay)
        else:
            t = max(0.0, min(1.0, ((px - ax) * ex + (py - ay) * ey) / l2))
            d = hypot(px - ax - t * ex, py - ay - t * ey)
        best = min(best, d)
        a = b
    return best if inside else -best


def centroid(points: Sequence[Point]) -> Point:
    """Vertex centroid (mean of the points)."""
    n = len(points)
    return (sum(q[0] for q in points) / n, sum(q[1] for q in points) / n)


def wrap_angle(a: float) -> float:
    """Angle wrapped to (-pi, pi]."""
    return math.atan2(math.sin(a), math.cos(a))


def yaw_from_quaternion(q: Sequence[float]) -> float:
    x, y, z, w = q
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def tilt_from_quaternion(q: Sequence[float]) -> float:
    """Angle between the body's z axis and the world's z axis."""
    x, y = q[0], q[1]
    cz = 1.0 - 2.0 * (x * x + y * y)  # (R e_z) . e_z
    return math.acos(max(-1.0, min(1.0, cz)))
