"""One entry point for every benchmark: ``python -m benchmarks [--quick]``.

Runs each benchmark module in its own process (so peak memory and timings do not leak
between them), prints their tables, and writes ``docs/benchmarks.md`` plus a
machine-readable ``benchmarks/results.json`` (atomically).
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import platform
import subprocess
import sys
import tempfile
from pathlib import Path

from supervisor.fileio import atomic_write_text

ROOT = Path(__file__).resolve().parents[1]

# (section title, module, extra args for full, extra args for quick, what it measures)
SECTIONS: list[tuple[str, str, list[str], list[str], str]] = [
    ("Start-up", "benchmarks/bench_startup.py", [], ["--quick"],
     "cold `deds --version`, `--help`, `check` and `compile`, and what each imports"),
    ("Toolkit on the paper's spec", "benchmarks/bench_core.py", [], ["--quick"],
     "load, compile and verify specs/quadruped.toml in process; cold `deds compile`; "
     "radial family"),
    ("Engine scaling", "benchmarks/bench_engine.py", [], ["--quick"],
     "generated specs of 10-25 predicates: compile time and peak RSS, and the limit error"),
    ("Explicit vs symbolic engine", "benchmarks/bench_symbolic.py", [], ["--quick"],
     "the quadruped, the radial family and generated specs through both engines: compile, "
     "verify, CTL AG/EF, peak RSS and BDD nodes (see docs/engines.md)"),
    ("Domain BDDs of the radial family", "benchmarks/bench_domain.py", [], ["--quick"],
     "the radial robots' domain BDD in the derived order and with dynamic reordering: "
     "nodes, build time, peak RSS (see docs/engines.md, \"radial8\")"),
    ("Gate and learner overhead", "benchmarks/bench_gate.py", [], ["--quick"],
     "gate lookup per learning step and the learner's own overhead per step"),
    ("Physics", "benchmarks/bench_sim.py", [],
     ["--activations", "100", "--cycles", "2", "--repeats", "2"],
     "physics steps/s and activations/s on one core"),
    ("Learning efficiency", "benchmarks/bench_learning.py", [], ["--quick"],
     "a shipped recipe's sweep (deds sweep), scored by executing the greedy policy"),
    ("Explorer page", "benchmarks/bench_explorer.py", [], ["--quick"],
     "deds explore: build time, page size, headless-Chromium response times"),
]


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return (f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, "
            f"{platform.system()} {platform.release()}, load average at start {load:.1f}")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="small sizes, few repeats")
    parser.add_argument("--only", help="comma-separated section modules to run (by file stem)")
    parser.add_argument("--out", default=str(ROOT / "docs" / "benchmarks.md"))
    args = parser.parse_args()
    only = set(args.only.split(",")) if args.only else None
    started = dt.datetime.now(dt.UTC).strftime("%Y-%m-%d %H:%M UTC")
    parts = [
        "# Benchmarks",
        "",
        f"Written by `python -m benchmarks{' --quick' if args.quick else ''}` on {started}.",
        f"Machine: {machine()}.",
        "Every figure is a median over repeated runs with the spread (min-max) beside it, "
        "unless the row says otherwise.",
        "",
    ]
    results: dict[str, object] = {"date": started, "machine": machine(), "quick": args.quick}
    for title, script, full, quick, what in SECTIONS:
        stem = Path(script).stem
        if only and stem not in only:
            continue
        path = ROOT / script
        if not path.exists():
            parts += [f"## {title}", "", f"_{script} is not present in this checkout._", ""]
            continue
        with tempfile.TemporaryDirectory() as tmp:
            json_out = Path(tmp) / "rows.json"
            module = "benchmarks." + stem
            cmd = [sys.executable, "-m", module, *(quick if args.quick else full)]
            supports_json = "--json" in path.read_text()
            if supports_json:
                cmd += ["--json", str(json_out)]
            print(f"== {title}: {' '.join(cmd[1:])}", flush=True)
            proc = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, check=False)
            sys.stdout.write(proc.stdout)
            if proc.returncode != 0:
                sys.stderr.write(proc.stderr)
            rows = json.loads(json_out.read_text()) if json_out.exists() else None
        shown = " ".join(["python -m", "benchmarks." + stem, *(quick if args.quick else full)])
        parts += [f"## {title}", "", what + ".", "", f"Command: `{shown}`", "",
                  proc.stdout.strip() if proc.returncode == 0 else
                  f"_failed with exit code {proc.returncode}:_\n\n```\n{proc.stderr[-2000:]}\n```",
                  ""]
        results[stem] = rows if rows is not None else proc.stdout
    parts += ["## Reading the numbers", "",
              "The targets these figures are read against: compile + verify of the quadruped "
              "< 50 ms, a cold CLI command < 1 s, a gate lookup < 1 µs, ≥ 50 activations/s "
              "per core on PyBullet.", ""]
    atomic_write_text(args.out, "\n".join(parts) + "\n")
    atomic_write_text(ROOT / "benchmarks" / "results.json", json.dumps(results, indent=1) + "\n")
    print(f"wrote {args.out} and benchmarks/results.json")
    return 0


if __name__ == "__main__":
    sys.exit(main())
