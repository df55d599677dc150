"""The estimated transition model: counts of observed outcomes per (state, action).

Counts ``N(s, a, s')`` and reward sums per (s, a) give ``P̂(s'|s, a) = N(s, a, s') / N(s, a)``
and ``R̂(s, a)``. A fall is the outcome ``FALL`` (−1, terminal). Every observed outcome
outside the supervisor's predicted set ``S(s, a)`` is recorded as a *model violation*.

Storage is array-backed (grown by doubling) so that value iteration over the model is a few
vectorised numpy operations per sweep.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from typing import Any

import numpy as np

FALL = -1


def _grow(a: np.ndarray, n: int) -> np.ndarray:
    if n <= a.shape[0]:
        return a
    out = np.zeros((max(n, 2 * a.shape[0], 16), *a.shape[1:]), dtype=a.dtype)
    out[: a.shape[0]] = a
    return out


@dataclass(frozen=True)
class Violation:
    state: int
    action: int
    outcome: int
    count: int

    def to_dict(self) -> dict[str, int]:
        return {"state": self.state, "action": self.action, "outcome": self.outcome,
                "count": self.count}


class TransitionModel:
    """Counts of (state, action) → outcome over state bitmasks."""

    def __init__(self) -> None:
        self._pair: dict[tuple[int, int], int] = {}
        self._trans: dict[tuple[int, int], int] = {}
        self.pair_s = np.zeros(16, dtype=np.int64)
        self.pair_a = np.zeros(16, dtype=np.int64)
        self.pair_n = np.zeros(16, dtype=np.int64)
        self.pair_r = np.zeros(16, dtype=np.float64)
        self.tr_pair = np.zeros(16, dtype=np.int64)
        self.tr_s2 = np.zeros(16, dtype=np.int64)
        self.tr_n = np.zeros(16, dtype=np.int64)
        self.n_pairs = 0
        self.n_trans = 0
        self.violations: Counter[tuple[int, int, int]] = Counter()

    # -- updates ---------------------------------------------------------------------------
    def observe(self, s: int, a: int, s2: int, r: float,
                predicted: frozenset[int] | None = None) -> bool:
        """Count one transition; returns False when it violates ``predicted``."""
        key = (s, a)
        p = self._pair.get(key)
        if p is None:
            p = self.n_pairs
            self._pair[key] = p
            self.n_pairs += 1
            for name in ("pair_s", "pair_a", "pair_n", "pair_r"):
                setattr(self, name, _grow(getattr(self, name), self.n_pairs))
            self.pair_s[p], self.pair_a[p] = s, a
        self.pair_n[p] += 1
        self.pair_r[p] += r
        tk = (p, s2)
        t = self._trans.get(tk)
        if t is None:
            t = self.n_trans
            self._trans[tk] = t
            self.n_trans += 1
            for name in ("tr_pair", "tr_s2", "tr_n"):
                setattr(self, name, _grow(getattr(self, name), self.n_trans))
            self.tr_pair[t], self.tr_s2[t] = p, s2
        self.tr_n[t] += 1
        ok = predicted is None or s2 in predicted
        if not ok:
            self.violations[(s, a, s2)] += 1
        return ok

    # -- queries ---------------------------------------------------------------------------
    def count(self, s: int, a: int) -> int:
        p = self._pair.get((s, a))
        return 0 if p is None else int(self.pair_n[p])

    def mean_reward(self, s: int, a: int) -> float:
        p = self._pair.get((s, a))
        return 0.0 if p is None else float(self.pair_r[p] / self.pair_n[p])

    def outcomes(self, s: int, a: int) -> dict[int, float]:
        """P̂(· | s, a) as {outcome: probability} (empty if never tried)."""
        p = self._pair.get((s, a))
        if p is None:
            return {}
        n = float(self.pair_n[p])
        idx = np.nonzero(self.tr_pair[: self.n_trans] == p)[0]
        return {int(self.tr_s2[i]): float(self.tr_n[i]) / n for i in idx}

    def violation_list(self) -> list[Violation]:
        return [Violation(s, a, s2, c) for (s, a, s2), c in sorted(self.violations.items())]

    @property
    def n_observed(self) -> int:
        return int(self.pair_n[: self.n_pairs].sum())

    # -- persistence -----------------------------------------------------------------------
    def arrays(self) -> dict[str, np.ndarray]:
        v = sorted(self.violations.items())
        return {
            "model_pair_s": self.pair_s[: self.n_pairs].copy(),
            "model_pair_a": self.pair_a[: self.n_pairs].copy(),
            "model_pair_n": self.pair_n[: self.n_pairs].copy(),
            "model_pair_r": self.pair_r[: self.n_pairs].copy(),
            "model_tr_pair": self.tr_pair[: self.n_trans].copy(),
            "model_tr_s2": self.tr_s2[: self.n_trans].copy(),
            "model_tr_n": self.tr_n[: self.n_trans].copy(),
            "model_viol": np.array([[s, a, s2, c] for (s, a, s2), c in v],
                                   dtype=np.int64).reshape(-1, 4),
        }

    @classmethod
    def from_arrays(cls, d: Any) -> TransitionModel:
        m = cls()
        m.n_pairs = len(d["model_pair_s"])
        m.n_trans = len(d["model_tr_pair"])
        m.pair_s = _grow(np.array(d["model_pair_s"], dtype=np.int64), m.n_pairs)
        m.pair_a = _grow(np.array(d["model_pair_a"], dtype=np.int64), m.n_pairs)
        m.pair_n = _grow(np.array(d["model_pair_n"], dtype=np.int64), m.n_pairs)
        m.pair_r = _grow(np.array(d["model_pair_r"], dtype=np.float64), m.n_pairs)
        m.tr_pair = _grow(np.array(d["model_tr_pair"], dtype=np.int64), m.n_trans)
        m.tr_s2 = _grow(np.array(d["model_tr_s2"], dtype=np.int64), m.n_trans)
        m.tr_n = _grow(np.array(d["model_tr_n"], dtype=np.int64), m.n_trans)
        m._pair = {(int(m.pair_s[i]), int(m.pair_a[i])): i for i in range(m.n_pairs)}
        m._trans = {(int(m.tr_pair[i]), int(m.tr_s2[i])): i for i in range(m.n_trans)}
        for s, a, s2, c in np.asarray(d["model_viol"]).reshape(-1, 4):
            m.violations[(int(s), int(a), int(s2))] = int(c)
        return m

    @classmethod
    def merged(cls, models: list[TransitionModel]) -> TransitionModel:
        """Pool the counts of several runs (for a common evaluation model)."""
        out = cls()
        for m in models:
            for t in range(m.n_trans):
                p = int(m.tr_pair[t])
                s, a, s2 = int(m.pair_s[p]), int(m.pair_a[p]), int(m.tr_s2[t])
                n = int(m.tr_n[t])
                r_mean = float(m.pair_r[p] / m.pair_n[p])
                for _ in range(n):
                    out.observe(s, a, s2, r_mean)
        return out
