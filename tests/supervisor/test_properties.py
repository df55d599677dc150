"""Property-based tests of the core, each against an independent oracle.

Test names start with ``test_pN_`` where N is the property's number
(docs/property-testing.md):

1. expression semantics and the printer/parser round trip;   2. spec and supervisor
round trips;   3. soundness;   4. maximal permissiveness;   5. monotonicity;
6. determinism;   7. DOT parsed back;   8. CTL against path enumeration;
9. stateful gated runs with an adversarial environment;   10. loader fuzzing.

Example counts come from the hypothesis profile (tests/conftest.py): ``ci`` in CI,
``dev`` locally, ``deep`` for the long run documented in docs/property-testing.md.
Tests marked ``slow`` are the heavier variants (larger specs) and do not run in CI.
"""

from __future__ import annotations

import contextlib
import itertools
import json
import os
import signal
import subprocess
import sys
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pydot
import pytest
import sympy
from hypothesis import Phase, example, given, note, settings
from hypothesis import strategies as st
from hypothesis.stateful import (
    RuleBasedStateMachine,
    initialize,
    invariant,
    precondition,
    rule,
)

from supervisor import (
    DedsError,
    Spec,
    dump_spec,
    load_spec,
    loads_spec,
    parse_expr,
    to_text,
)
from supervisor.analysis.ctl import ModelChecker
from supervisor.analysis.ctl_syntax import Formula, parse_ctl
from supervisor.automaton import Supervisor
from supervisor.errors import SpecError
from supervisor.export.dot import supervisor_dot, visible_text
from supervisor.export.serialize import dumps, supervisor_from_dict, supervisor_to_dict
from supervisor.ir import Action, Constraint, Predicate
from supervisor.logic.valuations import Valuations, evaluate
from supervisor.testing.strategies import (
    STYLES,
    control_basis_specs,
    expression_trees,
    expressions,
    predicate_names,
    render,
    specs,
    tree_to_sympy,
)
from tests.conftest import requires_dot
from tests.fuzz.mutators import mutate
from tests.supervisor.engines import compile_checked as compile_spec  # both engines agree
from tests.supervisor.prop_oracles import Brute, safe_set_of, sympy_value, tree_eval
from tests.supervisor.reference import reference

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "specs" / "quadruped_small.toml"

# The heavier variants: marked slow, and skipped under CI unless the deep profile is on.
_skip_in_ci = pytest.mark.skipif(
    bool(os.environ.get("CI")) and os.environ.get("HYPOTHESIS_PROFILE") != "deep",
    reason="slow property variant; run with HYPOTHESIS_PROFILE=deep")


def slow(test: Callable[..., None]) -> Callable[..., None]:
    """Mark a heavier variant ``slow`` and skip it in CI unless the deep profile is on."""
    marked: Callable[..., None] = pytest.mark.slow(_skip_in_ci(test))
    return marked

# tiny specs: the exhaustive oracles stay fast
tiny_specs = specs(max_predicates=4, max_actions=4, marked=None, docs=False)
small_specs = specs(max_predicates=4, max_actions=4, marked=None)


def valuation(names: tuple[str, ...], s: int) -> dict[str, bool]:
    return {p: bool(s >> i & 1) for i, p in enumerate(names)}


# == 1. expression semantics ===============================================================
@given(st.data())
def test_p1_parsed_equals_sympy_equals_plain_python(data: st.DataObject) -> None:
    """Text → parse_expr agrees with sympy substitution, the core's plain evaluator, the
    numpy evaluator and a plain Python evaluation of the drawn tree, on every valuation."""
    names = data.draw(predicate_names(1, 4), label="names")
    tree = data.draw(expression_trees(names, max_leaves=10), label="tree")
    style = data.draw(st.sampled_from(STYLES), label="style")
    text = render(tree, style)
    note(f"text: {text!r}")
    parsed = parse_expr(text, names)
    vectorised = Valuations(names)(parsed)
    built = tree_to_sympy(tree)
    for s in range(1 << len(names)):
        v = valuation(names, s)
        expected = tree_eval(tree, v)
        assert sympy_value(parsed, v) == expected, (text, v)
        assert sympy_value(built, v) == expected, (built, v)
        assert evaluate(parsed, v) == expected, (text, v)
        assert bool(vectorised[s]) == expected, (text, v)


@given(st.data())
def test_p1_print_parse_round_trip(data: st.DataObject) -> None:
    """parse_expr(to_text(e)) == e structurally, and printing is a fixpoint."""
    names = data.draw(predicate_names(1, 4), label="names")
    expr = data.draw(expressions(names, max_leaves=10), label="expr")
    text = to_text(expr)
    back = parse_expr(text, names)
    assert back == expr, (text, back)
    assert to_text(back) == text


@given(st.data())
def test_p1_parse_print_parse(data: st.DataObject) -> None:
    """Any drawn text: its parse, printed and parsed again, is the same expression."""
    names = data.draw(predicate_names(1, 4), label="names")
    text = render(data.draw(expression_trees(names, max_leaves=10)),
                  data.draw(st.sampled_from(STYLES)))
    first = parse_expr(text, names)
    assert parse_expr(to_text(first), names) == first


