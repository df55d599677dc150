"""The Markov test against independent oracles: scipy's G-test, a Markov environment, and
logs whose outcomes depend on the previous action by construction."""

from __future__ import annotations

import itertools
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from supervisor.learning.markov import g_statistic, markov_groups, markov_test


def _write(run: Path, rows: list[dict[str, Any]]) -> Path:
    run.mkdir(parents=True)
    (run / "log.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    return run


def _log(n: int, seed: int, depends: bool) -> list[dict[str, Any]]:
    """Two states, two actions; the successor of (s, a) is a coin flip, or (``depends``)
    the previous action with probability 0.9."""
    rng = np.random.default_rng(seed)
    rows: list[dict[str, Any]] = []
    s, prev_a = 0, 0
    for t in range(n):
        a = int(rng.integers(2))
        s2 = (prev_a if rng.random() < 0.9 else 1 - prev_a) if depends \
            else int(rng.integers(2))
        rows.append({"t": t, "s": s, "a": a, "s2": s2, "r": float(s2), "reset": False})
        s, prev_a = s2, a
    return rows


def test_g_statistic_is_scipys_log_likelihood_test() -> None:
    stats = pytest.importorskip("scipy.stats")
    rng = np.random.default_rng(3)
    group = rng.integers(0, 3, 400)
    ctx = rng.integers(0, 3, 400)
    out = (ctx + rng.integers(0, 2, 400)) % 3
    want = 0.0
    for g in range(3):
        sel = group == g
        table = np.zeros((3, 3))
        np.add.at(table, (ctx[sel], out[sel]), 1)
        table = table[table.sum(1) > 0][:, table.sum(0) > 0]
        want += stats.chi2_contingency(table, correction=False,
                                       lambda_="log-likelihood")[0]
    assert g_statistic(group, ctx, out) == pytest.approx(want, rel=1e-9)


def test_dependence_on_the_previous_action_is_found(tmp_path: Path) -> None:
    run = _write(tmp_path / "dep", _log(3000, 1, depends=True))
    res = markov_test([str(run)], context="action", permutations=100)
    assert res.p_value < 0.02 and res.excess_bits > 0.3
    assert not res.markov


def test_a_markov_log_is_not_rejected(tmp_path: Path) -> None:
    ps = []
    for seed in range(5):
        run = _write(tmp_path / f"m{seed}", _log(2000, seed, depends=False))
        res = markov_test([str(run)], context="action", permutations=100, seed=seed)
        assert abs(res.excess_bits) < 0.01
        ps.append(res.p_value)
    assert min(ps) > 0.01  # five independent tests at 1 %: all pass with prob. 0.95


def test_resets_break_the_history(tmp_path: Path) -> None:
    rows = _log(50, 0, depends=False)
    for r in rows:
        r["reset"] = True
    res = markov_test([str(_write(tmp_path / "r", rows))], permutations=5)
    assert res.samples == 0 and res.p_value == 1.0


def test_a_run_on_the_abstract_env_is_markov(tmp_path: Path) -> None:
    """The abstract env draws each outcome from (state, action) alone."""
    from sim.features import feature
    from sim.tasks import task
    from supervisor import compile_spec, load_spec
    from supervisor.learning import LearnConfig, run_trial
    from supervisor.learning.abstract_env import AbstractDedsEnv
    from supervisor.learning.gate import Gate
    from tests.paths import ROOT

    spec = ROOT / "specs" / "quadruped_small.toml"
    sup = compile_spec(load_spec(spec))
    n = len(sup.spec.actions)
    cfg = LearnConfig(task="turn", steps=4000, explore_until=4000, method="random", seed=2,
                      env={"kind": "abstract", "spec": str(spec)})
    run_trial(tmp_path / "run", cfg, Gate(sup, n), AbstractDedsEnv(sup, n, sup.initial[0]),
              task=task("turn"), feature=feature("none"))
    for outcome in ("state", "reward"):
        res = markov_test([str(tmp_path / "run")], outcome=outcome,
                          permutations=100)
        assert res.tested_groups > 0 and res.markov, res


def test_cli(tmp_path: Path) -> None:
    import subprocess
    import sys

    from tests.paths import ROOT

    run = _write(tmp_path / "dep", _log(1500, 4, depends=True))

    def deds(*a: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run([sys.executable, "-m", "supervisor", "markov-test", *a],
                              capture_output=True, text=True, cwd=ROOT, check=False)

    res = deds(str(run), "--json")
    assert res.returncode == 0, res.stderr
    assert json.loads(res.stdout)["p_value"] < 0.01
    for few in ("10", "99"):  # 99 permutations: p is never below 1 / 100
        bad = deds(str(run), "--permutations", few)
        assert bad.returncode == 2 and "at least 100" in bad.stderr
    shown = deds(str(run), "--groups", "2")
    assert shown.returncode == 0, shown.stderr
    assert "add most to G" in shown.stdout and "after action 0" in shown.stdout
    top = json.loads(deds(str(run), "--groups", "2", "--json").stdout)["top_groups"]
    assert len(top) == 2 and top[0]["share"] >= top[1]["share"]
    assert deds(str(run), "--groups", "-1").returncode == 2
    missing = deds(str(tmp_path / "nope"))
    assert missing.returncode == 2 and "not a run directory" in missing.stderr


def test_groups_split_the_statistic_and_show_what_depends(tmp_path: Path) -> None:
    """The groups' G values sum to the test's; the dependent group is found and its outcome
    counts per previous action are the log's own, counted here by hand."""
    rng = np.random.default_rng(5)
    rows: list[dict[str, Any]] = []
    prev_a = 0
    for t in range(4000):
        s = int(rng.integers(2))
        a = int(rng.integers(2))
        # in state 1 the outcome copies the previous action; in state 0 it is a coin flip
        s2 = prev_a if s == 1 else int(rng.integers(2))
        rows.append({"t": t, "s": s, "a": a, "s2": s2, "r": 0.0, "reset": False})
        prev_a = a
    run = str(_write(tmp_path / "g", rows))
    res = markov_test([run], permutations=100)
    groups = markov_groups([run], top=10)
    assert len(groups) == 4
    assert sum(g.g for g in groups) == pytest.approx(res.g, rel=1e-6)
    assert sum(g.share for g in groups) == pytest.approx(1.0, abs=1e-5)
    assert {(g.state, g.action) for g in groups[:2]} == {(1, 0), (1, 1)}
    assert all(g.share > 0.4 for g in groups[:2])
    by_hand: dict[tuple[int, int, int], dict[int, int]] = {}
    for prev, row in itertools.pairwise(rows):
        key = (row["s"], row["a"], prev["a"])
        by_hand.setdefault(key, {}).setdefault(row["s2"], 0)
        by_hand[key][row["s2"]] += 1
    for g in groups:
        assert g.samples == sum(c.samples for c in g.contexts)
        for c in g.contexts:
            assert {s2: k for s2, _r, k in c.outcomes} == by_hand[(g.state, g.action, c.context)]
    assert markov_groups([run], top=1) == groups[:1]
    with pytest.raises(ValueError, match="top"):
        markov_groups([run], top=0)


def test_a_window_tests_only_its_activations(tmp_path: Path) -> None:
    """A log dependent in its first half and Markov in its second: each half's window gets
    that half's verdict, and its sample count is the half's, counted here by hand."""
    first = _log(2000, 6, depends=True)
    second = _log(2000, 7, depends=False)
    for r in second:
        r["t"] += 2000
    run = str(_write(tmp_path / "mixed", first + second))
    dep = markov_test([run], permutations=100, window=(0, 2000))
    ind = markov_test([run], permutations=100, window=(2000, None))
    assert not dep.markov and dep.excess_bits > 0.3
    assert ind.markov and abs(ind.excess_bits) < 0.01
    # every activation after the first has a context; the window's first borrows the one
    # before it
    assert dep.samples == 1999 and ind.samples == 2000
    assert ind.window == (2000, None)
    top = markov_groups([run], window=(0, 2000), top=1)
    assert sum(c.samples for c in top[0].contexts) == top[0].samples
    with pytest.raises(ValueError, match="FIRST < LAST"):
        markov_test([run], window=(5, 5))


def test_cli_window(tmp_path: Path) -> None:
    import subprocess
    import sys

    from tests.paths import ROOT

    run = _write(tmp_path / "dep", _log(1500, 4, depends=True))

    def deds(*a: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run([sys.executable, "-m", "supervisor", "markov-test", *a],
                              capture_output=True, text=True, cwd=ROOT, check=False)

    res = deds(str(run), "--steps", "500:", "--json")
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    assert out["samples"] == 1000 and out["window"] == [500, None]
    assert "activations 500 to the end" in deds(str(run), "--steps", "500:").stdout
    for bad in ("abc", "7", "9:3", "-1:4"):
        r = deds(str(run), "--steps", bad)
        assert r.returncode == 2 and "--steps" in r.stderr, (bad, r.stderr)


def test_why_groups_are_not_tested_is_counted(tmp_path: Path) -> None:
    """Oracle: the groups counted by hand from the log. A deterministic cycle (every
    (state, action) one outcome, reached one way) tests nothing, and says why."""
    rng = np.random.default_rng(5)
    rows: list[dict[str, Any]] = []
    s, t = 0, 0
    for _ in range(400):  # a 3-state cycle, then a noisy tail of state 3
        a = s
        s2 = (s + 1) % 3 if t < 300 else int(rng.integers(3, 5))
        rows.append({"t": t, "s": s if t < 300 else 3, "a": a if t < 300 else int(
            rng.integers(2)), "s2": s2, "r": 0.0, "reset": False})
        s, t = s2, t + 1
    run = _write(tmp_path / "c", rows)
    for window in (None, (0, 300), (300, None)):
        res = markov_test([str(run)], permutations=100, window=window, min_samples=10)
        first, last = window or (0, None)
        kept = [(r, rows[i - 1]) for i, r in enumerate(rows)
                if i > 0 and r["t"] >= first and (last is None or r["t"] < last)]
        by: dict[tuple[int, int], list[tuple[int, int]]] = {}
        for r, prev in kept:
            by.setdefault((r["s"], r["a"]), []).append((prev["a"], r["s2"]))
        big = [v for v in by.values() if len(v) >= 10]
        assert res.sampled_groups == len(big)
        assert res.single_outcome_groups == sum(len({o for _, o in v}) == 1 for v in big)
        assert res.single_context_groups == sum(len({c for c, _ in v}) == 1 for v in big)
        assert res.tested_groups == sum(len({o for _, o in v}) > 1 and len({c for c, _ in v}) > 1
                                        for v in big)
    cycle = markov_test([str(run)], permutations=100, window=(0, 300))
    assert (cycle.tested_groups, cycle.sampled_groups) == (0, 3)
    assert cycle.single_outcome_groups == cycle.single_context_groups == 3


def test_the_reward_gap_is_the_largest_difference_of_mean_rewards(tmp_path: Path) -> None:
    """Oracle: the gap computed by hand from the log - per (state, action), the mean reward
    after each previous action seen >= min_samples times, max minus min, the largest over
    the groups - and the tercile cuts are numpy's quantiles of the tested rewards."""
    rng = np.random.default_rng(11)
    rows: list[dict[str, Any]] = []
    prev_a = 0
    for t in range(3000):
        s, a = int(rng.integers(3)), int(rng.integers(3))
        # state 1 earns 0.3 more after action 2; everything else is noise around s + a
        r = s + a + 0.3 * (s == 1 and prev_a == 2) + float(rng.normal(0, 0.01))
        rows.append({"t": t, "s": s, "a": a, "s2": int(rng.integers(3)), "r": r,
                     "reset": False})
        prev_a = a
    run = _write(tmp_path / "g", rows)
    for min_samples in (10, 108, 400):
        res = markov_test([str(run)], outcome="reward", permutations=20,
                          min_samples=min_samples)
        means: dict[tuple[int, int, int], list[float]] = {}
        for prev, row in itertools.pairwise(rows):
            means.setdefault((row["s"], row["a"], prev["a"]), []).append(row["r"])
        per: dict[tuple[int, int], list[float]] = {}
        for (s, a, _c), v in means.items():
            if len(v) >= min_samples:
                per.setdefault((s, a), []).append(float(np.mean(v)))
        want = max((max(v) - min(v) for v in per.values()), default=0.0)
        assert res.reward_gap == pytest.approx(want, abs=1e-6)
        cuts = np.quantile([r["r"] for r in rows[1:]], [1 / 3, 2 / 3])
        assert res.reward_cuts == pytest.approx(tuple(cuts), abs=1e-6)
    assert markov_test([str(run)], outcome="reward", permutations=20).reward_gap \
        == pytest.approx(0.3, abs=0.02)
