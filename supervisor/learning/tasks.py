"""What a learning task is to the learner: a reward and the two measures of the paper's figures.

The learner computes rewards from what the environment reports about one activation, not
from the environment's own reward, so one task definition serves the physics robot and the
abstract test environment alike. The contract an environment's ``info`` fulfils:
``info["rotation"]`` (body yaw change in rad, counter-clockwise positive),
``info["translation_body"]`` ((forward, lateral) displacement in m in the body frame at the
start of the activation), ``info["fall"]`` and, optionally, ``info["translation_stance"]``
(the same displacement of the centroid of the robot's feet; 0 where absent). Concrete
tasks (the quadruped's ``turn`` and ``walk``) are defined by the robot package
(:mod:`sim.tasks`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Protocol


@dataclass(frozen=True)
class StepMeasures:
    """Task-relevant measures of one activation."""

    rotation: float
    forward: float
    lateral: float
    fall: bool
    stance_forward: float = 0.0  # forward motion of the feet's centroid (m, body frame)

    @property
    def translation(self) -> float:
        return math.hypot(self.forward, self.lateral)


def measures(info: Mapping[str, Any]) -> StepMeasures:
    """The measures of one activation from its ``info`` (a reset's info: all zero)."""
    fwd, lat = info.get("translation_body", (0.0, 0.0))
    sfwd, _ = info.get("translation_stance", (0.0, 0.0))
    return StepMeasures(
        float(info.get("rotation", 0.0)), float(fwd), float(lat), bool(info.get("fall", False)),
        float(sfwd),
    )


def logged_measures(row: Mapping[str, Any]) -> StepMeasures:
    """The measures of a log row (``rot``, ``fwd``, ``lat``, ``fall``)."""
    return StepMeasures(float(row["rot"]), float(row["fwd"]), float(row["lat"]),
                        bool(row.get("fall", False)))


class Task(Protocol):
    """A learning task: its name (recorded in a run's config), reward and figure measures."""

    @property
    def name(self) -> str: ...

    def reward(self, m: StepMeasures) -> float:
        """The reward of one activation."""
        ...

    def progress_and_error(self, m: StepMeasures) -> tuple[float, float]:
        """(progress, error) of one activation: the two curves of the paper's figures."""
        ...