# == 2. round trips =========================================================================
@given(specs(max_predicates=5, max_actions=4, marked=None, metadata=True))
def test_p2_spec_toml_round_trip(spec: Spec) -> None:
    """spec → TOML text → spec is equal (docs with quotes, newlines, non-ASCII included)."""
    text = dump_spec(spec)
    note(text)
    back = loads_spec(text)
    assert back == spec
    assert dump_spec(back) == text


@given(specs(max_predicates=4, max_actions=4, marked=None))
def test_p2_supervisor_json_round_trip(spec: Spec) -> None:
    """compiled supervisor → JSON → load is equal, and re-dumps to the same bytes."""
    sup = compile_spec(spec)
    text = dumps(supervisor_to_dict(sup))
    back = supervisor_from_dict(json.loads(text))
    assert back == sup
    assert dumps(supervisor_to_dict(back)) == text


# == 3. soundness ===========================================================================
def check_sound(sup: Supervisor, brute: Brute) -> None:
    """Every supervised state legal; transients of allowed actions safe; listed successors
    are exactly S(s, a) and supervised; no deadlock; initial states right."""
    states = set(sup.states)
    assert len(states) == len(sup.states), "duplicate states"
    for s in sup.states:
        assert s in brute.legal, f"supervised state {s} is not legal"
        allowed = sup.allowed(s)
        assert allowed, f"deadlock at {s}"
        for a in allowed:
            assert brute.holds(sup.spec.actions[a].pre, s), f"pre false: {s}, {a}"
            bad = [t for t in brute.transients(s, a) if t not in brute.safe]
            assert not bad, f"unsafe transient {bad} of action {a} at {s}"
            outs = brute.outcomes(s, a)
            assert outs, f"action {a} at {s} has no outcome"
            assert set(sup.successors(s, a)) == outs, f"successors of {a} at {s}"
            assert outs <= states, f"outcome of {a} at {s} leaves the supervisor"
    assert set(sup.initial) <= states
    assert set(sup.initial) <= brute.initial
    reached, frontier = set(sup.initial), list(sup.initial)
    while frontier:
        s = frontier.pop()
        for a in sup.allowed(s):
            for t in brute.outcomes(s, a) - reached:
                reached.add(t)
                frontier.append(t)
    assert reached == states, f"not reachable from the initial states: {states - reached}"


@given(st.data())
def test_p3_states_are_the_reachable_ones(data: st.DataObject) -> None:
    """From one initial state, the supervisor holds exactly the safe states reachable under
    allowed actions and every outcome (and, when safe, the start state itself)."""
    spec = data.draw(tiny_specs, label="spec")
    brute = Brute(spec)
    start = data.draw(st.sampled_from(sorted(brute.legal)), label="start")
    one = Spec(spec.name, spec.predicates, spec.actions, spec.domain, spec.safety,
               minterm(spec.predicate_names, start), spec.marked)
    sup = compile_spec(one)
    brute = Brute(one)
    safe = safe_set_of(sup, brute)
    assert set(sup.initial) == ({start} & safe)
    assert set(sup.unrealizable) == ({start} - safe)
    check_sound(sup, brute)


@given(small_specs)
def test_p3_soundness_by_brute_force(spec: Spec) -> None:
    check_sound(compile_spec(spec), Brute(spec))


@given(specs(max_predicates=4, max_actions=4, marked=True, docs=False))
def test_p3_soundness_nonblocking(spec: Spec) -> None:
    """With ``marked``: sound, and a marked state stays reachable from every state."""
    sup = compile_spec(spec)
    brute = Brute(spec)
    check_sound(sup, brute)
    assert spec.marked is not None
    reach = {s for s in sup.states if brute.holds(spec.marked, s)}
    changed = True
    while changed:
        more = {s for s in set(sup.states) - reach
                if any(brute.outcomes(s, a) & reach for a in sup.allowed(s))}
        changed = bool(more)
        reach |= more
    assert reach == set(sup.states)


@given(specs(max_predicates=4, max_actions=4, marked=None, docs=False))
def test_p3_engine_equals_reference(spec: Spec) -> None:
    """The whole automaton equals the literal reference synthesis (tests/.../reference.py)."""
    sup = compile_spec(spec)
    ref = reference(spec)
    assert set(sup.states) == ref.states
    assert set(sup.initial) == ref.initial
    assert set(sup.unrealizable) == ref.unrealizable
    assert sup.legal_count == len(ref.legal)
    assert safe_set_of(sup, Brute(spec)) == ref.safe
    for s in sup.states:
        assert set(sup.allowed(s)) == ref.allowed[s], s
        for a in sup.allowed(s):
            assert set(sup.successors(s, a)) == ref.successors[s, a]


@given(control_basis_specs(max_legs=3, max_bindings=2).filter(
    lambda s: s.n <= 5 and len(s.actions) <= 24))
def test_p3_soundness_control_basis_specs(spec: Spec) -> None:
    """Specs generated by the control-basis layer compile to sound supervisors too."""
    check_sound(compile_spec(spec), Brute(spec))


@slow
@given(specs(min_predicates=5, max_predicates=7, max_actions=6, marked=None, docs=False))
def test_p3_soundness_larger_specs(spec: Spec) -> None:
    check_sound(compile_spec(spec), Brute(spec))


