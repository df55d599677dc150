"""The benchmarks run: a benchmark whose code rots prints error rows instead of numbers."""

from __future__ import annotations

import subprocess
import sys

from tests.paths import ROOT


def test_engine_comparison_runs_on_a_small_spec() -> None:
    res = subprocess.run([sys.executable, "-m", "benchmarks.bench_symbolic", "--only",
                          "specs/quadruped_small.toml", "--repeats", "1"], capture_output=True,
                         text=True, cwd=ROOT, check=False, timeout=300)
    assert res.returncode == 0, res.stderr
    rows = [ln for ln in res.stdout.splitlines() if ln.startswith("| quadruped_small")]
    assert len(rows) == 2 and all("Error" not in r for r in rows), res.stdout
