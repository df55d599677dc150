"""The quadruped's learning tasks and every reward weight, in one place.

* ``turn`` (paper Fig. 4): ``r = W_ROT * rotation − W_TRANS * ‖(forward, lateral)‖``
  — rewards counter-clockwise rotational progress, punishes translational displacement.
* ``walk`` (paper Fig. 5): ``r = W_FWD * forward + W_STANCE * stance − W_ROT_WALK * |rotation|``
  — rewards forward progress, punishes body rotation "slightly". ``forward`` is the body's
  progress, ``stance`` the progress of the centroid of the four feet (both in the body
  frame at the activation's start). :data:`DEFAULT_WEIGHTS` measures the body
  (``W_STANCE = 0``); ``deds learn --task walk`` (:data:`TASK_DEFAULTS`) measures the stance
  instead (``walk_forward=0, walk_stance=100``): a body shift alone then earns nothing
  either way, a foot put forward earns its share. Over a long run both progress alike,
  because the legs' reach bounds the body's offset from its feet.
* a fall (only possible without the supervisor) adds ``−FALL_PENALTY``.

The scales make a good step worth about 1: 0.1 rad of turning, or 1 cm forward. The same
reward is what :class:`sim.env.QuadrupedDedsEnv` returns from ``step`` and what the learner
(:mod:`supervisor.learning.runner`) optimises.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, fields
from typing import Literal, get_args

from sim.errors import TaskError
from supervisor.errors import did_you_mean
from supervisor.learning.tasks import StepMeasures

TaskName = Literal["turn", "walk"]
TASKS: tuple[TaskName, ...] = get_args(TaskName)



@dataclass(frozen=True)
class TaskWeights:
    """All reward weights (units: per rad, per m)."""

    turn_rotation: float = 10.0  # W_ROT: +1 per 0.1 rad of CCW rotation
    turn_translation: float = 50.0  # W_TRANS: −1 per 2 cm of displacement
    walk_forward: float = 100.0  # W_FWD: +1 per cm forward
    walk_rotation: float = 2.0  # W_ROT_WALK: −1 per 0.5 rad (≈ 29°) of rotation
    walk_stance: float = 0.0  # W_STANCE: +1 per cm the feet's centroid moves forward
    fall_penalty: float = 10.0  # ablation only: a fall ends the episode

    def to_dict(self) -> dict[str, float]:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: Mapping[str, float]) -> TaskWeights:
        names = [f.name for f in fields(cls)]
        for k in d:
            if k not in names:
                raise TaskError(f"unknown task weight {k!r}{did_you_mean(k, names)}; "
                                f"the weights are {', '.join(names)}")
        return cls(**{k: float(v) for k, v in d.items()})


DEFAULT_WEIGHTS = TaskWeights()

#: the paper's step at which exploration was switched off
PAPER_EXPLORE_UNTIL: dict[str, int] = {"turn": 20_000, "walk": 40_000}


@dataclass(frozen=True)
class TaskDefaults:
    """What ``deds learn --task T`` runs where a flag is not given: the paper's trial of T.

    ``spec``: a shipped spec (:data:`sim.spec.SHIPPED_SPECS`); ``stride`` / ``follow`` /
    ``shift_margin`` / ``shift_from``: the controller goals (:class:`sim.controllers.Goals`,
    None: the paper's objectives); ``lift_margin``: the stances' margin at the end of a body
    motion (:attr:`sim.predicates.Thresholds.contact_margin_lift`, None: off); ``q0``: the
    initial Q-value; ``weights``: overrides of
    :data:`DEFAULT_WEIGHTS`. Walking's were chosen on the ideal robot (docs/results.md,
    "The paper's walking trial", "Footholds that follow").
    """

    spec: str
    q0: float
    stride: tuple[float, float] | None = None
    shift_margin: float | None = None
    shift_from: str | None = None
    lift_margin: float | None = None
    weights: tuple[tuple[str, float], ...] = ()
    follow: float | None = None

    def __post_init__(self) -> None:
        TaskWeights.from_dict(dict(self.weights))
        if self.shift_from is not None or self.follow is not None:
            from sim.controllers import Goals

            Goals(stride=self.stride, shift_margin=self.shift_margin,
                  shift_from="body" if self.shift_from is None else self.shift_from,
                  follow=self.follow)
        if self.lift_margin is not None:
            from sim.predicates import Thresholds

            Thresholds(contact_margin_lift=self.lift_margin)


TASK_DEFAULTS: dict[TaskName, TaskDefaults] = {
    # the full basis, the body's progress and rotation, a small optimism
    "turn": TaskDefaults(spec="quadruped", q0=2.0),
    # the walking basis with footholds that follow (a 60 mm stride per cycle), shifts to a
    # point the feet fix, stances that can carry a swing, the stance's progress, a large
    # optimism
    "walk": TaskDefaults(spec="quadruped_follow", q0=20.0, follow=0.06,
                         shift_margin=0.02, shift_from="stance", lift_margin=0.016,
                         weights=(("walk_forward", 0.0), ("walk_stance", 100.0))),
}


def task_weights(task: str, overrides: Mapping[str, float] | None = None) -> TaskWeights:
    """The weights ``deds learn --task TASK`` uses: the defaults, ``TASK_DEFAULTS[task]``'s
    overrides, then ``overrides``."""
    w = DEFAULT_WEIGHTS.to_dict()
    w.update(dict(TASK_DEFAULTS[check_task(task)].weights))
    w.update(overrides or {})
    return TaskWeights.from_dict(w)


def check_task(name: str) -> TaskName:
    if name not in TASKS:
        raise TaskError(f"unknown task {name!r}{did_you_mean(name, TASKS)}; "
                        f"the tasks are {', '.join(TASKS)}")
    return name


def reward(task: str, m: StepMeasures, w: TaskWeights = DEFAULT_WEIGHTS) -> float:
    """The task reward of one activation."""
    if task == "turn":
        r = w.turn_rotation * m.rotation - w.turn_translation * m.translation
    elif task == "walk":
        r = (w.walk_forward * m.forward + w.walk_stance * m.stance_forward
             - w.walk_rotation * abs(m.rotation))
    else:
        check_task(task)
        raise AssertionError("unreachable")
    if m.fall:
        r -= w.fall_penalty
    return float(r)


def progress_and_error(task: str, m: StepMeasures) -> tuple[float, float]:
    """The two quantities of the paper's figures: (progress, error) per control step —
    turn: (rotation rad, translation m); walk: (forward m, |rotation| rad)."""
    if task == "turn":
        return m.rotation, m.translation
    return m.forward, abs(m.rotation)


@dataclass(frozen=True)
class LocomotionTask:
    """``turn`` or ``walk`` with its weights: a :class:`supervisor.learning.tasks.Task`."""

    name: TaskName
    weights: TaskWeights = field(default=DEFAULT_WEIGHTS)

    def __post_init__(self) -> None:
        check_task(self.name)

    def reward(self, m: StepMeasures) -> float:
        return reward(self.name, m, self.weights)

    def progress_and_error(self, m: StepMeasures) -> tuple[float, float]:
        return progress_and_error(self.name, m)


def task(name: str, weights: Mapping[str, float] | None = None) -> LocomotionTask:
    """The task ``name`` with ``weights`` (every weight of :class:`TaskWeights` by name)."""
    w = DEFAULT_WEIGHTS if weights is None else TaskWeights.from_dict(weights)
    return LocomotionTask(check_task(name), w)