# == 4. maximal permissiveness ==============================================================
def check_maximal(spec: Spec) -> None:
    sup = compile_spec(spec)
    brute = Brute(spec)
    safe = safe_set_of(sup, brute)
    assert sup.safe_count == len(safe) == len(brute.legal) - len(sup.removed)
    assert {r.state for r in sup.removed} <= brute.legal
    assert brute.is_valid(safe), "the engine's safe set is not closed/deadlock-free"
    legal, valid = brute.valid_subsets()
    safe_mask = sum(1 << i for i, s in enumerate(legal) if s in safe)
    larger = [m for m in valid.nonzero()[0].tolist() if m & ~safe_mask]
    assert not larger, (
        f"valid set {[s for i, s in enumerate(legal) if larger[0] >> i & 1]} is not inside "
        f"the engine's safe set {sorted(safe)}")
    assert safe == brute.greatest_valid()


@given(tiny_specs)
def test_p4_maximal_permissiveness(spec: Spec) -> None:
    """No valid (closed, deadlock-free, nonblocking) set of legal states, found by trying
    every subset, is outside the engine's safe set; the safe set itself is valid."""
    check_maximal(spec)


@given(specs(max_predicates=4, max_actions=4, marked=True, docs=False))
def test_p4_maximal_permissiveness_marked(spec: Spec) -> None:
    check_maximal(spec)


# == 5. monotonicity ========================================================================
def safe_of(spec: Spec) -> frozenset[int]:
    return safe_set_of(compile_spec(spec), Brute(spec))


def without_action(spec: Spec, i: int) -> Spec:
    return Spec(spec.name, spec.predicates, spec.actions[:i] + spec.actions[i + 1:],
                spec.domain, spec.safety, spec.initial, spec.marked, spec.doc)


@given(st.data())
def test_p5_adding_safety_never_enlarges(data: st.DataObject) -> None:
    """Safe set, reachable set and allowed relation all shrink (or stay) when a safety
    constraint is added."""
    spec = data.draw(tiny_specs, label="spec")
    extra = data.draw(expressions(spec.predicate_names, max_leaves=5), label="extra")
    stricter = Spec(spec.name, spec.predicates, spec.actions, spec.domain,
                    (*spec.safety, Constraint(extra, "extra")), spec.initial, spec.marked)
    # the added constraint may leave no legal state: compile it anyway (the empty supervisor)
    big, small = compile_spec(spec), compile_spec(stricter, validate=False)
    assert safe_set_of(small, Brute(stricter)) <= safe_set_of(big, Brute(spec))
    assert set(small.states) <= set(big.states)
    for s in small.states:
        assert set(small.allowed(s)) <= set(big.allowed(s))


@given(st.data())
def test_p5_removing_action_never_enlarges(data: st.DataObject) -> None:
    """Removing an action never enlarges the safe set; adding it back never shrinks it."""
    spec = data.draw(specs(max_predicates=4, min_actions=2, max_actions=5, marked=None,
                           docs=False), label="spec")
    i = data.draw(st.integers(0, len(spec.actions) - 1), label="removed action")
    fewer = without_action(spec, i)
    assert safe_of(fewer) <= safe_of(spec)


@given(st.data())
def test_p5_strengthening_pre_never_enlarges(data: st.DataObject) -> None:
    spec = data.draw(tiny_specs, label="spec")
    i = data.draw(st.integers(0, len(spec.actions) - 1), label="action")
    extra = data.draw(expressions(spec.predicate_names, max_leaves=4), label="extra")
    a = spec.actions[i]
    narrowed = Action(a.name, a.doc, sympy.And(a.pre, extra), a.during, a.effect,
                      a.modifies, a.alias)
    actions = (*spec.actions[:i], narrowed, *spec.actions[i + 1:])
    stricter = Spec(spec.name, spec.predicates, actions, spec.domain, spec.safety,
                    spec.initial, spec.marked)
    assert safe_of(stricter) <= safe_of(spec)


def _one_predicate(domain: tuple[str, ...], effect: str) -> Spec:
    flip = Action("flip", during=parse_expr("a"), effect=parse_expr(effect),
                  modifies=frozenset({"a"}))
    return Spec("flip", (Predicate("a"),), (flip,),
                domain=tuple(Constraint(parse_expr(d), d) for d in domain),
                safety=(Constraint(parse_expr("a"), "a"),))


def test_what_is_not_monotone() -> None:
    """Adding a *domain* constraint or strengthening an *effect* can enlarge the safe set:
    both remove outcomes. (So the monotonicity properties are only about safety, pre and
    the set of actions.) The number of removed states is not monotone either."""
    assert safe_of(_one_predicate((), "true")) == frozenset()
    assert safe_of(_one_predicate(("a",), "true")) == {1}
    assert safe_of(_one_predicate((), "a")) == {1}


# == 6. determinism =========================================================================
@given(small_specs)
def test_p6_deterministic_json_and_dot(spec: Spec) -> None:
    """Two compilations of equal specs (one re-loaded from TOML) give identical bytes."""
    a = compile_spec(spec)
    b = compile_spec(loads_spec(dump_spec(spec)))
    assert dumps(supervisor_to_dict(a)) == dumps(supervisor_to_dict(b))
    assert supervisor_dot(a) == supervisor_dot(b)


