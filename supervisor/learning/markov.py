"""Is a learner's state Markov? A test of whether the outcome of (state, action) depends on
what came before, from the activations of learning runs.

A learner on the DEDS state assumes that the outcome of an action depends on the state
and the action only. The test takes every logged activation that follows another one (not
across a reset), groups them by (state, action), and asks whether the outcome depends on
the *context*, the previous action or the previous state, within the groups:

* the statistic is the likelihood-ratio (G) statistic of independence of outcome and
  context, summed over the groups, and its plug-in conditional mutual information
  ``I(outcome; context | state, action) = G / (2 N ln 2)`` bits;
* the null distribution comes from permutations: the outcomes are shuffled among the
  activations of each group, which keeps every group's outcome and context counts and
  destroys any dependence between them. ``p`` is the fraction of permutations with a
  statistic at least the observed one (with the usual +1 correction), and ``excess`` the
  observed information minus its mean under the permutations (the plug-in estimate's
  bias: small samples look dependent by chance).

``window`` restricts the test to the activations ``t`` with ``first <= t < last`` (``last``
``None``: to the end), e.g. the exploring part of a trial or its greedy tail.

The outcome is the successor state (``"state"``), the activation's reward binned into
terciles over the runs (``"reward"``: whether the step went well, poorly or in between),
or both.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any, Literal

import numpy as np

from supervisor.learning.rundir import read_log

Context = Literal["action", "state"]
Outcome = Literal["state", "reward", "both"]
CONTEXTS: tuple[Context, ...] = ("action", "state")
OUTCOMES: tuple[Outcome, ...] = ("state", "reward", "both")


@dataclass(frozen=True)
class MarkovTest:
    """The result of :func:`markov_test` (JSON-able with :meth:`to_dict`)."""

    context: str
    outcome: str
    samples: int
    groups: int
    tested_groups: int
    g: float
    bits: float
    null_bits: float
    excess_bits: float
    p_value: float
    permutations: int
    window: Window | None = None  # the activations tested (None: all)
    #: groups with at least ``min_samples`` activations, and those of them whose outcome
    #: never varies or that always follow the same context: why a group is not tested (a
    #: process whose every outcome is the same, or whose every state is reached one way
    #: only, cannot show a dependence on the history)
    sampled_groups: int = 0
    single_outcome_groups: int = 0
    single_context_groups: int = 0
    #: the reward's tercile cuts, and the effect size of the history on the reward: the
    #: largest difference between a group's mean rewards after two of its contexts (each
    #: seen at least ``min_samples`` times), in reward units. A test of terciles splits
    #: any spread, even a physics robot's noise around one value; the gap says how much
    #: the history moves what a (state, action) earns
    reward_cuts: tuple[float, float] = (0.0, 0.0)
    reward_gap: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @property
    def markov(self) -> bool:
        """Whether the test does not reject independence at the 1 % level."""
        return self.p_value >= 0.01


#: activations ``first <= t < last``; ``last`` None: to the end of the run
Window = tuple[int, int | None]


def check_window(window: Window | None) -> None:
    """Raise ValueError unless ``window`` is None or ``(first, last)`` with
    ``0 <= first < last`` (``last`` may be None)."""
    if window is None:
        return
    first, last = window
    if first < 0 or (last is not None and last <= first):
        raise ValueError(f"window {first}:{'' if last is None else last}: needs 0 <= FIRST "
                         "< LAST (activations FIRST <= t < LAST; LAST empty for the end)")


def transitions(rows: Sequence[dict[str, Any]], context: Context = "action",
                window: Window | None = None) -> np.ndarray:
    """(state, action, context, successor, reward) of every activation that follows
    another in the same episode (and lies in ``window``), as a float array of shape
    (n, 5). The context of the window's first activation is the one before it."""
    check_window(window)
    first, last = window if window is not None else (0, None)
    out: list[tuple[float, float, float, float, float]] = []
    prev: dict[str, Any] | None = None
    for i, row in enumerate(rows):
        t = int(row.get("t", i))
        inside = t >= first and (last is None or t < last)
        if inside and prev is not None and not prev["reset"] and "error" not in row:
            c = prev["a"] if context == "action" else prev["s"]
            out.append((row["s"], row["a"], c, row["s2"], row["r"]))
        prev = None if "error" in row else row
    return np.array(out, dtype=np.float64).reshape(-1, 5)


def _codes(*cols: np.ndarray) -> np.ndarray:
    """One integer code per distinct row of the columns."""
    stacked = np.stack(cols, axis=1)
    _, inv = np.unique(stacked, axis=0, return_inverse=True)
    return np.asarray(inv, dtype=np.int64).reshape(-1)


