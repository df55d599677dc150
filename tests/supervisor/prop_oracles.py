"""Independent oracles for the property tests: the model's definitions, applied literally.

Nothing here calls the engine, :mod:`supervisor.analysis.semantics`,
:mod:`supervisor.logic.valuations` or :mod:`supervisor.analysis.verify`. Formulas are
evaluated by sympy substitution (through ``tests.supervisor.reference.truth``); frames
are computed by comparing predicate values by name; sets are Python sets (or, for the
exhaustive search over subsets of legal states, numpy arrays indexed by subset bitmask).
"""

from __future__ import annotations

from collections.abc import Iterator
from functools import cached_property
from typing import Any

import numpy as np
import sympy

from supervisor.automaton import Supervisor
from supervisor.ir import Spec
from tests.supervisor.reference import truth


def tree_eval(tree: tuple[Any, ...], valuation: dict[str, bool]) -> bool:
    """Plain Python evaluation of a :data:`supervisor.testing.strategies.ExprTree`."""
    op = tree[0]
    if op == "var":
        return valuation[tree[1]]
    if op == "const":
        return bool(tree[1])
    vals = [tree_eval(t, valuation) for t in tree[1:]]
    if op == "not":
        return not vals[0]
    if op == "and":
        return all(vals)
    if op == "or":
        return any(vals)
    if op == "xor":
        return sum(vals) % 2 == 1
    if op == "implies":
        return (not vals[0]) or vals[1]
    if op == "iff":
        return vals[0] == vals[1]
    raise AssertionError(op)


def sympy_value(expr: sympy.Basic, valuation: dict[str, bool]) -> bool:
    """Truth value by sympy substitution."""
    value = expr.subs({sympy.Symbol(k): v for k, v in valuation.items()})
    assert value in (sympy.true, sympy.false), value
    return value is sympy.true


class Brute:
    """The definitions of the model (docs/semantics.md), literally, over one small spec."""

    def __init__(self, spec: Spec) -> None:
        self.spec = spec
        self.names = spec.predicate_names
        self.every = range(1 << spec.n)
        self._truth: dict[tuple[sympy.Basic, int], bool] = {}

    def holds(self, expr: sympy.Basic, s: int) -> bool:
        key = (expr, s)
        if key not in self._truth:
            self._truth[key] = truth(expr, self.spec, s)
        return self._truth[key]

    def value(self, s: int, name: str) -> int:
        return s >> self.names.index(name) & 1

    @cached_property
    def domain(self) -> frozenset[int]:
        return frozenset(s for s in self.every
                         if all(self.holds(c.expr, s) for c in self.spec.domain))

    @cached_property
    def safe(self) -> frozenset[int]:
        return frozenset(s for s in self.every
                         if all(self.holds(c.expr, s) for c in self.spec.safety))

    @cached_property
    def legal(self) -> frozenset[int]:
        return self.domain & self.safe

    @cached_property
    def initial(self) -> frozenset[int]:
        if self.spec.initial is None:
            return self.legal
        return frozenset(s for s in self.domain if self.holds(self.spec.initial, s))

    def frame(self, s: int, a: int) -> Iterator[int]:
        """Valuations that agree with ``s`` on every predicate the action does not modify."""
        keep = [p for p in self.names if p not in self.spec.actions[a].modifies]
        for t in self.every:
            if all(self.value(t, p) == self.value(s, p) for p in keep):
                yield t

    def transients(self, s: int, a: int) -> frozenset[int]:
        act = self.spec.actions[a]
        return frozenset(t for t in self.frame(s, a)
                         if t in self.domain and self.holds(act.during, t))

    def outcomes(self, s: int, a: int) -> frozenset[int]:
        act = self.spec.actions[a]
        return frozenset(t for t in self.frame(s, a)
                         if t in self.domain and self.holds(act.effect, t))

    def candidate(self, s: int, a: int) -> bool:
        """The parts of *allowed* that do not depend on the set X."""
        return (self.holds(self.spec.actions[a].pre, s)
                and all(t in self.safe for t in self.transients(s, a))
                and bool(self.outcomes(s, a)))

    def allowed(self, s: int, a: int, x: frozenset[int] | set[int]) -> bool:
        return self.candidate(s, a) and self.outcomes(s, a) <= x

    def is_valid(self, x: frozenset[int]) -> bool:
        """X ⊆ Legal, every state of X has an allowed action (and reaches ``marked``)."""
        if not x <= self.legal:
            return False
        acts = range(len(self.spec.actions))
        if not all(any(self.allowed(s, a, x) for a in acts) for s in x):
            return False
        if self.spec.marked is None:
            return True
        reach = {s for s in x if self.holds(self.spec.marked, s)}
        changed = True
        while changed:
            more = {s for s in x - reach
                    if any(self.allowed(s, a, x) and self.outcomes(s, a) & reach for a in acts)}
            changed = bool(more)
            reach |= more
        return reach == x

    # -- exhaustive search over all subsets of the legal states ------------------------------
    def valid_subsets(self) -> tuple[list[int], np.ndarray]:
        """(legal states in order, boolean array over every subset bitmask: is it valid?)."""
        legal = sorted(self.legal)
        k = len(legal)
        if k > 16:
            raise ValueError("too many legal states for the exhaustive search")
        pos = {s: i for i, s in enumerate(legal)}
        xs = np.arange(1 << k, dtype=np.int64)
        member = [(xs >> i) & 1 == 1 for i in range(k)]
        acts = range(len(self.spec.actions))
        # need[i][a]: bitmask (over legal positions) that X must contain for action a at
        # legal[i]; None when a is never allowed there (not a candidate, or an outcome is
        # not even legal).
        need: list[list[int | None]] = []
        for s in legal:
            row: list[int | None] = []
            for a in acts:
                outs = self.outcomes(s, a)
                if not self.candidate(s, a) or not outs <= self.legal:
                    row.append(None)
                else:
                    row.append(sum(1 << pos[t] for t in outs))
            need.append(row)
        allowed = [[None if m is None else (xs & m) == m for m in row] for row in need]
        valid = np.ones(1 << k, dtype=bool)
        for i in range(k):
            has = np.zeros(1 << k, dtype=bool)
            for ok in allowed[i]:
                if ok is not None:
                    has |= ok
            valid &= ~member[i] | has
        if self.spec.marked is not None:
            marked_mask = sum(1 << pos[s] for s in legal if self.holds(self.spec.marked, s))
            reach = xs & marked_mask
            for _ in range(k):
                new = reach.copy()
                for i in range(k):
                    step = np.zeros(1 << k, dtype=bool)
                    for a, ok in enumerate(allowed[i]):
                        m = need[i][a]
                        if ok is not None and m is not None:
                            step |= ok & ((reach & m) != 0)
                    new |= np.where(member[i] & step, 1 << i, 0)
                reach = new
            valid &= reach == xs
        return legal, valid

    def greatest_valid(self) -> frozenset[int]:
        """Union of every valid subset (valid sets are closed under union)."""
        legal, valid = self.valid_subsets()
        union = int(np.bitwise_or.reduce(np.flatnonzero(valid))) if valid.any() else 0
        return frozenset(s for i, s in enumerate(legal) if union >> i & 1)


def safe_set_of(sup: Supervisor, brute: Brute) -> frozenset[int]:
    """The engine's greatest safe set: legal states minus the removed ones."""
    return brute.legal - {r.state for r in sup.removed}
