"""Learning efficiency: a shipped recipe's sweep, scored by executing the greedy policy.

A thin wrapper over ``deds sweep`` and ``deds sweep-report`` (the same settings and code
path as the CLI): the recipe's seeds run as ``deds learn`` runs, each scored every
``[evaluation] every`` activations by executing its greedy policy; the table is the sweep
report's (success fraction with a 95 % Wilson interval, learning speed = the first
evaluation after which the recipe's criterion holds at every later one).

    python -m benchmarks.bench_learning [--recipe specs/recipes/turn-dyna-short.toml]
        [--out DIR] [--jobs N] [--quick] [--json FILE]
        --quick: the recipe on the kinematic backend (the ideal robot), 1,500 activations
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

from supervisor.cli import main as deds
from supervisor.sweep.recipe import load_recipe
from supervisor.sweep.report import markdown, recipe_report

ROOT = Path(__file__).resolve().parents[1]
RECIPE = ROOT / "specs" / "recipes" / "turn-dyna-short.toml"


#: --quick: the recipe's lines replaced (the kinematic backend, a quarter of the steps)
QUICK = (('env = "pybullet"', 'env = "kinematic"'), ("steps = 6000", "steps = 1500"),
         ("explore-until = 5000", "explore-until = 1200"), ("every = 500", "every = 300"))


def _quick(recipe: Path, into: Path) -> Path:
    """The recipe shortened on the kinematic backend, under its own name."""
    r = load_recipe(recipe)
    text = r.source
    for old, new in QUICK:
        if old not in text:
            raise SystemExit(f"{recipe}: --quick replaces the line {old!r}, which is not there")
        text = text.replace(old, new)
    out = into / f"{r.name}-kinematic.toml"
    out.write_text(text, encoding="utf-8")
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--recipe", type=Path, default=RECIPE)
    ap.add_argument("--out", type=Path, help="sweep directory (default: a temporary one)")
    ap.add_argument("--jobs", type=int, default=None)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--json", type=Path, help="also write the report as JSON")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        out = args.out or Path(tmp) / "sweep"
        recipe = _quick(args.recipe, Path(tmp)) if args.quick else args.recipe
        cmd = ["sweep", str(recipe), "--out", str(out)]
        if args.jobs:
            cmd += ["--jobs", str(args.jobs)]
        rc = deds(cmd)
        if rc != 0:
            return rc
        rep = recipe_report(out / load_recipe(recipe).name)
        src = args.recipe.resolve()
        shown = src.relative_to(ROOT) if src.is_relative_to(ROOT) else src
        print(f"\nrecipe {shown}{' with --quick' if args.quick else ''}: {rep['command']}\n")
        sys.stdout.write(markdown([rep]))
        if args.json:
            args.json.write_text(json.dumps(rep, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
