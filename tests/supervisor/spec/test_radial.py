"""The radial family: the integer geometry against floating-point geometry, N = 4 against
the quadruped, the committed specs against the generator, and the CLI."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import pytest

from supervisor import load_spec
from supervisor.cli.controlbasis import main
from supervisor.errors import SpecError
from supervisor.spec.radial import (
    contains_centre,
    exclusions,
    interiors_disjoint,
    monotone_pairs,
    radial_model,
    radial_toml,
    stances,
)
from tests.paths import SPECS

EPS = 1e-9


def points(legs: tuple[int, ...], n: int) -> list[tuple[float, float]]:
    return [(math.cos(2 * math.pi * i / n), math.sin(2 * math.pi * i / n)) for i in legs]


def float_contains_centre(legs: tuple[int, ...], n: int, strict: bool) -> bool:
    """The centre is inside the convex hull: on the inner side of every hull edge."""
    pts = points(tuple(sorted(legs)), n)  # sorted by angle: the hull in counter-clockwise order
    for (x1, y1), (x2, y2) in zip(pts, pts[1:] + pts[:1], strict=True):
        cross = (x2 - x1) * (0 - y1) - (y2 - y1) * (0 - x1)
        if cross < -EPS or (strict and cross < EPS):
            return False
    return True


def float_interiors_disjoint(a: tuple[int, ...], b: tuple[int, ...], n: int) -> bool:
    """Separating-axis test on the edge normals of both convex polygons."""
    pa, pb = points(tuple(sorted(a)), n), points(tuple(sorted(b)), n)
    for poly in (pa, pb):
        for (x1, y1), (x2, y2) in zip(poly, poly[1:] + poly[:1], strict=True):
            nx, ny = y2 - y1, x1 - x2
            ra = [nx * x + ny * y for x, y in pa]
            rb = [nx * x + ny * y for x, y in pb]
            if max(ra) <= min(rb) + EPS or max(rb) <= min(ra) + EPS:
                return True
    return False


@pytest.mark.parametrize("n", [3, 4, 5, 6, 7, 8])
def test_containment_matches_floating_geometry(n: int) -> None:
    for k in range(3, n + 1):
        for c in itertools.combinations(range(n), k):
            assert contains_centre(c, n, "closed") == float_contains_centre(c, n, False), c
            assert contains_centre(c, n, "strict") == float_contains_centre(c, n, True), c


@pytest.mark.parametrize("n", [4, 5, 6])
def test_exclusions_match_floating_geometry(n: int) -> None:
    st = stances(n)
    want = [(i, j) for i, j in itertools.combinations(range(len(st)), 2)
            if float_interiors_disjoint(st[i], st[j], n)]
    assert exclusions(st, n) == want


def test_quadruped_stances_are_the_papers() -> None:
    st = stances(4)
    assert st == [(1, 2, 3), (0, 2, 3), (0, 1, 3), (0, 1, 2), (0, 1, 2, 3)]  # p1..p5
    assert exclusions(st, 4) == [(0, 2), (1, 3)]  # ~(p1 & p3), ~(p2 & p4)
    assert monotone_pairs(st) == []
    assert interiors_disjoint((1, 2, 3), (0, 1, 3), 4)
    assert not interiors_disjoint((1, 2, 3), (0, 1, 2), 4)


def test_stance_counts_by_hand() -> None:
    # pentagon: 5 triangles of three consecutive legs miss the centre, the 5 others
    # hold it; every 4-subset and the whole hold it: 5 + 5 + 1
    assert len(stances(5)) == 11
    # hexagon (closed): 20 triangles minus 6 consecutive ones; 15 quadrilaterals;
    # 6 pentagons; 1 hexagon
    assert len(stances(6)) == 14 + 15 + 6 + 1
    # strict: the 2 equilateral triangles, 15 - 6 quadrilaterals with no diameter side
    assert len(stances(6, "strict")) == 2 + 9 + 6 + 1
    assert len(stances(6, sizes=[3])) == 14 + 1


def test_radial4_is_the_quadruped() -> None:
    r = load_spec(SPECS / "radial" / "radial4.toml", validate=False)
    q = load_spec(SPECS / "quadruped.toml", validate=False)
    assert [(p.name, p.controller, p.inputs) for p in r.predicates] == \
        [(p.name, p.controller, p.inputs) for p in q.predicates]
    assert [c.expr for c in r.domain] == [c.expr for c in q.domain]
    assert [c.expr for c in r.safety] == [c.expr for c in q.safety]
    assert r.initial == q.initial
    assert r.actions == q.actions


@pytest.mark.parametrize("n", [4, 5, 6, 7, 8])
def test_committed_specs_are_fresh(n: int) -> None:
    assert (SPECS / "radial" / f"radial{n}.toml").read_text(encoding="utf-8") == radial_toml(n)


def test_radial5_loads_with_the_expected_predicates_and_composites() -> None:
    spec = load_spec(SPECS / "radial" / "radial5.toml", validate=False)
    assert spec.n == 11 + 5 + 1
    assert sum(1 for p in spec.predicates if p.controller == "contact") == 11
    # by hand: contact primitives = sum over stances of (legs + 1 body shift); posture =
    # N legs x (leg, φ) + all legs (φ); pairs in both orders, minus Φ1[i|S] with Φ2[i|i]
    st = stances(5)
    contact = sum(len(s) + 1 for s in st)
    posture = 2 * 5 + 1
    clash = sum(len(s) for s in st)
    composites = {a.bindings for a in spec.actions}
    assert len(composites) == contact + posture + 2 * (contact * posture - clash)


def test_bad_leg_counts() -> None:
    with pytest.raises(SpecError):
        radial_model(2)
    with pytest.raises(SpecError):
        radial_model(11)
    with pytest.raises(SpecError):
        radial_model(5, sizes=[2])


def test_generate_cli(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "r5.toml"
    assert main(["generate", "radial", "--legs", "5", "-o", str(out)]) == 0
    assert out.read_text(encoding="utf-8") == radial_toml(5)
    assert not [p for p in tmp_path.iterdir() if p.name != "r5.toml"]  # no temp file left
    assert main(["generate", "radial", "--legs", "4"]) == 0
    assert capsys.readouterr().out == radial_toml(4)
    assert main(["generate", "radial", "--legs", "12"]) == 2
    assert "between 3 and 10" in capsys.readouterr().err
    assert main(["generate", "radial", "--legs", "6", "--sizes", "3,x"]) == 2
    assert main(["generate", "radial", "--legs", "5", "-o", str(tmp_path / "no" / "f")]) == 2
