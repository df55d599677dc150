"""Explicit vs symbolic engine, side by side: compile, verify, CTL, peak RSS, BDD nodes.

Each measurement runs in a fresh subprocess (peak RSS is that of one run) with a time
limit; the table shows medians over the repeats (min-max beside compile). Problems: the
quadruped, the radial family in specs/radial/ and generated specs
(:func:`benchmarks.synthetic.synthetic_spec`). ``load`` is the spec loading (control-basis
derivation), not part of compile, nor is importing the engine (`dd`, CUDD).

    nice -n 10 python -m benchmarks.bench_symbolic            # all problems, 3 repeats
    nice -n 10 python -m benchmarks.bench_symbolic --quick    # small problems, 1 repeat
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
from dataclasses import asdict, dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CHILD = r"""
import json, resource, sys, time
from supervisor import compile_spec, load_spec
from supervisor.analysis.ctl_syntax import Formula
from supervisor.errors import EngineLimitError
from sympy.logic.boolalg import And, Or, Not, Implies
import sympy

def ctl_of(e):
    if isinstance(e, sympy.Symbol):
        return Formula(e.name)
    if e is sympy.true or e is sympy.false:
        return Formula(str(e).lower())
    xs = [ctl_of(a) for a in e.args]
    if isinstance(e, Not):
        return Formula("~", (xs[0],))
    if isinstance(e, Implies):
        return Formula("->", (xs[0], xs[1]))
    op = "&" if isinstance(e, And) else "|" if isinstance(e, Or) else None
    if op is None:
        raise SystemExit(f"no CTL form for {{e}}")
    out = xs[0]
    for x in xs[1:]:
        out = Formula(op, (out, x))
    return out

problem, engine = {problem!r}, {engine!r}
out = {{"problem": problem, "engine": engine}}
t0 = time.perf_counter()
if problem.startswith("synthetic:"):
    from benchmarks.synthetic import synthetic_spec
    _, n, k = problem.split(":")
    spec = synthetic_spec(int(n), int(k), seed=0)
else:
    spec = load_spec(problem)
out["load"] = time.perf_counter() - t0
out["predicates"], out["actions"] = spec.n, len(spec.actions)
t0 = time.perf_counter()
from supervisor.engine import get_engine
get_engine(engine)  # imported before the clock: a module's import is not synthesis
if engine == "symbolic":
    from supervisor.engine.bdd import backend
    backend()
out["import"] = time.perf_counter() - t0
t0 = time.perf_counter()
try:
    sup = compile_spec(spec, engine)
except (EngineLimitError, MemoryError) as exc:
    out["error"] = type(exc).__name__
    print(json.dumps(out)); raise SystemExit(0)
