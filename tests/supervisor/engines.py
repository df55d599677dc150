"""Both synthesis engines for the test suites: parametrisation, and exact comparison.

``ENGINES`` parametrises a test over ``explicit`` and ``symbolic`` (skipped with a reason
when ``dd`` is absent). :func:`compile_checked` is the property suite's compiler: it
compiles with every engine named by ``DEDS_TEST_ENGINE`` (default: both), asserts that
they agree exactly (:func:`assert_same`: every field but the engine's name) and returns
the first, so every property holds of both engines' output and the engines are checked
against each other on every spec the property suite draws. (``DEDS_TEST_ENGINE=symbolic``
alone makes P6's cross-process test fail on the recorded engine name: its subprocesses
compile explicitly.)
"""

from __future__ import annotations

import importlib.util
import os
from typing import Any

import pytest

from supervisor import compile_spec
from supervisor.automaton import Supervisor
from supervisor.ir import Spec

HAVE_DD = importlib.util.find_spec("dd") is not None
requires_dd = pytest.mark.skipif(
    not HAVE_DD, reason="the symbolic engine needs 'dd' (pip install 'deds-supervisor[symbolic]')")
ENGINES = ["explicit", pytest.param("symbolic", marks=requires_dd)]


def compile_with(spec: Spec, engine: str, validate: bool = True) -> Supervisor:
    """The supervisor of ``spec`` from ``engine``, as an explicit value."""
    from supervisor.engine.symbolic_supervisor import as_explicit

    return as_explicit(compile_spec(spec, engine, validate=validate))


def assert_same(a: Supervisor, b: Supervisor) -> None:
    """Exact agreement: states, initial, control patterns, successors, removals, counts."""
    assert a.states == b.states
    assert a.initial == b.initial
    assert a.unrealizable == b.unrealizable
    assert a.allowed_masks == b.allowed_masks
    assert a.removed == b.removed  # state, round and kind
    assert (a.legal_count, a.safe_count) == (b.legal_count, b.safe_count)
    for s in a.states:
        for act in a.allowed(s):
            assert a.successors(s, act) == b.successors(s, act)


def chosen_engines() -> tuple[str, ...]:
    """The engines ``DEDS_TEST_ENGINE`` names (``both`` by default; ``dd`` permitting)."""
    chosen = os.environ.get("DEDS_TEST_ENGINE", "both")
    names = ("explicit", "symbolic") if chosen == "both" else (chosen,)
    return tuple(n for n in names if n != "symbolic" or HAVE_DD) or ("explicit",)


def compile_checked(spec: Spec, engine: Any = None, *, validate: bool = True) -> Supervisor:
    """Compile with each test engine, check they agree exactly, return the first result."""
    if engine is not None:
        return compile_with(spec, engine, validate)
    results = [compile_with(spec, e, validate) for e in chosen_engines()]
    for other in results[1:]:
        assert_same(results[0], other)
    return results[0]
