"""One learning trial: the loop, its per-step JSONL log, atomic checkpoints and ``resume``.

Run directory layout (``runs/NAME``)::

    config.json      the run's configuration (task, method, seeds, spec, env, schedule, ...)
    log.jsonl        one line per activation (see ``LOG_FIELDS``)
    checkpoint.npz   Q-table, model counts, greedy-policy snapshots, RNG state, counters
    summary.json     written at the end (means before / after exploration, falls, violations)
    evals.jsonl      with ``eval_every``: the executed policy's scores (:mod:`.evaluation`)

The environment state is not serialised: the env is deterministic given its seed and the
actions, so ``resume`` resets it with the run's seed and *replays* the logged actions (and
resets) up to the checkpoint, checking every replayed outcome against the log, then
continues learning. The learner (Q, counts, RNG) comes from the checkpoint, so a resumed run
ends with exactly the Q-table and action sequence of an uninterrupted one.
"""

from __future__ import annotations

import io
import json
import os
import time
import traceback
from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from supervisor.errors import RunError
from supervisor.fileio import atomic_write_bytes, atomic_write_text
from supervisor.learning.agent import QLearner
from supervisor.learning.config import LearnConfig
from supervisor.learning.evaluation import (
    EVALS_FILE,
    Evaluation,
    execute,
    random_chooser,
    read_evaluations,
)
from supervisor.learning.gate import Gate
from supervisor.learning.memory import (
    NO_FEATURE,
    Feature,
    MemoryGate,
    deds_state,
    learner_gate,
    learner_key,
    remembered_of,
    step_key,
)
from supervisor.learning.rundir import read_config, read_log
from supervisor.learning.summary import Counters, summarize
from supervisor.learning.tasks import Task, measures
from supervisor.learning.transitions import FALL

LOG_FIELDS = ("t", "s", "a", "s2", "r", "rot", "fwd", "lat", "tau", "fall", "pred", "reset")


class DedsEnvLike(Protocol):
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[Any, dict[str, Any]]: ...

    def step(self, action: int) -> tuple[Any, Any, bool, bool, dict[str, Any]]: ...

    def close(self) -> None: ...


def _describe(exc: BaseException) -> str:
    """``Type: message (at file:line in func <- ...)``: where inside the simulator it broke."""
    frames = traceback.extract_tb(exc.__traceback__)[-14:]
    where = " <- ".join(f"{Path(f.filename).name}:{f.lineno} in {f.name}"
                        for f in reversed(frames))
    return f"{type(exc).__name__}: {exc} (at {where})"


def _state_of(obs: Any) -> int:
    return int(obs["state"]) if isinstance(obs, dict) else int(obs)


class Trial:
    """The state of a learning trial that a checkpoint captures."""

    def __init__(self, cfg: LearnConfig, gate: Gate | MemoryGate) -> None:
        self.cfg = cfg
        self.gate = gate
        self.learner = QLearner(gate, cfg.params)
        self.rng = np.random.default_rng(cfg.seed)
        self.t = 0
        self.c = Counters()
        self.snap_t: list[int] = []
        self.snaps: list[np.ndarray] = []

    def snapshot(self) -> None:
        self.snap_t.append(self.t)
        self.snaps.append(self.learner.policy())

    def checkpoint_bytes(self) -> bytes:
        arrays = self.learner.arrays()
        n = self.learner.n_rows
        snaps = np.full((len(self.snaps), n), -1, dtype=np.int64)
        for i, p in enumerate(self.snaps):
            snaps[i, : p.size] = p
        meta = {
            "t": self.t,
            "rng": self.rng.bit_generator.state,
            "counters": asdict(self.c),
            "config": self.cfg.to_dict(),
        }
        buf = io.BytesIO()
        arrays["snap_t"] = np.array(self.snap_t, dtype=np.int64)
        arrays["snaps"] = snaps
        arrays["meta"] = np.array(json.dumps(meta))
        np.savez(buf, **arrays)  # type: ignore[arg-type]
        return buf.getvalue()

    def load_checkpoint(self, path: Path) -> None:
        with np.load(path, allow_pickle=False) as d:
            meta = json.loads(str(d["meta"]))
            self.learner.load_arrays(d)
            self.snap_t = [int(x) for x in d["snap_t"]]
            self.snaps = [np.array(row) for row in d["snaps"]]
        self.t = int(meta["t"])
        self.rng.bit_generator.state = meta["rng"]
        self.c = Counters(**meta["counters"])


ProgressFn = Callable[[int, dict[str, float]], None]


