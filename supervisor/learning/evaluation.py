"""Scoring a trial by executing its policy, without disturbing the trial.

Every ``LearnConfig.eval_every`` activations the runner saves the environment
(``save_state``), executes the learner's current greedy policy for ``eval_steps``
activations, records what it achieved per activation, and restores the saved state. The
learner is only read (:meth:`~supervisor.learning.agent.QLearner.peek_greedy` adds no
rows), the trial's random stream is not touched, and the environment is back where it
was, so the trial's own trajectory is the one it has without evaluations. At the first
evaluation a uniform policy over the allowed actions is executed the same way, from the
same state, with its own random stream: the baseline a criterion compares with
("translation below random's").

A run's evaluations are the lines of ``evals.jsonl`` (:data:`EVAL_FIELDS`). Whether a
run *learned* is decided afterwards by a :class:`Criterion` over them
(:func:`learning_speed`).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from supervisor.errors import RunError
from supervisor.learning.gate import Gate
from supervisor.learning.memory import Feature, MemoryGate, deds_state, step_key
from supervisor.learning.summary import body_path
from supervisor.learning.tasks import Task, measures

#: the fields of one line of ``evals.jsonl``
EVAL_FIELDS = ("t", "policy", "steps", "progress", "error", "falls", "stopped",
               "net_rotation", "net_displacement")
EVALS_FILE = "evals.jsonl"
#: the random baseline's stream: seeded with (run seed, this)
RANDOM_STREAM = 0x5EED


class SavesState(Protocol):
    """An environment that can be forked: ``save_state`` / ``restore_state`` (and
    optionally ``discard_state`` to free what a saved state holds)."""

    def save_state(self) -> Any: ...

    def restore_state(self, saved: Any) -> None: ...

    def step(self, action: int) -> tuple[Any, Any, bool, bool, dict[str, Any]]: ...


@dataclass(frozen=True)
class Evaluation:
    """What one policy achieved, executed for up to ``steps`` activations from step ``t``
    of the trial. ``progress`` and ``error`` are means per executed activation (the task's
    :meth:`~supervisor.learning.tasks.Task.progress_and_error`); ``stopped`` says why an
    execution ended early (``"fall"``, ``"dead-end"``, ``"no-action"``) or is ``""``."""

    t: int
    policy: str
    steps: int
    progress: float
    error: float
    falls: int
    stopped: str
    net_rotation: float
    net_displacement: float

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        for k in ("progress", "error", "net_rotation", "net_displacement"):
            d[k] = round(float(d[k]), 9)
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Evaluation:
        missing = [k for k in EVAL_FIELDS if k not in d]
        if missing:
            raise RunError(f"an evaluation lacks {', '.join(missing)}: {d}")
        return cls(int(d["t"]), str(d["policy"]), int(d["steps"]), float(d["progress"]),
                   float(d["error"]), int(d["falls"]), str(d["stopped"]),
                   float(d["net_rotation"]), float(d["net_displacement"]))


Chooser = Callable[[int, np.ndarray], int]


def execute(env: SavesState, *, t: int, policy: str, choose: Chooser, key: int,
            gate: Gate | MemoryGate, base_gate: Gate, task: Task, feature: Feature,
            memory: str, steps: int) -> Evaluation:
    """Execute ``choose(key, allowed) -> action`` for up to ``steps`` activations from the
    environment's current state (learner key ``key``), then restore that state."""
    saved = env.save_state()
    prog: list[float] = []
    err: list[float] = []
    falls = 0
    stopped = ""
    path: list[dict[str, float]] = []
    try:
        s = key
        for _ in range(steps):
            allowed = gate.allowed_array(s)
            if allowed.size == 0:
                stopped = "no-action"
                break
            a = choose(s, allowed)
            obs, _, term, trunc, info = env.step(a)
            m = measures(info)
            p, e = task.progress_and_error(m)
            prog.append(p)
            err.append(e)
            path.append({"rot": m.rotation, "fwd": m.forward, "lat": m.lateral})
            d2 = int(obs["state"]) if isinstance(obs, dict) else int(obs)
            if m.fall:
                falls += 1
                stopped = "fall"
                break
            if not base_gate.allowed(d2):
                stopped = "dead-end"
                break
            if term or trunc:
                stopped = "episode-end"
                break
            s = step_key(memory, deds_state(s), a, d2, feature.value(info))
    finally:
        env.restore_state(saved)
        discard = getattr(env, "discard_state", None)
        if discard is not None:
            discard(saved)
    n = len(prog)
    yaw, dist = body_path(path)
    return Evaluation(t, policy, n, float(np.mean(prog)) if n else 0.0,
                      float(np.mean(err)) if n else 0.0, falls, stopped, yaw, dist)


def random_chooser(seed: int) -> Chooser:
    """A uniform choice among the allowed actions from its own stream (the baseline)."""
    rng = np.random.default_rng([seed, RANDOM_STREAM])

    def choose(_key: int, allowed: np.ndarray) -> int:
        return int(allowed[int(rng.integers(allowed.size))])

    return choose


def read_evaluations(run_dir: str | os.PathLike[str]) -> list[Evaluation]:
    """A run's evaluations in the order they were made (a partial last line is ignored)."""
    path = Path(run_dir) / EVALS_FILE
    out: list[Evaluation] = []
    if not path.is_file():
        return out
    with path.open() as fh:
        for line in fh:
            if not line.endswith("\n"):
                break
            out.append(Evaluation.from_dict(json.loads(line)))
    return out


@dataclass(frozen=True)
class Criterion:
    """When an executed policy has learned the task: mean progress per activation at least
    ``progress_at_least``, and mean error per activation below ``error_below`` - a number,
    or ``"random"`` for the run's own random baseline. ``no_falls``: an execution that
    fell fails."""

    progress_at_least: float
    error_below: float | str = "random"
    no_falls: bool = True

    def __post_init__(self) -> None:
        if not math.isfinite(self.progress_at_least):
            raise ValueError(f"progress_at_least must be a finite number, not "
                             f"{self.progress_at_least!r}")
        if isinstance(self.error_below, str):
            if self.error_below != "random":
                raise ValueError(f"error_below must be a number or 'random', not "
                                 f"{self.error_below!r}")
        elif not math.isfinite(self.error_below):
            raise ValueError(f"error_below must be finite, not {self.error_below!r}")

    def error_bound(self, baseline: Evaluation | None) -> float:
        if isinstance(self.error_below, str):
            if baseline is None:
                raise RunError("the criterion compares with the random baseline, and the run "
                               "has no random evaluation")
            return baseline.error
        return float(self.error_below)

    def holds(self, e: Evaluation, baseline: Evaluation | None) -> bool:
        if e.steps == 0 or (self.no_falls and e.falls):
            return False
        return e.progress >= self.progress_at_least and e.error < self.error_bound(baseline)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def greedy_evaluations(evals: Sequence[Evaluation]) -> list[Evaluation]:
    return [e for e in evals if e.policy == "greedy"]


def baseline_of(evals: Sequence[Evaluation]) -> Evaluation | None:
    return next((e for e in evals if e.policy == "random"), None)


def learning_speed(evals: Sequence[Evaluation], criterion: Criterion) -> int | None:
    """The step of the first greedy evaluation after which the criterion holds at every
    later one (it included); None when the last evaluation fails (the run did not learn)."""
    base = baseline_of(evals)
    speed: int | None = None
    for e in greedy_evaluations(evals):
        if criterion.holds(e, base):
            if speed is None:
                speed = e.t
        else:
            speed = None
    return speed
