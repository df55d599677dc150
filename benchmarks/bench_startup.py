"""Start-up time of the ``deds`` command: cold processes, median of N, and what each imports.

Each row runs the installed ``deds`` console script as a new process, as a user's shell
does (``python -m supervisor ARGS`` where no console script of this checkout is
installed; the table says which), and reports the median wall time; ``heaviest imports``
are the three largest cumulative entries of ``python -X importtime`` for the same
command. Run on an idle machine: the load average is printed with the table.

    python -m benchmarks.bench_startup            # 7 runs per row
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import sysconfig
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from benchmarks.common import table_main

ROOT = Path(__file__).resolve().parents[1]
#: the environment of every measured process: bytecode caching on (an installed package
#: has its modules compiled by pip; a checkout writes __pycache__ on the warm-up run)
ENV = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
TARGETS_MS = {"--version": 100, "--help": 100, "check": 250, "compile": 300}


@dataclass(frozen=True)
class Row:
    command: str
    median_ms: float
    min_ms: float
    target_ms: int
    heaviest_imports: str
    sympy_imported: bool


def deds_command() -> tuple[list[str], str]:
    """How to run ``deds``: the console script pip installed, when it runs this checkout's
    ``supervisor``, else ``python -m supervisor``; and a label for the table."""
    script = Path(sysconfig.get_path("scripts")) / "deds"
    if script.is_file() and os.access(script, os.X_OK):
        where = subprocess.run([sys.executable, "-c", "import supervisor; "
                                "print(supervisor.__file__)"], capture_output=True,
                               text=True, cwd=tempfile.gettempdir(), env=ENV, check=False)
        if Path(where.stdout.strip()).resolve() == ROOT / "supervisor" / "__init__.py":
            return [str(script)], "the installed `deds` console script"
    return [sys.executable, "-m", "supervisor"], "`python -m supervisor` (no console script " \
                                                 "of this checkout is installed)"


def _imports(args: list[str], env: dict[str, str] = ENV) -> tuple[str, bool]:
    out = subprocess.run([sys.executable, "-X", "importtime", *_PY_ARGS, *args],
                         capture_output=True, text=True, cwd=ROOT, env=env, check=False)
    rows = []
    for line in out.stderr.splitlines():
        if not line.startswith("import time:") or "|" not in line:
            continue
        _, cum, name = (x.strip() for x in line.split("|"))
        if cum.isdigit():
            rows.append((int(cum), name))
    top = [n for n in sorted(rows, reverse=True) if not n[1].startswith(("site", "encodings"))]
    heavy = ", ".join(f"{name.strip()} {us / 1000:.0f} ms" for us, name in top[:3])
    return heavy, any(name.strip() == "sympy" for _, name in rows)


def _time(args: list[str], repeats: int, env: dict[str, str] = ENV) -> list[float]:
    subprocess.run([*_CMD, *args], capture_output=True,
                   cwd=ROOT, env=env, check=False)  # fills the entry-point cache (if on)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        subprocess.run([*_CMD, *args], capture_output=True, cwd=ROOT, env=env, check=False)
        times.append(1000 * (time.perf_counter() - t0))
    return times


def _baseline(repeats: int) -> Row:
    """The interpreter alone (``python -c pass``, with this environment's site packages):
    the part of every row that is not deds'."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-c", "pass"], capture_output=True, env=ENV, check=False)
        times.append(1000 * (time.perf_counter() - t0))
    return Row("python -c pass (the interpreter alone)", round(statistics.median(times), 1),
               round(min(times), 1), 0, "", False)


_CMD: list[str] = []  # set by run(): the command that starts deds
_PY_ARGS: list[str] = []  # the same after "python -X importtime"
_LABEL = ""


def run(quick: bool) -> list[Row]:
    global _LABEL
    cmd, _LABEL = deds_command()
    _CMD[:] = cmd
    _PY_ARGS[:] = cmd[1:] if cmd[0] == sys.executable else cmd
    repeats = 3 if quick else 7
    out = Path(tempfile.mkdtemp()) / "q.json"
    cases = [("--version", ["--version"]), ("--help", ["--help"]),
             ("check", ["check", "specs/quadruped_small.toml"]),
             ("compile", ["compile", "specs/quadruped.toml", "-o", str(out)])]
    rows = [_baseline(repeats)]
    for key, args in cases:
        times = _time(args, repeats)
        heavy, sym = _imports(args)
        rows.append(Row("deds " + " ".join(a if a != str(out) else "x.json" for a in args),
                        round(statistics.median(times), 1), round(min(times), 1),
                        TARGETS_MS[key], heavy, sym))
    # the first --help after an install (or with DEDS_CACHE_DIR=""): entry points scanned
    env = {**ENV, "DEDS_CACHE_DIR": ""}
    times = _time(["--help"], repeats, env)
    heavy, sym = _imports(["--help"], env)
    rows.append(Row("deds --help (entry-point cache off: first run after an install)",
                    round(statistics.median(times), 1), round(min(times), 1), 0, heavy, sym))
    return rows


def table(rows: list[Row]) -> str:
    load = os.getloadavg()[0]
    lines = [f"load average {load:.2f}, {os.cpu_count()} cpus; median of cold processes "
             f"of {_LABEL or deds_command()[1]}",
             "", "| command | median (ms) | min (ms) | target (ms) | sympy | heaviest imports |",
             "| --- | ---: | ---: | ---: | --- | --- |"]
    lines += [f"| `{r.command}` | {r.median_ms:.0f} | {r.min_ms:.0f} | "
              f"{f'< {r.target_ms}' if r.target_ms else '—'} | "
              f"{'yes' if r.sympy_imported else 'no'} | {r.heaviest_imports or '—'} |"
              for r in rows]
    return "\n".join(lines)


if __name__ == "__main__":
    table_main(__doc__ or "", run, table)
