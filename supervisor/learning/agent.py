"""Tabular Q-learning over supervised states and allowed actions, plus model-based planning.

* ``q`` (baseline, the paper): after each activation
  ``Q(s,a) += α (r + γ max_{a'∈A(s')} Q(s',a') − Q(s,a))`` with
  ``α = max(alpha, 1 / N(s,a))`` (a running mean at first, then a constant step);
  a fall is terminal (no bootstrap).
* ``dyna`` (model-based): the same update, then ``sweeps`` synchronous sweeps of value
  iteration on the estimated model for every (s, a) tried so far,
  ``Q(s,a) ← R̂(s,a) + γ Σ_{s'} P̂(s'|s,a) max_{a'∈A(s')} Q(s',a')`` — Dyna-Q with full
  expected backups over the whole model instead of sampled ones (deterministic, and cheap:
  a few numpy operations over the tried pairs).

Untried allowed actions keep Q = ``q0``. ``A(s)`` comes from the
:class:`~supervisor.learning.gate.Gate` (the supervisor), or is every action in the ablation. The
learner's states are DEDS states, or with a one-step memory (:mod:`.memory`) integer keys
of (DEDS state, previous action) - the table does not care which.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from supervisor.learning.gate import Gate
from supervisor.learning.memory import MemoryGate
from supervisor.learning.schedule import boltzmann_choice
from supervisor.learning.transitions import FALL, TransitionModel, _grow

METHODS = ("q", "dyna", "random")


@dataclass(frozen=True)
class LearnerParams:
    method: str = "q"
    alpha: float = 0.1
    gamma: float = 0.9
    sweeps: int = 3
    q0: float = 0.0  # initial Q of every (state, action): > 0 is optimism, which drives
    # exploration towards untried actions (they look good until tried)

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, not {self.method!r}")
        if not (0.0 < self.alpha <= 1.0 and 0.0 <= self.gamma < 1.0):
            raise ValueError("need 0 < alpha <= 1 and 0 <= gamma < 1")


class QLearner:
    """Q-table over rows (one per state seen or supervised) × all actions."""

    def __init__(self, gate: Gate | MemoryGate, params: LearnerParams) -> None:
        self.gate = gate
        self.params = params
        self.n_actions = gate.n_actions
        self.rows: dict[int, int] = {}
        self.row_states = np.zeros(16, dtype=np.int64)
        self.q = np.zeros((16, self.n_actions), dtype=np.float64)
        self.mask = np.zeros((16, self.n_actions), dtype=bool)
        self.n_rows = 0
        self.model = TransitionModel()
        self._pr = np.zeros(0, dtype=np.int64)  # plan(): row of each model pair
        self._trr = np.zeros(0, dtype=np.int64)  # plan(): row of each model outcome
        for s in gate.states:
            self.row(s)

    def row(self, s: int) -> int:
        r = self.rows.get(s)
        if r is None:
            r = self.n_rows
            self.n_rows += 1
            self.rows[s] = r
            self.row_states = _grow(self.row_states, self.n_rows)
            self.q = _grow(self.q, self.n_rows)
            self.mask = _grow(self.mask, self.n_rows)
            self.row_states[r] = s
            self.mask[r] = self.gate.mask_of(s)
            self.q[r] = self.params.q0
        return r

    # -- acting ----------------------------------------------------------------------------
    def select(self, s: int, tau: float, u: float) -> int:
        """An allowed action: Boltzmann at temperature ``tau`` (0: greedy); ``random``
        method: uniform. ``u`` is the one uniform random number consumed."""
        allowed = self.gate.allowed_array(s)
        if allowed.size == 0:
            raise ValueError(f"no action is allowed in state {s}")
        if self.params.method == "random":
            return int(allowed[min(int(u * allowed.size), allowed.size - 1)])
        r = self.row(s)
        qa = self.q[r, allowed]
        return int(allowed[boltzmann_choice(qa, tau, u)])

    def greedy(self, s: int) -> int:
        return self.select(s, 0.0, 0.0)

    def peek_greedy(self, s: int, allowed: np.ndarray) -> int:
        """The greedy choice among ``allowed`` without touching the table (a state not seen
        yet gets no row: every action still has ``q0``, so the first is the argmax)."""
        r = self.rows.get(s)
        if r is None:
            return int(allowed[0])
        return int(allowed[int(np.argmax(self.q[r, allowed]))])

    def value(self, s2: int) -> float:
        if s2 == FALL:
            return 0.0
        allowed = self.gate.allowed_array(s2)
        if allowed.size == 0:
            return 0.0
        r = self.row(s2)
        return float(self.q[r, allowed].max())

    # -- learning --------------------------------------------------------------------------
    def learn(self, s: int, a: int, r: float, s2: int, predicted: frozenset[int] | None) -> bool:
        """Count the transition, update Q (and plan for ``dyna``); returns whether the
        outcome was predicted. ``s2 == FALL`` for a fall (terminal)."""
        ok = self.model.observe(s, a, s2, r, predicted)
        if self.params.method == "random":
            return ok
        row = self.row(s)
        n = self.model.count(s, a)
        alpha = max(self.params.alpha, 1.0 / n)
        target = r + self.params.gamma * self.value(s2)
        self.q[row, a] += alpha * (target - self.q[row, a])
        if self.params.method == "dyna":
            self.plan(self.params.sweeps)
        return ok

    def plan(self, sweeps: int) -> None:
        """``sweeps`` synchronous value-iteration sweeps over the tried (s, a) pairs."""
        m = self.model
        if m.n_pairs == 0 or sweeps <= 0:
            return
        # row indices of the model's pairs and outcomes, extended incrementally
        if self._pr.size < m.n_pairs:
            extra = [self.row(int(s)) for s in m.pair_s[self._pr.size: m.n_pairs]]
            self._pr = np.concatenate([self._pr, np.asarray(extra, dtype=np.int64)])
        if self._trr.size < m.n_trans:
            extra = [0 if int(x) == FALL else self.row(int(x))
                     for x in m.tr_s2[self._trr.size: m.n_trans]]
            self._trr = np.concatenate([self._trr, np.asarray(extra, dtype=np.int64)])
        pr, tr_row = self._pr, self._trr
        pa = m.pair_a[: m.n_pairs]
        rmean = m.pair_r[: m.n_pairs] / m.pair_n[: m.n_pairs]
        term = m.tr_s2[: m.n_trans] == FALL
        w = m.tr_n[: m.n_trans].astype(np.float64)
        tp = m.tr_pair[: m.n_trans]
        nr = self.n_rows
        q = self.q[:nr]
        mask = self.mask[:nr]
        has = mask.any(axis=1)
        g = self.params.gamma
        for _ in range(sweeps):
            v = np.where(mask, q, -np.inf).max(axis=1)
            v[~has] = 0.0
            ev = v[tr_row]
            ev[term] = 0.0
            exp = np.bincount(tp, weights=w * ev, minlength=m.n_pairs) / m.pair_n[: m.n_pairs]
            q[pr, pa] = rmean + g * exp

    def policy(self) -> np.ndarray:
        """Greedy action per row (−1 where nothing is allowed)."""
        nr = self.n_rows
        q = np.where(self.mask[:nr], self.q[:nr], -np.inf)
        out: np.ndarray = np.argmax(q, axis=1).astype(np.int64)
        out[~self.mask[:nr].any(axis=1)] = -1
        return out

    # -- persistence -----------------------------------------------------------------------
    def arrays(self) -> dict[str, np.ndarray]:
        d: dict[str, Any] = {
            "q": self.q[: self.n_rows].copy(),
            "row_states": self.row_states[: self.n_rows].copy(),
        }
        d.update(self.model.arrays())
        return d

    def load_arrays(self, d: Any) -> None:
        states = np.asarray(d["row_states"], dtype=np.int64)
        for s in states:
            self.row(int(s))
        if [self.rows[int(s)] for s in states] != list(range(len(states))):
            raise ValueError("checkpoint rows do not match the learner's state order")
        self.q[: len(states)] = np.asarray(d["q"], dtype=np.float64)
        self.model = TransitionModel.from_arrays(d)
        self._pr = np.zeros(0, dtype=np.int64)
        self._trr = np.zeros(0, dtype=np.int64)
