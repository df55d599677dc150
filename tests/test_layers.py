"""The packages' import structure: layers that point one way and no import cycles.

The graph is grimp's (import-linter's engine), which sees every import statement, those
inside functions included; the layer contracts themselves are in pyproject.toml
(``[tool.importlinter]``, run by ``lint-imports`` in CI).
"""

from __future__ import annotations

import grimp
import networkx as nx
import pytest


@pytest.fixture(scope="module")
def graph() -> nx.DiGraph:
    g = grimp.build_graph("supervisor", "sim")
    out = nx.DiGraph()
    for m in g.modules:
        out.add_node(m)
        for dep in g.find_modules_directly_imported_by(m):
            out.add_edge(m, dep)
    return out


def _package_free(g: nx.DiGraph) -> nx.DiGraph:
    """The graph without edges into package ``__init__`` modules that only re-export
    (``supervisor``, ``sim``, ``supervisor.learning``...): importing ``a.b`` runs ``a``."""
    packages = {m for m in g if any(o.startswith(m + ".") for o in g)}
    return g.subgraph(m for m in g if m not in packages).copy()


def test_supervisor_never_imports_sim(graph: nx.DiGraph) -> None:
    bad = [(a, b) for a, b in graph.edges if a.startswith("supervisor") and
           (b == "sim" or b.startswith("sim."))]
    assert not bad


def test_no_import_cycles_between_modules(graph: nx.DiGraph) -> None:
    cycles = list(nx.simple_cycles(_package_free(graph)))
    assert not cycles, cycles[:5]


def test_the_learning_layer_imports_no_robot_and_no_cli(graph: nx.DiGraph) -> None:
    for a, b in graph.edges:
        if a.startswith("supervisor.learning"):
            assert not b.startswith(("sim", "supervisor.cli")), (a, b)
