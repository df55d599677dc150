"""CTL: parsing, semantics on a hand-built automaton, witnesses and counterexamples."""

from __future__ import annotations

import pytest

from supervisor import compile_spec, loads_spec
from supervisor.analysis.ctl import check
from supervisor.analysis.ctl_syntax import parse_ctl
from supervisor.automaton import Supervisor
from supervisor.errors import CTLSyntaxError

# A ring a -> b -> c -> a driven by one action each, plus a branch from a into a sink d
# that loops on itself. States: {a}, {b}, {c}, {d} (exactly one is true).
RING = """
domain = ["(a & ~b & ~c & ~d) | (~a & b & ~c & ~d) | (~a & ~b & c & ~d) | (~a & ~b & ~c & d)"]
initial = "a"
[predicates]
a = "at a"
b = "at b"
c = "at c"
d = "at d"
[[actions]]
name = "ab"
pre = "a"
effect = "b"
modifies = ["a", "c", "d"]
[[actions]]
name = "bc"
pre = "b"
effect = "c"
modifies = ["a", "b", "d"]
[[actions]]
name = "ca"
pre = "c"
effect = "a"
modifies = ["b", "c", "d"]
[[actions]]
name = "ad"
pre = "a"
effect = "d"
modifies = ["b", "c", "a"]
[[actions]]
name = "dd"
pre = "d"
effect = "d"
"""


@pytest.fixture(scope="module")
def ring() -> Supervisor:
    sup = compile_spec(loads_spec(RING))
    assert sup.n_states == 4
    return sup


@pytest.mark.parametrize(
    ("formula", "holds"),
    [
        ("a", True),
        ("EX b", True),
        ("AX b", False),  # ad leads to d
        ("EF d", True),
        ("AF d", False),  # the ring can loop forever
        ("EG ~d", True),
        ("AG ~d", False),
        ("AG (a | b | c | d)", True),
        ("E [~d U c]", True),
        ("A [~d U c]", False),
        ("AG (d -> AG d)", True),
        ("AG (b -> AX c)", True),
        ("AG EF d", True),  # every ring state can go back to a and branch to d
        ("EF (b & EX c)", True),
        ("A [a U (b | d)]", True),
        ("AG (c -> EX a)", True),
    ],
)
def test_semantics_on_ring(ring: Supervisor, formula: str, holds: bool) -> None:
    assert check(ring, formula).holds is holds


def test_witness_and_counterexample_paths_are_real_paths(ring: Supervisor) -> None:
    spec = ring.spec
    r = check(ring, "EF c")
    names = [spec.format_state(st.state) for st in r.path]
    assert names == ["{a}", "{b}", "{c}"] and r.path_kind == "witness"
    r = check(ring, "AF d")
    assert not r.holds and r.path_kind == "counterexample" and r.loop_start is not None
    for st, nxt in zip(r.path, r.path[1:], strict=False):
        assert st.action is not None
        a = spec.action_index(st.action)
        assert nxt.state in ring.successors(st.state, a)
    assert all(spec.true_in(st.state) != ("d",) for st in r.path)


def test_ctl_parse_errors() -> None:
    names = ("p1", "p2")
    with pytest.raises(CTLSyntaxError, match="unknown predicate 'p3'"):
        parse_ctl("AG p3", names)
    with pytest.raises(CTLSyntaxError, match="expected 'U'"):
        parse_ctl("E [p1 p2]", names)
    with pytest.raises(CTLSyntaxError, match="column 5"):
        parse_ctl("p1 &", names)
