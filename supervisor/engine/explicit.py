"""The explicit engine: every valuation at once, as numpy boolean arrays of length ``2**n``.

Frames are handled with bit tricks on the index: "some valuation that agrees with
``s`` outside the modified predicates ``M``" is an OR over each bit ``b`` of ``M``,
done as a contiguous ``reshape(-1, 2, 2**b)`` reduction (highest bit first), which
leaves one entry per *frame class*; spreading a class value back inserts the bits
again (lowest first) with a broadcast. No per-state Python loop runs until the
(reachable) automaton is extracted.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from supervisor.automaton import Removal, RemovalKind, Supervisor
from supervisor.engine import ENGINE_LIMITS
from supervisor.errors import EngineLimitError
from supervisor.ir import TRUE, Spec
from supervisor.logic.valuations import BoolArray, Valuations

MAX_PREDICATES = ENGINE_LIMITS["explicit"]
SMALL = 14  # up to 2**14 valuations, spread frame classes by gather
CUBE_LIMIT = 12  # up to 2**12 valuations, reduce frame classes in one numpy call
MAX_WORK = 2**35  # valuations × actions; beyond this the explicit engine is not the right tool


@dataclass
class _ActionData:
    index: int
    mask: int
    bits: tuple[int, ...]
    candidate: BoolArray  # pre ∧ legal ∧ transients safe ∧ some outcome, per valuation
    outcome: BoolArray  # domain ∧ effect, per valuation


class ExplicitEngine:
    """Vectorised explicit-state synthesis (up to :data:`MAX_PREDICATES` predicates)."""

    name = "explicit"
    max_predicates = MAX_PREDICATES

    def synthesize(self, spec: Spec) -> Supervisor:
        return _Run(spec).supervisor()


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
        self.v = Valuations(spec.predicate_names)
        self._class_index: dict[tuple[int, ...], npt.NDArray[np.int64]] = {}
        self.domain = self._all(c.expr for c in spec.domain)
        self.safe = self._all(c.expr for c in spec.safety)
        self.legal = self.domain & self.safe
        self.unsafe_domain = self.domain & ~self.safe
        self.actions: list[_ActionData] = []
        for i in range(len(spec.actions)):
            act = self._action(i)
            if act is not None:
                self.actions.append(act)
            self.v.clear()  # per-action formulas are not shared: bound the cache

    def _all(self, exprs: object) -> BoolArray:
        out = np.ones(self.size, dtype=np.bool_)
        for e in exprs:  # type: ignore[attr-defined]
            out &= self.v(e)
        return out

    @staticmethod
    def any_class(arr: BoolArray, bits: tuple[int, ...]) -> BoolArray:
        """For each frame class (valuations equal outside ``bits``): is any element true?

        The result is indexed by the valuation with ``bits`` deleted.
        """
        n = arr.size.bit_length() - 1
        if bits and n <= CUBE_LIMIT:
            # small tables: one reduction over the axes of ``bits`` of the valuations viewed
            # as a 2×…×2 array (axis k is bit n-1-k) costs less than a halving per bit
            # (measured: compile of specs/quadruped.toml 29 -> 23 ms); for large tables numpy's
            # multi-axis reduction is up to 10× slower than the halvings
            cube = arr.reshape((2,) * n)
            out: BoolArray = np.asarray(cube.any(axis=tuple(n - 1 - b for b in bits)))
            return out.reshape(-1)
        x = arr
        for b in reversed(bits):  # highest bit first keeps lower positions intact
            lo = 1 << b
            y = x.reshape(-1, 2, lo)
            x = (y[:, 0, :] | y[:, 1, :]).reshape(-1)
        return x

    def spread(self, cls: BoolArray, bits: tuple[int, ...]) -> BoolArray:
        """A class-level array (from :meth:`any_class`) back to one value per valuation."""
        if not bits:
            return cls
        if self.n <= SMALL:  # few valuations: one gather beats a chain of broadcasts
            index = self._class_index.get(bits)
            if index is None:
                index = _class_index(self.n, bits)
                self._class_index[bits] = index
            return cls[index]
        x = cls
        for b in bits:  # lowest bit first
            lo = 1 << b
            x = np.broadcast_to(x.reshape(-1, 1, lo), (x.size // lo, 2, lo)).reshape(-1)
        return x

    def _action(self, i: int) -> _ActionData | None:
        a = self.spec.actions[i]
        mask = self.spec.modifies_mask(a)
        bits = tuple(b for b in range(self.n) if mask >> b & 1)
        bad_t = self.unsafe_domain if a.during is TRUE else self.unsafe_domain & self.v(a.during)
        outcome = self.domain if a.effect is TRUE else self.domain & self.v(a.effect)
        ok = ~self.any_class(bad_t, bits) & self.any_class(outcome, bits)
        if not ok.any():
            return None
        candidate = self.legal & self.spread(ok, bits)
        if a.pre is not TRUE:
            candidate &= self.v(a.pre)
        if not candidate.any():
            return None
        return _ActionData(i, mask, bits, candidate, outcome)

    def allowed_in(self, act: _ActionData, x: BoolArray) -> BoolArray:
        """Where ``act`` is allowed with respect to the set ``x``."""
        leaves = self.any_class(act.outcome & ~x, act.bits)
        return act.candidate & ~self.spread(leaves, act.bits)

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
        allowed = [(act, ok) for act in self.actions if (ok := self.allowed_in(act, x)).any()]
        reach = x & target
        changed = True
        while changed:
            changed = False
            for act, ok in allowed:
                hit = self.any_class(act.outcome & reach, act.bits)
                if not hit.any():
                    continue
                new = ok & self.spread(hit, act.bits) & ~reach
                if new.any():
                    reach |= new
                    changed = True
        return reach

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
        allowed = [(act, ok) for act in self.actions if (ok := self.allowed_in(act, x)).any()]
        reach = start.copy()
        changed = bool(reach.any())
        while changed:  # chaotic iteration: each action sees what the previous ones added
            changed = False
            for act, ok in allowed:
                src = self.any_class(reach & ok, act.bits)
                if not src.any():
                    continue
                img = act.outcome & self.spread(src, act.bits)
                if (img & ~reach).any():
                    reach |= img
                    changed = True
        return self._extract(x, reach, start, init & ~x, allowed, rank, kind)

    def _extract(self, x: BoolArray, reach: BoolArray, start: BoolArray, unreal: BoolArray,
                 allowed: list[tuple[_ActionData, BoolArray]], rank: npt.NDArray[np.int32],
                 kind: npt.NDArray[np.int8]) -> Supervisor:
        states = np.flatnonzero(reach)
        n_actions = len(self.spec.actions)
        matrix = np.zeros((states.size, max(n_actions, 1)), dtype=np.bool_)
        for act, ok in allowed:
            matrix[:, act.index] = ok[states]
        packed = np.packbits(matrix, axis=1, bitorder="little")
        masks = tuple(int.from_bytes(row.tobytes(), "little") for row in packed)
        removed_idx = np.flatnonzero(self.legal & ~x)
        kinds: tuple[RemovalKind, RemovalKind] = ("deadlock", "blocking")
        removed = tuple(Removal(int(s), int(rank[s]), kinds[int(kind[s])])
                        for s in removed_idx)
        return Supervisor(
            spec=self.spec,
            states=tuple(int(s) for s in states),
            initial=tuple(int(s) for s in np.flatnonzero(start)),
            allowed_masks=masks,
            removed=removed,
            unrealizable=tuple(int(s) for s in np.flatnonzero(unreal)),
            legal_count=int(self.legal.sum()),
            safe_count=int(x.sum()),
            engine="explicit",
        )


def _class_index(n: int, bits: tuple[int, ...]) -> npt.NDArray[np.int64]:
    """For every valuation, the index of its frame class (the valuation with ``bits`` deleted)."""
    idx = np.arange(1 << n, dtype=np.int64)
    out = np.zeros(1 << n, dtype=np.int64)
    j = 0
    for b in range(n):
        if b in bits:
            continue
        out |= ((idx >> b) & 1) << j
        j += 1
    return out
