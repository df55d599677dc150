"""Gate lookup cost per learning step, and the learner's own overhead per step.

The gate is queried with the supervised states of ``specs/quadruped.toml`` in a random
order; the learner (select + update, and for Dyna the planning sweeps) is timed on
transitions drawn from the supervisor itself, so no physics time is included.

    python benchmarks/bench_gate.py [--quick] [--json FILE]
"""

from __future__ import annotations

import statistics
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from benchmarks.common import table_main
from supervisor import compile_spec, load_spec
from supervisor.learning.agent import LearnerParams, QLearner
from supervisor.learning.gate import Gate

ROOT = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class Cost:
    what: str
    repeats: int
    median_us: float
    min_us: float
    max_us: float
    per: str


def _gate_lookup(gate: Gate, states: np.ndarray, repeats: int) -> Cost:
    samples = []
    lookup = gate.allowed
    for _ in range(repeats):
        t0 = time.perf_counter()
        for s in states:
            lookup(s)
        samples.append((time.perf_counter() - t0) / len(states) * 1e6)
    return Cost("gate.allowed(state)", repeats, statistics.median(samples), min(samples),
                max(samples), "lookup")


def _learner(gate: Gate, sup: object, steps: int, repeats: int, sweeps: int) -> Cost:
    samples = []
    for rep in range(repeats):
        rng = np.random.default_rng(rep)
        agent = QLearner(gate, LearnerParams())
        s = sup.initial[0]  # type: ignore[attr-defined]
        t0 = time.perf_counter()
        for _ in range(steps):
            a = agent.select(s, 0.5, float(rng.random()))
            succ = gate.predicted(s, a)
            outcomes = sorted(succ) if succ else [s]
            s2 = outcomes[int(rng.integers(len(outcomes)))]
            agent.learn(s, a, float(rng.normal()), s2, succ)
            if sweeps:
                agent.plan(sweeps)
            s = s2
        samples.append((time.perf_counter() - t0) / steps * 1e6)
    name = "Q-learning select + update" if not sweeps else (
        f"Dyna select + update + {sweeps} planning sweeps")
    return Cost(name, repeats, statistics.median(samples), min(samples), max(samples),
                "learning step (includes drawing an outcome from the supervisor)")


def run(quick: bool = False) -> list[Cost]:
    sup = compile_spec(load_spec(ROOT / "specs" / "quadruped.toml"))
    gate = Gate(sup, len(sup.spec.actions))
    rng = np.random.default_rng(0)
    states = rng.choice(np.asarray(sup.states), size=20_000 if quick else 200_000).tolist()
    repeats = 3 if quick else 7
    steps = 500 if quick else 3000
    return [_gate_lookup(gate, states, repeats),
            _learner(gate, sup, steps, repeats, 0),
            _learner(gate, sup, steps // 5, repeats, 3)]


def table(rows: list[Cost]) -> str:
    lines = ["| measurement | median µs | spread (min-max) | repeats | per |",
             "|---|---:|---:|---:|---|"]
    for r in rows:
        lines.append(f"| {r.what} | {r.median_us:.3f} | {r.min_us:.3f}-{r.max_us:.3f} | "
                     f"{r.repeats} | {r.per} |")
    return "\n".join(lines)


def main() -> None:
    table_main(__doc__ or "", run, table)


if __name__ == "__main__":
    main()
