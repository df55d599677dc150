"""Physics side of deds-supervisor: a PyBullet quadruped driven by the control basis.

Public API (imported lazily, so ``sim.controllers`` works without loading PyBullet)::

    from sim import QuadrupedDedsEnv, SupervisedEnv, run_audit, quadruped_spec
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS: dict[str, str] = {
    "QuadrupedDedsEnv": "sim.env",
    "SupervisedEnv": "sim.env",
    "DisallowedActionError": "sim.errors",
    "StepRecord": "sim.env",
    "run_audit": "sim.audit",
    "explore": "sim.audit",
    "AuditReport": "sim.audit",
    "HeuristicSupervisor": "sim.audit",
    "quadruped_spec": "sim.spec",
    "catalogue": "sim.spec",
    "RobotParams": "sim.robot",
    "PhysicsParams": "sim.physics",
    "ControlParams": "sim.control_params",
    "Thresholds": "sim.predicates",
    "run_gait": "sim.gaits",
    "TURN_GAIT": "sim.gaits",
    "WALK_GAIT": "sim.gaits",
    "STRAIGHT_WALK_GAIT": "sim.gaits",
    "render_gif": "sim.gif",
}

__all__ = [
    "STRAIGHT_WALK_GAIT",
    "TURN_GAIT",
    "WALK_GAIT",
    "AuditReport",
    "ControlParams",
    "DisallowedActionError",
    "HeuristicSupervisor",
    "PhysicsParams",
    "QuadrupedDedsEnv",
    "RobotParams",
    "StepRecord",
    "SupervisedEnv",
    "Thresholds",
    "catalogue",
    "explore",
    "quadruped_spec",
    "render_gif",
    "run_audit",
    "run_gait",
]


def __getattr__(name: str) -> Any:
    mod = _EXPORTS.get(name)
    if mod is None:
        raise AttributeError(f"module 'sim' has no attribute {name!r}")
    value = getattr(importlib.import_module(mod), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return __all__
