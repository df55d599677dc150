"""``deds sweep`` (every seed of one or more recipes as ``deds learn`` runs, on a process
pool or Ray) and ``deds sweep-report`` (the table, JSON and plots of a sweep directory).

Imported by :mod:`supervisor.cli`; the machinery is :mod:`supervisor.sweep`.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import os
import re
import sys
from pathlib import Path
from typing import Any

from supervisor.cli.argtypes import positive_int as _positive_int
from supervisor.errors import RecipeError
from supervisor.fileio import atomic_write_text

EXIT_OK, EXIT_FAIL = 0, 1


def _note(message: str) -> None:
    sys.stderr.write(f"deds: note: {message}\n")


def check_recipe_options(recipe: Any) -> None:
    """Parse a recipe's command line with ``deds``'s own parser: a bad option or value is a
    :class:`RecipeError` at the recipe's key, before any run starts."""
    from supervisor.cli import build_parser
    from supervisor.sweep.recipe import KeyLocator

    argv = [*recipe.argv(0), "--out", os.devnull]
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        try:
            build_parser().parse_args(argv)
        except SystemExit as exc:
            if exc.code in (0, None):
                return
            msg = err.getvalue().strip().splitlines()
            text = msg[-1] if msg else "invalid options"
            text = re.sub(r"^[^:]*: error: ", "", text)
            m = re.search(r"argument (--[A-Za-z0-9-]+)", text)
            key = m.group(1)[2:] if m else None
            where = KeyLocator(recipe.source, recipe.path or "<recipe>")("learn", key)
            raise RecipeError(f"[learn]: deds {recipe.command} rejects it: {text}",
                              where) from None


class _Progress:
    """One bar over every run's activations (tqdm, on a terminal), or a line per finished
    run; ``--no-progress``: nothing."""

    def __init__(self, args: argparse.Namespace) -> None:
        self.quiet = bool(args.no_progress)
        self.bar: Any = None
        if not self.quiet and sys.stderr.isatty():
            try:
                from tqdm import tqdm
            except ImportError:
                pass
            else:
                self.bar = tqdm(total=0, unit="act", desc="sweep", dynamic_ncols=True)
        self.reported: set[str] = set()

    def __call__(self, jobs: list[Any], status: dict[str, str]) -> None:
        from supervisor.sweep.run import steps_done

        left = sum(v not in ("complete", "failed") for v in status.values())
        if self.bar is not None:
            known = [steps_done(j.run_dir) for j in jobs]
            per_run = next((t for _, t in known if t), 0)  # runs not started: as the first
            total = sum(t or per_run for _, t in known)
            done = sum(min(d, t or per_run) for d, t in known)
            if total != self.bar.total:
                self.bar.total = total
            self.bar.update(done - self.bar.n)
            self.bar.set_postfix(runs_left=left, refresh=False)
        for key, v in status.items():
            if v in ("complete", "failed") and key not in self.reported:
                self.reported.add(key)
                if self.bar is None and not self.quiet:
                    sys.stderr.write(f"deds: {key}: {v} ({left} runs to go)\n")

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def cmd_sweep(args: argparse.Namespace) -> int:
    from supervisor.sweep.recipe import load_recipe
    from supervisor.sweep.run import jobs_of, run_sweep

    recipes = [load_recipe(p) for p in args.recipe]
    for r in recipes:
        check_recipe_options(r)
    jobs = jobs_of(recipes, args.out)
    progress = _Progress(args)
    try:
        result = run_sweep(jobs, backend=args.backend, n_jobs=args.jobs, address=args.address,
                           progress=progress, notify=_note)
    finally:
        progress.close()
    n = len(jobs)
    ran = len(result.attempts)
    sys.stdout.write(f"sweep {args.out}: {n} runs, {len(result.skipped)} already complete, "
                     f"{ran} run now, {len(result.failed)} failed\n")
    for key in result.failed:
        last = result.attempts[key][-1]
        sys.stdout.write(f"  failed: {key} (exit {last.returncode}, "
                         f"{len(result.attempts[key])} attempts): {last.stderr_tail}\n")
    if args.report:
        report_dir(args.out, None, None, as_json=False)
    return EXIT_FAIL if result.failed else EXIT_OK


