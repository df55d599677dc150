"""Both engines against the literal reference implementation (parametrised by engine)."""

from __future__ import annotations

import pytest

from supervisor import compile_spec, load_spec, loads_spec
from supervisor.engine import ENGINE_LIMITS
from supervisor.engine.explicit import MAX_PREDICATES
from supervisor.errors import EngineLimitError
from supervisor.ir import Action, Predicate, Spec
from tests.paths import SPECS
from tests.supervisor.engines import ENGINES, compile_with
from tests.supervisor.reference import reference


@pytest.fixture(params=ENGINES)
def engine(request: pytest.FixtureRequest) -> str:
    return str(request.param)


def assert_matches_reference(spec: Spec, engine: str = "explicit") -> None:
    sup = compile_with(spec, engine)
    ref = reference(spec)
    assert set(sup.states) == ref.states
    assert set(sup.initial) == ref.initial
    assert set(sup.unrealizable) == ref.unrealizable
    assert sup.legal_count == len(ref.legal)
    assert sup.safe_count == len(ref.safe)
    assert {r.state for r in sup.removed} == ref.legal - ref.safe
    for s in sup.states:
        assert set(sup.allowed(s)) == ref.allowed[s]
        for a in sup.allowed(s):
            assert set(sup.successors(s, a)) == ref.successors[s, a]


def test_quadruped_small_matches_reference(engine: str) -> None:
    assert_matches_reference(load_spec(SPECS / "quadruped_small.toml"), engine)


CHAIN = """
name = "chain"
safety = ["~bad"]
initial = "~a & ~b & ~bad"

[predicates]
a = "a"
b = "b"
bad = "unsafe"

[[actions]]
name = "set_a"
effect = "a"

[[actions]]
name = "set_b"
pre = "a"
effect = "b"
modifies = ["bad"]

[[actions]]
name = "risky"
pre = "b"
during = "bad"
effect = "~a"

[[actions]]
name = "reset"
pre = "a & b"
effect = "~a & ~b"
"""


def test_modified_outcomes_nondeterminism_and_transients(engine: str) -> None:
    spec = loads_spec(CHAIN)
    sup = compile_with(spec, engine)
    fmt = spec.format_state
    # set_b may also set `bad` (it modifies it), so it is never allowed: the environment
    # could pick the unsafe outcome. Hence b never becomes true, reset never happens.
    assert {fmt(s) for s in sup.states} == {"{}", "{a}"}
    assert sup.allowed_names(spec.parse_state("a")) == ("set_a",)
    assert_matches_reference(spec, engine)


MARKED = """
name = "marked"
marked = "goal"
initial = "~goal & ~trap"
safety = ["true"]

[predicates]
goal = "goal reached"
trap = "trapped"

[[actions]]
name = "to_goal"
pre = "~trap"
effect = "goal"

[[actions]]
name = "fall_in"
pre = "~goal"
effect = "trap"

[[actions]]
name = "stay"
pre = "trap"
effect = "trap"
"""


def test_marked_removes_blocking_states(engine: str) -> None:
    spec = loads_spec(MARKED)
    sup = compile_with(spec, engine)
    removed = {spec.format_state(r.state): r.kind for r in sup.removed}
    # {goal, trap} is marked itself and can stay; only {trap} can never reach a goal
    assert removed == {"{trap}": "blocking"}
    assert "fall_in" not in sup.allowed_names(spec.parse_state(""))
    assert_matches_reference(spec, engine)


def test_deadlock_removal_ranks_follow_the_fixpoint(engine: str) -> None:
    text = """
safety = ["~dead"]
initial = "~x & ~y & ~dead"
[predicates]
x = "x"
y = "y"
dead = "dead"
[[actions]]
name = "ok"
pre = "~x & ~y"
effect = "~x & ~y"
[[actions]]
name = "xy"
pre = "x & ~y"
effect = "y"
[[actions]]
name = "die"
pre = "x & y"
effect = "dead"
[[actions]]
name = "gox"
pre = "~x & ~y"
effect = "x"
"""
    spec = loads_spec(text)
    sup = compile_with(spec, engine)
    ranks = {spec.format_state(r.state): r.rank for r in sup.removed}
    # {x,y} can only die (round 1); {x} can only move to {x,y} (round 2)
    assert ranks == {"{x, y}": 1, "{y}": 1, "{x}": 2}  # {y}: no action at all
    assert sup.allowed_names(spec.parse_state("")) == ("ok",)
    assert_matches_reference(spec, engine)


def test_unrealizable_initial_state_is_reported(engine: str) -> None:
    text = MARKED.replace('initial = "~goal & ~trap"', 'initial = "trap & ~goal"')
    sup = compile_with(loads_spec(text), engine)
    assert not sup.realizable
    assert len(sup.unrealizable) == 1 and sup.initial == ()


def test_engine_limit_names_the_limit() -> None:
    n = MAX_PREDICATES + 1
    spec = Spec(name="big", predicates=tuple(Predicate(f"q{i}") for i in range(n)),
                actions=(Action("noop"),))
    with pytest.raises(EngineLimitError, match=f"at most {MAX_PREDICATES}"):
        compile_spec(spec)


def test_engine_limits_are_the_engines_own() -> None:
    """``deds check`` reads the limits without importing the engines: they must agree."""
    from supervisor.engine import _engines

    assert {n: cls.max_predicates for n, cls in _engines().items()} == ENGINE_LIMITS
