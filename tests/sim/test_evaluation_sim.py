"""Scoring by execution on the robot: forking PyBullet (and the kinematic robot) for an
evaluation leaves the trial bit-identical."""

from __future__ import annotations

import hashlib
from pathlib import Path

import pytest

from sim.env_config import EnvConfig
from sim.env_kinds import EnvKind
from sim.runs import load_run, make_env, resolve_spec, run_feature, run_task
from supervisor.learning import LearnConfig, run_trial
from supervisor.learning.evaluation import read_evaluations
from supervisor.learning.gate import Gate
from supervisor.learning.rundir import load_checkpoint_arrays


def _trial(out: Path, kind: EnvKind, eval_every: int) -> str:
    ec = EnvConfig(kind=kind, spec=resolve_spec(None))
    spec, sup = load_run(ec)
    cfg = LearnConfig(task="turn", steps=120, explore_until=80, method="q", seed=4, q0=2.0,
                      eval_every=eval_every, eval_steps=12, checkpoint_every=40,
                      env=ec.to_dict())
    env = make_env(ec, spec, sup, True)
    try:
        run_trial(out, cfg, Gate(sup, len(spec.actions)), env, task=run_task(cfg),
                  feature=run_feature(cfg))
    finally:
        env.close()
    ck = load_checkpoint_arrays(out)  # its meta records the config, which differs
    return hashlib.sha256((out / "log.jsonl").read_bytes() + ck["q"].tobytes()
                          + ck["row_states"].tobytes() + ck["snaps"].tobytes()).hexdigest()


@pytest.mark.parametrize("kind", ["pybullet", "kinematic"])
def test_evaluations_leave_the_physics_trial_bit_identical(tmp_path: Path,
                                                           kind: EnvKind) -> None:
    assert _trial(tmp_path / "plain", kind, 0) == _trial(tmp_path / "scored", kind, 40)
    evals = read_evaluations(tmp_path / "scored")
    assert [(e.t, e.policy) for e in evals] == [(0, "random"), (0, "greedy"), (40, "greedy"),
                                                (80, "greedy"), (120, "greedy")]
    assert all(e.steps == 12 and e.falls == 0 for e in evals)


def test_a_forked_what_if_leaves_the_trial_bit_identical() -> None:
    """Save, run other actions, restore: the trial then continues exactly as one never
    forked (oracle: the same actions without the fork). PyBullet's own restoreState does
    not give this (its solver keeps hidden state), so the fork's steps run in a copy."""
    import numpy as np

    from sim.env import QuadrupedDedsEnv
    from sim.spec import catalogue
    from supervisor import compile_spec

    spec = catalogue()
    sup = compile_spec(spec)

    def run(fork_at: int) -> list[tuple[int, float]]:
        env = QuadrupedDedsEnv(spec, backend="pybullet", task="turn")
        env.reset(seed=4)
        pick = np.random.default_rng(4)
        out = []
        try:
            for t in range(16):
                if t == fork_at:
                    saved = env.save_state()
                    other = np.random.default_rng(99)
                    for _ in range(12):
                        env.step(int(other.choice(list(sup.allowed(env.state)))))
                    env.restore_state(saved)
                    env.discard_state(saved)
                _, _, _, _, info = env.step(int(pick.choice(list(sup.allowed(env.state)))))
                out.append((env.state, info["rotation"]))
        finally:
            env.close()
        return out

    assert run(10) == run(-1)
