"""The radial-robot family: the quadruped's construction for N legs on a circle.

Legs ``0 … N-1`` stand at the angles ``2πi/N`` around the body centre. A *stance* is a
set of at least three legs whose support polygon contains the body centre (closed
containment by default: the centre may lie on an edge, as it does for the four
triangles of a square, which a small body shift makes stable). Everything is decided
with integer arithmetic on the angular gaps between chosen legs, never with floats:

* ``S`` contains the centre (closed) iff every cyclic gap between consecutive legs of
  ``S`` is at most ``N/2`` steps (strictly less for strict containment);
* two stances can never both be stable iff their polygons have disjoint interiors,
  i.e. some line separates them; for points on a circle that means two cut points,
  at legs or between legs, split the circle into two closed arcs holding one stance
  each (shared legs lie on the cut).

The spec (in the control-basis format, see docs/control-basis.md) has one contact
predicate per stance (named ``p1 …`` by size, then by the legs left out, so that
N = 4 gives the paper's ``p1 … p5``), one posture predicate per leg and one for all
legs; safety "some stance is stable"; domain "any stable sub-stance implies the full
stance", "a stable stance stays stable with one more foot down" (for N > 4) and the
geometric exclusions; the same two controllers and composition.
"""

from __future__ import annotations

import itertools
import json
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

from supervisor.errors import SpecError

MIN_LEGS = 3
MAX_LEGS = 10  # legs are printed as single digits in action names
Containment = Literal["closed", "strict"]


def gaps(legs: Sequence[int], n: int) -> list[int]:
    """Cyclic gaps, in steps of ``2π/N``, between consecutive legs of a sorted set."""
    s = sorted(legs)
    return [((s[(i + 1) % len(s)] - s[i]) % n) or n for i in range(len(s))]


def contains_centre(legs: Sequence[int], n: int, containment: Containment = "closed") -> bool:
    """Whether the support polygon of ``legs`` contains the body centre."""
    if len(legs) < 3:
        return False
    g = max(gaps(legs, n))
    return 2 * g <= n if containment == "closed" else 2 * g < n


def stances(n: int, containment: Containment = "closed",
            sizes: Sequence[int] | None = None) -> list[tuple[int, ...]]:
    """Every stance of an ``n``-legged radial robot, in predicate order.

    Ordered by size, then lexicographically by the legs left out (so that for N = 4
    the triangles come as {1,2,3}, {0,2,3}, {0,1,3}, {0,1,2}, as in the paper). With
    ``sizes``, only stances of those sizes are kept, and always the full stance.
    """
    legs = range(n)
    out: list[tuple[int, ...]] = []
    for k in range(3, n + 1):
        if sizes is not None and k not in sizes and k != n:
            continue
        chosen = [c for c in itertools.combinations(legs, k) if contains_centre(c, n, containment)]
        chosen.sort(key=lambda c: tuple(i for i in legs if i not in c))
        out.extend(chosen)
    return out


def _arc(start: int, end: int, m: int) -> set[int]:
    """Positions ``start … end`` going up modulo ``m`` (closed)."""
    out = {start}
    p = start
    while p != end:
        p = (p + 1) % m
        out.add(p)
    return out


def _cuts(legs: Sequence[int], n: int) -> tuple[int, int]:
    """Bitmasks over cut pairs ``(c1, c2)`` whose arc ``c1 … c2`` holds every leg.

    Positions ``0 … 2N-1`` on the circle: ``2i`` is leg ``i``, ``2i+1`` the gap after it.
    The first mask has bit ``c1·2N + c2``, the second the transposed bit ``c2·2N + c1``.
    """
    m = 2 * n
    pos = {2 * i for i in legs}
    fwd = rev = 0
    for c1 in range(m):
        for c2 in range(m):
            if c1 != c2 and pos <= _arc(c1, c2, m):
                fwd |= 1 << (c1 * m + c2)
                rev |= 1 << (c2 * m + c1)
    return fwd, rev


def interiors_disjoint(a: Sequence[int], b: Sequence[int], n: int) -> bool:
    """Whether the support polygons of ``a`` and ``b`` have disjoint interiors.

    Some line separates them (shared legs on it). A line meets the circle at two
    positions, and can be moved to a leg or to the middle of a gap without changing
    which legs lie on which side: so look for a cut pair with ``a`` on the arc
    ``c1 … c2`` and ``b`` on the arc ``c2 … c1``.
    """
    return bool(_cuts(a, n)[0] & _cuts(b, n)[1])


