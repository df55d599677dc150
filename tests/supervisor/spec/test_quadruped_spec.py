"""specs/quadruped.toml: the paper's quadruped in the control-basis layer.

Oracles: a brute-force count of the constraints written here in plain Python, the
hand derivation of docs/quadruped.md, and gait cycles searched in the compiled graph.
"""

from __future__ import annotations

import functools
import itertools
from collections import deque
from collections.abc import Callable

from supervisor import compile_spec, load_spec
from supervisor.automaton import Supervisor
from supervisor.ir import Action, Spec
from tests.paths import SPECS

SPEC = SPECS / "quadruped.toml"
LEGS = ("0", "1", "2", "3")


@functools.lru_cache(maxsize=1)
def spec() -> Spec:
    return load_spec(SPEC)


@functools.lru_cache(maxsize=1)
def sup() -> Supervisor:
    return compile_spec(spec())


def state(*true: str) -> int:
    return spec().mask(true)


def test_paper_predicate_names_and_bindings() -> None:
    want = {
        "p1": ("contact", ("1", "2", "3")), "p2": ("contact", ("0", "2", "3")),
        "p3": ("contact", ("0", "1", "3")), "p4": ("contact", ("0", "1", "2")),
        "p5": ("contact", LEGS), "p6": ("posture", ("0",)), "p7": ("posture", ("1",)),
        "p8": ("posture", ("2",)), "p9": ("posture", ("3",)), "p10": ("posture", LEGS),
    }
    got = {p.name: (p.controller, p.inputs) for p in spec().predicates}
    assert got == want
    assert spec().predicate_names == tuple(f"p{i}" for i in range(1, 11))


def test_legal_states_brute_force() -> None:
    count = 0
    for p1, p2, p3, p4, p5, *_posture in itertools.product((False, True), repeat=10):
        safety = p1 or p2 or p3 or p4 or p5
        domain = ((not (p1 or p2 or p3 or p4)) or p5) and not (p1 and p3) and not (p2 and p4)
        count += safety and domain
    # by hand (docs/quadruped.md): p5 forced; 3 choices for (p1,p3), 3 for (p2,p4);
    # posture free: 3 * 3 * 2**5
    assert count == 3 * 3 * 2**5 == 288
    assert sup().legal_count == count


def test_initial_state_and_realizable() -> None:
    s = sup()
    assert s.realizable
    assert s.initial == (state("p5", "p6", "p7", "p8", "p9", "p10"),)


def test_primitive_and_composite_counts_by_hand() -> None:
    # contact: 4 triangles x (3 legs + xy) + all legs x (4 legs + xy) = 21;
    # posture: 4 single legs x (the leg, phi) + all legs (phi) = 9
    prims = {a.bindings for a in spec().actions if len(a.bindings) == 1}
    assert len(prims) == 21 + 9
    # composites: contact x posture, either order, outputs disjoint: the 4 contact
    # primitives that move leg i clash with Φ2[i|i]
    pairs = {a.bindings for a in spec().actions if len(a.bindings) == 2}
    assert len(pairs) == 2 * (21 * 9 - 4 * 4)


def allowed(s: int, name: str) -> bool:
    return spec().action_index(name) in sup().allowed(s)


def legal_states() -> list[int]:
    return list(sup().states)


def test_moving_leg_0_needs_legs_1_2_3_stable() -> None:
    # every action that moves leg 0 is allowed only where p1 holds (worked explanation 1)
    moving0 = {i for i, a in enumerate(spec().actions)
               if any("0" in b.outputs for b in a.bindings)}
    assert moving0
    for s in legal_states():
        if moving0 & set(sup().allowed(s)):
            assert s & state("p1"), spec().format_state(s)
    assert allowed(state("p1", "p5"), "Φ1[0|012]")
    assert not allowed(state("p5"), "Φ1[0|012]")
    assert not allowed(state("p2", "p5"), "Φ1[0|012]")


def test_two_legs_never_lift_together() -> None:
    for a in spec().actions:
        legs = {r for b in a.bindings for r in b.outputs if r in LEGS}
        if len(legs) > 1:
            i = spec().action_index(a.name)
            assert all(i not in sup().allowed(s) for s in legal_states()), a.name


def test_body_shift_from_the_initial_stance() -> None:
    # worked explanation 2: from the initial four-legged stance only body motions and
    # no leg motion are allowed; the shift towards triangle 123 keeps p5 and may reach p1
    # (its effect is attempted: the shift can stop at a foot's reach limit)
    s0 = sup().initial[0]
    names = sup().allowed_names(s0)
    acts: list[Action] = [spec().actions[spec().action_index(n)] for n in names]
    assert all(not set(b.outputs) & set(LEGS) for a in acts for b in a.bindings)
    shift = [i for i in sup().allowed(s0) if spec().actions[i].name.startswith("Φ1[xy|123]")]
    assert len(shift) == 1
    succ = sup().successors(s0, shift[0])
    assert all(t & state("p5") for t in succ)
    assert any(t & state("p1") for t in succ) and any(not t & state("p1") for t in succ)


