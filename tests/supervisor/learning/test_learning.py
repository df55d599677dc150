"""The learner on a small abstract DEDS env (no physics): exploration only over allowed
actions, determinism, model violations, the ablation, learning, Dyna/VI, kill + resume."""

from __future__ import annotations

import itertools
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import pytest

from sim.features import feature
from sim.tasks import reward, task
from supervisor import compile_spec, load_spec
from supervisor.automaton import Supervisor
from supervisor.cli import main
from supervisor.learning import (
    FALL,
    LearnConfig,
    LearnerParams,
    QLearner,
    RunError,
    StepMeasures,
    TemperatureSchedule,
    TransitionModel,
    boltzmann_choice,
    read_log,
    run_trial,
)
from supervisor.learning.abstract_env import AbstractDedsEnv
from supervisor.learning.config import Memory
from supervisor.learning.fsm import build_fsm, cycles, fsm_dot
from supervisor.learning.gate import Gate
from supervisor.learning.model_score import learning_speed, policy_score
from supervisor.learning.tasks import measures
from tests.paths import ROOT

SPEC = ROOT / "specs" / "quadruped_small.toml"


@pytest.fixture(scope="module")
def sup() -> Supervisor:
    return compile_spec(load_spec(SPEC))


def _cfg(**kw: Any) -> LearnConfig:
    base: dict[str, Any] = {"task": "turn", "steps": 400, "explore_until": 300, "method": "q",
                            "seed": 0, "checkpoint_every": 100, "snapshot_every": 50,
                            "env": {"kind": "abstract", "spec": str(SPEC)}}
    base.update(kw)
    return LearnConfig(**base)


def _run(tmp: Path, sup: Supervisor, name: str, **kw: Any) -> dict[str, Any]:
    cfg = _cfg(**kw)
    n = len(sup.spec.actions)
    gate = Gate(sup, n) if cfg.supervised else Gate.ungated(n)
    env = AbstractDedsEnv(sup, n, sup.initial[0])
    return run_trial(tmp / name, cfg, gate, env, task=task(cfg.task, cfg.weights),
                     feature=feature(cfg.feature))


# -- exploration ----------------------------------------------------------------------------
def test_schedule_decays_then_switches_off() -> None:
    sch = TemperatureSchedule(2.0, 0.1, 1000)
    taus = [sch(t) for t in range(0, 1000, 50)]
    assert taus[0] == 2.0
    assert all(a > b for a, b in itertools.pairwise(taus))
    assert sch(999) == pytest.approx(0.1, rel=0.01)
    assert sch(1000) == 0.0 and sch(10**6) == 0.0
    with pytest.raises(ValueError):
        TemperatureSchedule(0.1, 1.0, 10)


def test_boltzmann_choice() -> None:
    q = np.array([0.0, 1.0, 0.5])
    assert boltzmann_choice(q, 0.0, 0.7) == 1
    us = (np.arange(20_000) + 0.5) / 20_000
    picks = np.bincount([boltzmann_choice(q, 0.5, u) for u in us], minlength=3) / us.size
    p = np.exp(q / 0.5) / np.exp(q / 0.5).sum()
    assert np.allclose(picks, p, atol=1e-3)


def test_only_allowed_actions_are_explored(tmp_path: Path, sup: Supervisor) -> None:
    summary = _run(tmp_path, sup, "a")
    rows = read_log(tmp_path / "a")
    assert len(rows) == 400 and summary["falls"] == 0
    for r in rows:
        assert r["a"] in sup.allowed(r["s"])


# -- determinism ------------------------------------------------------------------------------
@pytest.mark.parametrize("method", ["q", "dyna"])
def test_same_seed_same_q_and_actions(tmp_path: Path, sup: Supervisor, method: str) -> None:
    _run(tmp_path, sup, "a", method=method)
    _run(tmp_path, sup, "b", method=method)
    _run(tmp_path, sup, "c", method=method, seed=1)
    qa = np.load(tmp_path / "a" / "checkpoint.npz")["q"]
    qb = np.load(tmp_path / "b" / "checkpoint.npz")["q"]
    assert np.array_equal(qa, qb)
    acts = [[r["a"] for r in read_log(tmp_path / k)] for k in "abc"]
    assert acts[0] == acts[1]
    assert acts[0] != acts[2]


