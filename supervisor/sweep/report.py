"""A sweep's report: per recipe, the seeds that met the criterion (scored by execution), the
success fraction with a 95 % Wilson interval, held-out seeds apart, learning speeds, falls,
unpredicted outcomes, compute and elapsed time (Markdown, and JSON as docs/json-schema.md
describes).
"""

from __future__ import annotations

import json
import math
import os
import statistics
from collections.abc import Iterable, Sequence
from datetime import datetime
from pathlib import Path
from typing import Any

from supervisor.errors import SweepError
from supervisor.learning.evaluation import (
    Evaluation,
    baseline_of,
    greedy_evaluations,
    learning_speed,
    read_evaluations,
)
from supervisor.sweep.recipe import Recipe, parse_recipe
from supervisor.sweep.run import JOB_FILE, RECIPE_COPY

REPORT_VERSION = 1
#: z of a two-sided 95 % interval
Z95 = 1.959963984540054
#: report fields that depend on the machine and the moment, not on the runs' results
TIMING_FIELDS = ("wall_seconds", "wall_seconds_total", "elapsed_seconds")
#: how a sweep's job.json stamps an attempt's start (supervisor.sweep.run)
STARTED_FORMAT = "%Y-%m-%dT%H:%M:%S%z"


def wilson(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval of a binomial proportion (``n == 0``: (0, 1))."""
    if n <= 0:
        return 0.0, 1.0
    if not 0 <= successes <= n:
        raise ValueError(f"successes {successes} is not in 0..{n}")
    p = successes / n
    z2 = z * z
    centre = (p + z2 / (2 * n)) / (1 + z2 / n)
    half = z * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n)) / (1 + z2 / n)
    lo = 0.0 if successes == 0 else max(0.0, centre - half)
    hi = 1.0 if successes == n else min(1.0, centre + half)
    return lo, hi


def _fraction(seeds: Sequence[int], successes: Sequence[int]) -> dict[str, Any]:
    k, n = len(successes), len(seeds)
    lo, hi = wilson(k, n)
    return {"seeds": list(seeds), "successes": list(successes), "n": n, "k": k,
            "fraction": round(k / n, 4) if n else None,
            "interval_95": [round(lo, 4), round(hi, 4)]}


def _wall(run: Path, summary: dict[str, Any]) -> float:
    job = run / JOB_FILE
    if job.is_file():
        attempts = json.loads(job.read_text()).get("attempts", [])
        if attempts:
            return float(sum(a.get("wall_seconds") or 0.0 for a in attempts))
    return float(summary.get("wall_seconds", 0.0))


def attempt_spans(run: Path) -> list[tuple[float, float]]:
    """(start, end) in seconds since the epoch of each ended attempt of a run that has its
    start stamped (``job.json``)."""
    job = run / JOB_FILE
    if not job.is_file():
        return []
    spans = []
    for a in json.loads(job.read_text()).get("attempts", []):
        wall = a.get("wall_seconds")
        if wall is None or "started" not in a:
            continue
        try:
            start = datetime.strptime(a["started"], STARTED_FORMAT).timestamp()
        except (TypeError, ValueError):
            continue
        spans.append((start, start + float(wall)))
    return spans


def covered_seconds(spans: Iterable[tuple[float, float]]) -> float:
    """The length of the union of the intervals: the time in which at least one ran."""
    total, end = 0.0, -math.inf
    for a, b in sorted(spans):
        if b <= end:
            continue
        total += b - max(a, end)
        end = b
    return total


def recipe_of(recipe_dir: str | os.PathLike[str]) -> Recipe:
    d = Path(recipe_dir)
    copy = d / RECIPE_COPY
    if not copy.is_file():
        raise SweepError(f"{d} is not a sweep's recipe directory (no {RECIPE_COPY})")
    return parse_recipe(copy.read_text(encoding="utf-8"), str(copy), name=d.name)


def recipe_report(recipe_dir: str | os.PathLike[str]) -> dict[str, Any]:
    """The report of one recipe's runs (``OUT/RECIPE``) as a JSON-able dict."""
    d = Path(recipe_dir)
    r = recipe_of(d)
    crit = r.criterion
    complete: list[int] = []
    incomplete: list[int] = []
    successes: list[int] = []
    speed: dict[str, int] = {}
    falls: dict[str, int] = {}
    unpredicted: dict[str, int] = {}
    wall: dict[str, float] = {}
    spans: list[tuple[float, float]] = []
    final: dict[str, dict[str, float]] = {}
    random: dict[str, dict[str, float]] = {}
    curves: dict[str, list[list[float]]] = {}
    explore_until: int | None = None
    steps: int | None = None
    for seed in r.seeds:
        run = d / f"seed-{seed}"
        done = run / "summary.json"
        if not done.is_file():
            incomplete.append(seed)
            continue
        summary = json.loads(done.read_text())
        complete.append(seed)
        explore_until = int(summary["explore_until"])
        steps = int(summary["steps"])
        evals = read_evaluations(run)
        k = str(seed)
        falls[k] = int(summary["falls"])
        unpredicted[k] = int(summary["unpredicted_transitions"])
        wall[k] = round(_wall(run, summary), 1)
        spans += attempt_spans(run)
        greedy = greedy_evaluations(evals)
        base = baseline_of(evals)
        if not greedy or (base is None and crit.error_below == "random"):
            raise SweepError(f"{run} has no evaluations (was it run with --eval-every?)")
        curves[k] = [[e.t, round(e.progress, 7), round(e.error, 7)] for e in greedy]
        last: Evaluation = greedy[-1]
        final[k] = {"t": last.t, "progress": last.progress, "error": last.error}
        if base is not None:
            random[k] = {"progress": base.progress, "error": base.error}
        t = learning_speed(evals, crit)
        if t is not None:
            successes.append(seed)
            speed[k] = t
    held = [s for s in complete if s not in r.tuning_seeds]
    tuned = [s for s in complete if s in r.tuning_seeds]
    speeds = sorted(speed.values())
    return {
        "version": REPORT_VERSION,
        "recipe": r.name,
        "description": r.description,
        "task": r.task,
        "command": "deds " + " ".join(r.argv(0)).replace("--seed 0", "--seed SEED"),
        "criterion": crit.to_dict(),
        "evaluation": {"every": r.eval_every, "steps": r.eval_steps},
        "steps": steps,
        "explore_until": explore_until,
        "seeds": list(r.seeds),
        "tuning_seeds": list(r.tuning_seeds),
        "held_out_seeds": list(r.held_out_seeds),
        "complete_seeds": complete,
        "incomplete_seeds": incomplete,
        "successes": successes,
        "all": _fraction(complete, successes),
        "held_out": _fraction(held, [s for s in successes if s in held]),
        "tuning": _fraction(tuned, [s for s in successes if s in tuned]),
        "learning_speed": speed,
        "learning_speed_median": statistics.median(speeds) if speeds else None,
        "learning_speed_range": [speeds[0], speeds[-1]] if speeds else None,
        "falls": falls,
        "unpredicted": unpredicted,
        "final": final,
        "random": random,
        "curves": curves,
        "wall_seconds": wall,
        "wall_seconds_total": round(sum(wall.values()), 1),
        "elapsed_seconds": round(covered_seconds(spans), 1) if spans else None,
    }


def recipe_dirs(out: str | os.PathLike[str]) -> list[Path]:
    """The recipe directories of a sweep directory (or the directory itself)."""
    root = Path(out)
    if not root.is_dir():
        raise SweepError(f"sweep directory not found: {root}")
    if (root / RECIPE_COPY).is_file():
        return [root]
    found = sorted(p for p in root.iterdir() if (p / RECIPE_COPY).is_file())
    if not found:
        raise SweepError(f"{root} holds no sweep (no */{RECIPE_COPY}; is it a 'deds sweep "
                         "--out' directory?)")
    return found


def _pct(x: float | None) -> str:
    return "–" if x is None else f"{100 * x:.0f} %"


def _frac_cell(f: dict[str, Any]) -> str:
    if not f["n"]:
        return "–"
    lo, hi = f["interval_95"]
    return f"{f['k']}/{f['n']} = {_pct(f['fraction'])} [{_pct(lo)}, {_pct(hi)}]"


def _minutes(rep: dict[str, Any]) -> str:
    elapsed = rep.get("elapsed_seconds")
    return "–" if elapsed is None else f"{elapsed / 60:.0f} min"


def markdown(reports: Sequence[dict[str, Any]]) -> str:
    """The reports as one Markdown table (a row per recipe)."""
    head = ("| recipe | task | seeds | success (95 % Wilson) | held out | learning speed, "
            "median (range) | falls | unpredicted | compute | elapsed |\n"
            "|---|---|---|---|---|---|---|---|---|---|\n")
    rows = []
    for rep in reports:
        rng = rep["learning_speed_range"]
        sp = ("–" if rep["learning_speed_median"] is None
              else f"{rep['learning_speed_median']:,.0f} ({rng[0]:,}–{rng[1]:,})")
        n_inc = len(rep["incomplete_seeds"])
        seeds = f"{len(rep['complete_seeds'])}" + (f" (+{n_inc} incomplete)" if n_inc else "")
        rows.append(f"| {rep['recipe']} | {rep['task']} | {seeds} | {_frac_cell(rep['all'])} | "
                    f"{_frac_cell(rep['held_out'])} | {sp} | {sum(rep['falls'].values())} | "
                    f"{sum(rep['unpredicted'].values())} | "
                    f"{rep['wall_seconds_total'] / 60:.0f} min | {_minutes(rep)} |")
    return head + "\n".join(rows) + "\n"
