"""Walking trials whose learner sees more than the DEDS state: an experiment, not an API.

The DEDS state does not say where the feet stand relative to the body, and session 5 found
the walkers stuck in configurations the predicates cannot tell apart (docs/results.md).
This script refines the learner's state by a discrete *signature* of the foot
configuration, read from the simulated robot after every activation, and optionally
measures forward progress on a point between the body and the feet centroid (reward
shaping). The supervisor still gates by the DEDS state; the learner's key is
``(DEDS state, signature, previous DEDS state)`` (``--no-memory``: without the previous
state), the signature in the key's feature field. The refinement is done by replacing the
runner's two key functions for this process, so the supervisor's predicted successors
(which know no signatures) are not used: model violations are not counted in these runs.
``x4-stall`` is the library's ``LearnConfig.feature = "feet+moved"``, which counts them
(``walk_trials.py run --feature feet+moved``).

Signatures (feet in the body frame, relative to the neutral stance):

* ``back``: the foot furthest behind its neutral position (4 values);
* ``pair``: the two feet furthest behind (6 values);
* ``reach``: for each foot, whether it is within ``--band`` of the edge of its reach
  region (16 values);
* ``x4``: each foot's fore-aft offset in four bands, < −65, −65..−25, −25..+25, > +25 mm
  (256 values); ``x4-stall``: the same and whether the last activation left the body
  where it was (under 0.5 mm; 512 values);
* ``grid``: the eight body-frame foot coordinates rounded to ``--band`` (as many values as
  the run visits);
* ``stall``: only whether the last activation left the body where it was (2 values);
* ``none``: no signature (with the memory: ``--memory state``).

``--shaping K``: the walk reward's forward progress is that of the point ``(1 − K) body +
K feet centroid`` (K = 0: the body, as in ``deds learn``); body and feet stay within reach
of each other, so the long-run forward speed of every policy is the same for every K. The
body's own forward progress per activation is written to ``body_forward.npy``.

    python benchmarks/walk_signatures.py --out out/s6/gait-x4-dyna --actions gait \\
        --signature x4 --no-memory --method dyna
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from sim import QuadrupedDedsEnv, SupervisedEnv  # noqa: E402
from sim.activation import ControlParams, MotionOptions  # noqa: E402
from sim.env import foot_bands  # noqa: E402
from sim.kinematics import Measurement, Reach  # noqa: E402
from sim.tasks import DEFAULT_WEIGHTS  # noqa: E402
from supervisor import compile_spec  # noqa: E402
from supervisor.learning import LearnConfig, memory, run_trial, runner  # noqa: E402
from supervisor.learning.gate import Gate  # noqa: E402

sys.path.insert(0, str(ROOT / "benchmarks"))
from walk_trials import ACTION_SETS, action_set  # noqa: E402

SIGNATURES = ("none", "stall", "back", "pair", "reach", "x4", "x4-stall", "grid")


def body_frame_feet(m: Measurement) -> list[tuple[float, float]]:
    c, s = math.cos(m.yaw), math.sin(m.yaw)
    out = []
    for f in m.feet:
        dx, dy = f[0] - m.body[0], f[1] - m.body[1]
        out.append((c * dx + s * dy, -s * dx + c * dy))
    return out


def signature_fn(name: str, env: QuadrupedDedsEnv, band: float) -> Callable[[], int]:
    """The signature of the env's current configuration, as a small integer."""
    robot = env.robot
    neutral = [robot.neutral_foot_body(leg)[:2] for leg in range(4)]
    inner = Reach(r_min=0.05 + band, r_max=0.235 - band, yaw_max=0.85 - 4 * band)
    cells: dict[tuple[int, ...], int] = {}
    last: list[tuple[float, float] | None] = [None]

    def offsets() -> list[float]:
        return [f[0] - n[0] for f, n in zip(body_frame_feet(env.measurement), neutral,
                                            strict=True)]

    def still() -> bool:
        b = env.measurement.body
        prev, last[0] = last[0], (b[0], b[1])
        return prev is not None and math.hypot(b[0] - prev[0], b[1] - prev[1]) < 5e-4

    def sig() -> int:
        if name == "none":
            return 0
        if name == "stall":
            return int(still())
        if name == "back":
            ex = offsets()
            return min(range(4), key=ex.__getitem__)
        if name == "pair":
            ex = offsets()
            a, b = sorted(sorted(range(4), key=ex.__getitem__)[:2])
            return 4 * a + b
        if name == "reach":
            feet = body_frame_feet(env.measurement)
            return sum((0 if inner.contains(robot, leg, feet[leg]) else 1) << leg
                       for leg in range(4))
        if name in ("x4", "x4-stall"):
            v = foot_bands(robot, env.measurement)
            if name == "x4-stall":
                v += 256 * still()
            return v
        key = tuple(round(c / band) for f in body_frame_feet(env.measurement) for c in f)
        return cells.setdefault(key, len(cells))

    return sig


