"""Benchmark of the physics side: physics steps/s and activations/s on one core.

    python benchmarks/bench_sim.py            # table
    python benchmarks/bench_sim.py --json     # machine-readable
    python benchmarks/bench_sim.py --activations 400 --seed 1

Rows:
  raw physics        stepSimulation of the standing robot (12 position-controlled joints)
  turning gait       the hand-written turning cycle (sim.gaits.TURN_GAIT)
  walking gait       the hand-written walking cycle (sim.gaits.WALK_GAIT)
  random safe        random actions allowed by the paper's safety rule (sim.audit.explore)
  audit              random actions allowed by the compiled specs/quadruped.toml supervisor
                     (the workload of ``deds audit``), outcomes checked
  kinematic backend  the same random run on the ideal rigid robot (no physics)
Rates are given per wall-clock second and per CPU second of this process (the latter is
less sensitive to other load on the machine).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from sim.audit import explore
from sim.control_basis import default_spec
from sim.gaits import TURN_GAIT, WALK_GAIT, run_gait
from sim.model import Reference
from sim.physics import PhysicsParams, PyBulletWorld
from sim.robot import RobotParams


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


def timed(fn: Callable[[], tuple[int, int]]) -> tuple[int, int, float, float]:
    w0, c0 = time.perf_counter(), time.process_time()
    acts, steps = fn()
    return acts, steps, time.perf_counter() - w0, time.process_time() - c0


def raw_physics(n: int = 5000) -> tuple[int, int]:
    p = RobotParams()
    world = PyBulletWorld(p, PhysicsParams())
    ref = Reference.neutral(p)
    world.reset(ref)
    for _ in range(n // world.physics.substeps):
        world.command(ref)
    world.close()
    return 0, n


def gait(which: str, cycles: int) -> Callable[[], tuple[int, int]]:
    def run() -> tuple[int, int]:
        rep = run_gait(TURN_GAIT if which == "turn" else WALK_GAIT, cycles)
        return rep.activations, rep.physics_steps

    return run


def random_safe(n: int, seed: int, backend: str) -> Callable[[], tuple[int, int]]:
    def run() -> tuple[int, int]:
        rep = explore(default_spec(), n, seed, backend=backend)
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


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--activations", type=int, default=300, help="random activations per row")
    ap.add_argument("--cycles", type=int, default=6, help="gait cycles per gait row")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    rows = []
    for name, fn in (
        ("raw physics", raw_physics),
        ("turning gait", gait("turn", args.cycles)),
        ("walking gait", gait("walk", args.cycles)),
        ("random safe", random_safe(args.activations, args.seed, "pybullet")),
        ("audit", audit(args.activations, args.seed)),
        ("kinematic backend", random_safe(args.activations, args.seed, "kinematic")),
    ):
        acts, steps, wall, cpu = timed(fn)
        rows.append(Row(name, acts, steps, wall, cpu))
    if args.json:
        print(json.dumps([r.to_dict() for r in rows], indent=2))
        return 0
    print(f"python {sys.version.split()[0]}, {os.cpu_count()} cpus, load {os.getloadavg()[0]:.2f}")
    head = (
        f"{'row':18s} {'acts':>5s} {'steps/act':>9s} {'act/s wall':>10s} {'act/s cpu':>9s} "
        f"{'steps/s wall':>12s} {'steps/s cpu':>11s}"
    )
    print(head)
    print("-" * len(head))
    for r in rows:
        d = r.to_dict()
        print(
            f"{r.name:18s} {r.activations:5d} {d['steps_per_activation']:9.0f} "
            f"{d['activations_per_s_wall']:10.1f} {d['activations_per_s_cpu']:9.1f} "
            f"{d['steps_per_s_wall']:12.0f} {d['steps_per_s_cpu']:11.0f}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
