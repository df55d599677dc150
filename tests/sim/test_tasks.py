"""The quadruped's tasks: their rewards against the formulas of sim.tasks' docstring."""

from __future__ import annotations

import pytest

from sim.errors import TaskError
from sim.tasks import TaskWeights, reward, task
from supervisor.learning import StepMeasures
from supervisor.learning.tasks import measures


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


def test_the_walk_reward_can_measure_the_stance_instead_of_the_body() -> None:
    m = StepMeasures(-0.1, 0.03, 0.01, False, stance_forward=0.005)
    assert reward("walk", m) == pytest.approx(100 * 0.03 - 2 * 0.1)  # the default: the body
    stance = task("walk", {"walk_forward": 0.0, "walk_stance": 100.0})
    assert stance.reward(m) == pytest.approx(100 * 0.005 - 2 * 0.1)
    assert stance.progress_and_error(m) == (0.03, 0.1)  # the figures still show the body
    assert reward("turn", m) == reward("turn", StepMeasures(-0.1, 0.03, 0.01, False))
    assert measures({"translation_stance": (0.004, 0.001)}).stance_forward == 0.004
    assert measures({}).stance_forward == 0.0  # an env that does not report it


def test_unknown_task_and_weight_names_get_a_hint() -> None:
    with pytest.raises(TaskError, match="did you mean 'walk'"):
        task("wakl")
    with pytest.raises(TaskError, match="did you mean 'walk_rotation'"):
        TaskWeights.from_dict({"walk_rotaton": 1.0})