# -- model ------------------------------------------------------------------------------------
def test_model_counts_and_violations() -> None:
    m = TransitionModel()
    pred = frozenset({1, 2})
    assert m.observe(0, 3, 1, 1.0, pred)
    assert m.observe(0, 3, 1, 3.0, pred)
    assert not m.observe(0, 3, 5, 2.0, pred)
    assert m.count(0, 3) == 3 and m.mean_reward(0, 3) == pytest.approx(2.0)
    assert m.outcomes(0, 3) == pytest.approx({1: 2 / 3, 5: 1 / 3})
    assert [v.to_dict() for v in m.violation_list()] == [
        {"state": 0, "action": 3, "outcome": 5, "count": 1}]
    m2 = TransitionModel.from_arrays(m.arrays())
    assert m2.outcomes(0, 3) == m.outcomes(0, 3) and m2.violations == m.violations
    both = TransitionModel.merged([m, m2])
    assert both.count(0, 3) == 6


class _LyingEnv(AbstractDedsEnv):
    """Every 10th step lands in a state the supervisor did not predict."""

    def step(self, action: int) -> tuple[dict[str, Any], float, bool, bool, dict[str, Any]]:
        obs, r, term, trunc, info = super().step(action)
        self._n = getattr(self, "_n", 0) + 1
        if self._n % 10 == 0:
            pred = self.gate.predicted(int(info["state"]), 0) or frozenset()
            for s in self.gate.states:
                if s != info["state"] and self.gate.allowed(s):
                    self._state = s
                    break
            _ = pred
            obs = {"state": self._state}
        return obs, r, term, trunc, info


def test_unpredicted_outcomes_are_reported(tmp_path: Path, sup: Supervisor) -> None:
    cfg = _cfg(steps=200)
    n = len(sup.spec.actions)
    env = _LyingEnv(sup, n, sup.initial[0])
    summary = run_trial(tmp_path / "lie", cfg, Gate(sup, n), env, task=task(cfg.task))
    rows = read_log(tmp_path / "lie")
    bad = [r for r in rows if not r["pred"]]
    assert bad and summary["unpredicted_transitions"] == len(bad)
    for r in bad:
        assert r["s2"] not in sup.successors(r["s"], r["a"])
    assert summary["violations"]


# -- planning ---------------------------------------------------------------------------------
class _ChainSup:
    """Two states, two actions: in state 1 action 0 stays (reward 1), action 1 goes to 2."""

    states = (1, 2)

    def allowed(self, state: int) -> tuple[int, ...]:
        return (0, 1)

    def successors(self, state: int, action: int) -> tuple[int, ...]:
        return (1, 2)


def test_value_iteration_on_the_model_converges() -> None:
    g = Gate(_ChainSup(), 2)
    lr = QLearner(g, LearnerParams("dyna", gamma=0.5))
    for _ in range(3):
        lr.model.observe(1, 0, 1, 1.0)
        lr.model.observe(1, 1, 2, 0.0)
        lr.model.observe(2, 0, 2, 0.0)
        lr.model.observe(2, 1, 1, 0.0)
    lr.plan(200)
    v1 = 1.0 / (1 - 0.5)  # stay in 1 forever
    assert lr.q[lr.rows[1], 0] == pytest.approx(v1)
    assert lr.q[lr.rows[1], 1] == pytest.approx(0.5 * 0.5 * v1)
    assert lr.q[lr.rows[2], 1] == pytest.approx(0.5 * v1)
    assert lr.greedy(1) == 0 and lr.greedy(2) == 1
    pol = {1: 0, 2: 1}
    assert policy_score(pol, lr.model, 2, horizon=10) == pytest.approx(0.9)
    lr.model.observe(2, 1, FALL, -5.0)
    lr.plan(5)  # a fall is terminal: no crash, lower value
    assert lr.q[lr.rows[2], 1] < 0.5 * v1


# -- learning ---------------------------------------------------------------------------------
@pytest.mark.parametrize("method", ["q", "dyna"])
def test_learning_beats_random_allowed_actions(tmp_path: Path, sup: Supervisor,
                                               method: str) -> None:
    learned = _run(tmp_path, sup, "l", method=method, steps=3000, explore_until=2500,
                   snapshot_every=250, checkpoint_every=1000)
    rand = _run(tmp_path, sup, "r", method="random", steps=500, explore_until=0)
    assert learned["greedy"]["reward"] > rand["last_1000"]["reward"] + 0.2
    assert learned["greedy"]["progress"] > 3 * max(rand["last_1000"]["progress"], 0.005)
    speed = learning_speed([str(tmp_path / "l")])
    assert speed[0].activations_to_90 is not None and speed[0].final > 0


