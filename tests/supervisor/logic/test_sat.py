"""supervisor.logic.sat against sympy's own SAT solver and against brute-force evaluation."""

from __future__ import annotations

import itertools
from typing import Any

import sympy
from hypothesis import given
from hypothesis import strategies as st
from sympy.logic.boolalg import Nand, Nor, Xnor
from sympy.logic.inference import satisfiable

from supervisor.logic.sat import Clauses

NAMES = tuple(f"v{i}" for i in range(5))
SYMS = [sympy.Symbol(n) for n in NAMES]
OPS = (sympy.And, sympy.Or, sympy.Implies, sympy.Xor, sympy.Equivalent, Nand, Nor, Xnor)
LEAVES = [*SYMS, *(sympy.Not(s) for s in SYMS), sympy.true, sympy.false]


def _build(t: tuple[Any, ...]) -> sympy.Basic:
    op, a, b, c = t
    if op == "ite":
        return sympy.ITE(a, b, c)
    out: sympy.Basic = (op(a, b, c) if op in (sympy.And, sympy.Or, sympy.Xor, sympy.Equivalent)
                        else op(a, b))
    return out


formulas = st.recursive(
    st.sampled_from(LEAVES),
    lambda kids: st.tuples(st.sampled_from((*OPS, "ite")), kids, kids, kids).map(_build),
    max_leaves=10,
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
    if not any(e.atoms(sympy.ITE) for e in exprs):  # sympy mis-decides some: ITE(v0, False, v0)
        assert (satisfiable(sympy.And(*exprs)) is not False) == want


def test_constants_and_cached_literals() -> None:
    c = Clauses(NAMES)
    assert c.sat([sympy.true]) and not c.sat([sympy.false])
    e = sympy.And(SYMS[0], sympy.Not(SYMS[1]))
    assert c.literal(e) == c.literal(e)  # encoded once
    assert not c.sat([e, SYMS[1]]) and c.sat([e, SYMS[2]])
    assert c.sat([]) and c.sat([e])  # earlier questions leave no trace


def test_negated_conjunctions_stay_small() -> None:
    """``~safety`` of many clauses: exponential for to_cnf, linear for the encoding."""
    names = tuple(f"x{i}" for i in range(60))
    xs = [sympy.Symbol(n) for n in names]
    safety = sympy.And(*(sympy.Or(xs[i], xs[i + 1]) for i in range(59)))
    c = Clauses(names)
    assert c.sat([sympy.Not(safety)])
    assert not c.sat([sympy.Not(safety), *xs[::2], *xs[1::2]])
    assert c.sat([safety, *(sympy.Not(x) for x in xs[::2])])
    assert not c.sat([safety, sympy.Not(xs[0]), sympy.Not(xs[1])])


def test_unknown_names_are_refused() -> None:
    import pytest

    with pytest.raises(ValueError, match="not one of the predicates"):
        Clauses(NAMES).sat([sympy.Symbol("zz")])


def _value_at(e: sympy.Basic, j: int) -> bool:
    env = {s: bool(j >> i & 1) for i, s in enumerate(SYMS)}
    return bool(e.subs(env))


@given(formulas)
def test_truth_table_bits_are_the_formula_values(e: sympy.Basic) -> None:
    from supervisor.logic.tables import TruthTable

    table = TruthTable(NAMES)(e)
    assert table >> (1 << len(NAMES)) == 0  # no bit past the last valuation
    for j in range(1 << len(NAMES)):
        assert bool(table >> j & 1) == _value_at(e, j), (e, j)


@given(st.lists(formulas, min_size=1, max_size=3))
def test_both_satisfiability_paths_agree_with_brute_force(exprs: list[sympy.Basic]) -> None:
    from supervisor.logic.sat import Satisfiability

    want = brute_force(exprs)
    table, solver = Satisfiability(NAMES), Satisfiability(NAMES, truth_table_limit=0)
    assert table._vals is not None and solver._vals is None
    assert table.sat(exprs) == want
    assert solver.sat(exprs) == want
