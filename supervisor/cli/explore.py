"""``deds explore``: one self-contained HTML page to click through a supervisor (and a run).

Imported by :mod:`supervisor.cli` when present. The page builder is
:mod:`supervisor.export.explorer`; a learning run is read with the functions ``deds gait``
and ``deds plot`` use (:mod:`sim.cli`).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from supervisor.errors import DedsError
from supervisor.fileio import atomic_write_text

EXIT_OK = 0


class ExploreCliError(DedsError, ValueError):
    """Bad input to ``deds explore``."""


def _inputs(target: str, run: str | None) -> list[Path]:
    """The files the page is made from, which the output must not replace."""
    files = [Path(target)]
    if run is not None and Path(run).is_dir():
        files += [p for p in Path(run).iterdir() if p.is_file()]
    return files


def _same(a: Path, b: Path) -> bool:
    try:
        return a.exists() and b.exists() and a.samefile(b)
    except OSError:
        return False


def cmd_explore(args: argparse.Namespace) -> int:
    from supervisor.cli import engine_arg, load_supervisor_arg
    from supervisor.export.explorer import build_explorer

    out = Path(args.output)
    if out.suffix.lower() not in (".html", ".htm"):
        raise ExploreCliError(f"-o {args.output}: the page is HTML; give a file name ending "
                              "in .html")
    if not Path(args.target).is_file():
        raise ExploreCliError(f"{args.target}: file not found (a spec .toml or a compiled "
                              "supervisor .json)")
    for src in _inputs(args.target, args.run):
        if _same(out, src) or out.resolve() == src.resolve():
            raise ExploreCliError(f"-o {args.output}: refusing to overwrite the input file "
                                  f"{src}")
    if not 0.0 <= args.min_prob <= 1.0:
        raise ExploreCliError(f"--min-prob {args.min_prob}: a probability in [0, 1]")
    if args.cycles < 1:
        raise ExploreCliError(f"--cycles {args.cycles}: list at least 1 cycle")
    sup = load_supervisor_arg(args.target, engine_arg(args))
    page = build_explorer(sup, ctl=args.ctl, run=args.run, source=args.target,
                          min_prob=args.min_prob, cycle_limit=args.cycles)
    atomic_write_text(out, page)
    if not sup.realizable:
        sys.stderr.write(f"deds: warning: {sup.spec.name} is unrealizable from "
                         f"{len(sup.unrealizable)} initial state(s); the page lists them "
                         "under 'Removed states' with their reasons\n")
    size = len(page.encode("utf-8"))
    sys.stdout.write(f"wrote {out} ({sup.n_states} states, {sup.n_allowed} allowed pairs, "
                     f"{len(args.ctl)} CTL formula(s){', run ' + args.run if args.run else ''};"
                     f" {size / 1e6:.1f} MB)\n")
    return EXIT_OK


#: each command's line in ``deds --help`` (declared before its parser is built)
HELP = {
    "explore": ("write one self-contained HTML page to explore a "
                "supervisor (and a learning run) in a browser"),
}


def add_parsers(sub: Any) -> None:
    p = sub.add_parser("explore", help=HELP["explore"])
    p.add_argument("target", help="spec TOML file (compiled now) or compiled .json")
    p.add_argument("-o", "--output", required=True, help="the HTML file to write")
    p.add_argument("--run", metavar="RUN_DIR",
                   help="a run directory of deds learn: show its greedy policy, cycles, "
                        "outcome probabilities and learning curve")
    p.add_argument("--ctl", action="append", default=[], metavar="FORMULA",
                   help='a CTL formula to check and show with its path, e.g. "EF p4"; '
                        "repeatable")
    p.add_argument("--min-prob", type=float, default=0.05,
                   help="with --run: drop controller outcomes observed with lower "
                        "probability (as deds gait; default 0.05)")
    p.add_argument("--cycles", type=int, default=10,
                   help="with --run: cycles to list (as deds gait --limit; default 10)")
    from supervisor.engine import ENGINE_NAMES

    p.add_argument("--engine", default="explicit", choices=ENGINE_NAMES,
                   help="synthesis engine for a spec file (default: explicit)")
    p.set_defaults(func=cmd_explore)
