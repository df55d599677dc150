"""The Promela export, checked by running SPIN for real.

SPIN derives transients and outcomes itself from the exported formulas, so these tests
compare its verdicts with this package's verifier, explanations and CTL checker: no
error on compiled supervisors (the quadruped's included), and on a tampered one an error
whose trail leads to exactly the (state, action) that was tampered with.
"""

from __future__ import annotations

import dataclasses
import itertools
import re
import tempfile
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from supervisor import compile_spec, load_spec, loads_spec
from supervisor.analysis.ctl import check
from supervisor.analysis.explain import explain_action
from supervisor.automaton import Outcomes, Supervisor
from supervisor.cli import main
from supervisor.export.promela import (
    LTLSyntaxError,
    PromelaModel,
    parse_ltl,
    promela_model,
    spin_ltl,
)
from supervisor.export.serialize import dumps, load_json, load_supervisor, supervisor_to_dict
from supervisor.export.spin import (
    SpinReport,
    Trail,
    TrailStep,
    read_trail,
    run_spin,
    spin_missing,
)
from supervisor.logic.valuations import evaluate
from supervisor.testing.strategies import supervisors
from tests.paths import SPECS

QUADRUPED = SPECS / "quadruped.toml"
SMALL = SPECS / "quadruped_small.toml"
requires_spin = pytest.mark.skipif(spin_missing() is not None, reason=str(spin_missing()))


@pytest.fixture(scope="module")
def quadruped() -> Supervisor:
    return compile_spec(load_spec(QUADRUPED))


@pytest.fixture(scope="module")
def small() -> Supervisor:
    return compile_spec(load_spec(SMALL))


def spin(model: PromelaModel) -> tuple[SpinReport, Trail | None]:
    with tempfile.TemporaryDirectory(prefix="deds-spin-") as d:
        report = run_spin(model, d)
        trail = read_trail(d, model) if report.trail is not None else None
    assert report.complete, report.output
    return report, trail


def tamper(sup: Supervisor, state: int, action: int) -> Supervisor:
    """``sup`` with ``action`` also allowed at ``state``."""
    i = sup.states.index(state)
    masks = list(sup.allowed_masks)
    masks[i] |= 1 << action
    return dataclasses.replace(sup, allowed_masks=tuple(masks))


def assert_run_ends_with(trail: Trail, sup: Supervisor, state: int, action: int) -> None:
    """The counterexample is a run of ``sup`` (each step an allowed action, each next
    state one of its outcomes) whose last step takes ``action`` at ``state``."""
    out = Outcomes(sup.spec)
    assert trail.initial in sup.initial and trail.steps
    assert trail.steps[0].state == trail.initial
    for here, there in itertools.pairwise(trail.steps):
        assert here.action in sup.allowed(here.state)
        assert there.state in out(here.state, here.action)
    assert trail.steps[-1] == TrailStep(state, action)


# -- SPIN on shipped specs ------------------------------------------------------------------
@requires_spin
def test_spin_finds_no_error_in_the_quadruped(quadruped: Supervisor) -> None:
    assert (quadruped.n_states, quadruped.n_allowed) == (288, 27744)
    report, trail = spin(promela_model(quadruped))
    assert report.ok and trail is None, report.output
    assert report.assertion_violated is None and not report.invalid_end_state
    assert report.states_stored >= quadruped.n_states