_HASHER = """
import json, os, sys
if os.environ.get("DEDS_MUTANT"):  # the mutation check: break this process the same way
    from tests.mutation.mutants import apply
    apply(os.environ["DEDS_MUTANT"])
from supervisor import compile_spec, load_spec
from supervisor.export.dot import supervisor_dot
from supervisor.export.serialize import dumps, supervisor_to_dict
out = []
for path in sys.argv[1:]:
    sup = compile_spec(load_spec(path))
    out.append([dumps(supervisor_to_dict(sup)), supervisor_dot(sup)])
print(json.dumps(out))
"""


def _first_difference(a: str, b: str) -> str:
    i = next((k for k, (x, y) in enumerate(zip(a, b, strict=False)) if x != y),
             min(len(a), len(b)))
    return f"at offset {i}: {a[max(0, i - 80):i + 80]!r} vs {b[max(0, i - 80):i + 80]!r}"


@settings(max_examples=1, phases=[Phase.generate])  # subprocesses: no shrinking
@given(st.lists(small_specs, min_size=4, max_size=4))
def test_p6_deterministic_across_processes(drawn: list[Spec]) -> None:
    """Fresh interpreters with different hash seeds produce the same JSON and DOT bytes
    as this process."""
    with tempfile.TemporaryDirectory() as tmp:
        paths = []
        for k, spec in enumerate(drawn):
            p = Path(tmp) / f"s{k}.toml"
            p.write_text(dump_spec(spec), encoding="utf-8")
            paths.append(str(p))
        outputs = []
        for seed in ("0", "12345"):
            env = {**os.environ, "PYTHONHASHSEED": seed, "PYTHONPATH": str(ROOT)}
            run = subprocess.run([sys.executable, "-c", _HASHER, *paths], env=env,
                                 capture_output=True, text=True, check=False, timeout=300)
            assert run.returncode == 0, run.stderr[-3000:]
            outputs.append(json.loads(run.stdout))
        here = []
        for path in paths:
            sup = compile_spec(load_spec(path))
            here.append([dumps(supervisor_to_dict(sup)), supervisor_dot(sup)])
    for k, (a, b, c) in enumerate(zip(outputs[0], outputs[1], here, strict=True)):
        for what, x, y, z in (("JSON", a[0], b[0], c[0]), ("DOT", a[1], b[1], c[1])):
            assert x == y, f"spec {k} {what}, seed 0 vs 12345: {_first_difference(x, y)}"
            assert x == z, f"spec {k} {what}, subprocess vs here: {_first_difference(x, z)}"


# == 7. DOT parsed back =====================================================================
def dot_unquote(text: str) -> str:
    """The string value of a DOT ID as :func:`supervisor.export.dot.quote` wrote it."""
    if not (len(text) >= 2 and text[0] == text[-1] == '"'):
        return text
    body, out, i = text[1:-1], [], 0
    while i < len(body):
        c = body[i]
        if c == "\\" and i + 1 < len(body):
            nxt = body[i + 1]
            out.append({"n": "\n", "\\": "\\", '"': '"'}.get(nxt, c + nxt))
            i += 2
            continue
        out.append(c)
        i += 1
    return "".join(out)


def _plain(text: str) -> bool:
    """No control characters, non-characters or surrogates (``dot.visible_text`` shows them
    as ``\\xNN`` text, which a name could also contain literally), no newline (a merged
    label lists one name per line)."""
    return all(ord(c) >= 32 and ord(c) != 0x7F and c not in "\ufffe\uffff"
               and not 0xD800 <= ord(c) <= 0xDFFF for c in text)


def _plain_spec(spec: Spec) -> bool:
    return _plain(spec.name) and all(_plain(a.name) for a in spec.actions)


@given(specs(max_predicates=4, max_actions=4, marked=None).filter(_plain_spec))
def test_p7_dot_parses_back_to_the_same_graph(spec: Spec) -> None:
    """pydot reads back exactly the supervisor's states (labelled by true predicates),
    initial markers, and one edge per (state, successor) listing every action.
    (Names that DOT cannot show verbatim are left out: see :func:`_plain`.)"""
    sup = compile_spec(spec)
    text = supervisor_dot(sup, max_listed=1000)
    graphs = pydot.graph_from_dot_data(text)
    assert graphs is not None and len(graphs) == 1
    g = graphs[0]
    nodes = {n.get_name(): n for n in g.get_nodes()
             if n.get_name() not in ("graph", "node", "edge")}
    states = {k: v for k, v in nodes.items() if k.startswith("s") and k[1:].isdigit()}
    assert set(states) == {f"s{s}" for s in sup.states}
    for s in sup.states:
        label = dot_unquote(states[f"s{s}"].get_attributes()["label"])
        assert label == "{" + ", ".join(spec.true_in(s)) + "}"
        assert (states[f"s{s}"].get_attributes().get("peripheries") == "2") == (
            s in sup.initial)
    edges: dict[tuple[str, str], list[str]] = {}
    entry: set[str] = set()
    for e in g.get_edges():
        src, dst = str(e.get_source()), str(e.get_destination())
        if src.startswith("init"):
            entry.add(dst)
            continue
        assert (src, dst) not in edges, "parallel edges must be merged"
        edges[src, dst] = dot_unquote(e.get_attributes()["label"]).split("\n")
    assert entry == {f"s{s}" for s in sup.initial}
    expected: dict[tuple[str, str], list[str]] = {}
    for s, a, t in sup.transitions():
        expected.setdefault((f"s{s}", f"s{t}"), []).append(visible_text(spec.actions[a].name))
    assert {k: sorted(v) for k, v in edges.items()} == {
        k: sorted(v) for k, v in expected.items()}


