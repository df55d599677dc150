"""The symbolic engine against the explicit one, and its own queries, CTL and verifier.

Test names follow the property numbering of test_properties.py (``test_p3_…`` soundness
and engine agreement, ``test_p8_…`` CTL), so the mutation check
(``python -m tests.mutation --suite tests/supervisor/test_cross_engine.py``) reports them.
The oracle is always the explicit engine (itself checked against the literal reference
and brute force elsewhere) or the definitions evaluated one valuation at a time.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import pytest
from hypothesis import given
from hypothesis import strategies as st

from supervisor import compile_spec, load_spec
from supervisor.analysis.ctl import ModelChecker
from supervisor.analysis.ctl_syntax import parse_ctl
from supervisor.automaton import Supervisor
from supervisor.ir import Action, Predicate, Spec
from supervisor.testing.strategies import control_basis_specs, specs
from tests.paths import ROOT
from tests.supervisor.engines import HAVE_DD, assert_same
from tests.supervisor.test_properties import ctl_text, ctl_trees

pytestmark = pytest.mark.skipif(not HAVE_DD, reason="the symbolic engine needs 'dd' "
                                                    "(pip install 'deds-supervisor[symbolic]')")

QUADRUPED = ROOT / "specs" / "quadruped.toml"


def both(spec: Spec) -> tuple[Supervisor, Any]:
    from supervisor.engine.symbolic_supervisor import SymbolicSupervisor

    exp = compile_spec(spec, "explicit")
    sym = compile_spec(spec, "symbolic")
    assert isinstance(sym, SymbolicSupervisor)
    return exp, sym


def assert_engines_agree(spec: Spec) -> None:
    """Exact agreement, through the enumerated value and through the symbolic queries."""
    from supervisor.engine.symbolic_supervisor import SymbolicSupervisor

    exp, sym = both(spec)
    assert isinstance(sym, SymbolicSupervisor)
    assert_same(exp, sym.to_explicit())
    # the symbolic value's own counts and point queries, at every valuation
    assert sym.n_states == exp.n_states
    assert sym.n_allowed == exp.n_allowed
    assert sym.n_removed == len(exp.removed)
    assert sym.n_initial == len(exp.initial)
    assert sym.n_unrealizable == len(exp.unrealizable)
    assert sym.realizable == exp.realizable
    for s in range(1 << spec.n):
        assert sym.is_supervised(s) == exp.is_supervised(s)
        assert sym.allowed(s) == exp.allowed(s)
        assert sym.removal(s) == exp.removal(s)
        for a in exp.allowed(s):
            assert sym.successors(s, a) == exp.successors(s, a)


@given(specs(max_predicates=5, max_actions=5, marked=None, docs=False))
def test_p3_symbolic_equals_explicit(spec: Spec) -> None:
    assert_engines_agree(spec)


@given(specs(max_predicates=4, max_actions=4, marked=True, docs=False))
def test_p3_symbolic_equals_explicit_marked(spec: Spec) -> None:
    """With ``marked``: the blocking rounds and their interleaving with deadlock rounds."""
    assert_engines_agree(spec)


@given(control_basis_specs(max_legs=3, max_bindings=2).filter(lambda s: s.n <= 10))
def test_p3_symbolic_equals_explicit_control_basis(spec: Spec) -> None:
    assert_engines_agree(spec)


def test_p3_quadruped_identical_supervisor() -> None:
    """specs/quadruped.toml: the same 288-state supervisor from both engines, pair by pair."""
    spec = load_spec(QUADRUPED)
    exp, sym = both(spec)
    assert_same(exp, sym.to_explicit())
    assert sym.n_allowed == exp.n_allowed


@given(specs(max_predicates=4, max_actions=4, marked=True, docs=False), st.data())
def test_p8_symbolic_ctl_equals_explicit(spec: Spec, data: st.DataObject) -> None:
    """The BDD fixpoints give the same satisfying sets and verdicts as the labelling
    checker (which test_properties checks against path enumeration)."""
    from supervisor.analysis.ctl_symbolic import SymbolicModelChecker

    exp, sym = both(spec)
    tree = data.draw(ctl_trees(spec.predicate_names), label="formula")
    f = parse_ctl(ctl_text(tree), spec.predicate_names)
    smc = SymbolicModelChecker(sym)
    got = set(sym.manager.states(smc.sat(f)))
    if not exp.states:
        assert got == set()
        return
    mc = ModelChecker(exp)
    assert got == set(mc.sat(f))
    res, want = smc.check(f), mc.check(f)
    assert res.holds == want.holds
    assert res.satisfying_count == len(want.satisfying)
    succ = {(s, t) for s, _, t in exp.transitions()}
    for x, y in zip(res.path, res.path[1:], strict=False):
        assert (x.state, y.state) in succ, "a witness uses a transition that does not exist"


@given(specs(max_predicates=4, max_actions=4, marked=None, docs=False))
def test_p3_symbolic_verifies_by_both_methods(spec: Spec) -> None:
    from supervisor.analysis.verify_symbolic import verify_symbolic

    _, sym = both(spec)
    for method in ("explicit", "certificate"):
        report = verify_symbolic(sym, method=method)
        assert report.ok, (method, report.text())


def _tampered(sym: Any, **changes: Any) -> Any:
    return dataclasses.replace(sym, **changes)


def test_p3_certificate_check_rejects_tampered_supervisors() -> None:
    """The certificate check fails on a supervisor that drops an allowed action, adds a
    state, or claims a removal that was not forced — each caught by the explicit checker
    too — and names the state where it leaves a supervised state without an action."""
    from supervisor.analysis.verify_symbolic import verify_symbolic

    spec = load_spec(ROOT / "specs" / "quadruped_small.toml")
    _, sym = both(spec)
    m = sym.manager
    groups = sym.groups
    s0 = m.first_states(groups[0][1], 1)[0]  # a state where group 0 has an allowed action
    dropped = ((groups[0][0], groups[0][1] & ~m.cube(s0)), *groups[1:])
    extra_state = m.first_states(~sym.states_bdd, 1)[0]
    from supervisor.engine.bdd import Round

    bad_round = (Round(1, "deadlock", m.cube(s0)),)
    idle = tuple((g, ok & ~m.cube(s0)) for g, ok in groups)  # s0 supervised, nothing allowed
    report = verify_symbolic(_tampered(sym, groups=idle), method="certificate")
    assert any(f.check == "deadlock" and f.state == s0 for f in report.findings), report
    for what, changes in (("dropped pair", {"groups": dropped}),
                          ("extra state", {"states_bdd": sym.states_bdd
                                           | m.cube(extra_state)}),
                          ("unforced removal", {"rounds": bad_round})):
        bad = _tampered(sym, **changes)
        for method in ("certificate", "explicit"):
            report = verify_symbolic(bad, method=method)
            assert not report.ok, (what, method)


def test_p3_large_spec_past_the_explicit_limit() -> None:
    """30 independent toggles: 2**30 valuations (past the explicit engine), but the
    supervisor is known in closed form — every valuation, each toggle allowed everywhere."""
    from supervisor.analysis.verify_symbolic import verify_symbolic

    n = 30
    preds = tuple(Predicate(f"q{i}") for i in range(n))
    acts = tuple(Action(f"flip{i}", modifies=frozenset({f"q{i}"})) for i in range(n))
    spec = Spec(name="toggles", predicates=preds, actions=acts)
    sym: Any = compile_spec(spec, "symbolic")
    assert sym.n_states == 1 << n
    assert sym.n_allowed == n << n
    s = (1 << n) - 1 - 5
    assert sym.allowed(s) == tuple(range(n))
    assert set(sym.successors(s, 0)) == {s, s ^ 1}  # q0 may become anything
    report = verify_symbolic(sym)
    assert report.ok, report.text()


def test_symbolic_queries_reject_what_they_cannot_list() -> None:
    from supervisor.engine.symbolic_supervisor import SymbolicSizeError

    n = 30
    preds = tuple(Predicate(f"q{i}") for i in range(n))
    spec = Spec(name="toggles", predicates=preds,
                actions=(Action("flip", modifies=frozenset({"q0"})),))
    sym: Any = compile_spec(spec, "symbolic")
    with pytest.raises(SymbolicSizeError, match="1,073,741,824"):
        sym.to_networkx()
    with pytest.raises(SymbolicSizeError, match="allowed pairs"):
        sym.to_explicit()


def test_symbolic_cli_compile_verify_ctl(capsys: pytest.CaptureFixture[str]) -> None:
    from supervisor.cli import main

    path = str(ROOT / "specs" / "quadruped_small.toml")
    assert main(["compile", path, "--engine", "symbolic"]) == 0
    out = capsys.readouterr().out
    assert "symbolic (dd." in out
    assert main(["verify", path, "--engine", "symbolic"]) == 0
    assert main(["ctl", path, "--engine", "symbolic", "EF true", "AG false"]) == 1
    out = capsys.readouterr().out
    assert "EF true: holds" in out and "AG false: does NOT hold" in out


def test_unknown_engine_is_bad_input() -> None:
    from supervisor.cli import main

    assert main(["compile", str(ROOT / "specs" / "quadruped_small.toml"), "--engine", "bdd"]) == 2


@pytest.mark.slow
def test_p3_radial6_symbolic_verifies() -> None:
    """The hexapod: past the explicit engine; the certificate check accepts it."""
    from supervisor.analysis.verify_symbolic import verify_symbolic

    spec = load_spec(ROOT / "specs" / "radial" / "radial6.toml")
    sym: Any = compile_spec(spec, "symbolic")
    assert sym.realizable
    report = verify_symbolic(sym)
    assert report.ok, report.text()


@given(specs(max_predicates=4, max_actions=4, marked=True, docs=False))
def test_p3_symbolic_explanations_equal_explicit(spec: Spec) -> None:
    """Every state's status and every (state, action) reason, witness and round agree with
    the truth-table explanations."""
    from supervisor.analysis.explain import explain_state
    from supervisor.analysis.explain_symbolic import explain_state_symbolic

    exp, sym = both(spec)
    for s in range(1 << spec.n):
        want, got = explain_state(exp, s), explain_state_symbolic(sym, s)
        assert (got.status, got.rank, got.kind, got.violated) == (
            want.status, want.rank, want.kind, want.violated)
        for g, w in zip(got.actions, want.actions, strict=True):
            assert (g.code, g.witness, g.witness_rank, g.constraint) == (
                w.code, w.witness, w.witness_rank, w.constraint)
            assert g.text == w.text


@given(specs(max_predicates=4, max_actions=4, marked=None, docs=False), st.data())
def test_p7_symbolic_projection_equals_explicit(spec: Spec, data: st.DataObject) -> None:
    """The projected DOT view computed on BDDs is the explicit quotient."""
    from supervisor.export.dot import projected_view
    from supervisor.export.dot_symbolic import projected_view_symbolic

    exp, sym = both(spec)
    keep = data.draw(st.lists(st.sampled_from(spec.predicate_names), min_size=1,
                              unique=True), label="keep")
    assert projected_view_symbolic(sym, keep) == projected_view(exp, keep)


def test_symbolic_dot_cli_projection(capsys: pytest.CaptureFixture[str]) -> None:
    from supervisor.cli import main

    path = str(ROOT / "specs" / "quadruped.toml")
    assert main(["dot", path, "--project", "p1,p2", "--engine", "explicit"]) == 0
    want = capsys.readouterr().out
    assert main(["dot", path, "--project", "p1,p2", "--engine", "symbolic"]) == 0
    assert capsys.readouterr().out == want


@pytest.mark.parametrize("backend", ["dd.cudd", "dd.autoref"])
@given(specs(max_predicates=4, max_actions=4, marked=True, docs=False))
def test_p3_both_bdd_backends_equal_explicit(backend: str, spec: Spec) -> None:
    """CUDD and the pure-Python fallback give the explicit engine's supervisor."""
    import importlib.util

    from supervisor.engine.symbolic import SymbolicEngine

    if importlib.util.find_spec(backend) is None:
        pytest.skip(f"{backend} is not installed")
    sym = SymbolicEngine(prefer=backend).synthesize(spec)
    assert sym.backend == backend
    exp = compile_spec(spec, "explicit")
    assert_same(exp, sym.to_explicit())
    assert sym.n_allowed == exp.n_allowed


def test_reorder_option_keeps_the_supervisor() -> None:
    """Dynamic reordering changes the BDDs' shape, not the supervisor."""
    from supervisor.engine.symbolic import SymbolicEngine

    spec = load_spec(QUADRUPED)
    sym = SymbolicEngine(reorder=True).synthesize(spec)
    assert_same(compile_spec(spec, "explicit"), sym.to_explicit())