def test_ablation_without_supervisor_falls_and_resets(tmp_path: Path, sup: Supervisor) -> None:
    s = _run(tmp_path, sup, "nosup", supervised=False, steps=300)
    rows = read_log(tmp_path / "nosup")
    assert s["falls"] > 0 and s["falls_per_1000"] > 0
    assert s["resets"] >= s["falls"]
    assert all(r["reset"] for r in rows if r["fall"])
    assert s["unpredicted_transitions"] == 0  # nothing is predicted without a supervisor


# -- the learned controller -------------------------------------------------------------------
def test_gait_fsm_and_cycles(tmp_path: Path, sup: Supervisor) -> None:
    _run(tmp_path, sup, "g", method="dyna", steps=800, explore_until=600)
    ck = np.load(tmp_path / "g" / "checkpoint.npz")
    model = TransitionModel.from_arrays(ck)
    pol = {int(s): int(a) for s, a in zip(ck["row_states"], ck["snaps"][-1], strict=False)
           if a >= 0}
    start = read_log(tmp_path / "g", 1)[0]["s"]
    fsm = build_fsm(pol, model, start, 0.05)
    assert fsm.start == start and start in fsm.states
    cyc = cycles(fsm, limit=5)
    assert cyc
    g = fsm.graph()
    for c in cyc:
        for i, s in enumerate(c):
            assert g.has_edge(s, c[(i + 1) % len(c)])
    dot = fsm_dot(fsm, {s: f"S{s}" for s in fsm.states}, {a: f"A{a}" for a in range(10)},
                  highlight=cyc[0])
    assert dot.startswith('digraph "gait"') and "penwidth" in dot


# -- CLI --------------------------------------------------------------------------------------
def _learn_argv(out: Path, *extra: str) -> list[str]:
    return ["learn", "--task", "turn", "--env", "abstract", "--spec", str(SPEC),
            "--steps", "600", "--explore-until", "400", "--checkpoint-every", "100",
            "--no-progress", "--out", str(out), *extra]


