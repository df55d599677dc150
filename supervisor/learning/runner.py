"""One learning trial: the loop, its per-step JSONL log, atomic checkpoints and ``resume``.

Run directory layout (``runs/NAME``)::

    config.json      the run's configuration (task, method, seeds, spec, env, schedule, ...)
    log.jsonl        one line per activation (see ``LOG_FIELDS``)
    checkpoint.npz   Q-table, model counts, greedy-policy snapshots, RNG state, counters
    summary.json     written at the end (means before / after exploration, falls, violations)

The environment state is not serialised: the env is deterministic given its seed and the
actions, so ``resume`` resets it with the run's seed and *replays* the logged actions (and
resets) up to the checkpoint, checking every replayed outcome against the log, then
continues learning. The learner (Q, counts, RNG) comes from the checkpoint, so a resumed run
ends with exactly the Q-table and action sequence of an uninterrupted one.
"""

from __future__ import annotations

import io
import json
import math
import os
import time
import traceback
from collections import Counter
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Literal, Protocol, get_args

import numpy as np

from supervisor.errors import LearnConfigError, RunError, did_you_mean
from supervisor.fileio import atomic_write_bytes, atomic_write_text
from supervisor.learning.agent import LearnerParams, QLearner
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
from supervisor.learning.schedule import TemperatureSchedule
from supervisor.learning.tasks import Task, logged_measures, measures
from supervisor.learning.transitions import FALL, Violation

LOG_FIELDS = ("t", "s", "a", "s2", "r", "rot", "fwd", "lat", "tau", "fall", "pred", "reset")



class DedsEnvLike(Protocol):
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[Any, dict[str, Any]]: ...

    def step(self, action: int) -> tuple[Any, Any, bool, bool, dict[str, Any]]: ...

    def close(self) -> None: ...


Method = Literal["q", "dyna", "random"]
Memory = Literal["none", "state", "action"]


@dataclass(frozen=True)
class LearnConfig:
    """Everything a run is: written to ``config.json``, checked on construction.

    ``task`` and ``feature`` name a :class:`~supervisor.learning.tasks.Task` and a
    :class:`~supervisor.learning.memory.Feature` the caller resolves (the robot's in
    :mod:`sim.tasks`, :mod:`sim.features`); ``env`` is how the caller rebuilds the
    environment (the robot's :class:`sim.env_config.EnvConfig`)."""

    task: str = "turn"
    steps: int = 25_000
    explore_until: int = 20_000
    method: Method = "q"
    supervised: bool = True
    seed: int = 0
    alpha: float = 0.1
    gamma: float = 0.9
    sweeps: int = 3
    tau0: float = 1.0
    tau_min: float = 0.05
    q0: float = 0.0
    memory: Memory = "none"  # "state" / "action": a one-step memory in the learner's state
    feature: str = "none"  # "moved" / "feet" / "feet+moved": what the env reports (.memory)
    checkpoint_every: int = 500
    snapshot_every: int = 100
    env: dict[str, Any] = field(default_factory=dict)  # how to rebuild the env (CLI-defined)
    weights: dict[str, float] = field(default_factory=dict)  # the task's (empty: its defaults)

    def __post_init__(self) -> None:
        if self.method not in get_args(Method):
            raise LearnConfigError(f"method {self.method!r}"
                                   f"{did_you_mean(self.method, get_args(Method))}; "
                                   f"the methods are {', '.join(get_args(Method))}")
        if self.memory not in get_args(Memory):
            raise LearnConfigError(f"memory {self.memory!r}"
                                   f"{did_you_mean(self.memory, get_args(Memory))}; "
                                   f"the memories are {', '.join(get_args(Memory))}")
        for name in ("steps", "checkpoint_every", "snapshot_every", "sweeps"):
            v = getattr(self, name)
            if not (isinstance(v, int) and v > 0):
                raise LearnConfigError(f"{name} must be a whole number > 0, not {v!r}")
        if not (isinstance(self.explore_until, int) and self.explore_until >= 0):
            raise LearnConfigError(f"explore_until must be a whole number >= 0, "
                                   f"not {self.explore_until!r}")

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> LearnConfig:
        names = list(cls.__dataclass_fields__)
        for k in d:
            if k not in names:
                raise LearnConfigError(f"unknown run config key {k!r}{did_you_mean(k, names)}; "
                                       f"the keys are {', '.join(names)}")
        return cls(**d)

    @property
    def schedule(self) -> TemperatureSchedule:
        return TemperatureSchedule(self.tau0, self.tau_min, self.explore_until)

    @property
    def params(self) -> LearnerParams:
        return LearnerParams(self.method, self.alpha, self.gamma, self.sweeps, self.q0)