def exclusions(stance_list: Sequence[tuple[int, ...]], n: int) -> list[tuple[int, int]]:
    """Index pairs of stances that can never both be stable."""
    cuts = [_cuts(c, n) for c in stance_list]
    return [(i, j) for i, j in itertools.combinations(range(len(stance_list)), 2)
            if cuts[i][0] & cuts[j][1]]


def monotone_pairs(stance_list: Sequence[tuple[int, ...]]) -> list[tuple[int, int]]:
    """Index pairs ``(i, j)``: stance ``j`` is stance ``i`` plus one leg, not the full stance.

    With every foot of ``j`` down its polygon contains that of ``i``, so a stable ``i``
    makes ``j`` stable (the paper's "three-legged implies four-legged", one leg at a time;
    the full stance has its own constraint).
    """
    n_full = len(stance_list) - 1
    sets = [set(c) for c in stance_list]
    return [(i, j) for i in range(len(sets)) for j in range(n_full)
            if len(sets[j]) == len(sets[i]) + 1 and sets[i] < sets[j]]


@dataclass(frozen=True)
class RadialModel:
    """The generated model of one radial robot, before it is written as TOML."""

    n: int
    containment: Containment
    stances: tuple[tuple[int, ...], ...]
    exclusions: tuple[tuple[int, int], ...]

    @property
    def n_predicates(self) -> int:
        return len(self.stances) + self.n + 1

    def stance_name(self, i: int) -> str:
        return f"p{i + 1}"

    def posture_name(self, leg: int | None) -> str:
        k = len(self.stances)
        return f"p{k + 1 + leg}" if leg is not None else f"p{k + self.n + 1}"


def radial_model(n: int, containment: Containment = "closed",
                 sizes: Sequence[int] | None = None) -> RadialModel:
    if not isinstance(n, int) or not MIN_LEGS <= n <= MAX_LEGS:
        raise SpecError(f"a radial robot needs between {MIN_LEGS} and {MAX_LEGS} legs, got {n!r}")
    if containment not in ("closed", "strict"):
        raise SpecError(f"containment must be 'closed' or 'strict', got {containment!r}")
    if sizes is not None:
        bad = [s for s in sizes if not 3 <= s <= n]
        if bad:
            raise SpecError(f"stance sizes must be between 3 and {n}, got {bad}")
    st = stances(n, containment, sizes)
    if not st:
        raise SpecError(f"a {n}-legged radial robot has no stance under {containment} "
                        "containment")
    return RadialModel(n, containment, tuple(st), tuple(exclusions(st, n)))


def _q(text: str) -> str:
    return json.dumps(text, ensure_ascii=False)


def _legs(c: Sequence[int]) -> str:
    return "[" + ", ".join(_q(str(i)) for i in c) + "]"