def test_cli_learn_plot_gait(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    run = tmp_path / "cli"
    assert main(_learn_argv(run, "--method", "dyna")) == 0
    assert (run / "summary.json").is_file()
    assert main(["plot", str(run)]) == 0
    assert (run / "learning.png").stat().st_size > 1000
    assert (run / "learning.svg").read_text().lstrip().startswith("<?xml")
    dot = tmp_path / "gait.dot"
    assert main(["gait", str(run), "-o", str(dot)]) == 0
    assert "digraph" in dot.read_text()
    assert main(["gait", str(run), "--json"]) == 0
    out = capsys.readouterr().out
    assert '"name": "C1"' in out
    assert main(["learn-speed", str(run), "--json"]) == 0
    # bad input: exit 2
    assert main(_learn_argv(run, "--method", "dyna")) == 0  # complete, same config: no-op
    assert main(_learn_argv(run, "--seed", "5")) == 2  # another run lives there
    assert main(["plot", str(tmp_path / "nothing")]) == 2
    # with a one-step memory the controller's states name the action that led there
    mem = tmp_path / "mem"
    assert main(_learn_argv(mem, "--memory", "state")) == 0
    mem_dot = tmp_path / "mem.dot"
    assert main(["gait", str(mem), "-o", str(mem_dot)]) == 0
    labels = [ln for ln in mem_dot.read_text().splitlines()
              if ln.lstrip().startswith("s") and "label=" in ln and "->" not in ln]
    assert labels and all(" from {" in ln for ln in labels), labels
    assert main(["learn", "--env", "abstract", "--out", str(tmp_path / "x")]) == 2  # no task


# -- kill and resume --------------------------------------------------------------------------
def test_killed_run_resumes_to_the_identical_result(tmp_path: Path, sup: Supervisor) -> None:
    killed = tmp_path / "killed"
    # with the one-step memory: the resumed learner must also restore the previous action
    argv = [sys.executable, "-m", "supervisor", *_learn_argv(killed, "--method", "dyna",
                                                           "--memory", "state",
                                                           "--throttle", "0.004")]
    proc = subprocess.Popen(argv, cwd=ROOT, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, env={**os.environ, "PYTHONPATH": str(ROOT)})
    ck = killed / "checkpoint.npz"
    deadline = time.time() + 60
    while time.time() < deadline:
        if ck.is_file() and len(read_log(killed)) > 250:
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    done_before = len(read_log(killed))
    assert 100 <= done_before < 600, "kill the run between its first checkpoint and its end"
    assert not (killed / "summary.json").exists()
    # the resumed run replays the log to the checkpoint, then continues
    assert main(["learn", "--out", str(killed), "--resume", "--no-progress"]) == 0
    full = tmp_path / "full"
    assert main(_learn_argv(full, "--method", "dyna", "--memory", "state",
                            "--throttle", "0.004")) == 0
    a, b = np.load(killed / "checkpoint.npz"), np.load(full / "checkpoint.npz")
    for key in ("q", "row_states", "model_pair_n", "model_tr_n", "snaps"):
        assert np.array_equal(a[key], b[key]), key
    la, lb = read_log(killed), read_log(full)
    assert [(r["a"], r["s2"]) for r in la] == [(r["a"], r["s2"]) for r in lb]
    assert len(la) == 600
    sa = json.loads((killed / "summary.json").read_text())
    sb = json.loads((full / "summary.json").read_text())
    assert sa["greedy"] == sb["greedy"] and sa["falls"] == sb["falls"]


def test_resume_refuses_a_missing_run(tmp_path: Path) -> None:
    with pytest.raises(RunError):
        from supervisor.learning import read_config

        read_config(tmp_path / "none")
    assert main(["learn", "--out", str(tmp_path / "none"), "--resume"]) == 2


def test_import_supervisor_stays_light() -> None:
    code = ("import sys, supervisor, supervisor.learning, supervisor.learning.gate, "
            "supervisor.learning.abstract_env, supervisor.learning.model_score, "
            "supervisor.learning.fsm, supervisor.cli\n"
            "bad = [m for m in ('pybullet', 'gymnasium', 'matplotlib', 'tqdm', 'sim') "
            "if m in sys.modules]\n"
            "assert not bad, bad")
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)


# -- one-step memory --------------------------------------------------------------------------
class _HubSupervisor:
    """A hub state A (1) with two loops, A -0-> B (2) -1-> A and A -2-> C (4) -3-> A."""

    states = (1, 2, 4)
    initial = (1,)
    _allowed: ClassVar[dict[int, tuple[int, ...]]] = {1: (0, 2), 2: (1,), 4: (3,)}
    _next: ClassVar[dict[tuple[int, int], int]] = {(1, 0): 2, (2, 1): 1, (1, 2): 4, (4, 3): 1}

    def allowed(self, state: int) -> tuple[int, ...]:
        return self._allowed.get(state, ())

    def successors(self, state: int, action: int) -> tuple[int, ...]:
        nxt = self._next.get((state, action))
        return () if nxt is None else (nxt,)


class _HubEnv:
    """Leaving the hub turns the robot (+0.1 rad, reward +1) only into the loop it did not
    just come from, and turns it back (−0.1 rad) otherwise: the best cycle A B A C needs to
    know how A was reached."""

    def __init__(self) -> None:
        self.s, self.prev = 1, -1

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[dict[str, Any], dict[str, Any]]:
        self.s, self.prev = 1, -1
        return {"state": 1}, {}

    def step(self, a: int) -> tuple[dict[str, Any], float, bool, bool, dict[str, Any]]:
        rot = 0.0
        if self.s == 1:
            fresh = (a == 0 and self.prev != 1) or (a == 2 and self.prev != 3)
            rot = 0.1 if fresh else -0.1
        self.s, self.prev = _HubSupervisor._next[(self.s, a)], a
        return ({"state": self.s}, 0.0, False, False,
                {"rotation": rot, "translation_body": (0.0, 0.0), "fall": False})

    def close(self) -> None:
        return None


def _mean_reward(policy: Any, steps: int = 400) -> float:
    env, total = _HubEnv(), 0.0
    env.reset()
    for _ in range(steps):
        _, _, _, _, info = env.step(policy(env.s, env.prev))
        total += reward("turn", StepMeasures(info["rotation"], 0.0, 0.0, False))
    return total / steps


