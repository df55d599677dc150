"""The DEDS definitions, literally, one valuation at a time (pure Python, no numpy).

This is the second implementation of the semantics: the explicit engine works on
whole arrays, explanations and the independent verifier use these functions.
Results are memoised per spec, so checking every (state, action) pair of a
supervisor evaluates each formula at most once per valuation.
"""

from __future__ import annotations

from collections.abc import Iterator
from functools import lru_cache

from sympy.logic.boolalg import Boolean

from .evaluate import evaluate
from .ir import Action, Constraint, Spec


class Semantics:
    """Literal evaluation of a spec's definitions with per-valuation memoisation."""

    def __init__(self, spec: Spec) -> None:
        self.spec = spec
        self._cache: dict[tuple[Boolean, int], bool] = {}
        self._masks = [spec.modifies_mask(a) for a in spec.actions]
        # T(s, a) and S(s, a) depend on s only outside the frame: memoise per frame class
        self._trans: dict[tuple[int, int], tuple[int, ...]] = {}
        self._outs: dict[tuple[int, int], tuple[int, ...]] = {}
        self._safe_trans: dict[tuple[int, int], bool] = {}
        self._domain: dict[int, bool] = {}
        self._safe: dict[int, bool] = {}

    def holds(self, expr: Boolean, state: int) -> bool:
        key = (expr, state)
        hit = self._cache.get(key)
        if hit is None:
            hit = evaluate(expr, self.spec.valuation(state))
            self._cache[key] = hit
        return hit

    def violated(self, constraints: tuple[Constraint, ...], state: int) -> tuple[Constraint, ...]:
        return tuple(c for c in constraints if not self.holds(c.expr, state))

    def in_domain(self, state: int) -> bool:
        hit = self._domain.get(state)
        if hit is None:
            hit = not self.violated(self.spec.domain, state)
            self._domain[state] = hit
        return hit

    def is_safe(self, state: int) -> bool:
        hit = self._safe.get(state)
        if hit is None:
            hit = not self.violated(self.spec.safety, state)
            self._safe[state] = hit
        return hit

    def is_legal(self, state: int) -> bool:
        return self.in_domain(state) and self.is_safe(state)

    def is_initial(self, state: int) -> bool:
        """In the initial set: domain ∧ initial (default: every legal state)."""
        if self.spec.initial is None:
            return self.is_legal(state)
        return self.in_domain(state) and self.holds(self.spec.initial, state)

    def frame(self, state: int, action: int) -> Iterator[int]:
        """Valuations that agree with ``state`` outside the action's modified predicates."""
        mask = self._masks[action]
        base = state & ~mask
        sub = mask
        while True:
            yield base | sub
            if sub == 0:
                return
            sub = (sub - 1) & mask

    def transients(self, state: int, action: int) -> tuple[int, ...]:
        """T(s, a): domain ∧ during, agreeing with ``state`` outside the frame."""
        key = (state & ~self._masks[action], action)
        hit = self._trans.get(key)
        if hit is None:
            a = self.spec.actions[action]
            hit = tuple(sorted(t for t in self.frame(state, action)
                               if self.in_domain(t) and self.holds(a.during, t)))
            self._trans[key] = hit
        return hit

    def transients_safe(self, state: int, action: int) -> bool:
        """Whether every transient of ``action`` from ``state`` satisfies safety."""
        key = (state & ~self._masks[action], action)
        hit = self._safe_trans.get(key)
        if hit is None:
            hit = all(self.is_safe(t) for t in self.transients(state, action))
            self._safe_trans[key] = hit
        return hit

    def outcomes(self, state: int, action: int) -> tuple[int, ...]:
        """S(s, a): domain ∧ effect, agreeing with ``state`` outside the frame."""
        key = (state & ~self._masks[action], action)
        hit = self._outs.get(key)
        if hit is None:
            a = self.spec.actions[action]
            hit = tuple(sorted(t for t in self.frame(state, action)
                               if self.in_domain(t) and self.holds(a.effect, t)))
            self._outs[key] = hit
        return hit

    def action(self, index: int) -> Action:
        return self.spec.actions[index]


@lru_cache(maxsize=8)
def semantics_of(spec: Spec) -> Semantics:
    """A shared memoised :class:`Semantics` for ``spec``."""
    return Semantics(spec)