def parse_dot(text: str) -> tuple[dict[str, dict[str, str]], dict[tuple[str, str], list[str]],
                                  set[str]]:
    """(state nodes with attributes, merged edges with their action lists, entry targets)."""
    graphs = pydot.graph_from_dot_data(text)
    assert graphs is not None and len(graphs) == 1
    g = graphs[0]
    nodes = {n.get_name(): {k: str(v) for k, v in n.get_attributes().items()}
             for n in g.get_nodes() if n.get_name().startswith("s")
             and n.get_name()[1:].isdigit()}
    edges: dict[tuple[str, str], list[str]] = {}
    entry: set[str] = set()
    for e in g.get_edges():
        src, dst = str(e.get_source()), str(e.get_destination())
        if src.startswith("init"):
            entry.add(dst)
            continue
        assert (src, dst) not in edges, "parallel edges must be merged"
        edges[src, dst] = sorted(dot_unquote(e.get_attributes()["label"]).split("\n"))
    return nodes, edges, entry


@given(st.data())
def test_p7_projected_dot_is_the_quotient(data: st.DataObject) -> None:
    """``project=`` draws the quotient by the kept predicates: nodes, edges and actions."""
    spec = data.draw(specs(max_predicates=4, max_actions=4, marked=None, docs=False).filter(
        _plain_spec))
    keep = data.draw(st.lists(st.sampled_from(spec.predicate_names), min_size=1,
                              unique=True), label="project")
    sup = compile_spec(spec)
    nodes, edges, entry = parse_dot(supervisor_dot(sup, project=keep, max_listed=1000))
    mask = sum(1 << spec.predicate_names.index(p) for p in keep)
    assert set(nodes) == {f"s{s & mask}" for s in sup.states}
    assert entry == {f"s{s & mask}" for s in sup.initial}
    expected: dict[tuple[str, str], set[str]] = {}
    for s, a, t in sup.transitions():
        key = (f"s{s & mask}", f"s{t & mask}")
        expected.setdefault(key, set()).add(visible_text(spec.actions[a].name))
    assert edges == {k: sorted(v) for k, v in expected.items()}


def _graphviz_json(text: str) -> dict[str, Any]:
    run = subprocess.run(["dot", "-Tjson"], input=text, capture_output=True, text=True,
                         timeout=60, check=False)
    assert run.returncode == 0, run.stderr
    out: dict[str, Any] = json.loads(run.stdout, strict=False)  # raw control characters
    return out


@requires_dot
@settings(max_examples=10)
@given(specs(max_predicates=3, max_actions=3, marked=None).filter(_plain_spec))
@example(Spec("]", (Predicate("p1"),), (Action("a"),)))  # Graphviz 2.43: "]" after a tag
@example(Spec("[]", (Predicate("p1"),), (Action("]"),)))
def test_p7_graphviz_reads_the_same_graph(spec: Spec) -> None:
    """Graphviz's own parser (``dot -Tjson``) sees the same nodes and edges."""
    sup = compile_spec(spec)
    doc = _graphviz_json(supervisor_dot(sup, max_listed=1000))
    objects = doc.get("objects", [])
    names = [o["name"] for o in objects]
    states = {n for n in names if n.startswith("s") and n[1:].isdigit()}
    assert states == {f"s{s}" for s in sup.states}
    got = {(names[e["tail"]], names[e["head"]]) for e in doc.get("edges", [])
           if not names[e["tail"]].startswith("init")}
    assert got == {(f"s{s}", f"s{t}") for s, _, t in sup.transitions()}


@requires_dot
def test_p7_graphviz_accepts_nul_in_names() -> None:
    spec = Spec("a\x00b", (Predicate("p1"),), (Action("a"),))
    _graphviz_json(supervisor_dot(compile_spec(spec)))
    with pytest.raises(SpecError, match="control character U\\+0000"):  # actions: rejected
        Action("a\x00b")


@requires_dot
def test_p7_graphviz_accepts_control_characters_in_spec_name() -> None:
    spec = Spec("a\x01b", (Predicate("p1"),), (Action("a"),))
    _graphviz_json(supervisor_dot(compile_spec(spec)))


# == 8. CTL against path enumeration ========================================================
def minterm(names: tuple[str, ...], s: int) -> sympy.Basic:
    return sympy.And(*(sympy.Symbol(p) if s >> i & 1 else sympy.Not(sympy.Symbol(p))
                       for i, p in enumerate(names)))