@pytest.mark.parametrize("memory", ["state", "action"])
def test_memory_keys_round_trip_and_the_gate_answers_for_the_deds_state(memory: str) -> None:
    from supervisor.learning.memory import (
        MemoryGate,
        deds_state,
        learner_gate,
        learner_key,
        remembered,
        remembered_of,
    )

    for s, prev in itertools.product((0, 1, 5, 2**24 - 1), (-1, 0, 7, 481)):
        k = learner_key(s, prev, memory)
        assert (deds_state(k), remembered(k)) == (s, prev)
        assert learner_key(s, prev, "none") == s
    assert deds_state(FALL) == FALL
    gate = Gate(_HubSupervisor(), 4)
    mg = learner_gate(gate, memory)
    assert isinstance(mg, MemoryGate) and learner_gate(gate, "none") is gate
    for s in (1, 2, 4):
        for prev in (-1, 0, 1, 2, 3):
            k = learner_key(s, prev, memory)
            assert mg.allowed(k) == gate.allowed(s)
            assert list(mg.allowed_array(k)) == list(gate.allowed_array(s))
            for a in gate.allowed(s):
                pred = mg.predicted(k, a)
                assert pred is not None
                assert {deds_state(x) for x in pred} == set(gate.predicted(s, a) or ())
                assert {remembered(x) for x in pred} == {remembered_of(memory, s, a)}
                assert remembered_of(memory, s, a) == (a if memory == "action" else s)
    with pytest.raises(ValueError, match="memory"):
        learner_gate(gate, "two")


@pytest.mark.parametrize("memory", ["state", "action"])
def test_memory_learns_a_cycle_no_memoryless_policy_can_follow(tmp_path: Path,
                                                                memory: Memory) -> None:
    # oracle: every deterministic memoryless policy, by brute force, vs the best cycle
    from supervisor.learning.memory import learner_key, remembered_of

    sup = _HubSupervisor()
    memoryless = max(_mean_reward(lambda s, prev, pol=pol: pol[s])
                     for pol in ({1: a, 2: 1, 4: 3} for a in (0, 2)))
    best = _mean_reward(lambda s, prev: {2: 1, 4: 3}.get(s, 2 if prev == 1 else 0))
    assert memoryless < 0.0 < best
    final = {}
    mems: tuple[Memory, ...] = ("none", memory)
    for mem in mems:
        cfg = LearnConfig(task="turn", steps=1500, explore_until=1000, method="q", seed=0,
                          memory=mem, q0=2.0, checkpoint_every=500, snapshot_every=100)
        summary = run_trial(tmp_path / mem, cfg, Gate(sup, 4), _HubEnv(), task=task(cfg.task))
        assert summary["memory"] == mem
        ck = np.load(tmp_path / mem / "checkpoint.npz")
        table = {int(k): int(a) for k, a in zip(ck["row_states"], ck["snaps"][-1], strict=True)
                 if a >= 0}

        def policy(s: int, prev: int, table: dict[int, int] = table, mem: str = mem) -> int:
            # the env's ``prev`` is the previous action; the state before is its source
            before = {-1: -1, 0: 1, 1: 2, 2: 1, 3: 4}[prev]
            r = remembered_of(mem, before, prev) if prev >= 0 else -1
            return table[learner_key(s, r, mem)]

        final[mem] = _mean_reward(policy)
    assert final["none"] <= memoryless + 1e-9
    assert final[memory] == pytest.approx(best)


def test_model_optimal_policy_is_the_brute_force_optimum() -> None:
    from supervisor.learning.model_score import model_optimal_policy

    # two states; in 0: action 1 pays 1 and stays, action 2 pays 0 and moves to 1;
    # in 1: action 3 pays 3 and returns to 0, action 4 pays 0.5 and stays
    m = TransitionModel()
    for _ in range(4):
        m.observe(0, 1, 0, 1.0)
        m.observe(0, 2, 1, 0.0)
        m.observe(1, 3, 0, 3.0)
        m.observe(1, 4, 1, 0.5)
    m.observe(0, 9, 1, 100.0)  # tried once: excluded with min_count 2

    def discounted(pol: dict[int, int], gamma: float = 0.95) -> float:
        # exact value from state 0 of a deterministic policy on this chain (oracle)
        step = {(0, 1): (0, 1.0), (0, 2): (1, 0.0), (1, 3): (0, 3.0), (1, 4): (1, 0.5)}
        s, total, g = 0, 0.0, 1.0
        for _ in range(2000):
            s, r = step[(s, pol[s])]
            total += g * r
            g *= gamma
        return total

    best = max(({0: a, 1: b} for a in (1, 2) for b in (3, 4)), key=discounted)
    assert model_optimal_policy(m, 0.95, min_count=2) == best == {0: 2, 1: 3}
    assert model_optimal_policy(m, 0.95, min_count=1)[0] == 9  # the lucky single sample


