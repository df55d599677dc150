"""The event-driven DEDS environment: one step = one controller activation to convergence.

Observation: ``{"state": int bitmask, "predicates": 0/1 vector}`` over the spec's
predicates (bit i = predicate i). Action: an index into ``spec.actions``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any, Protocol, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from sim.activation import ActivationResult, run_activation, shift_distance
from sim.backend import Backend, KinematicBackend
from sim.control_params import ControlParams
from sim.controllers import PAPER_GOALS, Controller, Goals, controllers_of
from sim.errors import DisallowedActionError
from sim.geometry import wrap_angle
from sim.kinematics import Measurement, Reference
from sim.observations import foot_bands, stance_shift, stance_slip
from sim.physics import PhysicsParams, PyBulletWorld, WorldState
from sim.predicates import PredicateEvaluator, Thresholds, decode, encode
from sim.robot import N_LEGS, RobotParams
from sim.safety import SafetyMonitor
from sim.spec import catalogue
from sim.tasks import reward
from supervisor.ir import Spec
from supervisor.learning.tasks import measures

Obs = dict[str, Any]


class SupervisorLike(Protocol):
    """The duck-typed interface of a compiled supervisor (state ints are bitmasks)."""

    def allowed(self, state: int) -> tuple[int, ...]: ...

    def successors(self, state: int, action: int) -> tuple[int, ...]: ...

    def is_supervised(self, state: int) -> bool: ...


@dataclass(frozen=True)
class StepRecord:
    """One activation as the audit and the gait runner see it."""

    state: int
    action: int
    outcome: int
    held_throughout: int
    held_sometime: int
    visited: tuple[int, ...]
    result: ActivationResult
    rotation: float
    translation: tuple[float, float]


@dataclass(frozen=True)
class KinematicState:
    """A saved :class:`~sim.activation.KinematicBackend` (valid for that backend only: a
    reset makes a new one)."""

    backend: KinematicBackend
    saved: tuple[int, Measurement]


@dataclass(frozen=True)
class EnvState:
    """A saved environment (:meth:`QuadrupedDedsEnv.save_state`)."""

    world: WorldState | KinematicState
    ref: Reference | None
    measurement: Measurement
    state: int
    steps: int
    falls: int
    last_record: StepRecord | None


class QuadrupedDedsEnv(gym.Env[Obs, int]):
    """Gymnasium environment of the quadruped's DEDS.

    Parameters are grouped in frozen dataclasses (robot geometry, physics, control,
    thresholds, the controllers' :class:`~sim.controllers.Goals`). ``spec`` defaults to
    :func:`sim.spec.catalogue` (the quadruped's actions, constraint-free); any spec whose
    predicates and actions follow the control-basis conventions is accepted.
    ``backend="kinematic"`` swaps PyBullet for the ideal rigid robot (fast, for planning).
    ``task`` selects the reward (:func:`sim.tasks.reward`): ``"none"`` (0), ``"turn"`` or
    ``"walk"`` (forward progress minus rotation), as in the paper.
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 8}  # noqa: RUF012

    def __init__(
        self,
        spec: Spec | None = None,
        *,
        robot: RobotParams | None = None,
        physics: PhysicsParams | None = None,
        control: ControlParams | None = None,
        thresholds: Thresholds | None = None,
        goals: Goals | None = None,
        task: str = "none",
        init_noise: float = 0.0,
        max_steps: int | None = None,
        backend: str = "pybullet",
        gui: bool = False,
        render_mode: str | None = None,
    ) -> None:
        super().__init__()
        self.spec_ = spec if spec is not None else catalogue()
        self.robot = robot or RobotParams()
        self.physics = physics or PhysicsParams()
        self.thresholds = thresholds or Thresholds()
        th = self.thresholds
        # the controllers protect the stance margins nearest to the predicates' thresholds
        self.control = dataclasses.replace(
            control or ControlParams(),
            critical_margins=(th.contact_margin_hold, th.contact_margin, th.contact_margin_all),
        )
        if th.contact_margin_lift is not None:
            # a stance that holds at the end of a body motion can carry its free leg's swing
            self.control = dataclasses.replace(self.control,
                                               support_margin=th.contact_margin_lift)
        if task not in ("none", "turn", "walk"):
            raise ValueError(f"task must be 'none', 'turn' or 'walk', not {task!r}")
        if backend not in ("pybullet", "kinematic"):
            raise ValueError(f"backend must be 'pybullet' or 'kinematic', not {backend!r}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"unsupported render_mode {render_mode!r}")
        self.task = task
        self.init_noise = init_noise
        self.max_steps = max_steps
        self.backend_kind = backend
        self.render_mode = render_mode
        self.goals = goals or PAPER_GOALS
        self.evaluator = PredicateEvaluator(self.spec_.predicates, self.robot, self.thresholds,
                                            self.goals)
        self.controllers: tuple[tuple[Controller, ...], ...] = tuple(
            controllers_of(a, self.goals, th.stride_tol * th.posture_hold)
            for a in self.spec_.actions
        )
        #: the body shift onto each limit predicate's stance (the spec's own action)
        self._shift_of: dict[tuple[int, ...], Controller] = {}
        for _bit, legs in self.evaluator.limit_rules:
            found = [cs[0] for cs in self.controllers
                     if len(cs) == 1 and cs[0].output.kind == "xy" and cs[0].legs == legs]
            if not found:
                raise ValueError(
                    f"spec {self.spec_.name!r}: a limit predicate on legs "
                    f"{''.join(map(str, legs))} needs the spec's body shift onto them (an "
                    "action of Φ1 alone on those legs, bound to x, y)")
            self._shift_of[legs] = found[0]
        #: per action, the bitmask of the predicates it may change (its frame)
        self.frames: tuple[int, ...] = tuple(
            self.spec_.modifies_mask(a) for a in self.spec_.actions
        )
        n = self.spec_.n
        self.observation_space = spaces.Dict(
            {"state": spaces.Discrete(1 << n), "predicates": spaces.MultiBinary(n)}
        )
        self.action_space = spaces.Discrete(len(self.spec_.actions))  # type: ignore[assignment]
        self._world: PyBulletWorld | None = None
        if backend == "pybullet":
            self._world = PyBulletWorld(
                self.robot,
                self.physics,
                self.thresholds.contact_force,
                gui=gui,
                contact_height=self.thresholds.contact_height,
            )
        self._backend: Backend | None = None
        # an evaluation forks the trial into a copy of its world (see save_state)
        self._shadow: PyBulletWorld | None = None
        self._diverted: EnvState | None = None
        self._monitor = SafetyMonitor(self.thresholds)
        self._state = 0
        self._meas: Measurement | None = None
        self._ref: Reference | None = None  # the command the last activation ended with
        self._steps = 0
        self.falls = 0
        self.last_record: StepRecord | None = None
        self._tick_observer: Callable[[Measurement], None] | None = None

    # ---- gymnasium API -------------------------------------------------------------------
    @property
    def state(self) -> int:
        """The current DEDS state (bitmask over the spec's predicates)."""
        return self._state

    @property
    def n_actions(self) -> int:
        return len(self.spec_.actions)

    def start_reference(self) -> Reference:
        """The command the next activation starts from: the last one, resynchronised where
        the robot measurably departed from it (:meth:`Reference.resynced`)."""
        if self._meas is None:
            raise RuntimeError("call reset() before step()")
        if self._ref is None:
            return Reference.from_measurement(self.robot, self._meas)
        return self._ref.resynced(self._meas, self.control.resync_tol)

    def action_name(self, action: int) -> str:
        return self.spec_.actions[action].name

    def save_state(self) -> EnvState:
        """Everything the next steps depend on: the physics (PyBullet ``saveState``), the
        command, the measurement, the DEDS state and the counters. With
        :meth:`restore_state` the same actions then give the same trajectory - to ask
        "what would each action do from here?" without replaying the whole run.

        On PyBullet the steps between this call and the first :meth:`restore_state` of its
        result run in a copy of the world, and that restore returns to the untouched
        original: the trial continues bit for bit as if it had never been forked. Later
        restores of the same state use PyBullet's ``restoreState``, exact in everything
        PyBullet reports but not in its solver's internal state."""
        if self._backend is None or self._meas is None:
            raise RuntimeError("call reset() before save_state()")
        world: WorldState | KinematicState
        if isinstance(self._backend, PyBulletWorld):
            world = self._backend.save()
        else:
            if not isinstance(self._backend, KinematicBackend):
                raise AssertionError(f"unexpected backend {type(self._backend).__name__}")
            world = KinematicState(self._backend, self._backend.save())
        saved = EnvState(world, None if self._ref is None else self._ref.copy(),
                         self._meas, self._state, self._steps, self.falls, self.last_record)
        if self._world is not None and self._backend is self._world:
            # PyBullet's restoreState does not bring back the solver's hidden state, so a
            # trial continued after an in-place fork would differ in the last digits from
            # one never forked: the steps until the restore run in a copy of the world
            if self._shadow is None:
                self._shadow = PyBulletWorld(self.robot, self.physics,
                                             self.thresholds.contact_force,
                                             contact_height=self.thresholds.contact_height)
            self._shadow.copy_from(self._world, self.start_reference())
            self._backend = self._shadow
            self._diverted = saved
        return saved

    def restore_state(self, saved: EnvState) -> None:
        """Return to a state from :meth:`save_state` (made since the last reset)."""
        w = saved.world
        if isinstance(w, KinematicState):
            if w.backend is not self._backend:
                raise ValueError("the saved state belongs to another environment or was made "
                                 "before the last reset")
            w.backend.restore(w.saved)
        else:
            if self._world is None:
                raise ValueError("the saved state is of a pybullet world, this environment "
                                 "runs the kinematic backend")
            if saved is self._diverted:
                self._backend = self._world  # never stepped since the save: exact
            elif self._shadow is not None and w.client == self._shadow.client:
                self._shadow.restore(w)
                self._backend = self._shadow
            else:
                self._world.restore(w)
                self._backend = self._world
            if self._backend is self._world:
                self._diverted = None
        self._ref = None if saved.ref is None else saved.ref.copy()
        self._meas = saved.measurement
        self._state = saved.state
        self._steps = saved.steps
        self.falls = saved.falls
        self.last_record = saved.last_record

    def discard_state(self, saved: EnvState) -> None:
        """Free the physics memory of a saved state."""
        if isinstance(saved.world, WorldState):
            for world in (self._world, self._shadow):
                if world is not None and saved.world.client == world.client:
                    world.discard(saved.world)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Obs, dict[str, Any]]:
        """Start in a stable four-legged stance (neutral posture), optionally perturbed by
        ``init_noise`` (m of foot offset, a tenth of it in rad of body yaw) from np_random."""
        super().reset(seed=seed)
        noise = (
            self.init_noise
            if options is None
            else float(options.get("init_noise", self.init_noise))
        )
        yaw = float(self.np_random.uniform(-0.1, 0.1)) * noise * 10.0 if noise > 0 else 0.0
        ref = Reference.neutral(self.robot, phi=yaw)
        if noise > 0:
            for leg in range(N_LEGS):
                dx, dy = self.np_random.uniform(-noise, noise, size=2)
                ref.feet[leg][0] += float(dx)
                ref.feet[leg][1] += float(dy)
            ref.invalidate()
        self._ref = ref.copy()
        if self._world is not None:
            self._meas = self._world.reset(ref)
            self._backend = self._world
            self._diverted = None
        else:
            kb = KinematicBackend(ref, self.physics.time_step * self.physics.substeps)
            self._meas = kb.measure()
            self._backend = kb
        self._monitor.reset()
        self._state = self.limit_state(self.evaluator.state(self._meas))
        self._steps = 0
        self.falls = 0
        self.last_record = None
        return self._obs(), {"state": self._state, "predicates": self.true_names(self._state),
                             "foot_bands": foot_bands(self.robot, self._meas)}

    def limit_state(self, state: int) -> int:
        """``state`` with the spec's limit predicates set (:mod:`sim.predicates`): each one
        holds when its stance's body shift, run on the model from the command the next
        activation starts from, moves the body less than ``Thresholds.limit_move``."""
        rules = self.evaluator.limit_rules
        if not rules:
            return state
        ref = self.start_reference()
        dt = self.physics.time_step * self.physics.substeps
        state &= ~self.evaluator.limit_mask
        for bit, legs in rules:
            if shift_distance(ref, self._shift_of[legs], self.control, dt) \
                    < self.thresholds.limit_move:
                state |= 1 << bit
        return state

    def step(self, action: int) -> tuple[Obs, SupportsFloat, bool, bool, dict[str, Any]]:
        if self._backend is None or self._meas is None:
            raise RuntimeError("call reset() before step()")
        a = int(action)
        if not 0 <= a < self.n_actions:
            raise ValueError(f"action {action!r} is outside 0..{self.n_actions - 1}")
        before = self._meas
        s0 = self._state
        ref = self.start_reference()
        self._monitor.reset()
        n = self.spec_.n
        all_bits = (1 << n) - 1
        acc = {"and": all_bits, "or": 0}
        visited: set[int] = set()

        last = [s0]

        def on_tick(m: Measurement) -> bool:
            st = last[0] = self.evaluator.state(m, last[0])
            acc["and"] &= st
            acc["or"] |= st
            visited.add(st)
            if self._tick_observer is not None:
                self._tick_observer(m)
            return self._monitor.update(m)

        result = run_activation(self._backend, self.controllers[a], ref, self.control, on_tick)
        self._meas = result.final
        self._ref = ref
        self._state = self.limit_state(
            self.evaluator.latch(self._meas, s0, last[0], self.frames[a]))
        self._steps += 1
        safety = self._monitor.report()
        if safety.fall:
            self.falls += 1
        rot = wrap_angle(self._meas.yaw - before.yaw)
        dx, dy = self._meas.body[0] - before.body[0], self._meas.body[1] - before.body[1]
        c, s = math.cos(before.yaw), math.sin(before.yaw)
        fwd, lat = c * dx + s * dy, -s * dx + c * dy
        sdx, sdy = stance_shift(before, self._meas)
        sfwd, slat = c * sdx + s * sdy, -s * sdx + c * sdy
        seen = tuple(sorted(visited))
        slip = stance_slip(before, self._meas, result.lifted)
        self.last_record = StepRecord(
            s0, a, self._state, acc["and"], acc["or"], seen, result, rot, (dx, dy)
        )
        terminated = safety.fall
        truncated = self.max_steps is not None and self._steps >= self.max_steps and not terminated
        info: dict[str, Any] = {
            "state": self._state,
            "previous_state": s0,
            "predicates": self.true_names(self._state),
            "action": a,
            "action_name": self.spec_.actions[a].name,
            "rotation": rot,
            "translation": (dx, dy),
            "translation_body": (fwd, lat),
            "translation_stance": (sfwd, slat),
            "physics_steps": result.physics_steps,
            "sim_time": result.sim_time,
            "converged": result.converged,
            "timed_out": result.timed_out,
            "at_limit": result.at_limit,
            "lifted": result.lifted,
            "stance_slip": slip,
            "held_throughout": acc["and"],
            "held_sometime": acc["or"],
            "visited": seen,
            "fall": safety.fall,
            "safety": safety.to_dict(),
            "falls": self.falls,
            "foot_bands": foot_bands(self.robot, self._meas),
        }
        return self._obs(), self._reward(info), terminated, truncated, info

    @contextmanager
    def watching_ticks(self, observer: Callable[[Measurement], None]) -> Iterator[None]:
        """Call ``observer`` with every control tick's measurement of the steps taken
        inside the ``with`` block (rendering, logging); it must not change the world."""
        if self._tick_observer is not None:
            raise RuntimeError("a tick observer is already watching this environment")
        self._tick_observer = observer
        try:
            yield
        finally:
            self._tick_observer = None

    def action_masks(self) -> np.ndarray:
        """Every action is executable without a supervisor (see :class:`SupervisedEnv`)."""
        return np.ones(self.n_actions, dtype=bool)

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        return self.render_rgb()

    def render_rgb(self, width: int = 320, height: int = 240) -> np.ndarray:
        """An RGB frame of the current world (PyBullet TinyRenderer)."""
        if self._world is None:
            raise RuntimeError("rendering needs the pybullet backend")
        return self._world.render(width, height)

    def close(self) -> None:
        for world in (self._world, self._shadow):
            if world is not None:
                world.close()
        self._world = self._shadow = None
        self._diverted = None
        super().close()

    # ---- helpers -------------------------------------------------------------------------
    @property
    def measurement(self) -> Measurement:
        if self._meas is None:
            raise RuntimeError("call reset() first")
        return self._meas

    def true_names(self, state: int) -> tuple[str, ...]:
        return tuple(nm for i, nm in enumerate(self.evaluator.names) if state >> i & 1)

    def _obs(self) -> Obs:
        n = self.spec_.n
        return {
            "state": self._state,
            "predicates": np.array(decode(self._state, n), dtype=np.int8),
        }

    def _reward(self, info: dict[str, Any]) -> float:
        """The task's reward (:mod:`sim.tasks`, the learner's), 0 without a task."""
        return 0.0 if self.task == "none" else reward(self.task, measures(info))


class SupervisedEnv(gym.Wrapper[Obs, int, Obs, int]):
    """Only actions the supervisor allows can be executed; a disallowed one raises
    :class:`DisallowedActionError` (it is never silently run).

    ``info`` gains ``predicted`` (outcome ∈ supervisor.successors(state, action)),
    ``supervised`` (the new state is in the supervisor) and ``allowed``. An episode is
    truncated when the new state allows no action.
    """

    def __init__(self, env: QuadrupedDedsEnv, supervisor: SupervisorLike) -> None:
        super().__init__(env)
        self.supervisor = supervisor
        self.deds: QuadrupedDedsEnv = env

    def allowed(self) -> tuple[int, ...]:
        return tuple(self.supervisor.allowed(self.deds.state))

    def save_state(self) -> EnvState:
        """The wrapped environment's :meth:`QuadrupedDedsEnv.save_state` (the supervisor
        keeps no state of its own)."""
        return self.deds.save_state()

    def restore_state(self, saved: EnvState) -> None:
        self.deds.restore_state(saved)

    def discard_state(self, saved: EnvState) -> None:
        self.deds.discard_state(saved)

    def action_masks(self) -> np.ndarray:
        mask = np.zeros(self.deds.n_actions, dtype=bool)
        for a in self.allowed():
            mask[a] = True
        return mask

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Obs, dict[str, Any]]:
        obs, info = self.env.reset(seed=seed, options=options)
        s = self.deds.state
        info["supervised"] = bool(self.supervisor.is_supervised(s))
        info["allowed"] = self.allowed() if info["supervised"] else ()
        return obs, info

    def step(self, action: int) -> tuple[Obs, SupportsFloat, bool, bool, dict[str, Any]]:
        s = self.deds.state
        a = int(action)
        if not self.supervisor.is_supervised(s):
            raise DisallowedActionError(
                f"state {self._fmt(s)} is not in the supervisor: no action is allowed"
            )
        allowed = self.allowed()
        if a not in allowed:
            raise DisallowedActionError(
                f"action {a} ({self.deds.action_name(a) if 0 <= a < self.deds.n_actions else '?'}) "
                f"is not allowed in state {self._fmt(s)}"
            )
        obs, reward, terminated, truncated, info = self.env.step(a)
        s2 = self.deds.state
        info["predicted"] = s2 in tuple(self.supervisor.successors(s, a))
        info["supervised"] = bool(self.supervisor.is_supervised(s2))
        nxt = self.allowed() if info["supervised"] else ()
        info["allowed"] = nxt
        if not nxt and not terminated:
            truncated = True
        return obs, reward, terminated, truncated, info

    def _fmt(self, state: int) -> str:
        return "{" + ", ".join(self.deds.true_names(state)) + "}"


def state_of(values: Sequence[bool]) -> int:
    """Bitmask of a predicate vector."""
    return encode(values)
