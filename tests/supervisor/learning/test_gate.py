"""The fast gate agrees with the compiled supervisor and answers in well under a microsecond."""

from __future__ import annotations

import timeit

import numpy as np
import pytest

from supervisor import compile_spec, load_spec
from supervisor.automaton import Supervisor
from supervisor.learning.gate import Gate
from tests.paths import SPECS

SPEC = SPECS / "quadruped_small.toml"


@pytest.fixture(scope="module")
def sup() -> Supervisor:
    return compile_spec(load_spec(SPEC))


def test_gate_matches_supervisor(sup: Supervisor) -> None:
    n = len(sup.spec.actions)
    g = Gate(sup, n)
    assert len(g) == len(sup.states)
    for s in sup.states:
        assert g.allowed(s) == sup.allowed(s)
        assert list(g.allowed_array(s)) == list(sup.allowed(s))
        mask = g.mask_of(s)
        assert mask.dtype == np.bool_ and mask.shape == (n,)
        assert set(np.flatnonzero(mask)) == set(sup.allowed(s))
        assert g.is_supervised(s)
        for a in sup.allowed(s):
            assert g.is_allowed(s, a)
            assert g.predicted(s, a) == frozenset(sup.successors(s, a))


def test_outside_the_supervisor_nothing_is_allowed(sup: Supervisor) -> None:
    g = Gate(sup, len(sup.spec.actions))
    outside = next(s for s in range(1 << sup.spec.n) if s not in set(sup.states))
    assert g.allowed(outside) == ()
    assert g.allowed_array(outside).size == 0
    assert not g.mask_of(outside).any()
    assert not g.is_supervised(outside)
    assert g.row(outside) == -1
    s = sup.states[0]
    disallowed = next(a for a in range(len(sup.spec.actions)) if a not in sup.allowed(s))
    assert g.predicted(s, disallowed) is None


def test_arrays_are_read_only(sup: Supervisor) -> None:
    g = Gate(sup, len(sup.spec.actions))
    arr = g.allowed_array(sup.states[0])
    with pytest.raises(ValueError):
        arr[0] = 99
    with pytest.raises(ValueError):
        g.mask[0, 0] = True


def test_ungated_allows_everything() -> None:
    g = Gate.ungated(7)
    assert g.allowed(12345) == tuple(range(7))
    assert g.mask_of(3).all()
    assert g.is_supervised(99)
    assert g.predicted(0, 0) is None
    assert "ungated" in repr(g)


def test_lookup_is_fast(sup: Supervisor) -> None:
    g = Gate(sup, len(sup.spec.actions))
    s = sup.states[len(sup.states) // 2]
    n = 200_000
    per = min(timeit.repeat("g.allowed(s)", globals={"g": g, "s": s}, number=n, repeat=3)) / n
    # goal: < 1 µs; the bound leaves room for a loaded CI machine
    assert per < 3e-6, f"{per * 1e6:.2f} µs per lookup"
