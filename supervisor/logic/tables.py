"""Truth tables of formulas as Python integers: bit ``j`` of a table is the formula's value
at valuation ``j`` (predicate ``i`` is bit ``i`` of ``j``).

No numpy: ``&``, ``|`` and ``^`` of integers answer set questions over every valuation as
fast as numpy arrays do at the sizes they are used for (2**16 valuations are 8 KB), and
keep numpy off the paths of ``deds check`` and the control-basis derivation. Used by the
satisfiability checker (:mod:`supervisor.logic.sat`) and by the literal semantics
(:mod:`supervisor.analysis.semantics`).
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import reduce
from operator import and_, or_, xor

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


def atom_bits(i: int, n: int) -> int:
    """The valuations (of ``n`` predicates) in which predicate ``i`` is true."""
    half = 1 << i
    block = ((1 << half) - 1) << half  # 2**i zeros, then 2**i ones
    period = half << 1
    repeat = ((1 << (1 << n)) - 1) // ((1 << period) - 1)  # 1 every ``period`` bits
    return block * repeat


class TruthTable:
    """The truth tables of formulas over ``names``, each built once (specs share
    sub-formulas across actions, so every sub-formula's table is kept)."""

    def __init__(self, names: Sequence[str]) -> None:
        self.names = tuple(names)
        self.size = 1 << len(self.names)
        self.full = (1 << self.size) - 1
        self._columns = {name: atom_bits(i, len(self.names))
                         for i, name in enumerate(self.names)}
        self._cache: dict[Boolean, int] = {}

    def __call__(self, expr: Boolean) -> int:
        """The set of valuations satisfying ``expr``."""
        hit = self._cache.get(expr)
        if hit is None:
            hit = self._cache[expr] = self._eval(expr)
        return hit

    def _eval(self, e: Boolean) -> int:
        if isinstance(e, BooleanTrue):
            return self.full
        if isinstance(e, BooleanFalse):
            return 0
        if isinstance(e, sympy.Symbol):
            try:
                return self._columns[e.name]
            except KeyError:
                raise ValueError(f"the formula names {e.name!r}, which is not one of the "
                                 "predicates") from None
        args = [self(a) for a in e.args]
        full = self.full
        if isinstance(e, Not):
            return full ^ args[0]
        if isinstance(e, And):
            return reduce(and_, args)
        if isinstance(e, Or):
            return reduce(or_, args)
        if isinstance(e, Nand):
            return full ^ reduce(and_, args)
        if isinstance(e, Nor):
            return full ^ reduce(or_, args)
        if isinstance(e, Implies):
            return (full ^ args[0]) | args[1]
        if isinstance(e, Xor):
            return reduce(xor, args)
        if isinstance(e, Xnor):
            return full ^ reduce(xor, args)
        if isinstance(e, Equivalent):  # all equal
            return reduce(and_, args) | (full ^ reduce(or_, args))
        if isinstance(e, ITE):
            c, a, b = args
            return (c & a) | ((full ^ c) & b)
        raise TypeError(f"not a boolean expression: {e!r}")


__all__ = ["TruthTable", "atom_bits"]
