"""``deds export promela``: a supervisor's closed loop for an external model checker.

:func:`add_parsers` registers the subcommand on the ``deds`` subparsers object. Bad input
(an unreadable file, a malformed ``--ltl`` formula, an output path equal to the input)
raises :class:`~supervisor.errors.DedsError`, which the CLI maps to exit status 2.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from supervisor.errors import OutputError
from supervisor.fileio import atomic_write_text

EXIT_OK = 0


#: each command's line in ``deds --help`` (declared before its parser is built)
HELP = {
    "export": ("write the supervised closed loop for another "
               "model checker (Promela for SPIN)"),
}


def add_parsers(subparsers: Any) -> None:
    """Register ``export`` (with the format ``promela``) on an argparse subparsers object."""
    p = subparsers.add_parser("export", help=HELP["export"])
    fmt = p.add_subparsers(dest="format", metavar="FORMAT", required=True)
    pr = fmt.add_parser("promela", help="Promela for SPIN: safety asserted, deadlocks are "
                                        "invalid end states (docs/model-checking.md)")
    pr.add_argument("target", help="spec TOML file (compiled now) or compiled .json")
    pr.add_argument("-o", "--output", help="write the model here (atomically) instead of stdout")
    pr.add_argument("--ltl", metavar="FORMULA",
                    help='an LTL claim over the predicates, e.g. "[] <> p4" (no X)')
    from supervisor.engine import ENGINE_NAMES

    pr.add_argument("--engine", default="explicit", choices=ENGINE_NAMES,
                    help="synthesis engine for a spec file (default: explicit)")
    pr.set_defaults(func=cmd_export_promela)


def cmd_export_promela(args: argparse.Namespace) -> int:
    from supervisor.cli import engine_arg, load_supervisor_arg
    from supervisor.export.promela import parse_ltl, promela_model

    if args.output and Path(args.output).resolve() == Path(args.target).resolve():
        raise OutputError(f"refusing to overwrite the input file {args.target} with the "
                          "Promela model; choose another -o path")
    sup = load_supervisor_arg(args.target, engine_arg(args))
    if args.ltl is not None:
        parse_ltl(args.ltl, sup.spec.predicate_names)  # bad formulas fail before any work
    model = promela_model(sup, ltl=args.ltl)
    if args.output:
        atomic_write_text(args.output, model.text)
        sys.stdout.write(f"wrote {args.output} ({sup.n_states} states, {sup.n_allowed} "
                         "allowed pairs)\n")
    else:
        sys.stdout.write(model.text)
    return EXIT_OK
