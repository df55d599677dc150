"""The report's statistics against independent oracles."""

from __future__ import annotations

import json
import math
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from supervisor.learning.evaluation import Criterion, Evaluation, learning_speed
from supervisor.sweep.report import Z95, attempt_spans, covered_seconds, wilson


def _wilson_by_inversion(k: int, n: int) -> tuple[float, float]:
    """The Wilson interval as the set of p whose score test accepts k of n, found on a grid
    and refined by bisection (no closed form involved)."""

    def accepts(p: float) -> bool:
        if p <= 0.0:
            return k == 0
        if p >= 1.0:
            return k == n
        return abs(k / n - p) <= Z95 * math.sqrt(p * (1 - p) / n)

    grid = np.linspace(0.0, 1.0, 20001)
    ok = [p for p in grid if accepts(float(p))]
    lo, hi = float(ok[0]), float(ok[-1])

    def edge(inside: float, outside: float) -> float:
        for _ in range(60):
            mid = (inside + outside) / 2
            if accepts(mid):
                inside = mid
            else:
                outside = mid
        return inside

    if lo > 0:
        lo = edge(lo, lo - 1 / 20000)
    if hi < 1:
        hi = edge(hi, hi + 1 / 20000)
    return lo, hi


@given(st.integers(1, 40).flatmap(lambda n: st.tuples(st.integers(0, n), st.just(n))))
def test_wilson_is_the_inverted_score_test(kn: tuple[int, int]) -> None:
    k, n = kn
    lo, hi = wilson(k, n)
    olo, ohi = _wilson_by_inversion(k, n)
    assert abs(lo - olo) < 1e-6 and abs(hi - ohi) < 1e-6
    assert lo <= k / n <= hi


def _ev(t: int, progress: float, error: float = 0.0, policy: str = "greedy",
        falls: int = 0) -> Evaluation:
    return Evaluation(t, policy, 10, progress, error, falls, "", 0.0, 0.0)


@given(st.lists(st.tuples(st.floats(0, 1), st.floats(0, 1), st.booleans()), max_size=12),
       st.floats(0, 1), st.floats(0.01, 1))
def test_learning_speed_is_the_start_of_the_last_run_of_successes(
        rows: list[tuple[float, float, bool]], threshold: float, base_err: float) -> None:
    evals = [_ev(0, 0.0, base_err, "random")]
    evals += [_ev(100 * i, p, e, falls=int(f)) for i, (p, e, f) in enumerate(rows)]
    crit = Criterion(threshold)
    ok = [p >= threshold and e < base_err and not f for p, e, f in rows]
    # oracle: the earliest index from which every evaluation passes
    expected = None
    for i in range(len(ok)):
        if all(ok[i:]):
            expected = 100 * i
            break
    assert learning_speed(evals, crit) == expected


def test_numeric_error_bound_needs_no_baseline() -> None:
    crit = Criterion(0.1, 0.5)
    assert learning_speed([_ev(0, 0.2, 0.4), _ev(100, 0.2, 0.6)], crit) is None
    assert learning_speed([_ev(0, 0.0, 0.4), _ev(100, 0.2, 0.4)], crit) == 100


@given(st.lists(st.tuples(st.integers(0, 200), st.integers(0, 60)), max_size=12))
def test_covered_seconds_is_the_measure_of_the_union(pairs: list[tuple[int, int]]) -> None:
    """Against counting, second by second, the seconds that some interval covers."""
    spans = [(float(a), float(a + d)) for a, d in pairs]
    covered = {t for a, b in spans for t in range(int(a), int(b))}
    assert covered_seconds(spans) == len(covered)


def test_attempt_spans_read_the_job_record(tmp_path: Path) -> None:
    run = tmp_path / "seed-0"
    run.mkdir()
    (run / "job.json").write_text(json.dumps({"attempts": [
        {"started": "2026-01-02T03:04:05+0000", "returncode": 0, "wall_seconds": 10.5},
        {"started": "2026-01-02T03:04:30+0000", "returncode": None},  # never ended
        {"returncode": 0, "wall_seconds": 3.0},  # no start stamp
    ]}))
    t0 = datetime(2026, 1, 2, 3, 4, 5, tzinfo=UTC).timestamp()
    assert attempt_spans(run) == [(t0, t0 + 10.5)]
    assert attempt_spans(tmp_path / "missing") == []