out["compile"] = time.perf_counter() - t0
out["states"], out["pairs"] = sup.n_states, sup.n_allowed
out["groups"] = len(getattr(sup, "groups", ())) or None
out["bdd_nodes"] = getattr(sup, "bdd_nodes", None)
out["rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
print(json.dumps(out), flush=True)  # a partial row, in case verify or CTL time out
t0 = time.perf_counter()
if engine == "symbolic":
    from supervisor.analysis.verify_symbolic import verify_symbolic
    report = verify_symbolic(sup)
else:
    from supervisor.analysis.verify import verify
    report = verify(sup)
out["verify"] = time.perf_counter() - t0
out["verified"] = report.ok
print(json.dumps(out), flush=True)
safety = And(*(c.expr for c in spec.safety)) if spec.safety else sympy.true
formulas = [Formula("AG", (ctl_of(safety),)), Formula("EF", (Formula(spec.predicate_names[0]),))]
if engine == "symbolic":
    from supervisor.analysis.ctl_symbolic import SymbolicModelChecker as MC
else:
    from supervisor.analysis.ctl import ModelChecker as MC
t0 = time.perf_counter()
mc = MC(sup)
res = [mc.check(f) for f in formulas]
out["ctl"] = time.perf_counter() - t0
out["ag_holds"], out["ef_holds"] = res[0].holds, res[1].holds
out["backend"] = getattr(sup, "backend", None)
out["rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
print(json.dumps(out))
"""


@dataclass(frozen=True)
class Row:
    problem: str
    engine: str
    predicates: int
    actions: int
    repeats: int
    load: float | None = None
    compile: float | None = None
    compile_min: float | None = None
    compile_max: float | None = None
    verify: float | None = None
    ctl: float | None = None
    rss_mb: float | None = None
    states: int | None = None
    pairs: int | None = None
    bdd_nodes: int | None = None
    groups: int | None = None
    verified: bool | None = None
    error: str | None = None


def measure(problem: str, engine: str, repeats: int, timeout: float) -> Row:
    code = CHILD.format(root=str(ROOT), problem=problem, engine=engine)
    runs: list[dict[str, object]] = []
    for _ in range(repeats):
        try:
            proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                                  check=False, timeout=timeout, cwd=ROOT)
        except subprocess.TimeoutExpired as exc:
            partial = [ln for ln in (exc.stdout or b"").decode().splitlines() if ln.strip()]
            if not partial:
                return Row(problem, engine, 0, 0, len(runs), error=f"> {timeout:.0f} s")
            data = json.loads(partial[-1])  # compile (and perhaps verify) finished
            return Row(problem, engine, data["predicates"], data["actions"], 1,
                       load=data["load"], compile=data["compile"],
                       compile_min=data["compile"], compile_max=data["compile"],
                       verify=data.get("verify"), rss_mb=data["rss_mb"],
                       states=data["states"], pairs=data["pairs"],
                       bdd_nodes=data["bdd_nodes"], groups=data["groups"],
                       verified=data.get("verified"),
                       error=f"{'CTL' if 'verify' in data else 'verify'} > {timeout:.0f} s")
        if proc.returncode != 0:
            return Row(problem, engine, 0, 0, len(runs),
                       error=(proc.stderr.strip().splitlines() or ["failed"])[-1][:60])
        data = json.loads(proc.stdout.strip().splitlines()[-1])
        if "error" in data:
            return Row(problem, engine, data["predicates"], data["actions"], 0,
                       load=data["load"], error=data["error"])
        runs.append(data)

    def med(key: str) -> float:
        return statistics.median(float(r[key]) for r in runs)  # type: ignore[arg-type]

    first = runs[0]
    comp = [float(r["compile"]) for r in runs]  # type: ignore[arg-type]
    return Row(problem, engine, int(first["predicates"]), int(first["actions"]),  # type: ignore[call-overload]
               len(runs), med("load"), med("compile"), min(comp), max(comp), med("verify"),
               med("ctl"), max(float(r["rss_mb"]) for r in runs),  # type: ignore[arg-type]
               first["states"], first["pairs"], first["bdd_nodes"],  # type: ignore[arg-type]
               first["groups"], all(bool(r["verified"]) for r in runs))  # type: ignore[arg-type]


def table(rows: list[Row]) -> str:
    head = ("| problem | n | actions | engine | load s | compile s (min-max) | verify s | "
            "CTL AG+EF s | peak RSS MB | supervisor states | allowed pairs | "
            "BDD nodes after compile | groups |")
    lines = [head, "|" + "---|" * 13]
    for r in rows:
        name = r.problem.replace("specs/", "").replace(".toml", "")
        if r.error and r.compile is not None:  # compile finished, a later phase timed out
            verify = _f(r.verify) or r.error
            ctl = r.error if r.verify is not None else ""
            lines.append(
                f"| {name} | {r.predicates} | {r.actions} | {r.engine} | {_f(r.load)} | "
                f"{_f(r.compile)} (1 run) | {verify} | {ctl} | {_f(r.rss_mb, 0)} | "
                f"{r.states:,} | {r.pairs:,} | {r.bdd_nodes or ''} | {r.groups or ''} |")
            continue
        if r.error:
            lines.append(f"| {name} | {r.predicates} | {r.actions} | {r.engine} | "
                         f"{_f(r.load)} | {r.error} | | | | | | | |")
            continue
        lines.append(
            f"| {name} | {r.predicates} | {r.actions} | {r.engine} | {_f(r.load)} | "
            f"{_f(r.compile)} ({_f(r.compile_min)}-{_f(r.compile_max)}) | {_f(r.verify)}"
            f"{'' if r.verified else ' FAILED'} | {_f(r.ctl)} | {_f(r.rss_mb, 0)} | "
            f"{r.states:,} | {r.pairs:,} | {r.bdd_nodes or ''} | {r.groups or ''} |")
    return "\n".join(lines)


def _f(x: float | None, digits: int = 3) -> str:
    return "" if x is None else f"{x:.{digits}f}"


FULL = ["specs/quadruped.toml", "specs/radial/radial4.toml", "specs/radial/radial5.toml",
        "specs/radial/radial6.toml", "specs/radial/radial7.toml", "synthetic:20:100",
        "synthetic:20:1000",
        "synthetic:24:100", "synthetic:40:1000", "synthetic:100:10000",
        "specs/radial/radial8.toml"]
QUICK = ["specs/quadruped.toml", "specs/radial/radial5.toml", "synthetic:20:100"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="small problems, one repeat")
    parser.add_argument("--only", nargs="*", help="problems to run (paths or synthetic:N:K)")
    parser.add_argument("--repeats", type=int, default=None)
    parser.add_argument("--timeout", type=float, default=None,
                        help="seconds per run (default 60; radial8's load alone takes longer)")
    parser.add_argument("--json", help="also write the rows as JSON to this file")
    args = parser.parse_args()
    problems = args.only or (QUICK if args.quick else FULL)
    repeats = args.repeats or (1 if args.quick else 3)
    rows = []
    for p in problems:
        timeout = args.timeout or (600.0 if "radial8" in p else 60.0)
        for engine in ("explicit", "symbolic"):
            rows.append(measure(p, engine, repeats, timeout))
            print(f"  {p} {engine}: {rows[-1].compile or rows[-1].error}", file=sys.stderr,
                  flush=True)
    print(table(rows))
    if args.json:
        Path(args.json).write_text(json.dumps([asdict(r) for r in rows], indent=1))
    broken = [r for r in rows if r.error and not r.error.startswith(EXPECTED)]
    if broken:  # a limit or a timeout is a result; anything else is a broken benchmark
        for r in broken:
            print(f"error: {r.problem} {r.engine}: {r.error}", file=sys.stderr)
        raise SystemExit(1)


#: the errors that are results (an engine's limit, a timeout), not a broken benchmark
EXPECTED = ("EngineLimitError", "> ", "CTL > ", "verify > ")


if __name__ == "__main__":
    main()
