"""The toolkit on the paper's spec: load, compile and verify in process, cold CLI, radial family.

    python benchmarks/bench_core.py [--quick] [--json FILE]
"""

from __future__ import annotations

import functools
import statistics
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from benchmarks.common import table_main
from supervisor import compile_spec, load_spec
from supervisor.analysis.verify import verify

ROOT = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class Timing:
    what: str
    repeats: int
    median_ms: float
    min_ms: float
    max_ms: float
    note: str = ""


def timed(what: str, fn: Callable[[], object], repeats: int, note: str = "") -> Timing:
    fn()  # warm-up (imports, caches of the interpreter, not of the toolkit)
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        samples.append((time.perf_counter() - t0) * 1000)
    return Timing(what, repeats, statistics.median(samples), min(samples), max(samples), note)


def cold_cli(spec: Path, repeats: int) -> Timing:
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "supervisor", "compile", str(spec)],
                       check=True, capture_output=True)
        samples.append((time.perf_counter() - t0) * 1000)
    return Timing(f"cold `deds compile {spec.relative_to(ROOT)}`", repeats,
                  statistics.median(samples), min(samples), max(samples),
                  "new interpreter each time: imports + load + compile + print")


def run(quick: bool = False) -> list[Timing]:
    repeats = 3 if quick else 15
    rows = []
    for name in ("quadruped_small.toml", "quadruped.toml"):
        path = ROOT / "specs" / name
        if not path.exists():
            continue
        spec = load_spec(path)
        sup = compile_spec(spec)
        rows.append(timed(f"load {name}", functools.partial(load_spec, path), repeats,
                          "parse TOML + expressions + validation"))
        rows.append(timed(f"compile {name}", functools.partial(compile_spec, spec), repeats,
                          f"{len(spec.actions)} actions, {sup.n_states} states, "
                          f"{sup.n_allowed} allowed pairs"))
        rows.append(timed(f"verify {name}",
                          functools.partial(lambda s: verify(compile_spec(s)), spec),
                          max(3, repeats // 3), "independent checker, includes a compile"))
        rows.append(cold_cli(path, 3 if quick else 7))
    for legs in (4, 5, 6, 8):
        path = ROOT / "specs" / "radial" / f"radial{legs}.toml"
        if path.exists():
            rows.append(radial(path))
    return rows


RADIAL = r"""
import resource, sys, time
sys.path.insert(0, {root!r})
from supervisor import compile_spec, load_spec
from supervisor.errors import EngineLimitError
t0 = time.perf_counter(); spec = load_spec({path!r}); t1 = time.perf_counter()
try:
    sup = compile_spec(spec)
    t2 = time.perf_counter()
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"ok|{{(t1 - t0) * 1000:.1f}}|{{(t2 - t1) * 1000:.1f}}|"
          f"{{spec.n}} predicates, {{len(spec.actions)}} actions, {{sup.n_states}} states, "
          f"peak RSS {{rss:.0f}} MB")
except EngineLimitError as exc:
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"limit|{{(t1 - t0) * 1000:.1f}}|0|{{spec.n}} predicates, {{len(spec.actions)}} "
          f"actions, peak RSS {{rss:.0f}} MB: {{str(exc).split(';')[0]}}")
"""


def _peak_rss_mb(pid: int) -> float | None:
    """Peak resident memory of a live process (Linux ``VmHWM``), or None."""
    try:
        with open(f"/proc/{pid}/status") as fh:
            for line in fh:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024
    except OSError:
        return None
    return None


def radial(path: Path, timeout: float = 300) -> Timing:
    """One radial spec in a fresh process: load time, compile time (or the limit error) and
    peak memory; a run past ``timeout`` is stopped and its peak memory so far reported."""
    code = RADIAL.format(root=str(ROOT), path=str(path))
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE,
                            stderr=subprocess.DEVNULL, text=True)
    t0 = time.perf_counter()
    peak: float | None = None
    while proc.poll() is None and time.perf_counter() - t0 < timeout:
        peak = _peak_rss_mb(proc.pid) or peak
        time.sleep(0.25)
    if proc.poll() is None:
        peak = _peak_rss_mb(proc.pid) or peak
        proc.kill()
        proc.wait()
        mem = f", peak RSS {peak:.0f} MB when stopped" if peak else ""
        return Timing(f"load + compile {path.stem}", 1, 0, 0, 0, f"over {timeout:.0f} s{mem}")
    lines = (proc.stdout.read() if proc.stdout else "").strip().splitlines()
    if proc.returncode != 0 or not lines:
        raise RuntimeError(f"{path.name}: the compile process failed ({proc.returncode})")
    kind, load_ms, compile_ms, note = lines[-1].split("|", 3)
    return Timing(f"compile {path.stem}", 1, float(compile_ms), float(compile_ms),
                  float(compile_ms), f"load {float(load_ms):.0f} ms; {note}"
                  + (" (engine limit)" if kind == "limit" else ""))


def table(rows: list[Timing]) -> str:
    lines = ["| measurement | median ms | spread (min-max) | repeats | note |",
             "|---|---:|---:|---:|---|"]
    for r in rows:
        lines.append(f"| {r.what} | {r.median_ms:.1f} | {r.min_ms:.1f}-{r.max_ms:.1f} | "
                     f"{r.repeats} | {r.note} |")
    return "\n".join(lines)


def main() -> None:
    table_main(__doc__ or "", run, table)


if __name__ == "__main__":
    main()
