"""Tests of the shipped hypothesis strategies (supervisor/testing/strategies.py)."""

from __future__ import annotations

import importlib
import itertools
import sys

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from supervisor import compile_spec, load_spec, loads_spec, parse_expr
from supervisor.analysis.semantics import Semantics
from supervisor.errors import MissingDependencyError
from supervisor.ir import Spec, is_identifier
from supervisor.spec.validate import validate_spec
from supervisor.testing.strategies import (
    RESERVED,
    STYLES,
    RunStep,
    allowed_pairs,
    expression_texts,
    expression_trees,
    identifiers,
    legal_states,
    predicate_names,
    render,
    runs,
    spec_texts,
    specs,
    supervised_states,
    supervisors,
    transitions,
    tree_to_sympy,
    valuations,
)
from tests.paths import SPECS
from tests.supervisor.prop_oracles import Brute, tree_eval

EXAMPLE = SPECS / "quadruped_small.toml"


@given(identifiers())
def test_identifiers_are_identifiers(name: str) -> None:
    assert is_identifier(name) and name not in RESERVED


@given(predicate_names(2, 5))
def test_predicate_names_distinct(names: tuple[str, ...]) -> None:
    assert 2 <= len(names) <= 5 and len(set(names)) == len(names)


@given(predicate_names(style="p"))
def test_predicate_names_paper_style(names: tuple[str, ...]) -> None:
    assert names == tuple(f"p{i + 1}" for i in range(len(names)))


@given(st.data())
def test_expression_texts_parse_over_their_names(data: st.DataObject) -> None:
    names = data.draw(predicate_names())
    text = data.draw(expression_texts(names))
    parse_expr(text, names)  # never an unknown name or a syntax error


@given(st.data())
def test_every_style_means_the_same(data: st.DataObject) -> None:
    names = data.draw(predicate_names(1, 3))
    tree = data.draw(expression_trees(names, max_leaves=6))
    parsed = [parse_expr(render(tree, style), names) for style in STYLES]
    for s in range(1 << len(names)):
        v = {p: bool(s >> i & 1) for i, p in enumerate(names)}
        assert {bool(e.subs(v)) for e in parsed} == {tree_eval(tree, v)}


def test_render_rejects_unknown_style() -> None:
    with pytest.raises(ValueError, match="unknown style"):
        render(("var", "a"), "fancy")


def test_tree_to_sympy_constants() -> None:
    assert tree_to_sympy(("iff", ("const", True), ("var", "a"))) == parse_expr("a")


@given(specs(max_predicates=5, marked=None, metadata=True))
def test_specs_are_valid(spec: Spec) -> None:
    """Drawn specs pass validation: a legal state, satisfiable initial, during, effect."""
    validate_spec(spec)
    brute = Brute(spec)
    assert brute.legal
    for a in spec.actions:
        assert a.names == (a.name,) or a.alias not in {b.name for b in spec.actions}


@given(specs(min_predicates=2, max_predicates=2, min_actions=3, max_actions=3,
             initial=True, marked=True, docs=False))
def test_specs_respect_the_options(spec: Spec) -> None:
    assert spec.n == 2 and len(spec.actions) == 3
    assert spec.initial is not None and spec.marked is not None
    assert spec.doc == "" and spec.name == "spec"


@given(specs(names=("x", "y"), initial=False, marked=False))
def test_specs_with_given_names(spec: Spec) -> None:
    assert spec.predicate_names == ("x", "y")
    assert spec.initial is None and spec.marked is None


def test_specs_rejects_too_many_predicates() -> None:
    @given(specs(names=tuple(f"p{i}" for i in range(13))))
    def draw(spec: Spec) -> None:
        pass

    with pytest.raises(ValueError, match="1 to 12"):
        draw()


@settings(max_examples=20)
@given(spec_texts(max_predicates=3))
def test_spec_texts_load(text: str) -> None:
    loads_spec(text)


@settings(max_examples=20)
@given(supervisors(max_predicates=3))
def test_supervisors_are_compiled(sup: object) -> None:
    from supervisor.automaton import Supervisor

    assert isinstance(sup, Supervisor)


SUP = compile_spec(load_spec(EXAMPLE))
SEM = Semantics(SUP.spec)


@given(supervised_states(SUP))
def test_supervised_states(state: int) -> None:
    assert SUP.is_supervised(state)


@given(allowed_pairs(SUP))
def test_allowed_pairs(pair: tuple[int, int]) -> None:
    s, a = pair
    assert a in SUP.allowed(s)


@given(transitions(SUP))
def test_transitions(triple: tuple[int, int, int]) -> None:
    s, a, t = triple
    assert t in SUP.successors(s, a)


@given(valuations(SUP.spec))
def test_valuations(state: int) -> None:
    assert 0 <= state < 1 << SUP.spec.n


@given(legal_states(SUP.spec))
def test_legal_states(state: int) -> None:
    assert SEM.is_legal(state)


@given(runs(SUP, max_steps=15))
def test_runs_follow_the_supervisor(run: tuple[RunStep, ...]) -> None:
    """The docs' example: a gated run never leaves the supervisor."""
    assert run[0].state in SUP.initial
    for step, nxt in itertools.pairwise(run):
        assert step.action in SUP.allowed(step.state)
        assert step.successor in SUP.successors(step.state, step.action)
        assert nxt.state == step.successor
    assert run[-1].action is None


def test_missing_hypothesis_gives_install_hint(monkeypatch: pytest.MonkeyPatch) -> None:
    """Without hypothesis, importing the module says which extra to install."""
    real = importlib.import_module

    def fake(name: str, package: str | None = None) -> object:
        if name == "hypothesis" or name.startswith("hypothesis."):
            raise ImportError("No module named 'hypothesis'")
        return real(name, package)

    monkeypatch.setattr(importlib, "import_module", fake)
    monkeypatch.delitem(sys.modules, "supervisor.testing.strategies")
    with pytest.raises(MissingDependencyError, match=r"pip install 'deds-supervisor\[test\]'"):
        exec("import supervisor.testing.strategies", {})
    monkeypatch.undo()
    real("supervisor.testing.strategies")


def test_the_documented_user_example_runs(monkeypatch: pytest.MonkeyPatch) -> None:
    """docs/property-testing.md's first example (a user testing their own spec) passes."""
    doc = (EXAMPLE.parents[1] / "docs" / "property-testing.md").read_text(encoding="utf-8")
    block = doc.split("<!-- example: user-spec -->", 1)[1].split("```python\n", 1)[1]
    code = block.split("```", 1)[0]
    monkeypatch.chdir(EXAMPLE.parents[1])
    namespace: dict[str, object] = {}
    exec(compile(code, "docs/property-testing.md", "exec"), namespace)
    tests = [v for k, v in namespace.items() if k.startswith("test_") and callable(v)]
    assert len(tests) == 4
    for t in tests:
        t()