def _describe(exc: BaseException) -> str:
    """``Type: message (at file:line in func <- ...)``: where inside the simulator it broke."""
    frames = traceback.extract_tb(exc.__traceback__)[-14:]
    where = " <- ".join(f"{Path(f.filename).name}:{f.lineno} in {f.name}"
                        for f in reversed(frames))
    return f"{type(exc).__name__}: {exc} (at {where})"

def _state_of(obs: Any) -> int:
    return int(obs["state"]) if isinstance(obs, dict) else int(obs)


@dataclass
class Counters:
    falls: int = 0
    resets: int = 0
    dead_ends: int = 0
    unpredicted: int = 0
    sim_errors: int = 0
    reward_sum: float = 0.0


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


def load_checkpoint_arrays(run_dir: str | os.PathLike[str]) -> dict[str, Any]:
    """All arrays of a run's checkpoint (plus ``meta`` decoded)."""
    path = Path(run_dir) / "checkpoint.npz"
    if not path.is_file():
        raise RunError(f"no checkpoint in {run_dir} (is it a run directory?)")
    with np.load(path, allow_pickle=False) as d:
        out: dict[str, Any] = {k: np.array(d[k]) for k in d.files if k != "meta"}
        out["meta"] = json.loads(str(d["meta"]))
    return out


def read_config(run_dir: str | os.PathLike[str]) -> LearnConfig:
    path = Path(run_dir) / "config.json"
    if not path.is_file():
        raise RunError(f"{run_dir} is not a run directory (no config.json)")
    return LearnConfig.from_dict(json.loads(path.read_text()))


def read_log(run_dir: str | os.PathLike[str], limit: int | None = None) -> list[dict[str, Any]]:
    path = Path(run_dir) / "log.jsonl"
    rows: list[dict[str, Any]] = []
    if not path.is_file():
        return rows
    with path.open() as fh:
        for line in fh:
            if limit is not None and len(rows) >= limit:
                break
            if not line.endswith("\n"):
                break  # a partial last line of a killed run
            rows.append(json.loads(line))
    return rows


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
) -> dict[str, Any]:
    """Run (or resume) a trial to ``cfg.steps`` activations; returns the summary.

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
    if resume:
        old = read_config(out)
        if {**old.to_dict(), "steps": 0} != {**cfg.to_dict(), "steps": 0}:
            raise RunError(f"{out}: the configuration differs from the run's config.json")
        obs, info = env.reset(seed=cfg.seed)
        if ckpt.is_file():
            trial.load_checkpoint(ckpt)
        rows = read_log(out, trial.t)
        if len(rows) < trial.t:
            raise RunError(f"{out}: the log has {len(rows)} lines, the checkpoint {trial.t}")
        obs, info = _replay(env, rows, obs, info)
        fv = feature.value(info)
        if rows and not rows[-1]["reset"]:
            prev = remembered_of(cfg.memory, int(rows[-1]["s"]), int(rows[-1]["a"]))
        atomic_write_text(log_path, "".join(json.dumps(r) + "\n" for r in rows))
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
    with log_path.open("a") as log:
        while trial.t < cfg.steps:
            t = trial.t
            if t % cfg.snapshot_every == 0:
                trial.snapshot()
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
                log.flush()
                os.fsync(log.fileno())
                atomic_write_bytes(ckpt, trial.checkpoint_bytes())
    trial.snapshot()
    atomic_write_bytes(ckpt, trial.checkpoint_bytes())
    wall = time.perf_counter() - t0
    summary = summarize(out, trial, task, wall, trial.t - t_start)
    atomic_write_text(out / "summary.json", json.dumps(summary, indent=2) + "\n")
    return summary


def _replay(env: DedsEnvLike, rows: list[dict[str, Any]], obs: Any,
            info: dict[str, Any]) -> tuple[Any, dict[str, Any]]:
    """Replay logged actions; returns the last observation and its info."""
    for row in rows:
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


def phase_means(task: Task, rows: list[dict[str, Any]], lo: int, hi: int) -> dict[str, float]:
    """Mean progress / error / reward per step over log rows with lo <= t < hi, and the
    body's path over them (``net_rotation``, ``net_displacement``: see :func:`body_path`)."""
    sel = [r for r in rows if lo <= r["t"] < hi]
    if not sel:
        return {"steps": 0}
    pe = [task.progress_and_error(logged_measures(r)) for r in sel]
    yaw, dist = body_path(sel)
    return {
        "steps": len(sel),
        "progress": float(np.mean([p for p, _ in pe])),
        "error": float(np.mean([e for _, e in pe])),
        "reward": float(np.mean([r["r"] for r in sel])),
        "falls": int(sum(bool(r["fall"]) for r in sel)),
        "net_rotation": yaw,
        "net_displacement": dist,
    }


