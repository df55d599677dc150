"""Satisfiability of conjunctions of formulas over named predicates, past truth tables.

Each formula is encoded once into an incremental SAT solver (CaDiCaL through ``pysat``)
by the Tseitin transformation: every sub-formula gets a literal equivalent to it, defined
by a few clauses, so the encoding is linear in the formula (``to_cnf`` is exponential on
negated conjunctions such as ``~safety``). A conjunction is one ``solve`` under the
assumption of its formulas' literals. Specs share few distinct formulas among thousands of
actions (a control basis asks hundreds of thousands of questions about a few thousand
formulas), so each question costs microseconds.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable, Sequence
from typing import Any

import sympy
from sympy.logic.boolalg import (
    ITE,
    And,
    Boolean,
    BooleanFalse,
    BooleanTrue,
    Equivalent,
    Implies,
    Nand,
    Nor,
    Not,
    Or,
    Xnor,
    Xor,
)

from supervisor.logic.tables import TruthTable

#: the pysat solver: CaDiCaL 1.9.5 (fast on many small incremental questions)
SOLVER = "cd19"


class Clauses:
    """Formulas over ``names`` in one incremental solver; ``sat`` of a conjunction."""

    def __init__(self, names: Sequence[str]) -> None:
        from pysat.solvers import Solver

        self._var = {n: i + 1 for i, n in enumerate(names)}
        self._top = len(self._var)
        self._lit: dict[Boolean, int] = {}
        self._solver: Any = Solver(name=SOLVER)
        self._true = self._fresh()
        self._solver.add_clause([self._true])

    def _fresh(self) -> int:
        self._top += 1
        return self._top

    def _define_and(self, lits: list[int]) -> int:
        v = self._fresh()
        for x in lits:
            self._solver.add_clause([-v, x])
        self._solver.add_clause([v, *(-x for x in lits)])
        return v

    def _define_xor(self, a: int, b: int) -> int:
        v = self._fresh()
        for c in ([-v, a, b], [-v, -a, -b], [v, -a, b], [v, a, -b]):
            self._solver.add_clause(c)
        return v

    def literal(self, expr: Boolean) -> int:
        """A literal equivalent to ``expr`` (its defining clauses added once; cached)."""
        hit = self._lit.get(expr)
        if hit is not None:
            return hit
        lit = self._encode(expr)
        self._lit[expr] = lit
        return lit

    def _encode(self, e: Boolean) -> int:
        if isinstance(e, BooleanTrue):
            return self._true
        if isinstance(e, BooleanFalse):
            return -self._true
        if isinstance(e, sympy.Symbol):
            try:
                return self._var[e.name]
            except KeyError:
                raise ValueError(f"the formula names {e.name!r}, which is not one of the "
                                 "predicates") from None
        args = [self.literal(a) for a in e.args]
        if isinstance(e, Not):
            return -args[0]
        if isinstance(e, And):
            return self._define_and(args)
        if isinstance(e, Or):
            return -self._define_and([-x for x in args])
        if isinstance(e, Nand):
            return -self._define_and(args)
        if isinstance(e, Nor):
            return self._define_and([-x for x in args])
        if isinstance(e, Implies):
            return -self._define_and([args[0], -args[1]])
        if isinstance(e, Xor | Xnor):
            acc = args[0]
            for x in args[1:]:
                acc = self._define_xor(acc, x)
            return acc if isinstance(e, Xor) else -acc
        if isinstance(e, Equivalent):  # all equal
            if len(args) == 1:
                return self._true
            return self._define_and([-self._define_xor(a, b)
                                     for a, b in itertools.pairwise(args)])
        if isinstance(e, ITE):
            c, a, b = args
            return -self._define_and([-self._define_and([c, a]), -self._define_and([-c, b])])
        raise ValueError(f"cannot decide a formula with {type(e).__name__}: {e}")

    def sat(self, exprs: Iterable[Boolean]) -> bool:
        """Whether the conjunction of ``exprs`` has a model."""
        return bool(self._solver.solve(assumptions=[self.literal(e) for e in exprs]))


#: up to this many predicates, satisfiability is decided by a truth table
#: (:class:`TruthTable`), beyond by the SAT solver (:class:`Clauses`); both are exact, this
#: only chooses the faster
TRUTH_TABLE_LIMIT = 16


class Satisfiability:
    """Whether conjunctions of formulas over ``names`` have a model, memoised per question.

    The one satisfiability checker of the package (spec validation, the control-basis
    derivation): a truth table of every valuation up to :data:`TRUTH_TABLE_LIMIT`
    predicates, :class:`Clauses` (an incremental SAT solver) beyond.
    """

    def __init__(self, names: Sequence[str], truth_table_limit: int | None = None) -> None:
        self.names = tuple(names)
        limit = TRUTH_TABLE_LIMIT if truth_table_limit is None else truth_table_limit
        self._clauses: Clauses | None = None  # made on the first question past the table
        self._cache: dict[frozenset[Boolean], bool] = {}
        self._vals = TruthTable(self.names) if len(self.names) <= limit else None

    def sat(self, exprs: Iterable[Boolean]) -> bool:
        """Whether the conjunction of ``exprs`` has a model."""
        key = frozenset(exprs)
        hit = self._cache.get(key)
        if hit is None:
            if self._vals is not None:
                acc = self._vals.full
                for e in key:
                    acc &= self._vals(e)
                    if not acc:
                        break
                hit = acc != 0
            else:
                if self._clauses is None:
                    self._clauses = Clauses(self.names)
                hit = self._clauses.sat(key)
            self._cache[key] = hit
        return hit
