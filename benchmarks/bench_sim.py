"""Benchmark of the physics side: physics steps/s and activations/s on one core.

    python benchmarks/bench_sim.py            # table
    python benchmarks/bench_sim.py --json rows.json   # and every run as JSON
    python benchmarks/bench_sim.py --activations 400 --seed 1 --repeats 3

Rows:
  raw physics        stepSimulation of the standing robot (12 position-controlled joints)
  turning gait       the hand-written turning cycle (sim.gaits.TURN_GAIT), timed inside
                     env.step: the activations alone, without building and resetting the env
  walking gait       the hand-written walking cycle (sim.gaits.WALK_GAIT), timed the same way
  random safe        random actions allowed by the paper's safety rule (sim.audit.explore)
  audit              random actions allowed by the compiled specs/quadruped.toml supervisor
                     (the workload of ``deds audit``), outcomes checked
  kinematic backend  the same random run on the ideal rigid robot (no physics)
  walking basis      uniform supervised activations of the walking basis
                     (specs/quadruped_crawl.toml) with deds learn --task walk's goals
  limit predicates   the same on specs/quadruped_limit.toml: four model runs of a body
                     shift after every activation (sim.activation.shift_distance)
The random and audit rows time their whole run (env, resets, bookkeeping included).
Every row runs ``--repeats`` times (the trajectories are identical, the timings are not):
the median with the spread (min-max). Rates are given per wall-clock second and per CPU
second of this process (the latter is less sensitive to other load on the machine).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass

from sim.audit import explore
from sim.gaits import TURN_GAIT, WALK_GAIT, run_gait
from sim.kinematics import Reference
from sim.physics import PhysicsParams, PyBulletWorld
from sim.robot import RobotParams
from sim.spec import catalogue


@dataclass(frozen=True)
class Row:
    name: str
    activations: int
    physics_steps: int
    wall: float
    cpu: float

    def to_dict(self) -> dict[str, float | int | str]:
        return {
            "name": self.name,
            "activations": self.activations,
            "physics_steps": self.physics_steps,
            "wall_s": self.wall,
            "cpu_s": self.cpu,
            "activations_per_s_wall": self.activations / self.wall if self.activations else 0.0,
            "activations_per_s_cpu": self.activations / self.cpu if self.activations else 0.0,
            "steps_per_s_wall": self.physics_steps / self.wall,
            "steps_per_s_cpu": self.physics_steps / self.cpu,
            "steps_per_activation": self.physics_steps / self.activations
            if self.activations
            else 0.0,
        }


Workload = Callable[[], tuple[int, int] | tuple[int, int, float, float]]


def timed(fn: Workload) -> tuple[int, int, float, float]:
    """Activations, physics steps, wall and CPU seconds: the workload's own timing of its
    activations where it gives one, else the whole call."""
    w0, c0 = time.perf_counter(), time.process_time()
    out = fn()
    wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    if len(out) == 4:
        return out
    return out[0], out[1], wall, cpu


def raw_physics(n: int = 5000) -> tuple[int, int]:
    p = RobotParams()
    world = PyBulletWorld(p, PhysicsParams())
    ref = Reference.neutral(p)
    world.reset(ref)
    for _ in range(n // world.physics.substeps):
        world.command(ref)
    world.close()
    return 0, n


def gait(which: str, cycles: int) -> Callable[[], tuple[int, int, float, float]]:
    def run() -> tuple[int, int, float, float]:
        rep = run_gait(TURN_GAIT if which == "turn" else WALK_GAIT, cycles)
        return rep.activations, rep.physics_steps, rep.step_time, rep.step_cpu

    return run


def random_safe(n: int, seed: int, backend: str) -> Callable[[], tuple[int, int]]:
    def run() -> tuple[int, int]:
        rep = explore(catalogue(), n, seed, backend=backend)
        return rep.transitions_observed, int(rep.physics_steps_per_second * rep.wall_time)

    return run


def audit(n: int, seed: int) -> Callable[[], tuple[int, int]]:
    from sim.audit import run_audit
    from supervisor import compile_spec, load_spec

    spec = load_spec(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..",
                                  "specs", "quadruped.toml"))
    sup = compile_spec(spec)  # not timed

    def run() -> tuple[int, int]:
        rep = run_audit(spec, sup, n, seed)
        return rep.transitions_observed, int(rep.physics_steps_per_second * rep.wall_time)

    return run


#: the walking basis's stride goals (front, rear; m), of the "walking basis" and "limit
#: predicates" rows
STRIDE = (0.02, 0.04)

def walking_basis(spec_name: str, n: int, seed: int,
                  follow: bool = False) -> Callable[[], tuple[int, int]]:
    """``n`` uniform allowed activations of the shipped spec ``spec_name`` on PyBullet with
    the walking trial's shifts and predicate thresholds (``deds learn --task walk``'s
    defaults, :data:`sim.tasks.TASK_DEFAULTS`), and its footholds that follow (``follow``)
    or the stride goals 0.02, 0.04 m."""
    import numpy as np

    from sim.env_config import EnvConfig
    from sim.runs import robot_env
    from sim.spec import shipped_spec_path
    from sim.tasks import TASK_DEFAULTS
    from supervisor import compile_spec, load_spec

    path = shipped_spec_path(spec_name)
    spec = load_spec(path)
    sup = compile_spec(spec)  # not timed
    d = TASK_DEFAULTS["walk"]
    cfg = EnvConfig(kind="pybullet", spec=path, stride=None if follow else STRIDE,
                    follow=d.follow if follow else None, shift_margin=d.shift_margin,
                    shift_from=d.shift_from, lift_margin=d.lift_margin)

    def run() -> tuple[int, int]:
        env = robot_env(cfg, spec, backend="pybullet", task="walk")
        rng = np.random.default_rng(seed)
        steps = 0
        try:
            env.reset(seed=seed)
            for _ in range(n):
                allowed = tuple(sup.allowed(env.state))
                _, _, terminated, _, info = env.step(int(allowed[int(rng.integers(len(allowed)))]))
                steps += int(info["physics_steps"])
                if terminated:
                    env.reset(seed=seed)
        finally:
            env.close()
        return n, steps

    return run


def spread(values: list[float]) -> tuple[float, float, float]:
    """Median, min and max."""
    return statistics.median(values), min(values), max(values)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--activations", type=int, default=300, help="random activations per row")
    ap.add_argument("--cycles", type=int, default=6, help="gait cycles per gait row")
    ap.add_argument("--repeats", type=int, default=5, help="runs of every row (median, min-max)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", metavar="PATH", help="also write the rows (every run) as JSON")
    args = ap.parse_args(argv)
    if args.repeats < 1:
        ap.error(f"--repeats must be at least 1, got {args.repeats}")
    table: list[tuple[str, list[Row]]] = []
    for name, fn in (
        ("raw physics", raw_physics),
        ("turning gait", gait("turn", args.cycles)),
        ("walking gait", gait("walk", args.cycles)),
        ("random safe", random_safe(args.activations, args.seed, "pybullet")),
        ("audit", audit(args.activations, args.seed)),
        ("kinematic backend", random_safe(args.activations, args.seed, "kinematic")),
        ("walking default", walking_basis("quadruped_follow", args.activations, args.seed,
                                          follow=True)),
        ("walking basis", walking_basis("quadruped_crawl", args.activations, args.seed)),
        ("limit predicates", walking_basis("quadruped_limit", args.activations, args.seed)),
    ):
        runs = []
        for _ in range(args.repeats):
            acts, steps, wall, cpu = timed(fn)
            runs.append(Row(name, acts, steps, wall, cpu))
        table.append((name, runs))
    if args.json:
        from supervisor.fileio import atomic_write_text

        atomic_write_text(args.json, json.dumps(
            [{"name": name, "runs": [r.to_dict() for r in runs]} for name, runs in table],
            indent=1) + "\n")
    print(f"python {sys.version.split()[0]}, {os.cpu_count()} cpus, load "
          f"{os.getloadavg()[0]:.2f}; median (min-max) of {args.repeats} runs per row")
    head = (f"{'row':18s} {'acts':>5s} {'steps/act':>9s} {'act/s wall':>19s} "
            f"{'act/s cpu':>9s} {'steps/s wall':>21s}")
    print(head)
    print("-" * len(head))
    for name, runs in table:
        d = [r.to_dict() for r in runs]
        aw = spread([float(x["activations_per_s_wall"]) for x in d])
        ac = spread([float(x["activations_per_s_cpu"]) for x in d])
        sw = spread([float(x["steps_per_s_wall"]) for x in d])
        acts_txt = f"{runs[0].activations:5d}" if runs[0].activations else f"{'-':>5s}"
        per = f"{float(d[0]['steps_per_activation']):9.0f}" if runs[0].activations else \
            f"{'-':>9s}"
        rate = f"{aw[0]:6.1f} ({aw[1]:.1f}-{aw[2]:.1f})" if runs[0].activations else \
            f"{'-':>19s}"
        cpu_txt = f"{ac[0]:9.1f}" if runs[0].activations else f"{'-':>9s}"
        print(f"{name:18s} {acts_txt} {per} {rate:>19s} {cpu_txt} "
              f"{f'{sw[0]:7.0f} ({sw[1]:.0f}-{sw[2]:.0f})':>21s}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
