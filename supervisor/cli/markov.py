"""``deds markov-test``: does the outcome of (state, action) in learning runs depend on the
previous action or state? (:mod:`supervisor.learning.markov`)"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from supervisor.errors import RunError

EXIT_OK = 0


def cmd_markov_test(args: argparse.Namespace) -> int:
    import json

    from supervisor.learning.markov import markov_test

    if args.permutations < 99:
        raise RunError(f"--permutations {args.permutations}: at least 99, so that p can go "
                       "below 0.01 (p >= 1 / (permutations + 1))")
    if args.min_samples < 2:
        raise RunError(f"--min-samples {args.min_samples}: at least 2")
    for run in args.runs:
        if not (Path(run) / "log.jsonl").is_file():
            raise RunError(f"{run}: not a run directory (no log.jsonl)")
    res = markov_test(list(args.runs), context=args.context, outcome=args.outcome,
                      permutations=args.permutations, min_samples=args.min_samples,
                      seed=args.seed)
    if args.json:
        sys.stdout.write(json.dumps(res.to_dict(), indent=2) + "\n")
        return EXIT_OK
    floor = "<= " if res.p_value <= 1 / (res.permutations + 1) + 1e-12 else "= "
    verdict = ("no evidence that it does (p >= 0.01)" if res.markov
               else "it does (p < 0.01): the state is not Markov for these runs")
    sys.stdout.write(
        f"does the {res.outcome} outcome of (state, action) depend on the previous "
        f"{res.context}? {verdict}\n"
        f"  {res.samples:,} activations in {res.tested_groups:,} of {res.groups:,} "
        f"(state, action) groups with >= {args.min_samples} samples, two contexts and two "
        "outcomes\n"
        f"  I(outcome; previous {res.context} | state, action) = {res.bits:.4f} bits "
        f"(permutations: {res.null_bits:.4f}, excess {res.excess_bits:.4f}); "
        f"G = {res.g:,.1f}, p {floor}{res.p_value:.4f} ({res.permutations} permutations"
        f"{', none as large' if floor else ''})\n")
    return EXIT_OK


#: each command's line in ``deds --help`` (declared before its parser is built)
HELP = {
    "markov-test": ("test learning runs for outcomes that depend on the history "
                    "(is the learner's state Markov?)"),
}


def add_parsers(sub: Any) -> None:
    p = sub.add_parser(
        "markov-test", help=HELP["markov-test"],
        description="Groups the runs' activations by (state, action) and tests whether the "
                    "outcome depends on the previous action or state within the groups: the "
                    "G statistic of independence and its conditional mutual information, "
                    "against permutations of the outcomes within each group.")
    p.add_argument("runs", nargs="+", help="run directories of 'deds learn' (pooled)")
    p.add_argument("--context", choices=("action", "state"), default="action",
                   help="what came before: the previous action or the previous state "
                        "(default: action)")
    p.add_argument("--outcome", choices=("state", "reward", "both"), default="state",
                   help="the successor state, the reward's tercile, or both (default: state)")
    p.add_argument("--permutations", type=int, default=200,
                   help="permutations for the p-value (default: 200)")
    p.add_argument("--min-samples", type=int, default=10,
                   help="test (state, action) groups with at least this many activations "
                        "(default: 10)")
    p.add_argument("--seed", type=int, default=0, help="seeds the permutations (default: 0)")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=cmd_markov_test)
