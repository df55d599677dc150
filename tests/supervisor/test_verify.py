"""The independent verifier accepts engine output and catches every kind of tampering."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from supervisor import compile_spec, load_spec, loads_spec
from supervisor.automaton import Removal, Supervisor
from supervisor.verify import verify

SPECS = Path(__file__).resolve().parents[2] / "specs"


@pytest.fixture(scope="module")
def sup() -> Supervisor:
    return compile_spec(load_spec(SPECS / "quadruped_small.toml"))


def test_engine_output_verifies(sup: Supervisor) -> None:
    report = verify(sup)
    assert report.ok, report.text()
    assert dict(report.checks)["closure"] == sup.n_allowed


def _replace_edges(sup: Supervisor, i: int, edges: tuple) -> Supervisor:  # type: ignore[type-arg]
    new = list(sup.edges)
    new[i] = edges
    return dataclasses.replace(sup, edges=tuple(new))


def _checks_failed(sup: Supervisor) -> set[str]:
    return {f.check for f in verify(sup).findings}


def test_dropping_an_allowed_action_breaks_maximality(sup: Supervisor) -> None:
    i = next(i for i, e in enumerate(sup.edges) if len(e) > 1)
    assert "maximality" in _checks_failed(_replace_edges(sup, i, sup.edges[i][1:]))


def test_an_unsafe_action_is_caught(sup: Supervisor) -> None:
    spec = sup.spec
    hop = spec.action_index("hop01")
    s = sup.states[0]
    succ = sup.successors(s, sup.allowed(s)[0])
    tampered = _replace_edges(sup, 0, (*sup.edges[0], (hop, succ)))
    failed = _checks_failed(tampered)
    assert "transients" in failed  # lifting two legs passes through an unsafe state
    assert "closure" in failed  # and the listed successors are not S(s, hop01)


def test_a_missing_successor_is_caught(sup: Supervisor) -> None:
    i = next(i for i, e in enumerate(sup.edges) if any(len(ts) > 1 for _, ts in e))
    edges = tuple((a, ts[1:]) if len(ts) > 1 else (a, ts) for a, ts in sup.edges[i])
    assert "closure" in _checks_failed(_replace_edges(sup, i, edges))


def test_a_deadlock_is_caught(sup: Supervisor) -> None:
    assert "deadlock" in _checks_failed(_replace_edges(sup, 3, ()))


def test_an_unjustified_removal_is_caught() -> None:
    spec = loads_spec("""
[predicates]
a = "a"
[[actions]]
name = "flip"
effect = "a"
modifies = ["a"]
""")
    sup = compile_spec(spec)
    assert not sup.removed
    fake = dataclasses.replace(sup, removed=(Removal(1, 1, "deadlock"),))
    assert "maximality" in _checks_failed(fake)


def test_an_illegal_state_is_caught(sup: Supervisor) -> None:
    spec = sup.spec
    bad = spec.parse_state("p1 p3 p5")  # opposing triangles: violates the domain
    tampered = dataclasses.replace(sup, states=(*sup.states[:-1], bad))
    assert "soundness" in _checks_failed(tampered)