def g_statistic(group: np.ndarray, ctx: np.ndarray, out: np.ndarray) -> float:
    """Σ over groups of 2 Σ n_co ln(n_co n / (n_c n_o)): the G statistic of independence of
    ``out`` and ``ctx`` within each ``group`` (codes, one per sample)."""
    if group.size == 0:
        return 0.0
    gco = _codes(group, ctx, out)
    n_gco = np.bincount(gco)
    # the group, context and outcome of each distinct (g, c, o)
    first = np.zeros(n_gco.size, dtype=np.int64)
    first[gco] = np.arange(gco.size)
    n_g = np.bincount(group)
    gc = _codes(group, ctx)
    go = _codes(group, out)
    n_gc = np.bincount(gc)
    n_go = np.bincount(go)
    terms = n_gco * np.log(n_gco * n_g[group[first]] / (n_gc[gc[first]] * n_go[go[first]]))
    return float(2.0 * terms.sum())


@dataclass(frozen=True)
class _Prepared:
    """The tested activations: per sample its group, context and outcome codes, and its
    original (state, action, context, successor, reward tercile)."""

    group: np.ndarray
    ctx: np.ndarray
    out: np.ndarray
    rows: np.ndarray  # (n, 5): state, action, context, successor, reward tercile
    groups: int
    tested: int
    sampled: int = 0  # groups with at least min_samples activations
    single: int = 0  # of them, those with one outcome
    one_context: int = 0  # of them, those with one context
    cuts: tuple[float, float] = (0.0, 0.0)
    gap: float = 0.0


def reward_gap(data: np.ndarray, min_samples: int) -> float:
    """The largest difference between the mean rewards of one (state, action) after two
    of its contexts, each seen at least ``min_samples`` times (``data``: rows of
    :func:`transitions`)."""
    if data.shape[0] == 0:
        return 0.0
    gc = _codes(data[:, 0], data[:, 1], data[:, 2])
    n = np.bincount(gc)
    mean = np.bincount(gc, weights=data[:, 4]) / n
    first = np.zeros(n.size, dtype=np.int64)
    first[gc] = np.arange(gc.size)
    group = _codes(data[first, 0], data[first, 1])
    ok = n >= min_samples
    if not ok.any():
        return 0.0
    hi = np.full(int(group.max()) + 1, -np.inf)
    lo = np.full(int(group.max()) + 1, np.inf)
    np.maximum.at(hi, group[ok], mean[ok])
    np.minimum.at(lo, group[ok], mean[ok])
    both = np.isfinite(hi) & np.isfinite(lo)
    return float((hi[both] - lo[both]).max()) if both.any() else 0.0


def _prepare(runs: Sequence[str], context: Context, outcome: Outcome,
             min_samples: int, window: Window | None = None) -> _Prepared:
    if context not in CONTEXTS:
        raise ValueError(f"context must be one of {', '.join(CONTEXTS)}, not {context!r}")
    if outcome not in OUTCOMES:
        raise ValueError(f"outcome must be one of {', '.join(OUTCOMES)}, not {outcome!r}")
    parts = [transitions(read_log(r), context, window) for r in runs]
    data = np.concatenate(parts) if parts else np.zeros((0, 5))
    # pooled: the same (state, action) asks the same question in every run
    n_all = data.shape[0]
    group_all = _codes(data[:, 0], data[:, 1]) if n_all else np.zeros(0, dtype=np.int64)
    cuts = np.quantile(data[:, 4], [1 / 3, 2 / 3]) if n_all else np.zeros(2)
    rbin = np.searchsorted(cuts, data[:, 4], side="right").astype(np.float64)
    if outcome == "state":
        out_all = data[:, 3]
    else:
        out_all = rbin if outcome == "reward" else _codes(data[:, 3], rbin).astype(np.float64)
    ctx_all = data[:, 2]
    # keep the groups with enough samples, two contexts and two outcomes: only they can
    # show a dependence
    groups = int(group_all.max() + 1) if n_all else 0

    def distinct(col: np.ndarray) -> np.ndarray:
        """How many distinct values of ``col`` each group has."""
        pairs = np.unique(np.stack([group_all, _codes(col)], axis=1), axis=0)
        return np.bincount(pairs[:, 0], minlength=groups)

    if n_all:
        big = np.bincount(group_all, minlength=groups) >= min_samples
        outs, ctxs = distinct(out_all), distinct(ctx_all)
        ok = big & (ctxs > 1) & (outs > 1)
        sampled, single = int(big.sum()), int((big & (outs == 1)).sum())
        one_context = int((big & (ctxs == 1)).sum())
    else:
        ok = np.zeros(0, dtype=bool)
        sampled = single = one_context = 0
    keep = ok[group_all] if n_all else np.zeros(0, dtype=bool)
    tested = int(ok.sum())
    group = _codes(group_all[keep]) if keep.any() else np.zeros(0, dtype=np.int64)
    ctx = _codes(ctx_all[keep]) if keep.any() else np.zeros(0, dtype=np.int64)
    out = _codes(out_all[keep]) if keep.any() else np.zeros(0, dtype=np.int64)
    rows = np.column_stack([data[:, :4], rbin])[keep] if n_all else np.zeros((0, 5))
    return _Prepared(group, ctx, out, rows, groups, tested, sampled, single, one_context,
                     (float(cuts[0]), float(cuts[1])), reward_gap(data, min_samples))