@requires_spin
def test_an_unsafe_action_in_the_quadruped_file_is_reported_at_its_state(
        quadruped: Supervisor, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    spec = quadruped.spec
    s0 = quadruped.initial[0]
    a = next(a for a in range(len(spec.actions))
             if explain_action(quadruped, s0, a).code == "transient")
    data = supervisor_to_dict(quadruped)
    entry = next(e for e in data["states"] if e["state"] == s0)
    entry["allowed"].append({"action": spec.actions[a].name, "index": a})
    data["summary"]["allowed_pairs"] += 1  # a consistent file: only its verdict is wrong
    broken = tmp_path / "broken.json"
    broken.write_text(dumps(data), encoding="utf-8")
    pml = tmp_path / "broken.pml"
    assert main(["export", "promela", str(broken), "-o", str(pml)]) == 0
    capsys.readouterr()

    report, trail = spin(PromelaModel(pml.read_text(encoding="utf-8"), spec))
    assert report.errors == 1 and report.assertion_violated is not None
    assert trail is not None and trail.check == "safety while the action runs"
    assert (trail.state, trail.action) == (s0, a)
    assert_run_ends_with(trail, quadruped, s0, a)
    t = trail.transient
    assert t is not None  # a transient of (s0, a) the safety constraints reject:
    frame = spec.modifies_mask(spec.actions[a])
    val = spec.valuation(t)
    assert t & ~frame == s0 & ~frame
    assert all(evaluate(c.expr, val) for c in spec.domain)
    assert evaluate(spec.actions[a].during, val)
    assert not all(evaluate(c.expr, val) for c in spec.safety)


@requires_spin
def test_a_state_without_actions_is_a_deadlock_at_that_state(small: Supervisor,
                                                              tmp_path: Path) -> None:
    victim = next(s for s in small.states if s not in small.initial)
    data = supervisor_to_dict(small)
    entry = next(e for e in data["states"] if e["state"] == victim)
    data["summary"]["allowed_pairs"] -= len(entry["allowed"])  # consistent, but wrong
    entry["allowed"] = []
    path = tmp_path / "dead.json"
    path.write_text(dumps(data), encoding="utf-8")
    report, trail = spin(promela_model(load_supervisor(path)))
    assert report.invalid_end_state and report.assertion_violated is None
    assert trail is not None and trail.check == "deadlock"
    assert trail.state == victim and trail.action is None
    last = trail.steps[-1]
    assert_run_ends_with(trail, small, last.state, last.action)
    assert victim in small.successors(last.state, last.action)


@requires_spin
def test_a_search_cut_by_the_depth_bound_is_not_a_pass(small: Supervisor) -> None:
    with tempfile.TemporaryDirectory(prefix="deds-spin-") as d:
        report = run_spin(promela_model(small), d, depth=50)
    assert report.errors == 0 and not report.complete and not report.ok


# -- random specs ---------------------------------------------------------------------------
@requires_spin
@settings(max_examples=15)
@given(data=st.data(), sup=supervisors(max_predicates=4, max_actions=3))
def test_spin_agrees_with_the_verifier_on_random_specs(data: st.DataObject,
                                                       sup: Supervisor) -> None:
    """A compiled supervisor passes, unless an initial state is unrealizable (SPIN starts
    from every initial state of the spec); one more (state, action) pair makes SPIN fail
    there."""
    report, trail = spin(promela_model(sup))
    if not sup.realizable:
        assert trail is not None and trail.initial in sup.unrealizable, report.output
        assert trail.check in ("deadlock", "safety in the initial state")
        return
    assert report.ok, report.output
    bad: dict[str, list[tuple[int, int]]] = {}
    for s in sup.states:
        for a in range(len(sup.spec.actions)):
            if a not in sup.allowed(s):
                bad.setdefault(explain_action(sup, s, a).code, []).append((s, a))
    if not bad:
        return
    reason = data.draw(st.sampled_from(sorted(bad)))  # every kind of fault, not just the usual
    s, a = data.draw(st.sampled_from(bad[reason]))
    assert_tampering_is_found(sup, s, a)


EXPECTED_CHECK = {"pre": ("pre",), "transient": ("safety while the action runs",),
                  "no_outcome": ("an outcome exists",),
                  "leaves": ("safety in the outcome", "deadlock")}


def assert_tampering_is_found(sup: Supervisor, s: int, a: int) -> Trail:
    """With ``a`` also allowed at ``s``, SPIN fails in that step, for the reason
    `deds explain` gives for not allowing it."""
    reason = explain_action(sup, s, a).code
    broken = tamper(sup, s, a)
    report, trail = spin(promela_model(broken))
    assert report.errors == 1 and trail is not None, report.output
    assert_run_ends_with(trail, broken, s, a)
    assert trail.check in EXPECTED_CHECK[reason]
    if reason == "leaves":  # the run ends in an outcome outside the supervisor
        assert trail.state in Outcomes(sup.spec)(s, a)
        assert not sup.is_supervised(trail.state)
    else:
        assert (trail.state, trail.action) == (s, a)
    return trail


KINDS = """
name = "kinds"
domain = ["~(x & z)"]
safety = ["~bad"]
initial = "~x & ~y & ~bad"

[predicates]
x = "a switch"
y = "a trap: no action works there"
z = "a lock: x cannot be on while it is"
bad = "the unsafe condition"

[[actions]]
name = "flip"
pre = "~y"
modifies = ["x"]

[[actions]]
name = "needs_bad"
pre = "bad"

[[actions]]
name = "wobble"
during = "bad"
effect = "~bad"

[[actions]]
name = "spoil"
during = "~bad"
effect = "bad"

[[actions]]
name = "trap"
during = "~bad"
effect = "y"

[[actions]]
name = "clash"
effect = "x"
"""


@requires_spin
@pytest.mark.parametrize(("action", "reason", "check_"), [
    ("needs_bad", "pre", "pre"),
    ("wobble", "transient", "safety while the action runs"),
    ("clash", "no_outcome", "an outcome exists"),
    ("spoil", "leaves", "safety in the outcome"),
    ("trap", "leaves", "deadlock"),
])
def test_every_kind_of_fault_is_found_where_it_is(action: str, reason: str,
                                                   check_: str) -> None:
    sup = compile_spec(loads_spec(KINDS))
    a = sup.spec.action_index(action)
    s = next(s for s in sup.states if a not in sup.allowed(s)
             and explain_action(sup, s, a).code == reason)
    assert assert_tampering_is_found(sup, s, a).check == check_


# -- LTL ------------------------------------------------------------------------------------
LTL_VS_CTL = [
    ("[] (p1 | p2 | p3 | p4 | p5)", "AG (p1 | p2 | p3 | p4 | p5)"),
    ("G p5", "AG p5"),
    ("<> p4", "AF p4"),
    ("[] <> p10", "AG AF p10"),
    ("[] (p1 -> <> p5)", "AG (p1 -> AF p5)"),
    ("p5 U p10", "A [p5 U p10]"),
]


@requires_spin
@pytest.mark.parametrize(("ltl", "ctl"), LTL_VS_CTL)
def test_ltl_claims_agree_with_the_equivalent_ctl(small: Supervisor, ltl: str,
                                                 ctl: str) -> None:
    report, _ = spin(promela_model(small, ltl=ltl))
    assert report.ok == check(small, ctl).holds, report.output


def test_ltl_notations_are_the_same_formula() -> None:
    names = ("p1", "p2")
    assert parse_ltl("G (p1 -> F p2)", names) == parse_ltl("[](p1 -> <>p2)", names)
    assert parse_ltl("~p1 & p2 | p1", names) == parse_ltl("(!p1 && p2) || p1", names)
    assert parse_ltl("p1 R p2", names) == parse_ltl("p1 V p2", names)
    assert spin_ltl(parse_ltl("G (p1 -> F p2)", names)) == "[]((P_p1(cur) -> <>(P_p2(cur))))"
    # a predicate named like an operator is the predicate
    assert parse_ltl("[] G", ("G",)).args[0].op == "G"


@pytest.mark.parametrize(("text", "message"), [
    ("[] q1", "unknown predicate 'q1'"),
    ("X p1", "X (next) is not supported"),
    ("[] (p1 |", "column 9"),
    ("p1 $ p2", "unexpected character '$'"),
])
def test_bad_ltl_is_rejected(text: str, message: str) -> None:
    with pytest.raises(LTLSyntaxError, match=re.escape(message)):
        parse_ltl(text, ("p1", "p2"))


# -- command line ---------------------------------------------------------------------------
def test_cli_writes_the_model_atomically(small: Supervisor, tmp_path: Path,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "model.pml"
    assert main(["export", "promela", str(SMALL), "-o", str(out), "--ltl", "<> p4"]) == 0
    assert out.read_text(encoding="utf-8") == promela_model(small, ltl="<> p4").text
    assert sorted(p.name for p in tmp_path.iterdir()) == ["model.pml"]
    assert main(["export", "promela", str(SMALL)]) == 0
    assert capsys.readouterr().out.endswith(promela_model(small).text)


@pytest.mark.parametrize(("args", "message"), [
    (["nope.json"], "file not found: nope.json"),
    ([str(SMALL), "--ltl", "[] p11"], "unknown predicate 'p11' (did you mean 'p1'"),
    ([str(SMALL), "--ltl", "X p1"], "X (next) is not supported"),
])
def test_cli_bad_input_exits_2(args: list[str], message: str,
                               capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["export", "promela", *args]) == 2
    assert message in capsys.readouterr().err


def test_cli_refuses_to_overwrite_its_input(small: Supervisor, tmp_path: Path,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "sup.json"
    text = dumps(supervisor_to_dict(small))
    path.write_text(text, encoding="utf-8")
    assert main(["export", "promela", str(path), "-o", str(tmp_path / "." / "sup.json")]) == 2
    assert "refusing to overwrite the input file" in capsys.readouterr().err
    assert path.read_text(encoding="utf-8") == text and load_json(path)["format"]
