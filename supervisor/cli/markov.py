"""``deds markov-test``: does the outcome of (state, action) in learning runs depend on the
previous action or state? (:mod:`supervisor.learning.markov`)"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from supervisor.errors import RunError

if TYPE_CHECKING:
    from supervisor.learning.markov import GroupDependence

EXIT_OK = 0


def parse_window(text: str) -> tuple[int, int | None]:
    """``FIRST:LAST`` (either may be empty: 0, the end) as a window of activations."""
    from supervisor.learning.markov import check_window

    first_s, sep, last_s = text.partition(":")
    try:
        if not sep:
            raise ValueError
        first = int(first_s) if first_s.strip() else 0
        last = int(last_s) if last_s.strip() else None
    except ValueError:
        raise RunError(f"--steps {text!r}: expected FIRST:LAST, activations FIRST <= t < "
                       "LAST (e.g. 0:40000 for the exploring part, 40000: for the rest)"
                       ) from None
    try:
        check_window((first, last))
    except ValueError:
        raise RunError(f"--steps {text!r}: needs 0 <= FIRST < LAST") from None
    return first, last


def cmd_markov_test(args: argparse.Namespace) -> int:
    import json

    from supervisor.learning.markov import markov_test

    if args.permutations < 100:
        raise RunError(f"--permutations {args.permutations}: at least 100, so that p can go "
                       "below 0.01 (p >= 1 / (permutations + 1))")
    if args.groups < 0:
        raise RunError(f"--groups {args.groups}: at least 0")
    if args.min_samples < 2:
        raise RunError(f"--min-samples {args.min_samples}: at least 2")
    window = parse_window(args.steps) if args.steps is not None else None
    for run in args.runs:
        if not (Path(run) / "log.jsonl").is_file():
            raise RunError(f"{run}: not a run directory (no log.jsonl)")
    res = markov_test(list(args.runs), context=args.context, outcome=args.outcome,
                      permutations=args.permutations, min_samples=args.min_samples,
                      seed=args.seed, window=window)
    groups: tuple[GroupDependence, ...] = ()
    if args.groups:
        from supervisor.learning.markov import markov_groups

        groups = markov_groups(list(args.runs), context=args.context, outcome=args.outcome,
                               min_samples=args.min_samples, top=args.groups,
                               window=window)
    if args.json:
        out = res.to_dict()
        if args.groups:
            out["top_groups"] = [g.to_dict() for g in groups]
        sys.stdout.write(json.dumps(out, indent=2) + "\n")
        return EXIT_OK
    floor = "<= " if res.p_value <= 1 / (res.permutations + 1) + 1e-12 else "= "
    verdict = ("no evidence that it does (p >= 0.01)" if res.markov
               else "it does (p < 0.01): the state is not Markov for these runs")
    where = ""
    if window is not None:
        end = "the end" if window[1] is None else f"{window[1]:,}"
        where = f" (activations {window[0]:,} to {end})"
    sys.stdout.write(
        f"does the {res.outcome} outcome of (state, action) depend on the previous "
        f"{res.context}{where}? {verdict}\n"
        f"  {res.samples:,} activations in {res.tested_groups:,} of {res.groups:,} "
        f"(state, action) groups with >= {args.min_samples} samples, two contexts and two "
        "outcomes\n"
        f"  of the {res.sampled_groups:,} groups with >= {args.min_samples} samples, "
        f"{res.single_outcome_groups:,} have a single outcome and "
        f"{res.single_context_groups:,} a single previous {res.context}\n"
        f"  I(outcome; previous {res.context} | state, action) = {res.bits:.4f} bits "
        f"(permutations: {res.null_bits:.4f}, excess {res.excess_bits:.4f}); "
        f"G = {res.g:,.1f}, p {floor}{res.p_value:.4f} ({res.permutations} permutations"
        f"{', none as large' if floor else ''})\n")
    if res.outcome != "state":
        sys.stdout.write(
            f"  reward terciles cut at {res.reward_cuts[0]:.4g} and {res.reward_cuts[1]:.4g}; "
            f"the history moves a (state, action)'s mean reward by at most "
            f"{res.reward_gap:.4g} (previous {res.context}s seen >= {args.min_samples} "
            "times)\n")
    if groups:
        _write_groups(groups, args.runs[0], args.context, args.outcome)
    return EXIT_OK


def _names(run: str) -> tuple[Callable[[int], str], Callable[[int], str]]:
    """How to print the run's states and actions: by the spec's names where the run's
    config names a readable spec, else by number."""
    def state_num(s: int) -> str:
        return f"state {s}"

    def action_num(a: int) -> str:
        return f"action {a}"

    try:
        from supervisor import load_spec
        from supervisor.learning.rundir import read_config

        env = read_config(run).env
        spec = load_spec(str(env["spec"]))
        names = tuple(env.get("action_names") or (a.name for a in spec.actions))
    except (OSError, ValueError, KeyError, TypeError):
        return state_num, action_num
    return spec.format_state, lambda a: names[a] if 0 <= a < len(names) else action_num(a)


def _write_groups(groups: Sequence[GroupDependence], run: str, context: str,
                  outcome: str, shown: int = 4) -> None:
    state, action = _names(run)
    ctx_name = action if context == "action" else state
    w = sys.stdout.write
    w(f"\nthe (state, action) groups that add most to G, with the outcomes after each "
      f"previous {context}:\n")
    for g in groups:
        w(f"  {g.share:6.1%} of G ({g.bits:.4f} bits)  {state(g.state)}  {action(g.action)}"
          f"  ({g.samples:,} activations)\n")
        for c in g.contexts[:shown]:
            outs = ", ".join(
                (state(s2) if outcome != "reward" else "")
                + (f" r{r}" if outcome != "state" else "") + f" ×{k}"
                for s2, r, k in c.outcomes[:shown])
            more = " …" if len(c.outcomes) > shown else ""
            w(f"      after {ctx_name(c.context)} ({c.samples:,}): {outs}{more}\n")
        if len(g.contexts) > shown:
            w(f"      ({len(g.contexts) - shown} more {context}s)\n")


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
    p.add_argument("--steps", metavar="FIRST:LAST", default=None,
                   help="test only the activations FIRST <= t < LAST of each run (either "
                        "may be empty: from the start, to the end), e.g. 0:40000 for a "
                        "walking trial's exploration, 40000: for its greedy tail "
                        "(default: all)")
    p.add_argument("--groups", type=int, default=0, metavar="N",
                   help="also show the N (state, action) groups that add most to the "
                        "statistic, with the outcomes after each previous action or state "
                        "(r0-r2: the reward's tercile)")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=cmd_markov_test)
