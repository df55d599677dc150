"""Learning speed: how many real activations until the greedy policy is good.

Each run stores greedy-policy snapshots (every ``snapshot_every`` activations). A snapshot
is scored by its *expected mean reward per step* over ``horizon`` activations, starting
from the states in proportion to how often they were acted in (over all the runs pooled),
computed exactly on an estimated transition model (by propagating the
state distribution — no extra robot activations). To compare methods fairly all runs of a
task are scored on one common model: the pooled counts of all the runs given. A pair the
model has never seen is treated as absorbing with reward 0 (unknown).

``activations_to_90`` is the first snapshot step from which the score stays at or above
90 % of the run's final score; ``activations_to_90_of_best`` the same against 90 % of the
best final score among the runs given (``None``: never).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any

import numpy as np

from supervisor.learning.rundir import load_checkpoint_arrays, read_config
from supervisor.learning.transitions import FALL, TransitionModel


class ModelIndex:
    """A transition model laid out for scoring many policies: its states numbered, each
    pair's source state and mean reward, each outcome's pair, target and probability
    (falls dropped: they end the episode)."""

    def __init__(self, model: TransitionModel) -> None:
        n_p, n_t = model.n_pairs, model.n_trans
        pair_s = model.pair_s[:n_p]
        tr_s2 = model.tr_s2[:n_t]
        self.states = np.unique(np.concatenate([pair_s, tr_s2[tr_s2 != FALL]]))
        self.pair_of = {(int(s), int(a)): p
                        for p, (s, a) in enumerate(zip(pair_s, model.pair_a[:n_p], strict=True))}
        self.pair_src = np.searchsorted(self.states, pair_s)
        self.pair_reward = model.pair_r[:n_p] / np.maximum(model.pair_n[:n_p], 1)
        tr_pair = model.tr_pair[:n_t]
        keep = tr_s2 != FALL
        self.tr_pair = tr_pair[keep]
        self.tr_dst = np.searchsorted(self.states, tr_s2[keep])
        self.tr_prob = (model.tr_n[:n_t] / model.pair_n[tr_pair])[keep]

    def distribution(self, start: int | dict[int, float]) -> np.ndarray:
        """``start`` (a state or {state: probability}) as a vector over the model's states;
        states the model does not know carry no reward, so they are left out."""
        dist = np.zeros(self.states.size)
        for s, p in (start.items() if isinstance(start, dict) else [(start, 1.0)]):
            i = int(np.searchsorted(self.states, s))
            if i < self.states.size and self.states[i] == s:
                dist[i] += p
        return dist

    def score(self, policy: dict[int, int], start: np.ndarray, horizon: int = 200) -> float:
        """Expected mean reward per step of the deterministic ``policy`` over ``horizon``
        steps from the state distribution ``start`` (see :func:`policy_score`)."""
        chosen = np.zeros(self.pair_src.size, dtype=bool)
        for key in policy.items():
            p = self.pair_of.get(key)
            if p is not None:
                chosen[p] = True
        reward = np.zeros(self.states.size)
        reward[self.pair_src[chosen]] = self.pair_reward[chosen]
        sel = chosen[self.tr_pair]
        src = self.pair_src[self.tr_pair[sel]]
        dst, w = self.tr_dst[sel], self.tr_prob[sel]
        dist: np.ndarray = start.astype(np.float64, copy=True)
        total = 0.0
        for _ in range(horizon):
            total += float(dist @ reward)
            dist = np.bincount(dst, weights=dist[src] * w, minlength=self.states.size)
            if not dist.any():
                break
        return total / horizon


def policy_score(policy: dict[int, int], model: TransitionModel, start: int | dict[int, float],
                 horizon: int = 200) -> float:
    """Expected mean reward per step of a deterministic policy on ``model`` from a start
    state or a start distribution {state: probability}: the state distribution is pushed
    through the policy's estimated transitions; a state whose action the model has never
    seen (or a fall) ends the walk with reward 0."""
    index = ModelIndex(model)
    return index.score(policy, index.distribution(start), horizon)


@dataclass(frozen=True)
class SpeedResult:
    run: str
    method: str
    seed: int
    steps: list[int]
    scores: list[float]
    final: float
    activations_to_90: int | None
    activations_to_90_of_best: int | None = None

    def to_dict(self) -> dict[str, Any]:
        return {"run": self.run, "method": self.method, "seed": self.seed,
                "final_score": self.final, "activations_to_90": self.activations_to_90,
                "activations_to_90_of_best": self.activations_to_90_of_best,
                "curve": [[t, s] for t, s in zip(self.steps, self.scores, strict=True)]}


def visit_distribution(model: TransitionModel) -> dict[int, float]:
    """How often each state was acted in, over all the model's experience (normalised)."""
    n = model.pair_n[: model.n_pairs].astype(float)
    out: dict[int, float] = {}
    for s, c in zip(model.pair_s[: model.n_pairs], n, strict=True):
        out[int(s)] = out.get(int(s), 0.0) + float(c)
    total = sum(out.values()) or 1.0
    return {s: c / total for s, c in out.items()}


