"""A learning run's configuration (:class:`LearnConfig`): what ``config.json`` holds.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any, Literal, get_args

from supervisor.errors import LearnConfigError, did_you_mean
from supervisor.learning.agent import LearnerParams
from supervisor.learning.schedule import TemperatureSchedule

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
    eval_every: int = 0  # execute the greedy policy every N activations (0: never)
    eval_steps: int = 100  # activations per evaluation (supervisor.learning.evaluation)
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
        for name in ("steps", "checkpoint_every", "snapshot_every", "sweeps", "eval_steps"):
            v = getattr(self, name)
            if not (isinstance(v, int) and v > 0):
                raise LearnConfigError(f"{name} must be a whole number > 0, not {v!r}")
        for name in ("explore_until", "eval_every"):
            v = getattr(self, name)
            if not (isinstance(v, int) and not isinstance(v, bool) and v >= 0):
                raise LearnConfigError(f"{name} must be a whole number >= 0, not {v!r}")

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
