"""The learning tasks and every reward weight, in one place.

Rewards are computed by the learner from what the environment reports about one activation
(``info["rotation"]``: body yaw change in rad, counter-clockwise positive;
``info["translation_body"]``: (forward, lateral) displacement in m in the body frame at the
start of the activation; ``info["fall"]``), not from the environment's own reward, so the
same task definition applies to the physics robot and to the abstract test environment.

* ``turn`` (paper Fig. 4): ``r = W_ROT * rotation − W_TRANS * ‖(forward, lateral)‖``
  — rewards counter-clockwise rotational progress, punishes translational displacement.
* ``walk`` (paper Fig. 5): ``r = W_FWD * forward − W_ROT_WALK * |rotation|``
  — rewards forward progress, punishes body rotation "slightly".
* a fall (only possible without the supervisor) adds ``−FALL_PENALTY``.

The scales make a good step worth about 1: 0.1 rad of turning, or 1 cm forward.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import Any

TASKS = ("turn", "walk")


@dataclass(frozen=True)
class TaskWeights:
    """All reward weights (units: per rad, per m)."""

    turn_rotation: float = 10.0  # W_ROT: +1 per 0.1 rad of CCW rotation
    turn_translation: float = 50.0  # W_TRANS: −1 per 2 cm of displacement
    walk_forward: float = 100.0  # W_FWD: +1 per cm forward
    walk_rotation: float = 2.0  # W_ROT_WALK: −1 per 0.5 rad (≈ 29°) of rotation
    fall_penalty: float = 10.0  # ablation only: a fall ends the episode

    def to_dict(self) -> dict[str, float]:
        return asdict(self)


DEFAULT_WEIGHTS = TaskWeights()

#: the paper's step at which exploration was switched off
PAPER_EXPLORE_UNTIL = {"turn": 20_000, "walk": 40_000}


@dataclass(frozen=True)
class StepMeasures:
    """Task-relevant measures of one activation."""

    rotation: float
    forward: float
    lateral: float
    fall: bool

    @property
    def translation(self) -> float:
        return math.hypot(self.forward, self.lateral)


def measures(info: Mapping[str, Any]) -> StepMeasures:
    fwd, lat = info.get("translation_body", (0.0, 0.0))
    return StepMeasures(
        float(info.get("rotation", 0.0)), float(fwd), float(lat), bool(info.get("fall", False))
    )


def reward(task: str, m: StepMeasures, w: TaskWeights = DEFAULT_WEIGHTS) -> float:
    """The task reward of one activation."""
    if task == "turn":
        r = w.turn_rotation * m.rotation - w.turn_translation * m.translation
    elif task == "walk":
        r = w.walk_forward * m.forward - w.walk_rotation * abs(m.rotation)
    else:
        raise ValueError(f"unknown task {task!r} (expected one of {TASKS})")
    if m.fall:
        r -= w.fall_penalty
    return float(r)


def progress_and_error(task: str, m: StepMeasures) -> tuple[float, float]:
    """The two quantities of the paper's figures: (progress, error) per control step —
    turn: (rotation rad, translation m); walk: (forward m, |rotation| rad)."""
    if task == "turn":
        return m.rotation, m.translation
    return m.forward, abs(m.rotation)
