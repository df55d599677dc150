"""The quadruped's tasks: their rewards against the formulas of sim.tasks' docstring."""

from __future__ import annotations

import pytest

from sim.errors import TaskError
from sim.tasks import TaskWeights, reward, task
from supervisor.learning import StepMeasures


def test_task_rewards() -> None:
    turn = reward("turn", StepMeasures(0.1, 0.0, 0.02, False))
    assert turn == pytest.approx(10 * 0.1 - 50 * 0.02)
    walk = reward("walk", StepMeasures(-0.5, 0.01, 0.0, False))
    assert walk == pytest.approx(100 * 0.01 - 2 * 0.5)
    assert reward("walk", StepMeasures(0, 0, 0, True)) == -10.0
    with pytest.raises(ValueError):
        reward("swim", StepMeasures(0, 0, 0, False))


def test_a_task_object_is_its_reward_with_its_weights() -> None:
    m = StepMeasures(-0.2, 0.03, 0.01, False)
    walk = task("walk", {"walk_rotation": 60.0})
    assert walk.reward(m) == pytest.approx(100 * 0.03 - 60 * 0.2)
    assert walk.progress_and_error(m) == (0.03, 0.2)
    progress, error = task("turn").progress_and_error(m)
    assert progress == -0.2 and error == pytest.approx((0.03**2 + 0.01**2) ** 0.5)


def test_unknown_task_and_weight_names_get_a_hint() -> None:
    with pytest.raises(TaskError, match="did you mean 'walk'"):
        task("wakl")
    with pytest.raises(TaskError, match="did you mean 'walk_rotation'"):
        TaskWeights.from_dict({"walk_rotaton": 1.0})
