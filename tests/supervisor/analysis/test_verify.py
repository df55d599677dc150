"""The independent verifier accepts engine output and catches every kind of tampering."""

from __future__ import annotations

import dataclasses

import pytest

from supervisor import compile_spec, load_spec, loads_spec
from supervisor.analysis.verify import verify
from supervisor.automaton import Removal, Supervisor
from tests.paths import SPECS


@pytest.fixture(scope="module")
def sup() -> Supervisor:
    return compile_spec(load_spec(SPECS / "quadruped_small.toml"))


def test_engine_output_verifies(sup: Supervisor) -> None:
    report = verify(sup)
    assert report.ok, report.text()
    assert dict(report.checks)["closure"] == sup.n_allowed


def _replace_mask(sup: Supervisor, i: int, mask: int) -> Supervisor:
    new = list(sup.allowed_masks)
    new[i] = mask
    return dataclasses.replace(sup, allowed_masks=tuple(new))


def _checks_failed(sup: Supervisor) -> set[str]:
    return {f.check for f in verify(sup).findings}


def test_dropping_an_allowed_action_breaks_maximality(sup: Supervisor) -> None:
    i = next(i for i, m in enumerate(sup.allowed_masks) if m.bit_count() > 1)
    m = sup.allowed_masks[i]
    assert "maximality" in _checks_failed(_replace_mask(sup, i, m & (m - 1)))


def test_an_unsafe_action_is_caught(sup: Supervisor) -> None:
    spec = sup.spec
    hop = spec.action_index("hop01")
    tampered = _replace_mask(sup, 0, sup.allowed_masks[0] | 1 << hop)
    assert "transients" in _checks_failed(tampered)  # lifting two legs is never safe


def test_an_outcome_outside_the_states_is_caught(sup: Supervisor) -> None:
    i = sup.states.index(sup.initial[0])
    s = sup.states[i]
    t = next(t for t in sup.successors(s, sup.allowed(s)[0]) if t != s)
    j = sup.states.index(t)
    tampered = dataclasses.replace(
        sup, states=sup.states[:j] + sup.states[j + 1:],
        allowed_masks=sup.allowed_masks[:j] + sup.allowed_masks[j + 1:])
    assert "closure" in _checks_failed(tampered)


def test_a_deadlock_is_caught(sup: Supervisor) -> None:
    assert "deadlock" in _checks_failed(_replace_mask(sup, 3, 0))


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


def test_wrong_successor_sets_are_caught(sup: Supervisor) -> None:
    # an automaton whose outcome function drops one outcome of every multi-outcome action
    tampered = dataclasses.replace(sup)
    real = tampered._outcomes

    class Dropping:
        def __call__(self, state: int, action: int) -> tuple[int, ...]:
            out = real(state, action)
            return out[1:] if len(out) > 1 else out

    tampered.__dict__["_outcomes"] = Dropping()
    report = verify(tampered)
    assert any(f.check == "closure" and "differ from S(s,a)" in f.message
               for f in report.findings), report.text()


def test_unreachable_states_are_found_as_networkx_finds_them(sup: Supervisor) -> None:
    import networkx as nx

    g = sup.to_networkx()
    for t in sup.states:
        expected = set(sup.states) - nx.descendants(g, t) - {t}
        if expected:
            break
    else:
        pytest.skip("every state reaches every other one")
    report = verify(dataclasses.replace(sup, initial=(t,)))
    found = {f.state for f in report.findings if f.check == "reachability"}
    assert found == expected


def test_blocking_states_are_found_as_networkx_finds_them() -> None:
    import networkx as nx

    spec = loads_spec("""
marked = "a & b"
[predicates]
a = "a"
b = "b"
[[actions]]
name = "seta"
effect = "a"
modifies = ["a"]
[[actions]]
name = "setb"
effect = "b"
modifies = ["b"]
""")
    sup = compile_spec(spec)
    assert verify(sup).ok
    seta = spec.action_index("seta")
    # forbid "seta" everywhere: the states with a = 0 can no longer reach a & b
    tampered = dataclasses.replace(
        sup, allowed_masks=tuple(m & ~(1 << seta) if m & ~(1 << seta) else m
                                 for m in sup.allowed_masks))
    g = tampered.to_networkx()
    marked = {s for s in tampered.states if s == 0b11}
    can = set(marked).union(*(nx.ancestors(g, m) for m in marked))
    expected = set(tampered.states) - can
    assert expected
    found = {f.state for f in verify(tampered).findings if f.check == "nonblocking"}
    assert found == expected