def test_rotation_keeps_the_stances() -> None:
    # Φ2[φ|…] rotates about the centre of mass; contact predicates do not depend on φ,
    # so every successor has the same stances; the posture objective is attempted: it
    # may be reached, and once it holds it is kept
    stances = state("p1", "p2", "p3", "p4", "p5")
    for name, goal in (("Φ2[φ|0123]", "p10"), ("Φ2[φ|0]", "p6"), ("Φ2[φ|3]", "p9")):
        variants = [i for i, a in enumerate(spec().actions)
                    if a.name == name or a.name.startswith(name + " @ ")]
        assert variants
        for s in legal_states():
            for a in set(variants) & set(sup().allowed(s)):
                succ = sup().successors(s, a)
                assert all(t & stances == s & stances for t in succ)
                if s & state(goal):
                    assert all(t & state(goal) for t in succ)
                else:
                    assert any(t & state(goal) for t in succ)


def moves(a: Action) -> set[str]:
    return {r for b in a.bindings for r in b.outputs}


def gait_cycle(edge_ok: Callable[[Action], bool], state_ok: Callable[[int], bool],
               legs_needed: frozenset[str]) -> list[tuple[int, str]] | None:
    """A cycle of supervised states that moves every leg in ``legs_needed``.

    Product search over (state, legs moved so far); returns the cycle as
    (state, action) steps, or None.
    """
    s = sup()
    sp = spec()
    ok_actions = {i for i, a in enumerate(sp.actions) if edge_ok(a)}
    leg_of = {i: frozenset(moves(a)) & legs_needed for i, a in enumerate(sp.actions)}
    for start in s.states:
        if not state_ok(start):
            continue
        init = (start, frozenset[str]())
        prev: dict[tuple[int, frozenset[str]], tuple[tuple[int, frozenset[str]], int] | None] = {
            init: None}
        queue = deque([init])
        while queue:
            node = queue.popleft()
            st, done = node
            for a, succ in s.edges[s.states.index(st)]:
                if a not in ok_actions:
                    continue
                for t in succ:
                    if not state_ok(t):
                        continue
                    nxt = (t, done | leg_of[a])
                    if nxt in prev:
                        continue
                    prev[nxt] = (node, a)
                    if t == start and nxt[1] == legs_needed:
                        path: list[tuple[int, str]] = []
                        cur: tuple[int, frozenset[str]] = nxt
                        while prev[cur] is not None:
                            back = prev[cur]
                            assert back is not None
                            path.append((back[0][0], sp.actions[back[1]].name))
                            cur = back[0]
                        return path[::-1]
                    queue.append(nxt)
    return None


def test_turning_gait_exists() -> None:
    # the paper's turning gait: a cycle of stable three-legged stances, every step a
    # leg placement under which the body rotates (Φ2[φ|0123] ◁ Φ1[leg|…])
    three = state("p1", "p2", "p3", "p4")
    cycle = gait_cycle(lambda a: "phi" in moves(a) and bool(moves(a) & set(LEGS)),
                       lambda s: bool(s & three), frozenset(LEGS))
    assert cycle is not None and len(cycle) >= 4


def test_walking_gait_exists() -> None:
    # forward walking: leg placements and body translations only (no rotation)
    cycle = gait_cycle(lambda a: "phi" not in moves(a), lambda s: True, frozenset(LEGS))
    assert cycle is not None
    assert any("xy" in name for _, name in cycle) or len(cycle) >= 4


def test_supervisor_size_is_every_legal_state() -> None:
    # every legal state has an allowed action that stays legal (e.g. a body shift
    # towards a triangle that is already stable, or the rotation), so nothing is removed
    s = sup()
    assert s.safe_count == s.legal_count == 288 and not s.removed


def test_action_lookup_matches_a_scan_of_every_name() -> None:
    # oracle: the definition, a scan over all names and aliases (whitespace-insensitive)
    s = spec()

    def scan(name: str) -> tuple[int, ...]:
        want = "".join(name.split())
        return tuple(i for i, a in enumerate(s.actions)
                     if any((m := "".join(n.split())) == want or m.startswith(want + "@")
                            for n in a.names))

    queries = {n for a in s.actions for n in a.names}
    queries |= {n.split("@")[0].strip() for n in queries}
    queries |= {" ".join(q) for q in list(queries)[:50]}  # spaced-out spellings
    for q in sorted(queries):
        assert s.action_variants(q) == scan(q), q
