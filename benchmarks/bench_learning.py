"""Learning efficiency: real activations until the greedy policy reaches 90 % of its final
return, plain Q-learning vs the model-based method (Dyna), turn and walk, several seeds.

Each trial runs the real learner (``supervisor.learning.run_trial``) with the supervisor of
``specs/quadruped.toml`` as the gate. Its greedy-policy snapshots (every
``--snapshot-every`` activations) are scored on the pooled transition model of all trials
of the same task (``supervisor.learning.model_score.learning_speed``, the same scoring as
``deds learn-speed``); "to 90 %" is the first snapshot after which the score stays at or
above 90 % of the trial's final score. A trial whose final score is not positive learned
nothing and has no such number.

    python benchmarks/bench_learning.py [--quick] [--json FILE]
        --quick: the abstract DEDS env (no physics), 3 seeds x 1,500 activations
        default: PyBullet, 3 seeds x 3,000 activations (exploration off at 2,400)
    python benchmarks/bench_learning.py --runs out/runs/turn-q-s0 out/runs/turn-dyna-s0 ...
        score existing run directories instead (e.g. the full-length trials of
        docs/results.md)
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from dataclasses import asdict, dataclass
from pathlib import Path

from sim.env_config import EnvConfig
from sim.runs import make_env, run_feature, run_task
from supervisor import compile_spec, load_spec
from supervisor.learning import LearnConfig, read_config, run_trial
from supervisor.learning.gate import Gate
from supervisor.learning.model_score import SpeedResult, learning_speed

ROOT = Path(__file__).resolve().parents[1]

SPEC = str(ROOT / "specs" / "quadruped.toml")
SEEDS = (0, 1, 2)
METHODS = ("q", "dyna")
TASKS = ("turn", "walk")


@dataclass(frozen=True)
class Row:
    task: str
    method: str
    env: str
    trials: int
    activations: int
    positive: int  # trials whose final greedy score is positive (not: a gait was learned)
    to90_median: float | None
    to90_min: int | None
    to90_max: int | None
    final_median: float
    wall_s: float


def _trial(run_dir: Path, task: str, method: str, seed: int, env_kind: str, steps: int,
           explore: int, snapshot_every: int) -> None:
    env_cfg: dict[str, object] = {"kind": env_kind, "spec": SPEC}
    cfg = LearnConfig(task=task, steps=steps, explore_until=explore, method=method, seed=seed,
                      snapshot_every=snapshot_every, checkpoint_every=max(500, steps // 4),
                      env=env_cfg)
    spec = load_spec(SPEC)
    sup = compile_spec(spec)
    env = make_env(EnvConfig.from_dict(cfg.env), spec, sup, True)
    try:
        run_trial(run_dir, cfg, Gate(sup, len(spec.actions)), env, task=run_task(cfg),
                  feature=run_feature(cfg))
    finally:
        env.close()


def _rows(results: list[SpeedResult], cfgs: dict[str, LearnConfig],
          walls: dict[str, float]) -> list[Row]:
    rows: list[Row] = []
    groups: dict[tuple[str, str, str], list[SpeedResult]] = {}
    for r in results:
        c = cfgs[r.run]
        groups.setdefault((c.task, c.method, str(c.env.get("kind", "pybullet"))), []).append(r)
    for (task, method, env), rs in sorted(groups.items()):
        t90 = [r.activations_to_90 for r in rs if r.final > 0 and r.activations_to_90]
        rows.append(Row(task, method, env, len(rs), sum(cfgs[r.run].steps for r in rs),
                        sum(r.final > 0 for r in rs),  # positive
                        float(statistics.median(t90)) if t90 else None,
                        min(t90) if t90 else None, max(t90) if t90 else None,
                        float(statistics.median(r.final for r in rs)),
                        sum(walls.get(r.run, 0.0) for r in rs)))
    return rows


def score(run_dirs: list[str], walls: dict[str, float] | None = None) -> list[Row]:
    """Rows for existing run directories, each task scored on its own pooled model."""
    cfgs = {d: read_config(d) for d in run_dirs}
    results: list[SpeedResult] = []
    for task in TASKS:
        dirs = [d for d in run_dirs if cfgs[d].task == task]
        if dirs:
            results.extend(learning_speed(dirs))
    return _rows(results, cfgs, walls or {})


def run(quick: bool, tasks: tuple[str, ...] = TASKS) -> list[Row]:
    env_kind, steps, explore, snap = (("abstract", 1500, 1200, 50) if quick
                                      else ("pybullet", 3000, 2400, 100))
    walls: dict[str, float] = {}
    with tempfile.TemporaryDirectory(prefix="deds-bench-learning-") as tmp:
        dirs: list[str] = []
        for task in tasks:
            for method in METHODS:
                for seed in SEEDS:
                    d = Path(tmp) / f"{task}-{method}-s{seed}"
                    t0 = time.perf_counter()
                    _trial(d, task, method, seed, env_kind, steps, explore, snap)
                    walls[str(d)] = time.perf_counter() - t0
                    dirs.append(str(d))
        return score(dirs, walls)


def table(rows: list[Row]) -> str:
    head = (f"{'task':5s} {'method':6s} {'env':9s} {'trials':>6s} {'score>0':>7s} "
            f"{'to 90% median':>13s} {'(min-max)':>13s} {'final score':>11s} {'wall s':>7s}")
    out = [head, "-" * len(head)]
    for r in rows:
        rng = f"{r.to90_min}-{r.to90_max}" if r.to90_min is not None else "-"
        med = f"{r.to90_median:.0f}" if r.to90_median is not None else "-"
        out.append(f"{r.task:5s} {r.method:6s} {r.env:9s} {r.trials:6d} {r.positive:7d} "
                   f"{med:>13s} {rng:>13s} {r.final_median:11.3f} {r.wall_s:7.0f}")
    return "\n".join(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true",
                        help="abstract env (no physics), short trials")
    parser.add_argument("--runs", nargs="+", help="score these run directories instead")
    parser.add_argument("--json", help="also write the rows as JSON to this file")
    args = parser.parse_args()
    rows = score(args.runs) if args.runs else run(args.quick)
    print(table(rows))
    if args.json:
        Path(args.json).write_text(json.dumps([asdict(r) for r in rows], indent=1))


if __name__ == "__main__":
    main()
