"""Explanations: every reason code, checked against the definitions by hand."""

from __future__ import annotations

import pytest

from supervisor import compile_spec, load_spec, loads_spec
from supervisor.analysis.explain import explain_action, explain_state
from supervisor.automaton import Supervisor
from tests.paths import SPECS


@pytest.fixture(scope="module")
def sup() -> Supervisor:
    return compile_spec(load_spec(SPECS / "quadruped_small.toml"))


def test_lifting_leg_0_needs_legs_123(sup: Supervisor) -> None:
    spec = sup.spec
    s = spec.parse_state("p2 p5 p6 p7 p8 p9 p10")  # stable on {0,2,3} only
    r = explain_action(sup, s, spec.action_index("step0"))
    assert r.code == "transient" and r.constraint == "some stance is stable"
    assert r.witness is not None
    # the witness keeps every unmodified predicate and has no stance at all
    assert not set(spec.true_in(r.witness)) & {"p1", "p2", "p3", "p4", "p5"}
    ok = spec.parse_state("p1 p5 p6 p7 p8 p9 p10")
    assert explain_action(sup, ok, spec.action_index("step0")).allowed


def test_pre_false(sup: Supervisor) -> None:
    spec = sup.spec
    s = spec.parse_state("p1 p5")
    assert explain_action(sup, s, spec.action_index("twist")).allowed
    r = explain_action(sup, spec.parse_state("p1"), spec.action_index("twist"))
    assert r.code == "pre"


def test_state_statuses(sup: Supervisor) -> None:
    spec = sup.spec
    assert explain_state(sup, spec.parse_state("p1 p3 p5")).status == "impossible"
    assert explain_state(sup, spec.parse_state("")).status == "unsafe"
    assert explain_state(sup, sup.initial[0]).status == "supervised"


def test_leaves_names_the_removed_successor_and_its_round() -> None:
    spec = loads_spec("""
safety = ["~dead"]
initial = "~x & ~dead"
[predicates]
x = "x"
dead = "dead"
[[actions]]
name = "gox"
pre = "~x"
effect = "x"
[[actions]]
name = "wait"
pre = "~x"
effect = "~x"
[[actions]]
name = "die"
pre = "x"
during = "~dead"
effect = "dead"
""")
    sup = compile_spec(spec)
    r = explain_action(sup, spec.parse_state(""), spec.action_index("gox"))
    assert r.code == "leaves" and r.witness == spec.parse_state("x") and r.witness_rank == 1
    r = explain_action(sup, spec.parse_state("x"), spec.action_index("die"))
    assert r.code == "leaves" and r.witness_rank == 0 and r.constraint == "~dead"
    exp = explain_state(sup, spec.parse_state("x"))
    assert exp.status == "removed" and exp.rank == 1 and exp.kind == "deadlock"
    assert "die" in exp.text


def test_no_outcome() -> None:
    spec = loads_spec("""
domain = ["a -> b"]
[predicates]
a = "a"
b = "b"
[[actions]]
name = "only_a"
effect = "a"
[[actions]]
name = "idle"
""")
    sup = compile_spec(spec)
    # only_a modifies a alone; from {} the outcome {a} violates a -> b: no outcome
    r = explain_action(sup, spec.parse_state(""), spec.action_index("only_a"))
    assert r.code == "no_outcome"
