"""The explicit engine: every valuation at once, as numpy boolean arrays of length ``2**n``.

Frames are handled with a reshape: the ``2**n`` array is viewed as an
``n``-dimensional ``(2, …, 2)`` array whose axis ``n-1-i`` is predicate ``i``;
"some valuation that agrees with ``s`` outside the modified predicates ``M``"
is then ``any`` over the axes of ``M``, broadcast back. No per-state Python loop
runs until the (reachable) automaton is extracted.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from ..automaton import Removal, RemovalKind, Supervisor
from ..errors import EngineLimitError
from ..evaluate import BoolArray, Valuations
from ..ir import TRUE, Spec

MAX_PREDICATES = 24
MAX_WORK = 2**35  # valuations × actions; beyond this the explicit engine is not the right tool


@dataclass
class _ActionData:
    index: int
    mask: int
    axes: tuple[int, ...]
    candidate: BoolArray  # pre ∧ legal ∧ transients safe ∧ some outcome, per valuation
    outcome: BoolArray  # domain ∧ effect, per valuation


class ExplicitEngine:
    """Vectorised explicit-state synthesis (up to :data:`MAX_PREDICATES` predicates)."""

    name = "explicit"
    max_predicates = MAX_PREDICATES

    def synthesize(self, spec: Spec) -> Supervisor:
        start = time.perf_counter()
        run = _Run(spec)
        sup = run.supervisor()
        object.__setattr__(sup, "elapsed", time.perf_counter() - start)
        return sup


class _Run:
    def __init__(self, spec: Spec) -> None:
        n = spec.n
        if n > MAX_PREDICATES:
            raise EngineLimitError(
                f"spec {spec.name!r} has {n} predicates; the explicit engine handles at most "
                f"{MAX_PREDICATES} (2**{MAX_PREDICATES} valuations). Reduce the predicates "
                "or use a symbolic engine.")
        work = (1 << n) * max(1, len(spec.actions))
        if work > MAX_WORK:
            raise EngineLimitError(
                f"spec {spec.name!r}: {1 << n} valuations x {len(spec.actions)} actions = "
                f"{work:.3g} exceeds the explicit engine's work limit of {MAX_WORK:.3g} "
                "(valuations x actions)")
        self.spec = spec
        self.n = n
        self.size = 1 << n
        self.shape = (2,) * n
        self.v = Valuations(spec.predicate_names)
        self.domain = self._all(c.expr for c in spec.domain)
        self.safe = self._all(c.expr for c in spec.safety)
        self.legal = self.domain & self.safe
        self.actions = [a for a in (self._action(i) for i in range(len(spec.actions)))
                        if a is not None]
        self.v.clear()

    def _all(self, exprs: object) -> BoolArray:
        out = np.ones(self.size, dtype=np.bool_)
        for e in exprs:  # type: ignore[attr-defined]
            out &= self.v(e)
        return out

    def any_class(self, arr: BoolArray, axes: tuple[int, ...]) -> npt.NDArray[np.bool_]:
        """For each frame class (valuations equal outside ``axes``): is any element true?"""
        if not axes:
            return arr.reshape(self.shape)
        return np.asarray(arr.reshape(self.shape).any(axis=axes, keepdims=True))

    def spread(self, cls: npt.NDArray[np.bool_]) -> BoolArray:
        """A class-level array broadcast back to one value per valuation."""
        return np.broadcast_to(cls, self.shape).reshape(self.size)

    def _action(self, i: int) -> _ActionData | None:
        a = self.spec.actions[i]
        mask = self.spec.modifies_mask(a)
        axes = tuple(self.n - 1 - b for b in range(self.n) if mask >> b & 1)
        during = self.v(a.during) if a.during is not TRUE else None
        bad_t = self.domain & ~self.safe if during is None else self.domain & during & ~self.safe
        outcome = self.domain & self.v(a.effect)
        ok = ~self.any_class(bad_t, axes) & self.any_class(outcome, axes)
        candidate = self.legal & self.v(a.pre) & self.spread(ok)
        if not candidate.any():
            return None
        return _ActionData(i, mask, axes, candidate, outcome)

    def allowed_in(self, act: _ActionData, x: BoolArray) -> BoolArray:
        """Where ``act`` is allowed with respect to the set ``x``."""
        leaves = self.any_class(act.outcome & ~x, act.axes)
        return act.candidate & ~self.spread(leaves)

    # -- fixpoints -------------------------------------------------------------------------
    def safe_set(self, x: BoolArray, rank: npt.NDArray[np.int32], kind: npt.NDArray[np.int8],
                 round_: int) -> tuple[BoolArray, int]:
        """Greatest subset of ``x`` in which every state has an allowed action."""
        while True:
            has = np.zeros(self.size, dtype=np.bool_)
            for act in self.actions:
                has |= self.allowed_in(act, x)
            keep = x & has
            gone = x & ~keep
            if not gone.any():
                return x, round_
            round_ += 1
            rank[gone] = round_
            kind[gone] = 0
            x = keep

    def coreachable(self, x: BoolArray, target: BoolArray) -> BoolArray:
        """States of ``x`` from which ``target`` can be reached through allowed actions."""
        allowed = [(act, self.allowed_in(act, x)) for act in self.actions]
        reach = x & target
        while True:
            pre = np.zeros(self.size, dtype=np.bool_)
            for act, ok in allowed:
                pre |= ok & self.spread(self.any_class(act.outcome & reach, act.axes))
            new = x & pre & ~reach
            if not new.any():
                return reach
            reach = reach | new

    def supervisor(self) -> Supervisor:
        spec = self.spec
        rank = np.zeros(self.size, dtype=np.int32)
        kind = np.zeros(self.size, dtype=np.int8)
        x, round_ = self.safe_set(self.legal.copy(), rank, kind, 0)
        if spec.marked is not None:
            marked = self.v(spec.marked)
            while True:
                co = self.coreachable(x, marked)
                blocked = x & ~co
                if not blocked.any():
                    break
                round_ += 1
                rank[blocked] = round_
                kind[blocked] = 1
                x, round_ = self.safe_set(co, rank, kind, round_)
        init_expr = spec.initial if spec.initial is not None else TRUE
        init = self.domain & self.v(init_expr)
        if spec.initial is None:
            init &= self.safe
        start = init & x
        allowed = [(act, self.allowed_in(act, x)) for act in self.actions]
        reach = start.copy()
        frontier = start
        while frontier.any():
            img = np.zeros(self.size, dtype=np.bool_)
            for act, ok in allowed:
                img |= act.outcome & self.spread(self.any_class(frontier & ok, act.axes))
            frontier = img & ~reach
            reach |= frontier
        return self._extract(x, reach, start, init & ~x, allowed, rank, kind)

    def _extract(self, x: BoolArray, reach: BoolArray, start: BoolArray, unreal: BoolArray,
                 allowed: list[tuple[_ActionData, BoolArray]], rank: npt.NDArray[np.int32],
                 kind: npt.NDArray[np.int8]) -> Supervisor:
        states = np.flatnonzero(reach)
        per_state: dict[int, list[tuple[int, tuple[int, ...]]]] = {int(s): [] for s in states}
        for act, ok in allowed:
            idx = np.flatnonzero(ok & reach)
            if idx.size == 0:
                continue
            subs = _submasks(act.mask)
            base = idx & ~act.mask
            cand = base[:, None] | subs[None, :]
            hit = act.outcome[cand]
            intern: dict[int, tuple[int, ...]] = {}
            for row, s in enumerate(idx.tolist()):
                b = int(base[row])
                succ = intern.get(b)
                if succ is None:
                    succ = tuple(sorted(int(t) for t in cand[row][hit[row]]))
                    intern[b] = succ
                per_state[s].append((act.index, succ))
        removed_idx = np.flatnonzero(self.legal & ~x)
        kinds: tuple[RemovalKind, RemovalKind] = ("deadlock", "blocking")
        removed = tuple(Removal(int(s), int(rank[s]), kinds[int(kind[s])])
                        for s in removed_idx)
        return Supervisor(
            spec=self.spec,
            states=tuple(int(s) for s in states),
            initial=tuple(int(s) for s in np.flatnonzero(start)),
            edges=tuple(tuple(per_state[int(s)]) for s in states),
            removed=removed,
            unrealizable=tuple(int(s) for s in np.flatnonzero(unreal)),
            legal_count=int(self.legal.sum()),
            safe_count=int(x.sum()),
            engine="explicit",
        )


def _submasks(mask: int) -> npt.NDArray[np.int64]:
    """Every submask of ``mask`` (including 0 and ``mask``), ascending."""
    bits = [1 << b for b in range(mask.bit_length()) if mask >> b & 1]
    subs = np.zeros(1, dtype=np.int64)
    for b in bits:
        subs = np.concatenate([subs, subs | b])
    return np.sort(subs)