def test_a_stall_is_the_tail_of_activations_that_changed_nothing() -> None:
    from supervisor.learning.summary import is_still, still_tail

    def row(s: int, s2: int, fwd: float = 0.0, lat: float = 0.0,
            rot: float = 0.0) -> dict[str, Any]:
        return {"s": s, "s2": s2, "fwd": fwd, "lat": lat, "rot": rot}

    moving = [row(1, 2), row(2, 2, fwd=0.01), row(2, 2, rot=0.1), row(2, 2, lat=-0.001)]
    quiet = [row(2, 2), row(2, 2, fwd=1e-4, lat=-1e-4, rot=1e-3)]
    assert not any(is_still(r) for r in moving) and all(is_still(r) for r in quiet)
    assert still_tail(moving) == 0 and still_tail([]) == 0
    assert still_tail(moving + quiet * 3) == 6
    assert still_tail(quiet + moving[:1] + quiet) == 2
    assert still_tail(quiet, translation=1e-5) == 0  # the tolerances are the caller's
    assert still_tail(quiet[::-1], translation=1e-5) == 1


def _reference_score(policy: dict[int, int], model: TransitionModel, start: dict[int, float],
                     horizon: int) -> float:
    """policy_score's definition, one state at a time through the model's own queries."""
    dist, total = dict(start), 0.0
    for _ in range(horizon):
        nxt: dict[int, float] = {}
        for s, p in dist.items():
            a = policy.get(s, -1)
            if a < 0 or model.count(s, a) == 0:
                continue
            total += p * model.mean_reward(s, a)
            for s2, q in model.outcomes(s, a).items():
                if s2 != FALL:
                    nxt[s2] = nxt.get(s2, 0.0) + p * q
        dist = nxt
    return total / horizon


def test_policy_scores_match_the_state_by_state_definition() -> None:
    rng = np.random.default_rng(3)
    for _ in range(30):
        model = TransitionModel()
        n_states, n_actions = int(rng.integers(2, 12)), int(rng.integers(1, 4))
        for _ in range(int(rng.integers(1, 200))):
            s, a = int(rng.integers(n_states)), int(rng.integers(n_actions))
            s2 = FALL if rng.random() < 0.05 else int(rng.integers(n_states + 2))
            model.observe(s, a, s2, float(rng.normal()))
        policy = {s: int(rng.integers(-1, n_actions)) for s in range(n_states + 2)
                  if rng.random() < 0.9}
        start = {int(s): float(w) for s, w in
                 zip(rng.choice(n_states + 3, size=3, replace=False), rng.random(3), strict=True)}
        horizon = int(rng.integers(1, 40))
        assert policy_score(policy, model, start, horizon) == pytest.approx(
            _reference_score(policy, model, start, horizon), abs=1e-12)


def test_the_body_path_chains_body_frame_steps() -> None:
    from supervisor.learning.summary import body_path

    def row(fwd: float, lat: float, rot: float) -> dict[str, float]:
        return {"fwd": fwd, "lat": lat, "rot": rot}

    # four 1 m steps, each followed by a quarter turn: a square, back at the start
    yaw, dist = body_path([row(1.0, 0.0, math.pi / 2)] * 4)
    assert yaw == pytest.approx(2 * math.pi) and dist == pytest.approx(0.0, abs=1e-12)
    # steps that turn left and right in turn walk a straight line
    yaw, dist = body_path([row(0.01, 0.0, 0.2), row(0.01, 0.0, -0.2)] * 50)
    assert yaw == pytest.approx(0.0, abs=1e-12) and dist == pytest.approx(1.0, rel=0.03)
    assert body_path([]) == (0.0, 0.0)
    # against a second implementation: complex numbers, the heading as a running sum
    rng = np.random.default_rng(0)
    for _ in range(20):
        steps = rng.normal(size=(int(rng.integers(1, 60)), 3)) * (0.05, 0.05, 0.5)
        heading = np.concatenate([[0.0], np.cumsum(steps[:-1, 2])])
        z = np.sum(np.exp(1j * heading) * (steps[:, 0] + 1j * steps[:, 1]))
        yaw, dist = body_path([row(*map(float, st)) for st in steps])
        assert yaw == pytest.approx(steps[:, 2].sum()) and dist == pytest.approx(abs(z))


