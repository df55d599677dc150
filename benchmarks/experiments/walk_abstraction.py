"""Does the predicate abstraction contain a walking gait? The model-optimal policy, executed.

Pools the estimated transition models of the given runs, computes the policy that is optimal
*on that model* (value iteration, discount ``--gamma``, over the (state, action) pairs tried
at least ``--min-count`` times), scores it on the model (expected reward per activation, as
``deds learn-speed`` does), then executes it on the PyBullet robot for ``--activations``
activations from the start stance and reports what it really does. A model that promises
progress its own optimal policy does not deliver is not Markov in the learner's state: the
same (state, action) moves the robot differently in configurations the state does not tell
apart.

    python -m benchmarks.experiments.walk_abstraction out/runs/walk-q-s0 out/runs/walk-dyna-s0
"""

from __future__ import annotations

import argparse
import json
import statistics
from pathlib import Path

from supervisor.learning.memory import step_key
from supervisor.learning.model_score import (
    model_optimal_policy,
    policy_score,
    run_model,
    visit_distribution,
)
from supervisor.learning.rundir import read_config
from supervisor.learning.transitions import TransitionModel


def execute(policy: dict[int, int], spec_path: str, memory: str, task: str,
            activations: int, seed: int = 0) -> dict[str, float]:
    """Run ``policy`` (uniform allowed actions where it has no entry) on the robot."""
    import random

    from sim import QuadrupedDedsEnv
    from supervisor import compile_spec, load_spec

    spec = load_spec(spec_path)
    sup = compile_spec(spec)
    env = QuadrupedDedsEnv(spec)
    env.reset(seed=seed)
    rng = random.Random(seed)
    fwd: list[float] = []
    rot: list[float] = []
    key = env.state
    off = 0
    for _ in range(activations):
        s = env.state
        allowed = sup.allowed(s)
        a = policy.get(key, -1)
        if a not in allowed:
            off += 1
            a = allowed[rng.randrange(len(allowed))]
        _, _, term, _, info = env.step(a)
        fwd.append(float(info["translation_body"][0]))
        rot.append(float(info["rotation"]))
        key = step_key(memory, s, a, env.state)
        if term:
            break
    env.close()
    half = len(fwd) // 2
    return {"activations": len(fwd), "off_policy": off,
            "forward_mm_per_act": 1000 * statistics.mean(fwd),
            "forward_mm_per_act_second_half": 1000 * statistics.mean(fwd[half:]),
            "rotation_rad_per_act": statistics.mean(rot)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--min-count", type=int, nargs="+", default=[1, 5])
    ap.add_argument("--gamma", type=float, default=0.95)
    ap.add_argument("--activations", type=int, default=600)
    ap.add_argument("--json", help="also write the results here")
    args = ap.parse_args()
    cfgs = [read_config(r) for r in args.runs]
    if len({c.memory for c in cfgs}) != 1 or len({c.task for c in cfgs}) != 1:
        raise SystemExit("pool runs of one task and one memory only")
    model = TransitionModel.merged([run_model(r) for r in args.runs])
    start = visit_distribution(model)
    results = []
    print("| pairs tried ≥ | policy states | model's expected reward / act. "
          "| executed: forward mm / act. (second half) | off-policy |")
    print("|---:|---:|---:|---|---:|")
    for k in args.min_count:
        pol = model_optimal_policy(model, args.gamma, k)
        score = policy_score(pol, model, start, 400)
        got = execute(pol, cfgs[0].env["spec"], cfgs[0].memory, cfgs[0].task, args.activations)
        results.append({"min_count": k, "states": len(pol), "model_score": score, **got})
        print(f"| {k} | {len(pol)} | {score:.3f} | {got['forward_mm_per_act']:.2f} "
              f"({got['forward_mm_per_act_second_half']:.2f}) | {got['off_policy']} |")
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=2) + "\n")


if __name__ == "__main__":
    main()
