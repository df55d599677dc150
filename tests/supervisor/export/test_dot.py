"""DOT output parsed back with pydot (an independent parser), and rendering with `dot`."""

from __future__ import annotations

from collections import Counter

import pydot
import pytest

from supervisor import compile_spec, load_spec, loads_spec
from supervisor.errors import DotSizeError
from supervisor.export.dot import supervisor_dot
from supervisor.export.render import render_bytes
from tests.conftest import requires_dot
from tests.paths import SPECS

SPEC = SPECS / "quadruped_small.toml"

SMALL = """
initial = "~a & ~b"
[predicates]
a = "a"
b = "b \\"quoted\\""
[[actions]]
name = "set_a"
effect = "a"
[[actions]]
name = "set_a_too"
effect = "a"
[[actions]]
name = "flip_b"
effect = "b"
modifies = ["b"]
"""


def _parsed(text: str) -> pydot.Dot:
    graphs = pydot.graph_from_dot_data(text)
    assert graphs is not None, "pydot could not parse the DOT text"
    (graph,) = graphs
    return graph


def _src(e: pydot.Edge) -> str:
    return str(e.get_source())


def _dst(e: pydot.Edge) -> str:
    return str(e.get_destination())


MEDIUM = SPEC.read_text()


@pytest.mark.parametrize("text", [SMALL, MEDIUM.replace('modifies = ["p10"]', 'modifies = []')
                                  .replace('modifies = ["p6", "p7", "p8", "p9"]', "")],
                         ids=["small", "stances"])
def test_dot_nodes_and_edges_match_the_automaton(text: str) -> None:
    sup = compile_spec(loads_spec(text))
    g = _parsed(supervisor_dot(sup, max_edges=100_000))
    nodes = {n.get_name() for n in g.get_nodes()} - {"node", "edge", "graph"}
    state_nodes = {n for n in nodes if n.startswith("s")}
    assert state_nodes == {f"s{s}" for s in sup.states}
    edges = Counter((_src(e), _dst(e)) for e in g.get_edges() if _src(e).startswith("s"))
    expected = {(f"s{s}", f"s{t}") for s, _, t in sup.transitions()}
    assert set(edges) == expected and all(c == 1 for c in edges.values())


def test_parallel_actions_are_merged_and_labels_escaped() -> None:
    sup = compile_spec(loads_spec(SMALL))
    text = supervisor_dot(sup, max_listed=1)
    g = _parsed(text)
    labels = [e.get("label") for e in g.get_edges() if _src(e) == "s0"]
    assert '"2 actions"' in labels  # set_a and set_a_too both lead {} -> {a}
    init_nodes = [n for n in g.get_nodes() if n.get_name() == "s0"]
    assert init_nodes and init_nodes[0].get("peripheries") == "2"


def test_projection_is_the_quotient_automaton() -> None:
    sup = compile_spec(load_spec(SPEC))
    keep = ("p1", "p2", "p3", "p4", "p5")
    mask = sup.spec.mask(keep)
    g = _parsed(supervisor_dot(sup, project=keep))
    got = {(_src(e), _dst(e)) for e in g.get_edges() if _src(e).startswith("s")}
    assert got == {(f"s{s & mask}", f"s{t & mask}") for s, _, t in sup.transitions()}
    nodes = {n.get_name() for n in g.get_nodes() if n.get_name().startswith("s")}
    assert nodes == {f"s{s & mask}" for s in sup.states}


def test_size_guard() -> None:
    sup = compile_spec(load_spec(SPEC))
    with pytest.raises(DotSizeError, match="--max-states"):
        supervisor_dot(sup, max_states=10)
    with pytest.raises(DotSizeError, match="--project"):
        supervisor_dot(sup)  # 249 nodes fit, but several thousand edges do not


def test_dot_is_deterministic() -> None:
    spec = load_spec(SPEC)
    assert supervisor_dot(compile_spec(spec), max_edges=100_000) == supervisor_dot(
        compile_spec(spec), max_edges=100_000)


@requires_dot
def test_render_svg_with_graphviz() -> None:
    sup = compile_spec(loads_spec(SMALL))
    svg = render_bytes(supervisor_dot(sup), "svg").decode()
    assert svg.lstrip().startswith("<?xml") and "<svg" in svg
    assert "set_a" in svg  # an edge label made it into the picture
