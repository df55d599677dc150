"""Supervised reinforcement learning on DEDS environments (Huber & Grupen 1998, issue 6).

Library code, independent of the physics: any environment with ``reset(seed=)`` /
``step(a)`` whose observation carries the DEDS ``state`` bitmask and whose ``info`` reports
``rotation``, ``translation_body`` and ``fall`` can be learned on.

* :mod:`.tasks` — the ``turn`` / ``walk`` rewards and all their weights;
* :mod:`.schedule` — Boltzmann exploration and its temperature schedule;
* :mod:`.agent` — tabular Q-learning (``q``) and the model-based ``dyna`` method;
* :mod:`.model` — transition counts, P̂ and model-violation reports;
* :mod:`.runner` — one trial: log, atomic checkpoints, resume by replay;
* :mod:`.evaluate` — learning speed (activations until 90 % of the final return);
* :mod:`.fsm` — the learned gait as a finite-state controller and its cycles;
* :mod:`.toy` — a small abstract DEDS env for fast tests.
"""

from __future__ import annotations

from sim.tasks import DEFAULT_WEIGHTS, PAPER_EXPLORE_UNTIL, TASKS, TaskWeights, reward
from supervisor.learning.agent import METHODS, LearnerParams, QLearner
from supervisor.learning.runner import LearnConfig, RunError, read_config, read_log, run_trial
from supervisor.learning.schedule import TemperatureSchedule, boltzmann_choice
from supervisor.learning.transitions import FALL, TransitionModel, Violation

__all__ = [
    "DEFAULT_WEIGHTS",
    "FALL",
    "METHODS",
    "PAPER_EXPLORE_UNTIL",
    "TASKS",
    "LearnConfig",
    "LearnerParams",
    "QLearner",
    "RunError",
    "TaskWeights",
    "TemperatureSchedule",
    "TransitionModel",
    "Violation",
    "boltzmann_choice",
    "read_config",
    "read_log",
    "reward",
    "run_trial",
]