def shaped(env: QuadrupedDedsEnv, k: float, body_forward: list[float]) -> None:
    """Report forward progress of ``(1 − k) body + k feet centroid`` in ``info``."""
    inner_step = env.step

    def point(m: Measurement) -> tuple[float, float]:
        fx = sum(f[0] for f in m.feet) / 4
        fy = sum(f[1] for f in m.feet) / 4
        return (1 - k) * m.body[0] + k * fx, (1 - k) * m.body[1] + k * fy

    def step(a: int) -> Any:
        before = env.measurement
        p0 = point(before)
        obs, r, term, trunc, info = inner_step(a)
        p1 = point(env.measurement)
        c, s = math.cos(before.yaw), math.sin(before.yaw)
        dx, dy = p1[0] - p0[0], p1[1] - p0[1]
        body_forward.append(float(info["translation_body"][0]))
        info["translation_body"] = (c * dx + s * dy, -s * dx + c * dy)
        return obs, r, term, trunc, info

    env.step = step  # type: ignore[method-assign]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("--spec", default="specs/quadruped.toml")
    ap.add_argument("--actions", default="paper", choices=("paper", *ACTION_SETS))
    ap.add_argument("--signature", default="none", choices=SIGNATURES)
    ap.add_argument("--band", type=float, default=0.02, help="m: the reach band or grid cell")
    ap.add_argument("--no-memory", action="store_true", help="no previous DEDS state")
    ap.add_argument("--shaping", type=float, default=0.0, metavar="K")
    ap.add_argument("--method", default="q", choices=("q", "dyna", "random"))
    ap.add_argument("--gamma", type=float, default=0.9)
    ap.add_argument("--q0", type=float, default=2.0)
    ap.add_argument("--rotation-weight", type=float, default=None, metavar="W",
                    help="the walk task's rotation weight (default: TaskWeights().walk_rotation)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--steps", type=int, default=45_000)
    ap.add_argument("--explore-until", type=int, default=40_000)
    ap.add_argument("--backend", default="kinematic", choices=("pybullet", "kinematic"))
    ap.add_argument("--viable-margin", type=float, default=None, metavar="M")
    args = ap.parse_args(argv)

    spec = action_set(args.spec, args.actions)
    sup = compile_spec(spec)
    env = QuadrupedDedsEnv(spec, task="walk", backend=args.backend,
                           control=ControlParams(options=MotionOptions(viable_margin=args.viable_margin)))
    body_forward: list[float] = []
    if args.shaping:
        shaped(env, args.shaping, body_forward)
    sig = signature_fn(args.signature, env, args.band)
    keep_prev = not args.no_memory

    def learner_key(state: int, remembered: int, mem: str, feature: int = 0) -> int:
        return memory.learner_key(state, -1, "none", sig())

    def step_key(mem: str, state: int, action: int, next_state: int, feature: int = 0) -> int:
        return memory.learner_key(next_state, state if keep_prev else -1, "state", sig())

    setattr(runner, "learner_key", learner_key)  # noqa: B010 - this process only
    setattr(runner, "step_key", step_key)  # noqa: B010
    setattr(memory.MemoryGate, "predicted", lambda self, key, action, *_: None)  # noqa: B010

    cfg = LearnConfig(task="walk", steps=args.steps, explore_until=args.explore_until,
                      method=args.method, seed=args.seed, gamma=args.gamma, q0=args.q0,
                      memory="state",
                      weights={**DEFAULT_WEIGHTS.to_dict(),
                               **({"walk_rotation": args.rotation_weight}
                                  if args.rotation_weight is not None else {})},
                      env={"kind": args.backend, "spec": args.spec, "actions": args.actions,
                           "signature": args.signature, "band": args.band,
                           "no_memory": args.no_memory, "shaping": args.shaping,
                           **({"viable_margin": args.viable_margin}
                              if args.viable_margin is not None else {})})
    try:
        summary = run_trial(args.out, cfg, Gate(sup, len(spec.actions)), SupervisedEnv(env, sup))
    finally:
        env.close()
    rows = runner.read_log(args.out)
    fwd = np.array(body_forward if body_forward else [r["fwd"] for r in rows])
    if body_forward:
        np.save(Path(args.out) / "body_forward.npy", fwd)
    blocks = [1000 * float(fwd[i:i + 5000].mean()) for i in range(0, len(fwd), 5000)]
    g = fwd[args.explore_until:]
    print(f"{args.out}: falls {summary['falls']}, {summary['activations_per_second']} act/s, "
          f"{summary['learner_states']} learner states, {summary['still_at_end']} still at "
          f"the end; body forward mm/act per 5,000: "
          f"{' '.join(f'{b:+.2f}' for b in blocks)}; greedy {1000 * float(g.mean()):+.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