def run_trial(
    run_dir: str | os.PathLike[str],
    cfg: LearnConfig,
    gate: Gate,
    env: DedsEnvLike,
    *,
    task: Task,
    feature: Feature = NO_FEATURE,
    resume: bool = False,
    progress: ProgressFn | None = None,
    replaying: Callable[[int, int], None] | None = None,
    notify: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Run (or resume) a trial to ``cfg.steps`` activations; returns the summary.

    On resume the logged activations are replayed first (``replaying(i, n)`` after each);
    a run that already has ``cfg.steps`` activations and a summary is left as it is (the
    summary is returned with ``"resumed": "complete"``). ``notify`` receives what a user
    should know (a run killed before its first checkpoint starts again from 0).

    ``task`` gives the reward (its name must be ``cfg.task``). ``gate`` gates by DEDS state;
    with ``cfg.memory`` or a ``feature`` (named ``cfg.feature``) the learner sees it through
    a :class:`~supervisor.learning.memory.MemoryGate`. The log records DEDS states (and, with
    a feature, each outcome's feature ``f``)."""
    out = Path(run_dir)
    base_gate = gate
    if task.name != cfg.task:
        raise RunError(f"the task {task.name!r} is not the configured task {cfg.task!r}")
    if feature.name != cfg.feature:
        raise RunError(f"the feature {feature.name!r} is not the configured {cfg.feature!r}")
    feat = cfg.feature
    lgate = learner_gate(gate, cfg.memory, feat)
    trial = Trial(cfg, lgate)
    prev = -1  # what the current learner state remembers (-1 after a reset)
    fv = 0  # the feature of the current configuration
    ckpt = out / "checkpoint.npz"
    log_path = out / "log.jsonl"
    evals_path = out / EVALS_FILE
    if cfg.eval_every and not (hasattr(env, "save_state") and hasattr(env, "restore_state")):
        raise RunError(f"evaluations (eval_every {cfg.eval_every}) fork the environment, and "
                       f"{type(env).__name__} has no save_state/restore_state")
    if resume:
        old = read_config(out)
        if {**old.to_dict(), "steps": 0} != {**cfg.to_dict(), "steps": 0}:
            raise RunError(f"{out}: the configuration differs from the run's config.json")
        if ckpt.is_file():
            trial.load_checkpoint(ckpt)
        elif notify is not None:
            notify(f"{out}: no checkpoint yet (the run was stopped before its first one, at "
                   f"{cfg.checkpoint_every} activations): it starts again from activation 0")
        done = out / "summary.json"
        if trial.t >= cfg.steps and done.is_file():
            summary: dict[str, Any] = json.loads(done.read_text())
            return {**summary, "resumed": "complete"}
        obs, info = env.reset(seed=cfg.seed)
        rows = read_log(out, trial.t)
        if len(rows) < trial.t:
            raise RunError(f"{out}: the log has {len(rows)} lines, the checkpoint {trial.t}")
        obs, info = _replay(env, rows, obs, info, replaying)
        fv = feature.value(info)
        if rows and not rows[-1]["reset"]:
            prev = remembered_of(cfg.memory, int(rows[-1]["s"]), int(rows[-1]["a"]))
        atomic_write_text(log_path, "".join(json.dumps(r) + "\n" for r in rows))
        kept = [e for e in read_evaluations(out) if e.t < trial.t]
        atomic_write_text(evals_path, "".join(json.dumps(e.to_dict()) + "\n" for e in kept))
    else:
        out.mkdir(parents=True, exist_ok=True)
        if ckpt.exists() or log_path.exists():
            raise RunError(f"{out} already holds a run (use --resume, or another --out)")
        atomic_write_text(out / "config.json", json.dumps(cfg.to_dict(), indent=2) + "\n")
        obs, info = env.reset(seed=cfg.seed)
        fv = feature.value(info)
    atomic_write_text(out / "config.json", json.dumps(cfg.to_dict(), indent=2) + "\n")

    sched = cfg.schedule
    mem = cfg.memory
    s = learner_key(_state_of(obs), prev, mem, fv)
    recent: list[float] = []
    t0 = time.perf_counter()
    t_start = trial.t

    def evaluate(t: int, key: int) -> None:
        if not cfg.eval_every or (t % cfg.eval_every and t != cfg.steps):
            return
        policies: list[tuple[str, Callable[[int, Any], int]]] = []
        if t == 0:
            policies.append(("random", random_chooser(cfg.seed)))
        policies.append(("greedy", random_chooser(cfg.seed + 1) if cfg.method == "random"
                         else trial.learner.peek_greedy))
        for name, choose in policies:
            e = execute(env, t=t, policy=name, choose=choose, key=key,  # type: ignore[arg-type]
                        gate=lgate, base_gate=base_gate, task=task, feature=feature,
                        memory=mem, steps=cfg.eval_steps)
            evals.write(json.dumps(e.to_dict()) + "\n")
            last_eval[0] = e

    last_eval: list[Evaluation | None] = [None]
    with log_path.open("a") as log, evals_path.open("a") as evals:
        while trial.t < cfg.steps:
            t = trial.t
            if t % cfg.snapshot_every == 0:
                trial.snapshot()
            evaluate(t, s)
            if not lgate.allowed(s):
                raise RunError(f"state {deds_state(s)} allows no action right after a reset")
            tau = sched(t)
            u = float(trial.rng.random())
            a = trial.learner.select(s, tau, u)
            try:
                obs, _, term, trunc, info = env.step(a)
            except Exception as exc:  # a crash inside the simulator (see docs/learning.md)
                trial.c.sim_errors += 1
                log.write(json.dumps({"t": t, "s": deds_state(s), "a": a, "s2": deds_state(s),
                                      "r": 0.0, "rot": 0.0, "fwd": 0.0, "lat": 0.0,
                                      "tau": round(tau, 6), "fall": False, "pred": True,
                                      "reset": True, "error": _describe(exc)}) + "\n")
                trial.c.resets += 1
                obs, info = env.reset()
                s = learner_key(_state_of(obs), -1, mem, feature.value(info))
                trial.t += 1
                continue
            s2_deds = _state_of(obs)
            fv = feature.value(info)
            s2 = step_key(mem, deds_state(s), a, s2_deds, fv)
            m = measures(info)
            r = task.reward(m)
            outcome = FALL if m.fall else s2
            pred = (lgate.predicted(s, a, fv) if isinstance(lgate, MemoryGate)
                    else lgate.predicted(s, a))
            ok = trial.learner.learn(s, a, r, outcome, pred)
            dead = not base_gate.allowed(s2_deds)
            do_reset = bool(m.fall or term or trunc or dead)
            trial.c.falls += int(m.fall)
            trial.c.dead_ends += int(dead and not m.fall)
            trial.c.unpredicted += int(not ok)
            trial.c.reward_sum += r
            row = {"t": t, "s": deds_state(s), "a": a, "s2": s2_deds, "r": round(r, 6),
                   "rot": round(m.rotation, 7), "fwd": round(m.forward, 7),
                   "lat": round(m.lateral, 7), "tau": round(tau, 6), "fall": m.fall,
                   "pred": ok, "reset": do_reset}
            if feat != "none":
                row["f"] = fv
            log.write(json.dumps(row) + "\n")
            if do_reset:
                trial.c.resets += 1
                obs, info = env.reset()
                s = learner_key(_state_of(obs), -1, mem, feature.value(info))
            else:
                s = s2
            trial.t += 1
            recent.append(r)
            if len(recent) > 200:
                del recent[:100]
            if progress is not None:
                progress(trial.t, {"reward": float(np.mean(recent[-100:])), "tau": tau,
                                   "falls": trial.c.falls})
            if trial.t % cfg.checkpoint_every == 0 or trial.t == cfg.steps:
                for fh in (log, evals):
                    fh.flush()
                    os.fsync(fh.fileno())
                atomic_write_bytes(ckpt, trial.checkpoint_bytes())
        evaluate(trial.t, s)  # the final score (at cfg.steps)
    trial.snapshot()
    atomic_write_bytes(ckpt, trial.checkpoint_bytes())
    wall = time.perf_counter() - t0
    summary = summarize(out, cfg, task, trial.t, trial.c, trial.learner, wall, trial.t - t_start)
    if last_eval[0] is not None:
        summary["last_evaluation"] = last_eval[0].to_dict()
    atomic_write_text(out / "summary.json", json.dumps(summary, indent=2) + "\n")
    return summary


def _replay(env: DedsEnvLike, rows: list[dict[str, Any]], obs: Any, info: dict[str, Any],
            replaying: Callable[[int, int], None] | None = None) -> tuple[Any, dict[str, Any]]:
    """Replay logged actions; returns the last observation and its info."""
    for i, row in enumerate(rows):
        if replaying is not None:
            replaying(i + 1, len(rows))
        if "error" in row:
            try:
                env.step(int(row["a"]))
            except Exception:
                obs, info = env.reset()
                continue
            raise RunError(f"replay diverged at step {row['t']}: the logged simulator "
                           "error did not recur")
        obs, _, _, _, info = env.step(int(row["a"]))
        if _state_of(obs) != int(row["s2"]):
            raise RunError(
                f"replay diverged at step {row['t']}: outcome {_state_of(obs)}, "
                f"logged {row['s2']} (is the environment deterministic?)")
        if row["reset"]:
            obs, info = env.reset()
    return obs, info
