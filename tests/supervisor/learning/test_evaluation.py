"""Scoring by execution: evaluations leave the trial untouched, score what a replay scores,
and survive an interrupted run."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from sim.features import feature
from sim.tasks import task
from supervisor import compile_spec, load_spec
from supervisor.automaton import Supervisor
from supervisor.errors import RunError
from supervisor.learning import LearnConfig, run_trial
from supervisor.learning.abstract_env import AbstractDedsEnv
from supervisor.learning.evaluation import read_evaluations
from supervisor.learning.gate import Gate
from supervisor.learning.rundir import load_checkpoint_arrays, read_log
from supervisor.learning.tasks import measures
from tests.paths import ROOT

SPEC = ROOT / "specs" / "quadruped_small.toml"


@pytest.fixture(scope="module")
def sup() -> Supervisor:
    return compile_spec(load_spec(SPEC))


def _cfg(**kw: Any) -> LearnConfig:
    base: dict[str, Any] = {"task": "turn", "steps": 400, "explore_until": 300, "method": "q",
                            "seed": 5, "checkpoint_every": 100, "q0": 1.0,
                            "env": {"kind": "abstract", "spec": str(SPEC)}}
    base.update(kw)
    return LearnConfig(**base)


class _Interrupted(AbstractDedsEnv):
    """Stops the trial (as a kill would) after ``limit`` steps of its own."""

    limit = 10**9

    def step(self, action: int) -> tuple[dict[str, Any], float, bool, bool, dict[str, Any]]:
        self.limit -= 1
        if self.limit < 0:
            raise KeyboardInterrupt
        return super().step(action)


def _run(out: Path, sup: Supervisor, cfg: LearnConfig, env: Any = None,
         resume: bool = False) -> dict[str, Any]:
    n = len(sup.spec.actions)
    env = env if env is not None else AbstractDedsEnv(sup, n, sup.initial[0])
    return run_trial(out, cfg, Gate(sup, n), env, task=task(cfg.task), feature=feature(cfg.feature),
                     resume=resume)


@pytest.mark.parametrize(("method", "memory", "feat"),
                         [("q", "none", "none"), ("dyna", "state", "moved"),
                          ("random", "none", "none")])
def test_evaluations_leave_the_trial_bit_identical(tmp_path: Path, sup: Supervisor,
                                                   method: str, memory: str, feat: str) -> None:
    plain = _cfg(method=method, memory=memory, feature=feat)
    scored = _cfg(method=method, memory=memory, feature=feat, eval_every=70, eval_steps=25)
    _run(tmp_path / "a", sup, plain)
    _run(tmp_path / "b", sup, scored)
    assert (tmp_path / "a/log.jsonl").read_bytes() == (tmp_path / "b/log.jsonl").read_bytes()
    qa, qb = (load_checkpoint_arrays(tmp_path / d) for d in "ab")
    assert np.array_equal(qa["q"], qb["q"])
    assert np.array_equal(qa["row_states"], qb["row_states"])
    evals = read_evaluations(tmp_path / "b")
    assert [e.t for e in evals if e.policy == "greedy"] == [0, 70, 140, 210, 280, 350, 400]
    assert [e.policy for e in evals].count("random") == 1
    assert not (tmp_path / "a" / "evals.jsonl").read_text()


def test_final_evaluation_scores_what_a_replay_scores(tmp_path: Path, sup: Supervisor) -> None:
    """Oracle: a fresh env replays the logged actions, then the checkpoint's greedy policy
    (argmax of Q over the allowed actions, the first allowed for an unseen state) runs."""
    cfg = _cfg(eval_every=100, eval_steps=30, method="dyna")
    _run(tmp_path / "r", sup, cfg)
    final = [e for e in read_evaluations(tmp_path / "r") if e.policy == "greedy"][-1]
    assert final.t == cfg.steps
    n = len(sup.spec.actions)
    gate = Gate(sup, n)
    env = AbstractDedsEnv(sup, n, sup.initial[0])
    obs, _ = env.reset(seed=cfg.seed)
    for row in read_log(tmp_path / "r"):
        obs, *_ = env.step(int(row["a"]))
        if row["reset"]:
            obs, _ = env.reset()
    ck = load_checkpoint_arrays(tmp_path / "r")
    rows = {int(s): i for i, s in enumerate(ck["row_states"])}
    tk = task("turn")
    s = int(obs["state"])
    prog, err = [], []
    for _ in range(cfg.eval_steps):
        allowed = list(gate.allowed(s))
        if s in rows:
            q = ck["q"][rows[s]]
            a = max(allowed, key=lambda x: (q[x], -x))
        else:
            a = allowed[0]
        obs, _, _, _, info = env.step(a)
        p, e = tk.progress_and_error(measures(info))
        prog.append(p)
        err.append(e)
        s = int(obs["state"])
        if not gate.allowed(s):
            break
    assert final.steps == len(prog)
    assert final.progress == pytest.approx(float(np.mean(prog)), abs=1e-8)
    assert final.error == pytest.approx(float(np.mean(err)), abs=1e-8)


def test_resumed_run_has_the_evaluations_of_an_uninterrupted_one(tmp_path: Path,
                                                                 sup: Supervisor) -> None:
    cfg = _cfg(eval_every=60, eval_steps=20)
    _run(tmp_path / "full", sup, cfg)
    n = len(sup.spec.actions)
    env = _Interrupted(sup, n, sup.initial[0])
    env.limit = 290 + 4 * 20  # past the checkpoint at 200 and the evaluations up to 240
    with pytest.raises(KeyboardInterrupt):
        _run(tmp_path / "cut", sup, cfg, env=env)
    assert len(read_evaluations(tmp_path / "cut")) >= len(
        [e for e in read_evaluations(tmp_path / "full") if e.t < 200])
    _run(tmp_path / "cut", sup, cfg, resume=True)
    for name in ("log.jsonl", "evals.jsonl"):
        assert (tmp_path / "cut" / name).read_text() == (tmp_path / "full" / name).read_text()
    full = json.loads((tmp_path / "full/summary.json").read_text())
    cut = json.loads((tmp_path / "cut/summary.json").read_text())
    assert full["last_evaluation"] == cut["last_evaluation"]


def test_evaluation_needs_a_forkable_env(tmp_path: Path, sup: Supervisor) -> None:
    class NoFork:
        def __init__(self, inner: AbstractDedsEnv) -> None:
            self.inner = inner

        def reset(self, **kw: Any) -> Any:
            return self.inner.reset(**kw)

        def step(self, a: int) -> Any:
            return self.inner.step(a)

        def close(self) -> None:
            pass

    n = len(sup.spec.actions)
    with pytest.raises(RunError, match="save_state"):
        _run(tmp_path / "x", sup, _cfg(eval_every=50),
             env=NoFork(AbstractDedsEnv(sup, n, sup.initial[0])))
