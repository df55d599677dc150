"""Engine scaling: compile time and peak memory for generated specs of 10-22 predicates.

Each measurement runs in a fresh subprocess so that peak RSS is that of one compile.
Prints a table with the median and spread (min-max) over the repeats.

    python benchmarks/bench_engine.py            # 10, 14, 18, 20 predicates (and 22)
    python benchmarks/bench_engine.py --quick    # fewer sizes, one repeat
"""

from __future__ import annotations

import json
import statistics
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

from benchmarks.common import table_main

ROOT = Path(__file__).resolve().parents[1]

CHILD = r"""
import json, resource, sys, time
sys.path.insert(0, {root!r})
from benchmarks.synthetic import synthetic_spec
from supervisor import compile_spec
from supervisor.errors import EngineLimitError
spec = synthetic_spec({n}, {actions}, seed={seed})
t0 = time.perf_counter()
try:
    sup = compile_spec(spec)
except EngineLimitError as exc:
    print(json.dumps({{"error": str(exc)}}))
    raise SystemExit(0)
elapsed = time.perf_counter() - t0
print(json.dumps({{"seconds": elapsed, "states": sup.n_states, "allowed": sup.n_allowed,
                   "legal": sup.legal_count,
                   "rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}}))
"""


@dataclass(frozen=True)
class EngineRow:
    predicates: int
    actions: int
    repeats: int
    seconds_median: float
    seconds_min: float
    seconds_max: float
    peak_rss_mb: float
    legal_states: int
    supervisor_states: int
    allowed_pairs: int
    error: str | None = None


def measure(n: int, actions: int, repeats: int) -> EngineRow:
    runs = []
    code = CHILD.format(root=str(ROOT), n=n, actions=actions, seed=0)
    for _ in range(repeats):
        out = subprocess.run(
            [sys.executable, "-c", code], capture_output=True, text=True, check=True
        ).stdout
        data = json.loads(out.strip().splitlines()[-1])
        if "error" in data:
            return EngineRow(n, actions, 0, 0, 0, 0, 0, 0, 0, 0, data["error"])
        runs.append(data)
    secs = [r["seconds"] for r in runs]
    return EngineRow(
        n,
        actions,
        repeats,
        statistics.median(secs),
        min(secs),
        max(secs),
        max(r["rss_mb"] for r in runs),
        runs[0]["legal"],
        runs[0]["states"],
        runs[0]["allowed"],
    )


SIZES = [
    (10, 100),
    (14, 100),
    (18, 100),
    (18, 1000),
    (20, 100),
    (20, 1000),
    (22, 100),
    (24, 100),
    (25, 10),
]
QUICK = [(10, 100), (14, 100), (18, 100)]


def run(quick: bool = False) -> list[EngineRow]:
    sizes = QUICK if quick else SIZES
    repeats = 1 if quick else 3
    return [measure(n, a, repeats if n < 22 else 1) for n, a in sizes]


def table(rows: list[EngineRow]) -> str:
    head = (
        "| predicates | actions | compile s (median) | spread (min-max) | peak RSS MB "
        "| legal states | supervisor states | allowed pairs |\n"
        "|---:|---:|---:|---:|---:|---:|---:|---:|"
    )
    lines = [head]
    for r in rows:
        if r.error:
            lines.append(
                f"| {r.predicates} | {r.actions} | limit: {r.error.split(';')[0]} | | | | | |"
            )
            continue
        lines.append(
            f"| {r.predicates} | {r.actions} | {r.seconds_median:.3f} | "
            f"{r.seconds_min:.3f}-{r.seconds_max:.3f} | {r.peak_rss_mb:.0f} | "
            f"{r.legal_states} | {r.supervisor_states} | {r.allowed_pairs} |"
        )
    return "\n".join(lines)


def main() -> None:
    table_main(__doc__ or "", run, table)


if __name__ == "__main__":
    main()