@st.composite
def kripke(draw: st.DrawFn) -> Supervisor:
    """A small random total transition structure, as a Supervisor: state ``s`` has one or
    two allowed actions whose pre is ``s``'s minterm and whose effect is the disjunction
    of the chosen successors' minterms (every predicate modified, no domain)."""
    names = draw(st.sampled_from([("p", "q"), ("p", "q", "r")]))
    every = list(range(1 << len(names)))
    states = sorted(draw(st.lists(st.sampled_from(every), min_size=1, max_size=6,
                                  unique=True)))
    actions: list[Action] = []
    masks = []
    for s in states:
        succ = draw(st.lists(st.sampled_from(states), min_size=1, max_size=3, unique=True))
        groups: dict[int, list[int]] = {}
        for t in succ:
            groups.setdefault(draw(st.integers(0, 1)), []).append(t)
        mask = 0
        for k, ts in sorted(groups.items()):
            mask |= 1 << len(actions)
            actions.append(Action(f"a{s}_{k}", pre=minterm(names, s),
                                  effect=sympy.Or(*(minterm(names, t) for t in ts)),
                                  modifies=frozenset(names)))
        masks.append(mask)
    initial = sorted(draw(st.lists(st.sampled_from(states), min_size=1, unique=True)))
    spec = Spec("kripke", tuple(Predicate(n) for n in names), tuple(actions))
    return Supervisor(spec, tuple(states), tuple(initial), tuple(masks), (), (),
                      len(states), len(states))


CTL_UNARY = ("EX", "AX", "EF", "AF", "EG", "AG")
#: a CTL formula as a nested tuple: ("atom", name), ("true",), (op, sub[, sub])
Tree = tuple[Any, ...]


def ctl_trees(names: tuple[str, ...]) -> st.SearchStrategy[Tree]:
    leaves = st.one_of(st.sampled_from(names).map(lambda n: ("atom", n)),
                       st.sampled_from(("true", "false")).map(lambda c: (c,)))

    def extend(sub: st.SearchStrategy[Tree]) -> st.SearchStrategy[Tree]:
        return st.one_of(
            st.tuples(st.sampled_from(("~", *CTL_UNARY)), sub),
            st.tuples(st.sampled_from(("&", "|", "^", "->", "<->", "EU", "AU")), sub, sub))

    return st.recursive(leaves, extend, max_leaves=5)


def ctl_text(t: Tree) -> str:
    op = t[0]
    if op == "atom":
        return str(t[1])
    if op in ("true", "false"):
        return str(op)
    if op == "~" or op in CTL_UNARY:
        return f"{op} ({ctl_text(t[1])})"
    if op in ("EU", "AU"):
        return f"{op[0]} [({ctl_text(t[1])}) U ({ctl_text(t[2])})]"
    return f"({ctl_text(t[1])}) {op} ({ctl_text(t[2])})"


class PathOracle:
    """CTL by enumerating finite paths of length |S|+1 (enough: any longer behaviour
    repeats a state, so a path that avoids or keeps a set that long can be pumped)."""

    def __init__(self, sup: Supervisor) -> None:
        self.states = list(sup.states)
        self.bits = {p: 1 << i for i, p in enumerate(sup.spec.predicate_names)}
        self.succ = {s: sorted({t for _, ts in e for t in ts})
                     for s, e in zip(sup.states, sup.edges, strict=True)}
        self.horizon = len(self.states) + 1

    def paths(self, s: int, length: int) -> Iterator[tuple[int, ...]]:
        if length == 1:
            yield (s,)
            return
        for t in self.succ[s]:
            for rest in self.paths(t, length - 1):
                yield (s, *rest)

    def sat(self, t: Tree) -> set[int]:
        return {s for s in self.states if self.holds(t, s)}

    def holds(self, t: Tree, s: int) -> bool:
        op, h = t[0], self.horizon
        if op == "atom":
            return bool(s & self.bits[t[1]])
        if op in ("true", "false"):
            return bool(op == "true")
        if op == "~":
            return not self.holds(t[1], s)
        if op in ("&", "|", "^", "->", "<->"):
            x, y = self.holds(t[1], s), self.holds(t[2], s)
            return {"&": x and y, "|": x or y, "^": x != y, "->": (not x) or y,
                    "<->": x == y}[op]
        f = t[1]
        if op == "EX":
            return any(self.holds(f, u) for u in self.succ[s])
        if op == "AX":
            return all(self.holds(f, u) for u in self.succ[s])
        if op == "EF":
            return any(any(self.holds(f, u) for u in p) for p in self.paths(s, h))
        if op == "AF":
            return all(any(self.holds(f, u) for u in p) for p in self.paths(s, h))
        if op == "EG":
            return any(all(self.holds(f, u) for u in p) for p in self.paths(s, h))
        if op == "AG":
            return all(all(self.holds(f, u) for u in p) for p in self.paths(s, h))
        g = t[2]

        def until(p: tuple[int, ...]) -> bool:
            for u in p:
                if self.holds(g, u):
                    return True
                if not self.holds(f, u):
                    return False
            return False

        if op == "EU":
            return any(until(p) for p in self.paths(s, h))
        if op == "AU":
            return all(until(p) for p in self.paths(s, h))
        raise AssertionError(op)


