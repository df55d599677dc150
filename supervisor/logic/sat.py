"""Satisfiability of conjunctions of formulas over named predicates, past truth tables.

Each formula is converted once to CNF (sympy's ``to_cnf``) and kept as clauses of signed
variable numbers; a conjunction is decided by a small DPLL on the union of its formulas'
clauses. Specs share few distinct formulas among thousands of actions, so the conversion,
not the search, is what a cache saves (sympy's ``satisfiable`` converts the whole
conjunction again for every question).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import TYPE_CHECKING

import numpy as np
import sympy
from sympy.logic.boolalg import And, Boolean, Not, Or, to_cnf

if TYPE_CHECKING:
    from supervisor.logic.valuations import Valuations


class Clauses:
    """CNF clauses of formulas over ``names`` (cached per formula), and satisfiability."""

    def __init__(self, names: Sequence[str]) -> None:
        self._var = {n: i + 1 for i, n in enumerate(names)}
        self._cnf: dict[Boolean, list[frozenset[int]]] = {}

    def of(self, expr: Boolean) -> list[frozenset[int]]:
        """CNF clauses of ``expr`` as sets of signed variable numbers (cached)."""
        hit = self._cnf.get(expr)
        if hit is None:
            hit = []
            cnf = to_cnf(expr, simplify=False)
            if cnf == sympy.false:
                hit = [frozenset()]
            elif cnf != sympy.true:
                for clause in (cnf.args if isinstance(cnf, And) else (cnf,)):
                    lits = clause.args if isinstance(clause, Or) else (clause,)
                    c = frozenset(-self._var[str(lit.args[0])] if isinstance(lit, Not)
                                  else self._var[str(lit)] for lit in lits)
                    if not any(-x in c for x in c):  # drop tautologies once
                        hit.append(c)
            self._cnf[expr] = hit
        return hit

    def sat(self, exprs: Iterable[Boolean]) -> bool:
        """Whether the conjunction of ``exprs`` has a model."""
        clauses: list[frozenset[int]] = []
        for e in exprs:
            clauses.extend(self.of(e))
        return dpll(clauses)


def dpll(clauses: Sequence[frozenset[int]]) -> bool:
    """Whether the clause set (no tautologies) is satisfiable.

    DPLL with batch unit propagation and pure literals, which decide the nearly-Horn
    queries of the layer (implications, exclusions, unit guards) without branching.
    """
    return _dpll(list(clauses))


def _dpll(clauses: list[frozenset[int]]) -> bool:
    if any(not c for c in clauses):
        return False
    while True:
        if not clauses:
            return True
        units = {next(iter(c)) for c in clauses if len(c) == 1}
        if not units:
            lits = {x for c in clauses for x in c}
            units = {x for x in lits if -x not in lits}  # pure literals
            if not units:
                break
        if any(-x in units for x in units):
            return False
        neg = frozenset(-x for x in units)
        nxt: list[frozenset[int]] = []
        for c in clauses:
            if c.isdisjoint(units):
                r = c - neg
                if not r:
                    return False
                nxt.append(r)
        clauses = nxt
    counts: dict[int, int] = {}
    for c in clauses:
        for x in c:
            counts[x] = counts.get(x, 0) + 1
    lit = max(counts, key=lambda x: (counts[x], -abs(x)))
    return any(_dpll([*clauses, frozenset({choice})]) for choice in (lit, -lit))


#: up to this many predicates, satisfiability is decided by a truth table (numpy), beyond by
#: DPLL on cached clauses; both are exact, this only chooses the faster
TRUTH_TABLE_LIMIT = 16


class Satisfiability:
    """Whether conjunctions of formulas over ``names`` have a model, memoised per question.

    The one satisfiability checker of the package (spec validation, the control-basis
    derivation): a truth table of every valuation up to :data:`TRUTH_TABLE_LIMIT`
    predicates, :class:`Clauses` and :func:`dpll` beyond.
    """

    def __init__(self, names: Sequence[str], truth_table_limit: int | None = None) -> None:
        self.names = tuple(names)
        limit = TRUTH_TABLE_LIMIT if truth_table_limit is None else truth_table_limit
        self._clauses = Clauses(self.names)
        self._cache: dict[frozenset[Boolean], bool] = {}
        self._vals: Valuations | None = None
        if len(self.names) <= limit:
            from supervisor.logic.valuations import Valuations

            self._vals = Valuations(self.names)

    def sat(self, exprs: Iterable[Boolean]) -> bool:
        """Whether the conjunction of ``exprs`` has a model."""
        key = frozenset(exprs)
        hit = self._cache.get(key)
        if hit is None:
            if self._vals is not None:
                acc = np.ones(self._vals.size, dtype=np.bool_)
                for e in key:
                    acc &= self._vals(e)
                hit = bool(acc.any())
            else:
                hit = self._clauses.sat(key)
            self._cache[key] = hit
        return hit

    def clauses(self, expr: Boolean) -> list[frozenset[int]]:
        """CNF clauses of ``expr`` as sets of signed variable numbers (cached)."""
        return self._clauses.of(expr)
