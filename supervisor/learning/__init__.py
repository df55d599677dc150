"""Supervised reinforcement learning on DEDS environments (Huber & Grupen 1998).

Library code, independent of any robot: any environment with ``reset(seed=)`` /
``step(a)`` whose observation carries the DEDS ``state`` bitmask and whose ``info`` reports
``rotation``, ``translation_body`` and ``fall`` can be learned on, for any
:class:`~supervisor.learning.tasks.Task`.

* :mod:`.gate` — the supervisor as the learner sees it: allowed actions, predictions;
* :mod:`.tasks` — what a task is (reward, figure measures) and the per-step measures;
* :mod:`.schedule` — Boltzmann exploration and its temperature schedule;
* :mod:`.agent` — tabular Q-learning (``q``) and the model-based ``dyna`` method;
* :mod:`.transitions` — transition counts, P̂ and model-violation reports;
* :mod:`.memory` — a one-step memory and features in the learner's state;
* :mod:`.runner` — one trial: log, atomic checkpoints, resume by replay;
* :mod:`.model_score` — learning speed estimated on a run's learned model;
* :mod:`.fsm` — the learned gait as a finite-state controller and its cycles;
* :mod:`.abstract_env` — a small abstract DEDS env for fast tests.
"""

from __future__ import annotations

from supervisor.errors import RunError
from supervisor.learning.agent import METHODS, LearnerParams, QLearner
from supervisor.learning.config import LearnConfig
from supervisor.learning.rundir import read_config, read_log
from supervisor.learning.runner import run_trial
from supervisor.learning.schedule import TemperatureSchedule, boltzmann_choice
from supervisor.learning.tasks import StepMeasures, Task, measures
from supervisor.learning.transitions import FALL, TransitionModel, Violation

__all__ = [
    "FALL",
    "METHODS",
    "LearnConfig",
    "LearnerParams",
    "QLearner",
    "RunError",
    "StepMeasures",
    "Task",
    "TemperatureSchedule",
    "TransitionModel",
    "Violation",
    "boltzmann_choice",
    "measures",
    "read_config",
    "read_log",
    "run_trial",
]