def run_model(run_dir: str | os.PathLike[str]) -> TransitionModel:
    return TransitionModel.from_arrays(load_checkpoint_arrays(run_dir))


def learning_speed(run_dirs: list[str], horizon: int = 200,
                   model: TransitionModel | None = None) -> list[SpeedResult]:
    """Score every run's snapshots on one pooled model (``model``, or the pooled counts of
    the runs). Runs with different memories or features have different learner states, so
    they are pooled and scored separately."""
    if model is None:
        groups: dict[tuple[str, str], list[str]] = {}
        for d in run_dirs:
            c = read_config(d)
            groups.setdefault((c.memory, c.feature), []).append(d)
        if len(groups) > 1:
            scored = {r.run: r for g in groups.values() for r in learning_speed(g, horizon)}
            return [scored[str(d)] for d in run_dirs]
        model = TransitionModel.merged([run_model(d) for d in run_dirs])
    index = ModelIndex(model)
    start = index.distribution(visit_distribution(model))
    out: list[SpeedResult] = []
    for d in run_dirs:
        cfg = read_config(d)
        ck = load_checkpoint_arrays(d)
        states = [int(x) for x in ck["row_states"]]
        steps = [int(x) for x in ck["snap_t"]]
        scores = []
        for snap in ck["snaps"]:
            pol = {s: int(a) for s, a in zip(states, snap, strict=False) if a >= 0}
            scores.append(index.score(pol, start, horizon))
        final = scores[-1] if scores else 0.0
        t90 = _stays_above(steps, scores, 0.9 * final) if scores and final > 0 else None
        out.append(SpeedResult(str(d), cfg.method, cfg.seed, steps, scores, final, t90))
    best = max((r.final for r in out), default=0.0)
    return [SpeedResult(r.run, r.method, r.seed, r.steps, r.scores, r.final,
                        r.activations_to_90, _stays_above(r.steps, r.scores, 0.9 * best)
                        if best > 0 else None) for r in out]


def _stays_above(steps: list[int], scores: list[float], level: float) -> int | None:
    ok = np.asarray(scores) >= level
    for i in range(len(ok)):
        if ok[i:].all():
            return steps[i]
    return None


def model_optimal_policy(model: TransitionModel, gamma: float = 0.95, min_count: int = 1,
                         sweeps: int = 400) -> dict[int, int]:
    """The greedy policy of value iteration on ``model`` over pairs tried ≥ ``min_count``."""
    by_state: dict[int, list[int]] = {}
    for p in range(model.n_pairs):
        if model.pair_n[p] >= min_count:
            by_state.setdefault(int(model.pair_s[p]), []).append(p)
    outs: dict[int, list[tuple[int, float]]] = {p: [] for ps in by_state.values() for p in ps}
    for t in range(model.n_trans):
        p = int(model.tr_pair[t])
        if p in outs:
            outs[p].append((int(model.tr_s2[t]), float(model.tr_n[t] / model.pair_n[p])))
    reward = {p: float(model.pair_r[p] / model.pair_n[p]) for p in outs}
    value = dict.fromkeys(by_state, 0.0)
    q: dict[int, float] = {}
    for _ in range(sweeps):
        q = {p: reward[p] + gamma * sum(w * value.get(s2, 0.0) for s2, w in outs[p]
                                        if s2 != FALL) for p in outs}
        value = {s: max(q[p] for p in ps) for s, ps in by_state.items()}
    return {s: int(model.pair_a[max(ps, key=lambda p: q[p])]) for s, ps in by_state.items()}
