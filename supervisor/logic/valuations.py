"""Evaluating boolean expressions: over one valuation, or vectorised over all of them.

The vectorised form is what the explicit engine uses: every valuation of ``n``
predicates is an index ``0 .. 2**n - 1`` and predicate ``i`` is bit ``i`` of it.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import numpy.typing as npt
import sympy
from sympy.logic.boolalg import (
    ITE,
    And,
    Boolean,
    BooleanFalse,
    BooleanTrue,
    Equivalent,
    Implies,
    Not,
    Or,
    Xor,
)

BoolArray = npt.NDArray[np.bool_]


def evaluate(expr: Boolean, valuation: Mapping[str, bool]) -> bool:
    """Plain recursive evaluation of ``expr`` under ``valuation`` (no sympy substitution)."""
    if isinstance(expr, BooleanTrue):
        return True
    if isinstance(expr, BooleanFalse):
        return False
    if isinstance(expr, sympy.Symbol):
        return bool(valuation[expr.name])
    args = expr.args
    if isinstance(expr, Not):
        return not evaluate(args[0], valuation)
    if isinstance(expr, And):
        return all(evaluate(a, valuation) for a in args)
    if isinstance(expr, Or):
        return any(evaluate(a, valuation) for a in args)
    if isinstance(expr, Xor):
        return sum(evaluate(a, valuation) for a in args) % 2 == 1
    if isinstance(expr, Implies):
        return (not evaluate(args[0], valuation)) or evaluate(args[1], valuation)
    if isinstance(expr, Equivalent):
        values = {evaluate(a, valuation) for a in args}
        return len(values) == 1
    if isinstance(expr, ITE):
        c, t, e = args
        return evaluate(t, valuation) if evaluate(c, valuation) else evaluate(e, valuation)
    raise TypeError(f"not a boolean expression: {expr!r}")


class Valuations:
    """All ``2**n`` valuations of ``names`` as numpy bit columns, with an evaluation cache."""

    def __init__(self, names: tuple[str, ...]) -> None:
        self.names = names
        self.n = len(names)
        self.size = 1 << self.n
        index = np.arange(self.size, dtype=np.uint64)
        self._columns: dict[str, BoolArray] = {
            name: ((index >> i) & 1).astype(np.bool_) for i, name in enumerate(names)
        }
        self._cache: dict[Boolean, BoolArray] = {}

    def column(self, name: str) -> BoolArray:
        return self._columns[name]

    def __call__(self, expr: Boolean) -> BoolArray:
        """Truth value of ``expr`` at every valuation (read-only; whole expressions are cached)."""
        hit = self._cache.get(expr)
        if hit is None:
            hit = self._eval(expr)
            hit.setflags(write=False)
            self._cache[expr] = hit
        return hit

    #: up to this many predicates every sub-expression's table is cached and kept (≤ 64 KB
    #: each): specs share sub-formulas across actions (the control basis' rules)
    SHARE_LIMIT = 16

    def clear(self) -> None:
        """Drop cached results (the engine calls this to bound memory; a no-op for small
        tables, which are kept)."""
        if self.n > self.SHARE_LIMIT:
            self._cache.clear()

    def _eval(self, expr: Boolean) -> BoolArray:
        if isinstance(expr, BooleanTrue):
            return np.ones(self.size, dtype=np.bool_)
        if isinstance(expr, BooleanFalse):
            return np.zeros(self.size, dtype=np.bool_)
        if isinstance(expr, sympy.Symbol):
            return self._columns[expr.name]
        sub = self if self.n <= self.SHARE_LIMIT else self._eval
        args = [sub(a) for a in expr.args]
        if isinstance(expr, Not):
            return ~args[0]
        if isinstance(expr, And):
            out = np.logical_and.reduce(args)
        elif isinstance(expr, Or):
            out = np.logical_or.reduce(args)
        elif isinstance(expr, Xor):
            out = np.logical_xor.reduce(args)
        else:
            return self._eval_other(expr, args)
        return np.asarray(out, dtype=np.bool_)

    def _eval_other(self, expr: Boolean, args: list[BoolArray]) -> BoolArray:
        if isinstance(expr, Implies):
            implied: BoolArray = ~args[0] | args[1]
            return implied
        if isinstance(expr, Equivalent):
            all_true: BoolArray = np.logical_and.reduce(args)
            any_true: BoolArray = np.logical_or.reduce(args)
            return all_true | ~any_true
        if isinstance(expr, ITE):
            c, t, e = args
            picked: BoolArray = np.where(c, t, e)
            return picked
        raise TypeError(f"not a boolean expression: {expr!r}")
