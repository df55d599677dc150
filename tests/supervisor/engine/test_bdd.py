"""The BDD layer's helpers against independent oracles: the conjunct split against
truth-table evaluation, the spectral order against a graph whose best order is known, the
bottom-up conjunction and the relational product against the plain BDD operations, and a
spec where a candidate set outside Legal would leak into the nonblocking fixpoint."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from sympy.logic.boolalg import Boolean

from supervisor import compile_spec
from supervisor.ir import Spec
from supervisor.logic.valuations import Valuations
from supervisor.spec.loader import loads_spec
from supervisor.testing.expressions import expressions
from supervisor.testing.strategies import control_basis_specs, specs
from tests.supervisor.engines import HAVE_DD, assert_same

pytestmark = pytest.mark.skipif(not HAVE_DD, reason="the symbolic engine needs 'dd' "
                                                    "(pip install 'deds-supervisor[symbolic]')")

NAMES = ("a", "b", "c", "d")


@given(st.lists(expressions(NAMES, max_leaves=10), min_size=1, max_size=4))
def test_conjuncts_are_equivalent_to_the_formula(exprs: list[Boolean]) -> None:
    """Every truth-table row: the formulas hold iff all their conjuncts do."""
    from supervisor.engine.bdd import conjuncts

    vals = Valuations(NAMES)
    whole = np.logical_and.reduce([vals(e) for e in exprs])
    parts = [c for e in exprs for c in conjuncts(e)]
    split = np.logical_and.reduce([vals(c) for c in parts])
    assert (whole == split).all()


def test_conjuncts_split_the_domain_into_two_predicate_clauses() -> None:
    from supervisor.engine.bdd import conjuncts

    spec = loads_spec('''
name = "s"
domain = ["(a | b) -> c & d", "~(a | d)"]
[predicates]
a = "a"
b = "b"
c = "c"
d = "d"
[[actions]]
name = "noop"
''')
    parts = [c for d in spec.domain for c in conjuncts(d.expr)]
    assert sorted(len(p.free_symbols) for p in parts) == [1, 1, 2, 2, 2, 2]


def test_spectral_order_lays_a_path_out_in_path_order() -> None:
    """The Fiedler vector of a path is monotone along it: the order is the path (either
    direction), whatever the declaration order; unrelated names come first."""
    from supervisor.engine.bdd import spectral_order

    path = ["p3", "p7", "p1", "p5", "p2", "p6", "p4"]
    names = [*sorted(path), "q"]
    order = spectral_order(names, list(itertools.pairwise(path)))
    assert order[0] == "q"
    assert list(order[1:]) in (path, path[::-1])
    assert spectral_order(names, list(itertools.pairwise(path))) == order


def test_spectral_order_is_a_permutation_with_components_kept_together() -> None:
    from supervisor.engine.bdd import spectral_order

    names = [f"v{i}" for i in range(12)]
    cliques = [("v0", "v5", "v9"), ("v5", "v2"), ("v1", "v11"), ("v3", "v4"), ("v4", "v8")]
    order = spectral_order(names, cliques)
    assert sorted(order) == sorted(names)
    assert set(order[:4]) == {"v6", "v7", "v10"} | {order[3]}  # isolated names first
    pos = {n: i for i, n in enumerate(order)}
    for comp in ({"v0", "v5", "v9", "v2"}, {"v3", "v4", "v8"}, {"v1", "v11"}):
        idx = sorted(pos[n] for n in comp)
        assert idx == list(range(idx[0], idx[0] + len(comp)))


@given(st.one_of(specs(), control_basis_specs()))
def test_all_of_and_the_relational_product_equal_the_plain_operations(spec: Spec) -> None:
    from supervisor.engine.bdd import Manager

    for prefer in ("dd.cudd", "dd.autoref"):
        m = Manager(spec, prefer=prefer)
        plain = m.true
        for c in spec.domain:
            plain = plain & m.expr(c.expr)
        assert m.all_of(c.expr for c in spec.domain) == plain
        names = list(m.order)
        for a in spec.actions[:5]:
            frame = [n for n in names if spec.bit(n) & spec.modifies_mask(a)]
            u, v = plain, m.expr(a.effect)
            assert m.and_exist(frame, u, v) == m.exist(frame, u & v)
            assert m.meets(u, v) == ((u & v) != m.false)


def test_repairs_from_illegal_states_do_not_enter_the_nonblocking_fixpoint() -> None:
    """``fix`` is safe in its transients from every state, including the unsafe ones, and
    leads into the marked region; the engine's candidate sets are only exact on Legal, so
    the backward closure must stay within the states it starts from. The initial state
    ``~x & y`` is unsafe: the spec is unrealizable, and both engines must say so and agree
    on every set (a closure that wandered outside Legal would keep it)."""
    spec = loads_spec('''
name = "repair"
safety = ["x"]
marked = "y"
initial = "~x & y & z"
[predicates]
x = "x"
y = "y"
z = "z"
[[actions]]
name = "fix"
during = "x"
effect = "x"
modifies = ["x"]
[[actions]]
name = "mark"
pre = "z"
effect = "y"
modifies = ["y"]
[[actions]]
name = "stay"
''')
    from supervisor.engine.symbolic_supervisor import SymbolicSupervisor, as_explicit

    exp = compile_spec(spec, "explicit")
    sym = compile_spec(spec, "symbolic")
    assert isinstance(sym, SymbolicSupervisor)
    assert not exp.realizable and not sym.realizable
    assert_same(exp, as_explicit(sym))
    x = spec.bit("x")
    assert sym.manager.count(sym.safe_bdd & ~sym.legal_bdd) == 0
    assert all(sym.manager.holds(sym.legal_bdd, s) == bool(s & x) for s in range(8))


def test_spectral_order_does_not_depend_on_the_eigen_solvers_basis(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """A cycle's second Laplacian eigenvalue has multiplicity two (as every radial
    robot's clause graph has, by its rotations), so an eigen-solver may return any vector
    of that plane; the order must not change when the returned basis is rotated in it."""
    from supervisor.engine.bdd import spectral_order

    names = [f"c{i}" for i in range(8)]
    cycle = [(names[i], names[(i + 1) % 8]) for i in range(8)]
    lap = np.zeros((8, 8))
    for i in range(8):
        lap[i, (i + 1) % 8] = lap[(i + 1) % 8, i] = -1.0
    lap[np.diag_indices_from(lap)] = 2.0
    vals = np.linalg.eigvalsh(lap)
    assert abs(vals[1] - vals[2]) < 1e-9  # the premise: a degenerate Fiedler value
    plain = spectral_order(names, cycle)
    real_eigh = np.linalg.eigh

    def rotated(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        w, v = real_eigh(a)
        c, s = np.cos(0.7), np.sin(0.7)
        v = v.copy()
        v[:, 1], v[:, 2] = c * v[:, 1] - s * v[:, 2], s * v[:, 1] + c * v[:, 2]
        return w, v

    monkeypatch.setattr(np.linalg, "eigh", rotated)
    assert spectral_order(names, cycle) == plain
    # the projection of c0's unit vector on that plane is cos(2πi/8) at c_i (times a
    # constant): the order goes from c4, the far side, back to c0, ties by declaration
    assert plain == ("c4", "c3", "c5", "c2", "c6", "c1", "c7", "c0")


def _count_formula(spec: Spec, prefer: str, expr: object) -> tuple[int, int, int]:
    """Exact count of ``expr``, of its complement and ``Manager.count`` (in a function, so
    that no BDD outlives its manager)."""
    from supervisor.engine.bdd import Manager

    m = Manager(spec, prefer=prefer)
    u = m.expr(expr)
    return m._exact_count(u, spec.n), m._exact_count(~u, spec.n), m.count(u)


@given(expressions(NAMES, max_leaves=12))
def test_the_exact_count_is_the_truth_tables(expr: object) -> None:
    """``Manager._exact_count`` (CUDD's count is a double past 2**50) against the truth table,
    for formulas and their complements: dd hands out the regular node's children, so a
    complemented edge must flip them (counting them as they are counts the wrong function)."""
    spec = loads_spec('[predicates]\na = "a"\nb = "b"\nc = "c"\nd = "d"\n'
                      '[[actions]]\nname = "x"\n')
    want = int(Valuations(NAMES)(expr).sum())
    for prefer in ("dd.cudd", "dd.autoref"):
        assert _count_formula(spec, prefer, expr) == (want, 16 - want, want)


def _wide_counts(spec: Spec, prefer: str) -> tuple[int, ...]:
    from supervisor.engine.bdd import Manager

    m = Manager(spec, prefer=prefer)
    xs = [m.bdd.var(n) for n in spec.predicate_names]
    some = m.false
    odd = m.false  # parity: half of the valuations, built from complemented edges
    for x in xs:
        some = some | x
        odd = m.bdd.apply("xor", odd, x)
    f = ~xs[0] | (xs[0] & xs[1] & ~xs[2])  # 5 of the 8 valuations of x0 x1 x2
    return (m.count(some), m.count(~some), m.count(odd), m.count(~odd), m.count(f),
            m.count(~f))


def test_counts_past_two_to_the_fifty_are_exact() -> None:
    """60 predicates: ``x0 | ... | x59`` has 2**60 - 1 models and its complement one, which
    a double cannot tell apart from 2**60; the count must be exact either way."""
    names = [f"x{i}" for i in range(60)]
    spec = loads_spec("[predicates]\n" + "".join(f'{n} = "{n}"\n' for n in names)
                      + '[[actions]]\nname = "x"\n')
    for prefer in ("dd.cudd", "dd.autoref"):
        assert _wide_counts(spec, prefer) == (2**60 - 1, 1, 2**59, 2**59, 5 * 2**57,
                                               3 * 2**57)


def _cudd_or_skip() -> None:
    from supervisor.engine.bdd import backend

    try:
        backend("dd.cudd")
    except Exception:
        pytest.skip("the memory budget is CUDD's (dd.cudd); this dd has only dd.autoref")


def test_a_memory_budget_stops_synthesis_with_the_stage_it_reached() -> None:
    """CUDD past its budget returns no node; the engine reports the spec, the budget and the
    stage instead of dd's NULL-pointer ValueError, and the same spec compiles within a
    budget it fits (radial6's BDDs peak at about 45,000 nodes)."""
    from supervisor import load_spec
    from supervisor.engine.symbolic import SymbolicEngine
    from supervisor.errors import EngineLimitError
    from tests.paths import SPECS

    _cudd_or_skip()
    spec = load_spec(SPECS / "radial" / "radial6.toml")
    with pytest.raises(EngineLimitError) as err:
        SymbolicEngine(max_memory=1 << 20).synthesize(spec)
    text = str(err.value)
    assert "'radial6'" in text and "1.0 MiB" in text and "while building the domain" in text
    sup = SymbolicEngine(max_memory=256 << 20).synthesize(spec)
    assert sup.n_states == SymbolicEngine().synthesize(spec).n_states


def test_a_budget_must_be_positive() -> None:
    from supervisor.engine.symbolic import SymbolicEngine

    for bad in (0, -1):
        with pytest.raises(ValueError, match="max_memory"):
            SymbolicEngine(max_memory=bad)


def test_progress_reports_every_stage_in_order_and_changes_nothing() -> None:
    """The stages a long synthesis reports, each ending at its total, and the same
    supervisor as without a listener."""
    from supervisor import load_spec
    from supervisor.engine.symbolic import SymbolicEngine
    from tests.paths import SPECS

    spec = load_spec(SPECS / "radial" / "radial6.toml")
    calls: list[tuple[str, int, int]] = []
    sup = SymbolicEngine(progress=lambda *c: calls.append(c)).synthesize(spec)
    plain = SymbolicEngine().synthesize(spec)
    stages = list(dict.fromkeys(c[0] for c in calls))
    assert stages == ["domain", "action groups", "fixpoint round 1", "reachable states",
                      "allowed sets within the reachable states"]
    for stage in stages:
        mine = [c for c in calls if c[0] == stage]
        assert all(0 <= d <= t for _, d, t in mine if t)
        if mine[-1][2]:
            assert mine[-1][1] == mine[-1][2], stage
    pairs: list[tuple[str, int, int]] = []
    assert sup.count_allowed(lambda *c: pairs.append(c)) == plain.n_allowed == sup.n_allowed
    assert pairs[-1] == ("allowed pairs", len(sup.groups), len(sup.groups))
    assert (sup.n_states, sup.n_initial) == (plain.n_states, plain.n_initial)


def test_ctl_progress_counts_the_pre_images_and_changes_no_answer() -> None:
    from supervisor import load_spec
    from supervisor.analysis.ctl_symbolic import SymbolicModelChecker
    from supervisor.analysis.ctl_syntax import parse_ctl
    from supervisor.engine.symbolic import SymbolicEngine
    from tests.paths import SPECS

    spec = load_spec(SPECS / "quadruped.toml")
    sup = SymbolicEngine().synthesize(spec)
    f = parse_ctl("AG EF (p1 & p6)", spec.predicate_names)
    calls: list[tuple[str, int, int]] = []
    got = SymbolicModelChecker(sup, lambda *c: calls.append(c)).check(f)
    plain = SymbolicModelChecker(sup).check(f)
    assert got == plain
    assert calls and [c[1] for c in calls] == list(range(1, len(calls) + 1))
    assert {c[0] for c in calls} == {f"checking {f} (pre-images)"}
