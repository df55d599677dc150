"""A learning run's pieces rebuilt from its ``config.json``: spec, supervisor, env, task, feature.

A run directory (:mod:`supervisor.learning.runner`) records how its environment was made
(``LearnConfig.env``, validated as :class:`sim.env_config.EnvConfig`); these functions
rebuild it the same way for ``deds learn``, resume, ``deds replay``, the gait reports and the
benchmarks, so every reader of a run sees the robot it learned on.
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

from sim.env_config import EnvConfig
from sim.errors import EnvConfigError
from sim.features import feature
from sim.spec import SHIPPED_SPECS, default_spec_path, shipped_spec_path
from sim.tasks import TASK_DEFAULTS, LocomotionTask, check_task, task
from supervisor import Spec, Supervisor, compile_spec, load_spec
from supervisor.errors import RunError
from supervisor.learning.abstract_env import AbstractDedsEnv
from supervisor.learning.config import LearnConfig
from supervisor.learning.memory import Feature

if TYPE_CHECKING:
    from sim.control_params import ControlParams


def resolve_spec(path: str | os.PathLike[str] | None, task: str | None = None) -> str:
    """The absolute path of a spec: a file, or the name of a shipped spec
    (:data:`sim.spec.SHIPPED_SPECS`, e.g. ``quadruped_crawl``). None: the task's default
    (:data:`sim.tasks.TASK_DEFAULTS`), or the full quadruped spec without a task."""
    if path is None:
        if task is None:
            return default_spec_path()
        return shipped_spec_path(TASK_DEFAULTS[check_task(task)].spec)
    text = os.fspath(path)
    p = Path(text)
    if p.is_file():
        return str(p.resolve())
    if p.suffix == "" and os.sep not in text and "/" not in text:
        try:
            return shipped_spec_path(text)
        except ValueError as exc:
            raise RunError(f"spec {text!r}: not a file, and {exc}") from None
    raise RunError(f"spec file not found: {text} (or give the name of a shipped spec: "
                   f"{', '.join(SHIPPED_SPECS)})")


def run_spec(env_cfg: EnvConfig) -> Spec:
    """The spec a run used: its spec file, restricted to ``env_cfg.action_names`` when a
    run gated a subset of the spec's actions (the order of the spec is kept)."""
    spec = load_spec(env_cfg.spec)
    names = env_cfg.action_names
    if names is None:
        return spec
    wanted = set(names)
    missing = sorted(wanted - {a.name for a in spec.actions})
    if missing:
        raise RunError(f"{env_cfg.spec}: the run's actions {missing[:3]} are not in "
                       "the spec (was it changed since the run?)")
    return dataclasses.replace(spec, actions=tuple(a for a in spec.actions if a.name in wanted))


def load_run(env_cfg: EnvConfig) -> tuple[Spec, Supervisor]:
    """The run's spec and its compiled supervisor."""
    spec = run_spec(env_cfg)
    return spec, compile_spec(spec)


def control_params(env_cfg: EnvConfig) -> ControlParams | None:
    """The ``sim.activation.ControlParams`` a run's env config asks for, or None for the
    defaults (see :class:`sim.env_config.EnvConfig` for the fields)."""
    return env_cfg.control_params()


def make_env(env_cfg: EnvConfig, spec: Spec, sup: Supervisor, supervised: bool) -> Any:
    """The environment a run's ``config.json`` describes."""
    if env_cfg.kind == "abstract":
        return AbstractDedsEnv(sup, len(spec.actions), sup.initial[0],
                               world_seed=env_cfg.world_seed, delay=env_cfg.delay)
    from sim.env import SupervisedEnv

    env = robot_env(env_cfg, spec, backend=env_cfg.kind)
    return SupervisedEnv(env, sup) if supervised else env


def robot_env(env_cfg: EnvConfig, spec: Spec, backend: str = "pybullet", **kwargs: Any) -> Any:
    """The run's robot: a ``QuadrupedDedsEnv`` with the motion, the controller goals and the
    joint servos its env config asks for (``kwargs``: the env's other arguments, e.g. ``task``)."""
    from sim.env import QuadrupedDedsEnv

    if env_cfg.follow is not None and any(p.controller == "reach" for p in spec.predicates):
        raise EnvConfigError(
            f"spec {spec.name!r} has reach predicates, which measure a foot from its posture "
            "goal in the body frame; with follow goals a foothold is fixed by another foot, "
            "so there is none: use stride goals (--stride FRONT,REAR) with this spec")
    return QuadrupedDedsEnv(spec=spec, backend=backend,
                            control=control_params(env_cfg), goals=env_cfg.goals(),
                            thresholds=env_cfg.thresholds(),
                            physics=env_cfg.physics_params(), **kwargs)


def run_task(cfg: LearnConfig) -> LocomotionTask:
    """The task a run optimises (its name and weights from the config)."""
    return task(cfg.task, cfg.weights)


def run_feature(cfg: LearnConfig) -> Feature:
    """The feature a run's learner state holds."""
    return feature(cfg.feature)


def env_config(cfg: LearnConfig) -> EnvConfig:
    """The run's env config, validated."""
    return EnvConfig.from_dict(cfg.env)
