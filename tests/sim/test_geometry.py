from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from sim.geometry import centroid, convex_hull, stability_margin, tilt_from_quaternion, wrap_angle

SQUARE = [(1.0, 1.0), (1.0, -1.0), (-1.0, -1.0), (-1.0, 1.0)]


def test_hull_drops_interior_points() -> None:
    assert len(convex_hull([*SQUARE, (0.0, 0.0), (0.5, 0.2)])) == 4


def test_margin_inside_outside_and_degenerate() -> None:
    assert stability_margin((0.0, 0.0), SQUARE) == pytest.approx(1.0)
    assert stability_margin((0.5, 0.0), SQUARE) == pytest.approx(0.5)
    assert stability_margin((2.0, 0.0), SQUARE) == pytest.approx(-1.0)
    assert stability_margin((0.0, 1.0), [(-1.0, 0.0), (1.0, 0.0)]) == pytest.approx(-1.0)
    tri = [(1.0, 1.0), (1.0, -1.0), (-1.0, -1.0)]
    assert stability_margin((0.0, 0.0), tri) == pytest.approx(0.0, abs=1e-12)
    assert stability_margin(centroid(tri), tri) > 0


def test_angles() -> None:
    assert wrap_angle(3 * math.pi) == pytest.approx(math.pi)
    assert tilt_from_quaternion((0.0, 0.0, 0.0, 1.0)) == pytest.approx(0.0)
    s = math.sin(0.25)
    assert tilt_from_quaternion((s, 0.0, 0.0, math.cos(0.25))) == pytest.approx(0.5)


_coord = st.floats(-0.3, 0.3, allow_nan=False)


@given(st.lists(st.tuples(_coord, _coord), min_size=3, max_size=3),
       st.floats(-1e-3, 1e-3))
def test_triangle_hull_is_the_general_chain(pts: list[tuple[float, float]],
                                             bend: float) -> None:
    from sim.geometry import _monotone_chain

    near = [pts[0], pts[1], ((pts[0][0] + pts[1][0]) / 2 + bend * 1e-12,
                             (pts[0][1] + pts[1][1]) / 2)]  # (nearly) collinear, too
    for ps in (pts, near):
        assert convex_hull(ps) == _monotone_chain(sorted(set(ps))) or len(set(ps)) < 3


def _margin_reference(p: tuple[float, float], support: list[tuple[float, float]]) -> float:
    """stability_margin as defined: every hull edge through _segment_distance."""
    from sim.geometry import _segment_distance

    hull = convex_hull(support)
    if len(hull) < 3:
        return stability_margin(p, support)
    inside = all((b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]) >= 0.0
                 for a, b in zip(hull, hull[1:] + hull[:1], strict=True))
    best = min(_segment_distance(p, a, b) for a, b in zip(hull, hull[1:] + hull[:1],
                                                          strict=True))
    return best if inside else -best


@given(st.tuples(_coord, _coord), st.lists(st.tuples(_coord, _coord), min_size=3, max_size=6))
def test_margin_is_its_definition_bit_for_bit(p: tuple[float, float],
                                              pts: list[tuple[float, float]]) -> None:
    assert stability_margin(p, pts) == _margin_reference(p, pts)