def report_dir(out: str, json_dir: str | None, plot_dir: str | None, *, as_json: bool,
               plot: bool = True) -> list[dict[str, Any]]:
    import json

    from supervisor.sweep.report import markdown, recipe_dirs, recipe_report

    reports = []
    for d in recipe_dirs(out):
        rep = recipe_report(d)
        reports.append(rep)
        jd = Path(json_dir) if json_dir else d
        jd.mkdir(parents=True, exist_ok=True)
        atomic_write_text(jd / (f"{rep['recipe']}.json" if json_dir else "report.json"),
                          json.dumps(rep, indent=1) + "\n")
        if plot and rep["curves"]:
            from supervisor.sweep.plot import plot_report

            pd = Path(plot_dir) if plot_dir else d
            pd.mkdir(parents=True, exist_ok=True)
            plot_report(rep, pd / (f"{rep['recipe']}.png" if plot_dir else "report.png"))
    if as_json:
        sys.stdout.write(json.dumps(reports, indent=1) + "\n")
    else:
        sys.stdout.write(markdown(reports))
    return reports


def cmd_sweep_report(args: argparse.Namespace) -> int:
    report_dir(args.dir, args.json_dir, args.plot_dir, as_json=args.json,
               plot=not args.no_plot)
    return EXIT_OK


#: each command's line in ``deds --help`` (declared before its parser is built)
HELP = {
    "sweep": ("run every seed of one or more recipes as 'deds learn' runs (local "
              "process pool or Ray); skips complete runs, resumes interrupted ones"),
    "sweep-report": ("a sweep's results: success fractions (95%% Wilson), held-out "
                     "seeds, learning speed by execution; Markdown, JSON, plots"),
}


def add_parsers(sub: Any) -> None:
    p = sub.add_parser(
        "sweep", help=HELP["sweep"],
        description="Each (recipe, seed) is a 'deds learn' run in OUT/RECIPE/seed-S. Run the "
                    "same command again after an interruption: complete runs are skipped, "
                    "started ones resumed. A run whose process dies is retried once. Recipes: "
                    "docs/sweeps.md; shipped ones in specs/recipes/.")
    p.add_argument("recipe", nargs="+",
                   help="recipe TOML files (e.g. specs/recipes/paper-turn.toml)")
    p.add_argument("--out", required=True, help="the sweep directory (new, or to continue)")
    p.add_argument("--jobs", type=_positive_int, default=None,
                   help="runs at once (default: the machine's cores; with --backend ray: "
                        "the CPUs of a local Ray instance)")
    p.add_argument("--backend", choices=("process", "ray"), default="process",
                   help="process: a local pool; ray: Ray tasks (pip install "
                        "'deds-supervisor[ray]'), on a local instance or --address's cluster")
    p.add_argument("--address", default=None,
                   help="with --backend ray: the cluster to join ('auto': the one 'ray start' "
                        "made here; or HOST:PORT); default: a new local instance. The cluster's "
                        "nodes must share --out's file system")
    p.add_argument("--report", action="store_true",
                   help="print the report afterwards (as deds sweep-report OUT)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar or run lines")
    p.set_defaults(func=cmd_sweep)

    r = sub.add_parser(
        "sweep-report", help=HELP["sweep-report"],
        description="Reads OUT/RECIPE/seed-*/ (evals.jsonl, summary.json) of a 'deds sweep' "
                    "directory. Writes OUT/RECIPE/report.json and report.png (or into "
                    "--json-dir / --plot-dir as RECIPE.json / RECIPE.png) and prints the "
                    "Markdown table.")
    r.add_argument("dir", help="a 'deds sweep --out' directory (or one recipe's directory in it)")
    r.add_argument("--json-dir", help="write RECIPE.json here (e.g. docs/results)")
    r.add_argument("--plot-dir", help="write RECIPE.png here (e.g. docs/img)")
    r.add_argument("--no-plot", action="store_true", help="no plots (no matplotlib needed)")
    r.add_argument("--json", action="store_true", help="print the reports as JSON instead")
    r.set_defaults(func=cmd_sweep_report)
