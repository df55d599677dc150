"""Hypothesis strategies for property-testing specs, expressions and supervisors.

Install the optional extra first: ``pip install 'deds-supervisor[test]'``. Typical use::

    from hypothesis import given
    from supervisor import compile_spec, load_spec
    from supervisor.testing.strategies import runs

    SUP = compile_spec(load_spec("specs/my_robot.toml"))

    @given(runs(SUP, max_steps=30))
    def test_my_invariant(run):
        assert all(SUP.spec.valuation(step.state)["p5"] for step in run)

What is here:

* :func:`identifiers`, :func:`predicate_names` — names the spec language accepts;
* :func:`expression_trees`, :func:`expressions`, :func:`expression_texts` — boolean
  formulas over given predicates, as a plain tree, as sympy, or as spec-language text
  in several formatting styles (:func:`render`);
* :func:`specs`, :func:`spec_texts`, :func:`supervisors` — whole *valid* specs
  (predicates, domain, safety, initial, marked, actions with pre/during/effect/modifies)
  that pass :func:`supervisor.spec.validate.validate_spec`, their TOML text, and their
  compiled supervisors;
* :func:`valuations`, :func:`legal_states`, :func:`supervised_states`,
  :func:`allowed_pairs`, :func:`transitions`, :func:`runs` — states and gated runs of a
  given spec or compiled supervisor.

* :func:`control_basis_texts`, :func:`control_basis_specs` — specs written as a control
  basis (resources, controllers, composition; see docs/control-basis.md), as TOML text and
  as the core Spec the control-basis layer generates from it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

from supervisor.errors import require

require("hypothesis", "test")  # raises MissingDependencyError with the install hint

import sympy  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from sympy.logic.boolalg import (  # noqa: E402
    Boolean,
    Not,
)

from supervisor.automaton import Supervisor  # noqa: E402
from supervisor.ir import RESERVED, Action, Binding, Constraint, Predicate, Spec  # noqa: E402
from supervisor.logic.valuations import Valuations  # noqa: E402
from supervisor.spec.syntax import to_text  # noqa: E402
from supervisor.testing.expressions import (  # noqa: E402
    STYLES,
    ExprTree,
    expression_texts,
    expression_trees,
    expressions,
    identifiers,
    predicate_names,
    render,
    tree_to_sympy,
)

__all__ = [
    "RESERVED",
    "STYLES",
    "ExprTree",
    "RunStep",
    "allowed_pairs",
    "control_basis_specs",
    "control_basis_texts",
    "expression_texts",
    "expression_trees",
    "expressions",
    "identifiers",
    "legal_states",
    "predicate_names",
    "render",
    "runs",
    "spec_texts",
    "specs",
    "supervised_states",
    "supervisors",
    "transitions",
    "tree_to_sympy",
    "valuations",
]




# -- specs ----------------------------------------------------------------------------------
@lru_cache(maxsize=4)
def _docs(enabled: bool) -> st.SearchStrategy[str]:
    """Free text for docs and labels: quotes, backslashes, newlines and non-ASCII included."""
    if not enabled:
        return st.just("")
    return st.one_of(st.just(""), st.text(max_size=12),
                     st.sampled_from(['say "hi"', "back\\slash", "two\nlines", "Φ1 ◁ Φ2",
                                      "tab\there", "'single'", "#not a comment", "a\x7fb"]))


@lru_cache(maxsize=1)
def _action_names() -> st.SearchStrategy[str]:
    return st.one_of(
        identifiers(),
        st.text(st.characters(exclude_categories=("Cc", "Cf", "Cs")), min_size=1,
                max_size=10).filter(lambda s: bool(s.strip())),  # no control characters
        st.sampled_from(["Φ1[0|012]", "Φ2 ◁ Φ1", "lift leg 0", 'say "go"', "a\\b"]),
    )


def _holding_at(expr: Boolean, state_valuation: dict[str, bool]) -> Boolean:
    """``expr`` or its negation, whichever is true at the valuation."""
    from supervisor.logic.valuations import evaluate

    return expr if evaluate(expr, state_valuation) else Not(expr)


@st.composite
def specs(
    draw: st.DrawFn,
    *,
    names: Sequence[str] | None = None,
    min_predicates: int = 1,
    max_predicates: int = 4,
    min_actions: int = 1,
    max_actions: int = 4,
    max_domain: int = 2,
    max_safety: int = 2,
    max_leaves: int = 5,
    initial: bool | None = None,
    marked: bool | None = False,
    docs: bool = True,
    metadata: bool = False,
) -> Spec:
    """Valid specs: at least one legal state, satisfiable initial, during and effect.

    ``initial``/``marked``: ``True`` always give the formula, ``False`` never, ``None``
    sometimes. ``metadata`` also draws control-basis predicate metadata and bindings.
    Frames are biased to be small: ``during``/``effect`` mostly mention only the
    declared ``modifies``. At most 12 predicates (validity is checked by enumeration).
    """
    if names is None:
        names = draw(predicate_names(min_predicates, max_predicates))
    names = tuple(names)
    if not 1 <= len(names) <= 12:
        raise ValueError("specs() draws 1 to 12 predicates")
    vals = Valuations(names)
    n = len(names)

    def valuation(state: int) -> dict[str, bool]:
        return {p: bool(state >> i & 1) for i, p in enumerate(names)}

    def label_doc(expr: Boolean) -> tuple[str, str]:
        if draw(st.booleans()):
            return to_text(expr), ""
        return draw(_docs(docs).filter(bool) if docs else st.just("c")), draw(_docs(docs))

    witness = draw(st.integers(0, (1 << n) - 1))
    domain: list[Constraint] = []
    for _ in range(draw(st.integers(0, max_domain))):
        e = _holding_at(draw(expressions(names, max_leaves=max_leaves)), valuation(witness))
        domain.append(Constraint(e, *label_doc(e)))
    safety: list[Constraint] = []
    for _ in range(draw(st.integers(0, max_safety))):
        e = _holding_at(draw(expressions(names, max_leaves=max_leaves)), valuation(witness))
        safety.append(Constraint(e, *label_doc(e)))

    in_domain = vals(sympy.true).copy()
    for c in domain:
        in_domain &= vals(c.expr)
    domain_states = [int(s) for s in in_domain.nonzero()[0]]
    pick_domain_state = st.sampled_from(domain_states)

    init_expr = None
    if initial if initial is not None else draw(st.booleans()):
        init_expr = _holding_at(draw(expressions(names, max_leaves=max_leaves)),
                                valuation(draw(pick_domain_state)))
    marked_expr = None
    if marked if marked is not None else draw(st.booleans()):
        marked_expr = draw(expressions(names, max_leaves=max_leaves))

    predicates = []
    for p in names:
        controller: str | None = None
        inputs: tuple[str, ...] = ()
        if metadata and draw(st.booleans()):
            controller = draw(st.sampled_from(["Φ1", "Φ2", "phi3"]))
            inputs = tuple(draw(st.lists(st.sampled_from("0123"), max_size=3)))
        predicates.append(Predicate(p, draw(_docs(docs)), controller, inputs))

    used: set[str] = set()
    actions = []
    for _ in range(draw(st.integers(min_actions, max_actions))):
        aname = draw(_action_names().filter(lambda s: s not in used))
        used.add(aname)
        alias = None
        if draw(st.integers(0, 3)) == 0:
            alias = draw(identifiers().filter(lambda s: s not in used))
            used.add(alias)
        modifies: list[str] = draw(st.lists(st.sampled_from(names), unique=True, max_size=n))
        small_frame = bool(modifies) and draw(st.integers(0, 4)) > 0
        frame_names: tuple[str, ...] = tuple(modifies) if small_frame else names
        during = effect = sympy.true
        if draw(st.booleans()):
            during = _holding_at(draw(expressions(frame_names, max_leaves=max_leaves)),
                                 valuation(draw(pick_domain_state)))
        if draw(st.integers(0, 4)):
            effect = _holding_at(draw(expressions(frame_names, max_leaves=max_leaves)),
                                 valuation(draw(pick_domain_state)))
        pre = draw(st.one_of(st.just(sympy.true), expressions(names, max_leaves=max_leaves)))
        bindings: tuple[Binding, ...] = ()
        if metadata and draw(st.booleans()):
            bindings = (Binding("Φ1", "Φ1[0|012]", ("0",), ("0", "1", "2")),)
        actions.append(Action(name=aname, alias=alias, doc=draw(_docs(docs)), pre=pre,
                              during=during, effect=effect, modifies=frozenset(modifies),
                              bindings=bindings))
    return Spec(
        name=draw(st.one_of(identifiers(), _docs(docs).filter(bool))) if docs else "spec",
        doc=draw(_docs(docs)), predicates=tuple(predicates), actions=tuple(actions),
        domain=tuple(domain), safety=tuple(safety), initial=init_expr, marked=marked_expr)


def spec_texts(**kwargs: Any) -> st.SearchStrategy[str]:
    """TOML text of valid specs (the keyword arguments are those of :func:`specs`)."""
    from supervisor.spec.loader import dump_spec

    return specs(**kwargs).map(dump_spec)


def supervisors(**kwargs: Any) -> st.SearchStrategy[Supervisor]:
    """Compiled supervisors of drawn specs (keyword arguments as for :func:`specs`)."""
    from supervisor import compile_spec

    return specs(**kwargs).map(compile_spec)


# -- states of a spec or supervisor ---------------------------------------------------------
def valuations(spec: Spec) -> st.SearchStrategy[int]:
    """Any state (valuation bitmask) of ``spec``."""
    return st.integers(0, (1 << spec.n) - 1)


def legal_states(spec: Spec) -> st.SearchStrategy[int]:
    """States satisfying domain and safety (enumerated: keep ``spec.n`` small)."""
    vals = Valuations(spec.predicate_names)
    legal = vals(sympy.true).copy()
    for c in (*spec.domain, *spec.safety):
        legal &= vals(c.expr)
    states = [int(s) for s in legal.nonzero()[0]]
    return st.sampled_from(states) if states else st.nothing()


def supervised_states(sup: Supervisor) -> st.SearchStrategy[int]:
    """States of the (reachable) supervisor; nothing when it has none."""
    return st.sampled_from(sup.states) if sup.states else st.nothing()


def allowed_pairs(sup: Supervisor) -> st.SearchStrategy[tuple[int, int]]:
    """``(state, action index)`` pairs the supervisor allows."""
    pairs = [(s, a) for s in sup.states for a in sup.allowed(s)]
    return st.sampled_from(pairs) if pairs else st.nothing()


def transitions(sup: Supervisor) -> st.SearchStrategy[tuple[int, int, int]]:
    """``(state, action index, successor)`` triples of the supervisor."""
    triples = list(sup.transitions())
    return st.sampled_from(triples) if triples else st.nothing()


@dataclass(frozen=True)
class RunStep:
    """One step of a gated run: at ``state`` the controller chose ``action``; the
    environment answered ``successor`` (``None`` on the last step: no action taken)."""

    state: int
    action: int | None = None
    successor: int | None = None


@st.composite
def runs(draw: st.DrawFn, sup: Supervisor, *, max_steps: int = 20) -> tuple[RunStep, ...]:
    """Gated runs: start at an initial state, pick an allowed action, the environment
    (hypothesis) picks one of its listed successors. The last step has no action."""
    if not sup.initial:
        draw(st.nothing())
    state = draw(st.sampled_from(sup.initial))
    out: list[RunStep] = []
    for _ in range(draw(st.integers(0, max_steps))):
        allowed = sup.allowed(state)
        if not allowed:  # impossible for a correct supervisor; surface it to the test
            break
        a = draw(st.sampled_from(allowed))
        t = draw(st.sampled_from(sup.successors(state, a)))
        out.append(RunStep(state, a, t))
        state = t
    out.append(RunStep(state))
    return tuple(out)


# -- control-basis specs --------------------------------------------------------------------
def _toml_list(items: Sequence[str]) -> str:
    return "[" + ", ".join(f'"{x}"' for x in items) + "]"


@st.composite
def control_basis_texts(draw: st.DrawFn, *, max_legs: int = 3, max_controllers: int = 2,
                        max_bindings: int = 3, constraints: bool = True) -> str:
    """TOML text of a control-basis spec: legs and a body as resources, one or two
    controllers with explicit input bindings, a composition rule, one predicate per
    (controller, input binding), and optionally domain/safety over those predicates.

    The text is well-formed; whether the generated actions pass validation depends on
    the drawn constraints (:func:`control_basis_specs` keeps only the valid ones).
    """
    legs = [str(i) for i in range(draw(st.integers(2, max_legs)))]
    subsets = [tuple(c for k, c in enumerate(legs) if m >> k & 1)
               for m in range(1, 1 << len(legs))]
    lines = ["[resources]", f"legs = {_toml_list(legs)}", 'body = ["x", "y"]', ""]
    predicates: list[str] = []
    k = 0
    for c in range(draw(st.integers(1, max_controllers))):
        inputs = draw(st.lists(st.sampled_from(subsets), min_size=1, max_size=max_bindings,
                               unique=True))
        rules = draw(st.lists(st.sampled_from(('{ one_of = "inputs" }', '["x", "y"]',
                                                '["x"]')), min_size=1, unique=True))
        lines += [f"[controllers.c{c + 1}]", f'symbol = "Φ{c + 1}"', f'ascii = "phi{c + 1}"',
                  "inputs = [" + ", ".join(_toml_list(i) for i in inputs) + "]",
                  "outputs = [" + ", ".join(rules) + "]",
                  'depends = ["inputs", "x", "y"]']
        if draw(st.booleans()):
            lines.append('falsified_by_moving = "legs"')
        lines.append(f'preserves = "{draw(st.sampled_from(("self", "supersets", "none")))}"')
        lines.append("")
        for i in inputs:
            k += 1
            predicates.append(f'q{k} = {{ doc = "c{c + 1} on {",".join(i)}", '
                              f'controller = "c{c + 1}", inputs = {_toml_list(i)} }}')
    names = tuple(f"q{i + 1}" for i in range(k))
    lines += ["[composition]", f"max_concurrent = {draw(st.integers(1, 2))}",
              f'outputs = "{draw(st.sampled_from(("disjoint", "shared")))}"',
              f"same_controller = {str(draw(st.booleans())).lower()}", ""]
    head = ['name = "control_basis"']
    if constraints:
        witness = {p: draw(st.booleans()) for p in names}
        for key in ("domain", "safety"):
            exprs = [_holding_at(draw(expressions(names, max_leaves=4)), witness)
                     for _ in range(draw(st.integers(0, 2)))]
            head.append(f"{key} = {_toml_list([to_text(e) for e in exprs])}")
    return "\n".join([*head, "", *lines, "[predicates]", *predicates]) + "\n"


@st.composite
def control_basis_specs(draw: st.DrawFn, /, **kwargs: Any) -> Spec:
    """Valid specs generated by the control-basis layer from :func:`control_basis_texts`
    (keyword arguments as there); drawn texts the layer rejects are discarded."""
    from hypothesis import assume

    from supervisor.errors import DedsError
    from supervisor.spec.loader import loads_spec

    text = draw(control_basis_texts(**kwargs))
    try:
        return loads_spec(text)
    except DedsError:
        assume(False)
        raise  # unreachable: assume(False) rejects the example