def radial_toml(n: int, containment: Containment = "closed",
                sizes: Sequence[int] | None = None) -> str:
    """The spec of an ``n``-legged radial robot in the control-basis format."""
    m = radial_model(n, containment, sizes)
    full = len(m.stances) - 1
    sub = [m.stance_name(i) for i in range(full)]
    every = [m.stance_name(i) for i in range(len(m.stances))]
    size_note = "" if sizes is None else f", stance sizes {sorted(set(sizes) | {n})}"
    lines = [
        f"# Generated by `deds generate radial --legs {n}"
        + ("" if containment == "closed" else f" --containment {containment}")
        + ("" if sizes is None else " --sizes " + ",".join(str(s) for s in sorted(sizes)))
        + "`: do not edit by hand.",
        f"# {n} legs at angles 2πi/{n}; {len(m.stances)} stances ({containment} containment of "
        f"the body centre{size_note}),",
        f"# {n + 1} posture predicates, {len(m.exclusions)} geometric exclusions. "
        "See supervisor/spec/radial.py and docs/control-basis.md.",
        f"name = {_q(f'radial{n}')}",
        f"doc = {_q(f'radial robot with {n} legs: the quadruped construction generalised')}",
        "domain = [",
    ]
    if sub:
        lines.append(f"  {{ expr = {_q('(' + ' | '.join(sub) + ') -> ' + every[full])}, "
                     f"name = {_q('a stable sub-stance implies the full stance')} }},")
    mono = monotone_pairs(m.stances)
    if mono:
        by_sub: dict[int, list[int]] = {}
        for i, j in mono:
            by_sub.setdefault(i, []).append(j)
        text = " & ".join(
            f"({m.stance_name(i)} -> " + " & ".join(m.stance_name(j) for j in js) + ")"
            if len(js) > 1 else f"({m.stance_name(i)} -> {m.stance_name(js[0])})"
            for i, js in by_sub.items())
        lines.append(f"  {{ expr = {_q(text)}, "
                     f"name = {_q('a stable stance stays stable with one more foot down')} }},")
    if m.exclusions:
        ex = " & ".join(f"~({m.stance_name(i)} & {m.stance_name(j)})" for i, j in m.exclusions)
        lines.append(f"  {{ expr = {_q(ex)}, "
                     f"name = {_q('opposing stances are never both stable')} }},")
    lines += [
        "]",
        "safety = [",
        f"  {{ expr = {_q(' | '.join(every))}, name = {_q('some stance is stable')} }},",
        "]",
        "initial = " + _q(" & ".join([every[full], *(f"~{s}" for s in sub),
                                      *(m.posture_name(i) for i in range(n)),
                                      m.posture_name(None)])),
        "",
        "[resources]",
        f"legs = {_legs(range(n))}",
        'body = ["x", "y", "phi"]',
        "",
        "[resource_symbols]",
        'phi = "φ"',
        "",
        "[controllers.contact]",
        'symbol = "Φ1"',
        'ascii = "phi1"',
        'doc = "contact configuration: stable stance of its input legs"',
        "inputs = [",
        *(f"  {_legs(c)}," for c in m.stances),
        "]",
        'outputs = [{ one_of = "inputs" }, ["x", "y"]]',
        'effect = "attempted"',
        'depends = ["inputs", "x", "y"]',
        'falsified_by_moving = "legs"',
        'preserves = "supersets"',
        "",
        "[controllers.posture]",
        'symbol = "Φ2"',
        'ascii = "phi2"',
        'doc = "kinematic conditioning: good posture of its input legs"',
        'inputs = [{ subsets = "legs", size = 1 }, "legs"]',
        "outputs = [",
        '  { one_of = "inputs", for_inputs = [{ subsets = "legs", size = 1 }] },',
        '  ["phi"],',
        "]",
        'effect = "attempted"',
        'depends = ["legs", "x", "y", "phi"]',
        'falsified_by_moving = "legs"',
        'preserves = "self"',
        "",
        "[composition]",
        "max_concurrent = 2",
        'outputs = "disjoint"',
        "same_controller = false",
        "",
        "[predicates]",
    ]
    for i, c in enumerate(m.stances):
        legs = " ".join(str(x) for x in c)
        what = "all legs" if i == full else f"legs {legs}"
        doc = f"stable stance on {what} (Φ1 on {{{','.join(str(x) for x in c)}}})"
        lines.append(f"{m.stance_name(i)} = {{ doc = {_q(doc)}, controller = \"contact\", "
                     f"inputs = {_legs(c)} }}")
    for leg in range(n):
        doc = f"good posture of leg {leg} (Φ2 on {{{leg}}})"
        lines.append(f"{m.posture_name(leg)} = {{ doc = {_q(doc)}, "
                     f"controller = \"posture\", inputs = [{_q(str(leg))}] }}")
    alls = ",".join(str(i) for i in range(n))
    doc = f"good posture of all legs (Φ2 on {{{alls}}})"
    lines.append(f"{m.posture_name(None)} = {{ doc = {_q(doc)}, "
                 f"controller = \"posture\", inputs = {_legs(range(n))} }}")
    return "\n".join(lines) + "\n"


__all__ = [
    "MAX_LEGS",
    "MIN_LEGS",
    "RadialModel",
    "contains_centre",
    "exclusions",
    "gaps",
    "interiors_disjoint",
    "monotone_pairs",
    "radial_model",
    "radial_toml",
    "stances",
]
