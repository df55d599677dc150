"""The library's front door: the README's three lines, and a spec built in Python checked."""

from __future__ import annotations

import pytest
import sympy

from supervisor import Action, Constraint, Predicate, Spec, compile_spec, load_spec, verify
from supervisor.errors import SpecError
from tests.paths import SPECS


def test_the_readme_lines() -> None:
    sup = compile_spec(load_spec(SPECS / "quadruped_small.toml"))
    assert verify(sup).ok


def test_compile_spec_validates_a_spec_built_in_python() -> None:
    x = sympy.Symbol("x")
    bad = Spec("bad", (Predicate("x"),), (Action("a"),),
               domain=(Constraint(x, "x"),), safety=(Constraint(~x, "not x"),))
    with pytest.raises(SpecError, match="no legal state"):
        compile_spec(bad)
    empty = compile_spec(bad, validate=False)  # the documented switch: compiled as it is
    assert empty.states == () and not empty.realizable