@pytest.mark.parametrize("memory", ["none", "state", "action"])
def test_feature_keys_round_trip_and_predictions_keep_the_observed_feature(memory: str) -> None:
    from supervisor.learning.memory import (
        MemoryGate,
        deds_state,
        feature_of,
        learner_gate,
        learner_key,
        remembered,
        step_key,
    )

    for s, prev, f in itertools.product((0, 1, 5, 2**24 - 1), (-1, 0, 7, 481), (0, 1, 255, 511)):
        k = learner_key(s, prev, memory, f)
        assert deds_state(k) == s and feature_of(k) == f
        assert remembered(k) == (-1 if memory == "none" else prev)
        assert 0 <= k < 2**63  # fits the Q-table's int64 row states
    keys = {learner_key(s, p, memory, f) for s in range(4) for p in (-1, 2) for f in range(3)}
    assert len(keys) == 4 * (1 if memory == "none" else 2) * 3  # injective
    gate = Gate(_HubSupervisor(), 4)
    mg = learner_gate(gate, memory, "feet+moved")
    assert isinstance(mg, MemoryGate)
    for s in (1, 2, 4):
        k = learner_key(s, 0, memory, 3)
        for a in gate.allowed(s):
            pred = mg.predicted(k, a, 9)
            assert pred == frozenset(step_key(memory, s, a, t, 9)
                                     for t in gate.predicted(s, a) or ())
    with pytest.raises(ValueError, match="feature 32768"):
        learner_key(1, 0, memory, 2**15)
    if memory != "none":
        with pytest.raises(ValueError, match="remembered value 65535"):
            learner_key(1, 65535, memory, 1)


def test_feature_values_from_the_info() -> None:
    from supervisor.learning.memory import MOVED_TRANSLATION

    def value(name: str, info: dict[str, Any]) -> int:
        return feature(name).value(info)

    eps = 1e-9
    assert value("none", {}) == 0
    assert value("moved", {"translation_body": (0.0, 0.0)}) == 0
    assert value("moved", {}) == 0  # a reset has not moved
    # the bound is on the planar distance, not on each component
    d = MOVED_TRANSLATION / 2**0.5
    assert value("moved", {"translation_body": (d + eps, d + eps)}) == 1
    assert value("moved", {"translation_body": (MOVED_TRANSLATION - eps, 0.0)}) == 0
    info = {"translation_body": (0.01, 0.0), "foot_bands": 0b10_01_11_00}
    assert value("feet", info) == 0b10_01_11_00
    assert value("feet+moved", info) == 256 + 0b10_01_11_00
    assert feature("feet+moved").describe(256 + 0b10_01_11_00) == "feet 2130, moved"
    with pytest.raises(ValueError, match="foot_bands"):
        value("feet", {"translation_body": (0.0, 0.0)})
    with pytest.raises(ValueError, match="did you mean 'feet'"):
        feature("fet")


def test_the_abstract_env_reports_its_stance_moving_with_its_body(sup: Supervisor) -> None:
    """No feet: the walking reward of the stance (``walk_stance``) sees the body's move."""
    n = len(sup.spec.actions)
    env = AbstractDedsEnv(sup, n, sup.initial[0], noise=0.3)
    obs, _ = env.reset(seed=3)
    gate = Gate(sup, n)
    moved = 0
    for i in range(40):
        allowed = gate.allowed_array(obs["state"])
        obs, _, _, _, info = env.step(int(allowed[i % allowed.size]))
        assert info["translation_stance"] == info["translation_body"]
        m = measures(info)
        assert m.stance_forward == m.forward
        moved += m.forward != 0.0
    assert moved > 0
