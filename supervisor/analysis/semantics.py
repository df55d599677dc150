"""The DEDS definitions, literally, over sets of valuations (pure Python, no numpy).

This is the second implementation of the semantics: the explicit engine works on numpy
arrays, explanations and the independent verifier use these functions. Sets of valuations
are Python integers used as bitsets, so a truth table is built once per formula and
T(s, a), S(s, a) are a few integer operations each.
"""

from __future__ import annotations

from collections.abc import Iterator
from functools import lru_cache

from sympy.logic.boolalg import (
    Boolean,
)

from supervisor.ir import Action, Constraint, Spec
from supervisor.logic.bits import members
from supervisor.logic.tables import TruthTable


class Semantics:
    """Literal evaluation of a spec's definitions, with sets of valuations as bitsets.

    A set of valuations is a Python ``int`` whose bit ``v`` says whether valuation ``v``
    belongs to it; a formula's truth table is built once by recursion over its syntax tree
    (no numpy, no engine code). The frame class of ``s`` under a modified-predicate mask
    ``m`` is ``P_m << (s & ~m)`` with ``P_m`` the bitset of the subsets of ``m``, so T(s, a)
    and S(s, a) are one shift and two ands each.
    """

    def __init__(self, spec: Spec) -> None:
        self.spec = spec
        self.table = TruthTable(spec.predicate_names)  # the set of valuations of a formula
        self.size = self.table.size
        self.full = self.table.full
        self._masks = [spec.modifies_mask(a) for a in spec.actions]
        self._subsets: dict[int, int] = {}
        self.domain_bits = self._all(spec.domain)
        self.safe_bits = self._all(spec.safety)
        self.legal_bits = self.domain_bits & self.safe_bits
        self._outs: dict[tuple[int, int], tuple[int, ...]] = {}

    def _all(self, constraints: tuple[Constraint, ...]) -> int:
        out = self.full
        for c in constraints:
            out &= self.table(c.expr)
        return out

    def holds(self, expr: Boolean, state: int) -> bool:
        return bool(self.table(expr) >> state & 1)

    # -- states ----------------------------------------------------------------------------
    def violated(self, constraints: tuple[Constraint, ...], state: int) -> tuple[Constraint, ...]:
        return tuple(c for c in constraints if not self.holds(c.expr, state))

    def in_domain(self, state: int) -> bool:
        return bool(self.domain_bits >> state & 1)

    def is_safe(self, state: int) -> bool:
        return bool(self.safe_bits >> state & 1)

    def is_legal(self, state: int) -> bool:
        return bool(self.legal_bits >> state & 1)

    def is_initial(self, state: int) -> bool:
        """In the initial set: domain ∧ initial (default: every legal state)."""
        if self.spec.initial is None:
            return self.is_legal(state)
        return self.in_domain(state) and self.holds(self.spec.initial, state)

    # -- actions ---------------------------------------------------------------------------
    def mask_of(self, action: int) -> int:
        """The bitmask of the predicates ``action`` may modify (its frame)."""
        return self._masks[action]

    def classes(self, action: int) -> Iterator[int]:
        """The frame classes of ``action``: one base valuation (zero on the frame) each."""
        rest = (self.size - 1) & ~self._masks[action]
        sub = rest
        while True:
            yield sub
            if sub == 0:
                return
            sub = (sub - 1) & rest

    def frame_bits(self, state: int, action: int) -> int:
        """Valuations that agree with ``state`` outside the action's modified predicates."""
        mask = self._masks[action]
        pattern = self._subsets.get(mask)
        if pattern is None:
            pattern = 1
            for b in range(self.spec.n):
                if mask >> b & 1:
                    pattern |= pattern << (1 << b)
            self._subsets[mask] = pattern
        return pattern << (state & ~mask)

    def frame(self, state: int, action: int) -> Iterator[int]:
        return iter(members(self.frame_bits(state, action)))

    def transient_bits(self, state: int, action: int) -> int:
        """T(s, a) as a bitset: domain ∧ during, agreeing with ``state`` outside the frame."""
        a = self.spec.actions[action]
        return self.frame_bits(state, action) & self.domain_bits & self.table(a.during)

    def transients(self, state: int, action: int) -> tuple[int, ...]:
        return members(self.transient_bits(state, action))

    def transients_safe(self, state: int, action: int) -> bool:
        """Whether every transient of ``action`` from ``state`` satisfies safety."""
        return not self.transient_bits(state, action) & (self.full ^ self.safe_bits)

    def outcome_bits(self, state: int, action: int) -> int:
        """S(s, a) as a bitset: domain ∧ effect, agreeing with ``state`` outside the frame."""
        a = self.spec.actions[action]
        return self.frame_bits(state, action) & self.domain_bits & self.table(a.effect)

    def outcomes(self, state: int, action: int) -> tuple[int, ...]:
        """S(s, a), sorted (memoised per frame class)."""
        key = (state & ~self._masks[action], action)
        hit = self._outs.get(key)
        if hit is None:
            hit = self._outs[key] = members(self.outcome_bits(state, action))
        return hit

    def action(self, index: int) -> Action:
        return self.spec.actions[index]


@lru_cache(maxsize=8)
def semantics_of(spec: Spec) -> Semantics:
    """A shared memoised :class:`Semantics` for ``spec``."""
    return Semantics(spec)