def markov_test(runs: Sequence[str], *, context: Context = "action",
                outcome: Outcome = "state", permutations: int = 200,
                min_samples: int = 10, seed: int = 0,
                window: Window | None = None) -> MarkovTest:
    """Test the runs' logs for dependence of the outcome on the context (module doc)."""
    prep = _prepare(runs, context, outcome, min_samples, window)
    group, ctx, out, groups, tested = prep.group, prep.ctx, prep.out, prep.groups, prep.tested
    n = int(group.size)
    g_obs = g_statistic(group, ctx, out)
    rng = np.random.default_rng(seed)
    null: list[float] = []
    order = np.argsort(group, kind="stable")
    sorted_group = group[order]
    for _ in range(permutations):
        # shuffle the outcomes among each group's samples: sort by (group, random key)
        key = rng.random(n)
        perm = np.lexsort((key, sorted_group))
        shuffled = np.empty_like(out)
        shuffled[order] = out[order][perm]
        null.append(g_statistic(group, ctx, shuffled))
    scale = 2.0 * n * math.log(2.0) if n else 1.0
    null_arr = np.array(null)
    p = float((1 + np.sum(null_arr >= g_obs - 1e-9)) / (1 + permutations)) if n else 1.0
    bits = g_obs / scale
    null_bits = float(null_arr.mean() / scale) if null else 0.0
    return MarkovTest(context, outcome, n, groups, tested, round(g_obs, 4), round(bits, 6),
                      round(null_bits, 6), round(bits - null_bits, 6), round(p, 6),
                      permutations, window, prep.sampled, prep.single, prep.one_context,
                      (round(prep.cuts[0], 6), round(prep.cuts[1], 6)), round(prep.gap, 6))


@dataclass(frozen=True)
class ContextOutcomes:
    """One context of a group: how often it came before, and what followed it."""

    context: int  # the previous action or state
    samples: int
    #: (successor state, reward tercile 0-2, count), most frequent first
    outcomes: tuple[tuple[int, int, int], ...]


@dataclass(frozen=True)
class GroupDependence:
    """How much one (state, action) group adds to the test's statistic, and why."""

    state: int
    action: int
    samples: int
    g: float
    share: float  # of the statistic summed over the tested groups
    bits: float  # the group's part of I(outcome; context | state, action), in bits
    contexts: tuple[ContextOutcomes, ...]  # most frequent first

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def markov_groups(runs: Sequence[str], *, context: Context = "action",
                  outcome: Outcome = "state", min_samples: int = 10,
                  top: int = 10, window: Window | None = None
                  ) -> tuple[GroupDependence, ...]:
    """The ``top`` (state, action) groups with the largest G statistic, each with the
    outcomes that follow each context: where the history matters and how. The groups and
    the outcome are those of :func:`markov_test` with the same arguments."""
    if top < 1:
        raise ValueError(f"top must be >= 1, not {top!r}")
    prep = _prepare(runs, context, outcome, min_samples, window)
    n = int(prep.group.size)
    if n == 0:
        return ()
    per = np.array([g_statistic(np.zeros(int(k.sum()), dtype=np.int64),
                                _codes(prep.ctx[k]), _codes(prep.out[k]))
                    for k in (prep.group == g for g in range(int(prep.group.max()) + 1))])
    total = float(per.sum())
    scale = 2.0 * n * math.log(2.0)
    found: list[GroupDependence] = []
    for g in np.argsort(-per, kind="stable")[:top]:
        rows = prep.rows[prep.group == g]
        ctxs: list[ContextOutcomes] = []
        values, counts = np.unique(rows[:, 2], return_counts=True)
        for c in values[np.argsort(-counts, kind="stable")]:
            sel = rows[rows[:, 2] == c]
            outs, k = np.unique(sel[:, 3:5], axis=0, return_counts=True)
            order = np.argsort(-k, kind="stable")
            ctxs.append(ContextOutcomes(
                int(c), int(sel.shape[0]),
                tuple((int(outs[i, 0]), int(outs[i, 1]), int(k[i])) for i in order)))
        found.append(GroupDependence(
            int(rows[0, 0]), int(rows[0, 1]), int(rows.shape[0]), round(float(per[g]), 4),
            round(float(per[g]) / total, 6) if total > 0 else 0.0,
            round(float(per[g]) / scale, 6), tuple(ctxs)))
    return tuple(found)