def body_path(rows: list[dict[str, Any]]) -> tuple[float, float]:
    """The body's net yaw change (rad) and straight-line displacement (m) over consecutive
    log rows, chaining each activation's displacement in the body frame at its start
    (``fwd``, ``lat``) and its yaw change (``rot``).

    Per-activation means say how much each step moves and turns; the path says where the
    robot got: a gait whose steps turn left and right in turn walks a straight line."""
    x = y = yaw = 0.0
    for r in rows:
        c, s = math.cos(yaw), math.sin(yaw)
        x += c * r["fwd"] - s * r["lat"]
        y += s * r["fwd"] + c * r["lat"]
        yaw += r["rot"]
    return yaw, math.hypot(x, y)


#: an activation that left the DEDS state as it was and moved the body less than this
#: (m forward and sideways; rad) changed nothing: a no-op (its controllers stopped at a
#: limit)
STILL_TRANSLATION = 5e-4
STILL_ROTATION = 5e-3


def is_still(row: dict[str, Any], translation: float = STILL_TRANSLATION,
             rotation: float = STILL_ROTATION) -> bool:
    """Whether the activation of a log row changed nothing (see ``STILL_TRANSLATION``)."""
    return bool(row["s"] == row["s2"] and abs(row["fwd"]) < translation
                and abs(row["lat"]) < translation and abs(row["rot"]) < rotation)


def still_tail(rows: list[dict[str, Any]], translation: float = STILL_TRANSLATION,
               rotation: float = STILL_ROTATION) -> int:
    """How many activations at the end of the log changed nothing (a stalled robot)."""
    n = 0
    for row in reversed(rows):
        if not is_still(row, translation, rotation):
            break
        n += 1
    return n


def _deds_violations(viol: list[Violation]) -> list[dict[str, int]]:
    """Violations over DEDS states (a memory's keys of one DEDS state pooled)."""
    pooled: Counter[tuple[int, int, int]] = Counter()
    for v in viol:
        pooled[(deds_state(v.state), v.action, deds_state(v.outcome))] += v.count
    return [Violation(s, a, s2, c).to_dict() for (s, a, s2), c in sorted(pooled.items())]


def summarize(out: Path, trial: Trial, task: Task, wall: float, new_steps: int
              ) -> dict[str, Any]:
    cfg = trial.cfg
    rows = read_log(out)
    viol = trial.learner.model.violation_list()
    return {
        "task": cfg.task,
        "method": cfg.method,
        "supervised": cfg.supervised,
        "seed": cfg.seed,
        "steps": trial.t,
        "explore_until": cfg.explore_until,
        "falls": trial.c.falls,
        "falls_per_1000": 1000.0 * trial.c.falls / max(trial.t, 1),
        "resets": trial.c.resets,
        "dead_ends": trial.c.dead_ends,
        "sim_errors": trial.c.sim_errors,
        "sim_error_examples": [r["error"] for r in rows if "error" in r][:5],
        "unpredicted_transitions": trial.c.unpredicted,
        "violations": _deds_violations(viol)[:50],
        "memory": cfg.memory,
        "feature": cfg.feature,
        "learner_states": trial.learner.n_rows,
        "distinct_pairs_tried": trial.learner.model.n_pairs,
        "exploring": phase_means(task, rows, 0, cfg.explore_until),
        "greedy": phase_means(task, rows, cfg.explore_until, cfg.steps),
        "last_1000": phase_means(task, rows, max(0, trial.t - 1000), trial.t),
        "still_at_end": still_tail(rows),
        "wall_seconds": round(wall, 2),  # of this invocation (a resumed run: since resuming)
        "activations_per_second": round(new_steps / wall, 2) if wall > 0 else None,
    }