def check_path(sup: Supervisor, path: tuple[Any, ...], loop: int | None) -> None:
    succ = {s: {t for _, ts in e for t in ts} for s, e in zip(sup.states, sup.edges,
                                                               strict=True)}
    for a, b in itertools.pairwise(path):
        assert b.state in succ[a.state], "path uses a non-existent transition"
    if loop is not None:
        assert path[-1].state == path[loop].state, "lasso does not close"


@given(st.data())
def test_p8_ctl_agrees_with_path_enumeration(data: st.DataObject) -> None:
    sup = data.draw(kripke(), label="structure")
    tree = data.draw(ctl_trees(sup.spec.predicate_names), label="formula")
    text = ctl_text(tree)
    formula = parse_ctl(text, sup.spec.predicate_names)
    oracle = PathOracle(sup)
    mc = ModelChecker(sup)
    expected = oracle.sat(tree)
    assert set(mc.sat(formula)) == expected, text
    result = mc.check(formula)
    assert result.holds == (set(sup.initial) <= expected)
    if result.path:
        check_path(sup, result.path, result.loop_start)
        inner = oracle.sat(tree[1]) if len(tree) > 1 and tree[0] != "atom" else set()
        kind = (tree[0], result.path_kind)
        last = result.path[-1].state
        if kind in (("EF", "witness"),):
            assert last in inner
        if kind == ("AG", "counterexample"):
            assert last not in inner
        if kind in (("EG", "witness"), ("AF", "counterexample")):
            want = inner if tree[0] == "EG" else set(sup.states) - inner
            assert all(step.state in want for step in result.path)


@given(st.data())
def test_p8_ctl_formula_printing_round_trip(data: st.DataObject) -> None:
    names = ("p", "q", "r")
    f = parse_ctl(ctl_text(data.draw(ctl_trees(names))), names)
    assert isinstance(f, Formula)
    assert flat(parse_ctl(str(f), names)) == flat(f)


def flat(f: Formula) -> Tree:
    """A CTL tree with chains of the associative ``& | ^`` flattened (the printer writes
    ``p & (q & r)`` as ``p & q & r``, which parses left-nested: equal up to this)."""
    if f.op in ("&", "|", "^"):
        parts: list[Tree] = []
        for a in f.args:
            fa = flat(a)
            parts.extend(fa[1:] if fa[0] == f.op else [fa])
        return (f.op, *parts)
    return (f.op, *(flat(a) for a in f.args))


# == 9. stateful gated runs ==================================================================
class GatedRun(RuleBasedStateMachine):
    """A controller gated by the supervisor runs on the abstract model; an adversary picks
    every outcome from S(s, a) as *defined* (not from the supervisor's own lists) and every
    transient it passes through. The run must stay legal, supervised and deadlock-free."""

    def __init__(self) -> None:
        super().__init__()
        self.sup: Supervisor | None = None
        self.brute: Brute | None = None
        self.state: int | None = None

    @initialize(spec=specs(max_predicates=4, max_actions=4, marked=None, docs=False))
    def compile(self, spec: Spec) -> None:
        # no assume() on a supervised initial state: about a third of the generated specs
        # have none, and filtering them trips the filter_too_much health check on unlucky
        # seeds; such a run only checks the invariant
        self.sup = compile_spec(spec)
        self.brute = Brute(spec)

    @precondition(lambda self: self.sup is not None and bool(self.sup.initial))
    @rule(data=st.data())
    def start(self, data: st.DataObject) -> None:
        assert self.sup is not None
        self.state = data.draw(st.sampled_from(self.sup.initial), label="initial")

    @precondition(lambda self: self.sup is not None and not self.sup.initial)
    @rule()
    def no_supervised_start(self) -> None:
        """Without a supervised initial state there is no run: then no initial state of
        the spec lies in the greatest valid set, found by exhaustive search."""
        assert self.brute is not None
        assert not self.brute.initial & self.brute.greatest_valid(), "initial state lost"

    @precondition(lambda self: self.state is not None)
    @rule(data=st.data())
    def step(self, data: st.DataObject) -> None:
        """Any allowed action; the environment picks any defined outcome."""
        assert self.sup is not None and self.brute is not None and self.state is not None
        allowed = self.sup.allowed(self.state)
        assert allowed, "deadlock"
        a = data.draw(st.sampled_from(allowed), label="action")
        for t in self.brute.transients(self.state, a):
            assert t in self.brute.safe, f"unsafe transient {t}"
        outcomes = sorted(self.brute.outcomes(self.state, a))
        assert outcomes, "allowed action without outcome"
        self.state = data.draw(st.sampled_from(outcomes), label="outcome")

    @precondition(lambda self: self.state is not None)
    @rule(data=st.data())
    def adversarial_step(self, data: st.DataObject) -> None:
        """The environment answers with the outcome that leaves the fewest choices."""
        assert self.sup is not None and self.brute is not None and self.state is not None
        allowed = self.sup.allowed(self.state)
        assert allowed, "deadlock"
        a = data.draw(st.sampled_from(allowed), label="action")
        outcomes = sorted(self.brute.outcomes(self.state, a))
        assert outcomes, "allowed action without outcome"
        sup = self.sup
        self.state = min(outcomes, key=lambda t: (len(sup.allowed(t))
                                                  if sup.is_supervised(t) else -1, t))

    @invariant()
    def inside_the_safe_set(self) -> None:
        if self.state is None or self.sup is None or self.brute is None:
            return
        assert self.state in self.brute.legal, "left the legal states"
        assert self.sup.is_supervised(self.state), "left the supervisor"
        assert self.sup.removal(self.state) is None
        assert self.sup.allowed(self.state), "deadlock"


