"""supervisor.logic.sat against sympy's own SAT solver and against brute-force evaluation."""

from __future__ import annotations

import itertools

import sympy
from hypothesis import given
from hypothesis import strategies as st
from sympy.logic.inference import satisfiable

from supervisor.logic.sat import Clauses

NAMES = tuple(f"v{i}" for i in range(5))
SYMS = [sympy.Symbol(n) for n in NAMES]
OPS = (sympy.And, sympy.Or, sympy.Implies, sympy.Xor, sympy.Equivalent)

formulas = st.recursive(
    st.sampled_from(SYMS).flatmap(lambda s: st.sampled_from([s, sympy.Not(s)])),
    lambda kids: st.tuples(st.sampled_from(OPS), kids, kids).map(lambda t: t[0](t[1], t[2])),
    max_leaves=8,
)


def brute_force(exprs: list[sympy.Basic]) -> bool:
    for bits in itertools.product((False, True), repeat=len(NAMES)):
        env = dict(zip(SYMS, bits, strict=True))
        if all(bool(e.subs(env)) for e in exprs):
            return True
    return False


@given(st.lists(formulas, min_size=1, max_size=3))
def test_sat_is_satisfiability(exprs: list[sympy.Basic]) -> None:
    want = brute_force(exprs)
    assert Clauses(NAMES).sat(exprs) == want
    assert (satisfiable(sympy.And(*exprs)) is not False) == want


def test_constants_and_cached_clauses() -> None:
    c = Clauses(NAMES)
    assert c.sat([sympy.true]) and not c.sat([sympy.false])
    e = sympy.And(SYMS[0], sympy.Not(SYMS[1]))
    assert c.of(e) is c.of(e)  # converted once
    assert not c.sat([e, SYMS[1]]) and c.sat([e, SYMS[2]])