GatedRun.TestCase.settings = settings(settings.default, stateful_step_count=20)
test_p9_gated_runs_stay_safe = GatedRun.TestCase


# == 10. fuzzing the loader ==================================================================
class Hang(BaseException):
    # a BaseException, so that no `except Exception` in the code under test swallows it
    """Raised by the alarm when one input takes too long."""


@contextlib.contextmanager
def time_limit(seconds: float) -> Iterator[None]:
    def on_alarm(signum: int, frame: object) -> None:
        raise Hang(f"input took more than {seconds} s")

    old = signal.signal(signal.SIGALRM, on_alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def only_deds_errors(text: str) -> None:
    """loads_spec either succeeds or raises a DedsError, within the time limit."""
    with time_limit(10.0), contextlib.suppress(DedsError):
        loads_spec(text)


TOML_BITS = st.sampled_from([
    "[predicates]\n", "[[actions]]\n", 'name = "a"\n', 'p1 = "x"\n', 'pre = "p1 -> ~p1"\n',
    "modifies = [\"p1\"]\n", 'safety = ["p1 | p2"]\n', 'domain = "("\n', "initial = 3\n",
    'effect = "p1 <-> p2 <-> p1"\n', "actions = 1\n", "[predicates.p1]\n", 'doc = """\n',
    "marked = [ ]\n", "=", '"', "'", "\n", "[", "]", "{", "}", ",", "#", "\\u0000",
])


@given(st.one_of(st.text(max_size=300),
                 st.lists(st.one_of(TOML_BITS, st.text(max_size=8)), max_size=40).map(
                     "".join)))
def test_p10_loader_text_raises_only_deds_errors(text: str) -> None:
    only_deds_errors(text)


@given(st.binary(max_size=300))
def test_p10_loader_bytes_file_raises_only_deds_errors(data: bytes) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        p = Path(tmp) / "spec.toml"
        p.write_bytes(data)
        with time_limit(10.0), contextlib.suppress(DedsError):
            load_spec(p)


@given(st.one_of(small_specs.map(dump_spec), st.just(EXAMPLE.read_text(encoding="utf-8"))),
       st.integers(0, 2**32 - 1), st.integers(1, 6))
def test_p10_mutated_valid_specs_raise_only_deds_errors(text: str, seed: int,
                                                        rounds: int) -> None:
    """Grammar-aware fuzzing: valid specs with tokens, keys, values and expressions
    mutated (see tests/fuzz/mutators.py)."""
    mutated = mutate(text, seed, rounds)
    note(repr(mutated))
    only_deds_errors(mutated)


@settings(max_examples=8)
@given(st.one_of(small_specs.map(dump_spec), st.just(EXAMPLE.read_text(encoding="utf-8"))),
       st.integers(0, 2**32 - 1))
def test_p10_cli_check_exits_0_or_2(text: str, seed: int) -> None:
    """``deds check`` on a mutated spec file: exit 0 or 2, never a traceback."""
    from supervisor.cli import main

    mutated = mutate(text, seed, 3)
    with tempfile.TemporaryDirectory() as tmp:
        p = Path(tmp) / "spec.toml"
        p.write_text(mutated, encoding="utf-8", errors="surrogatepass")
        with time_limit(10.0):
            code = main(["check", str(p)])
    assert code in (0, 2)


def test_p10_cli_check_subprocess_no_traceback() -> None:
    """Through a real process: bad inputs give exit 2 and one message, no traceback."""
    cases = ["", "\x00\xff", "[predicates]\np1 = 1\n", 'initial = "(((p1"\n[predicates]\np1=""\n',
             EXAMPLE.read_text(encoding="utf-8").replace('pre = "p5"', 'pre = "p5 &"', 1)]
    with tempfile.TemporaryDirectory() as tmp:
        for k, text in enumerate(cases):
            p = Path(tmp) / f"c{k}.toml"
            p.write_text(text, encoding="utf-8")
            run = subprocess.run([sys.executable, "-m", "supervisor", "check", str(p)],
                                 check=False, capture_output=True, text=True, timeout=60,
                                 env={**os.environ, "PYTHONPATH": str(ROOT)})
            assert run.returncode == 2, (text, run.stdout, run.stderr)
            assert "Traceback" not in run.stderr
            assert run.stderr.startswith("deds: error:")


def test_p10_deeply_nested_expression_is_a_spec_error() -> None:
    """Regression (found by the fuzzer): deep nesting used to escape as RecursionError."""
    for text in ("(" * 400 + "p1" + ")" * 400, "~" * 3000 + "p1"):
        with pytest.raises(DedsError):
            loads_spec(f'initial = "{text}"\n[predicates]\np1 = ""\n[[actions]]\nname = "a"\n')


def test_predicate_named_true_is_rejected() -> None:
    with pytest.raises(DedsError):
        loads_spec('[predicates]\ntrue = ""\n[[actions]]\nname = "a"\n')
