"""How a learning run's environment is built: the typed, validated ``env`` of its config.

A run's ``config.json`` holds this as a plain table (``LearnConfig.env``) so that the
generic runner can store it; :meth:`EnvConfig.from_dict` checks it (unknown keys are refused
with a "did you mean") and :meth:`EnvConfig.to_dict` writes only the fields that are set,
so a config reads as what was asked for.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING, Any

from sim.env_kinds import ENV_KINDS, EnvKind
from sim.errors import EnvConfigError
from supervisor.errors import did_you_mean

if TYPE_CHECKING:
    from sim.control_params import ControlParams
    from sim.controllers import Goals
    from sim.physics import PhysicsParams
    from sim.predicates import Thresholds


@dataclass(frozen=True)
class EnvConfig:
    """The environment of a run.

    ``kind``: ``pybullet`` (the physics robot), ``kinematic`` (the ideal robot) or
    ``abstract`` (no robot: a random DEDS world over the supervisor, for tests).
    ``spec``: the spec file (absolute path). ``actions`` / ``action_names``: a named subset
    of the spec's actions (:mod:`sim.action_sets`) and the names it selected.
    Motion options (robots only): ``swing_speed`` (m/s, ``ControlParams.foot_speed``),
    ``yaw_servo_gain`` (``MotionOptions.yaw_servo_gain``), and the ablations
    ``lift_guard`` (false: the swing controllers lift a foot whatever the support),
    ``placement_reach`` (r_max of the region a swing may place a foot in) and
    ``viable_margin``; ``shift_guard`` (true: a body shift onto a stance starts only where
    it makes its stance, ``MotionOptions.shift_guard``; needs ``shift_from = "stance"``).
    ``servo_gain`` (PyBullet only): the joint servos' stiffness
    (``PhysicsParams.position_gain``; 0.3 reproduces runs made before the servos were
    softened). Controller goals (robots only, :class:`sim.controllers.Goals`): ``stride``
    (front, rear forward offsets of the single-leg posture goals, m), ``shift_margin`` (m)
    and ``shift_from`` (``"body"`` or ``"stance"``; None: ``"body"``), or instead of
    ``stride`` ``follow`` (the crawl's stride, m per cycle, of footholds that follow the foot
    before them). Predicates (robots
    only): ``lift_margin`` (m, :attr:`sim.predicates.Thresholds.contact_margin_lift`; None:
    off) and ``stride_tol`` (m, :attr:`sim.predicates.Thresholds.stride_tol`; None: its
    default). ``world_seed`` and ``delay``: the abstract env's.
    """

    spec: str
    kind: EnvKind = "pybullet"
    actions: str | None = None
    action_names: tuple[str, ...] | None = None
    lift_guard: bool | None = None
    swing_speed: float | None = None
    yaw_servo_gain: float | None = None
    placement_reach: float | None = None
    viable_margin: float | None = None
    servo_gain: float | None = None
    stride: tuple[float, float] | None = None
    shift_margin: float | None = None
    shift_from: str | None = None
    lift_margin: float | None = None
    stride_tol: float | None = None
    shift_guard: bool | None = None
    follow: float | None = None
    world_seed: int = 1234
    delay: float = 0.0

    def __post_init__(self) -> None:
        if self.kind not in ENV_KINDS:
            raise EnvConfigError(f"env kind {self.kind!r}{did_you_mean(self.kind, ENV_KINDS)}; "
                                 f"the kinds are {', '.join(ENV_KINDS)}")
        motion = {"lift_guard": self.lift_guard, "swing_speed": self.swing_speed,
                  "yaw_servo_gain": self.yaw_servo_gain,
                  "placement_reach": self.placement_reach, "viable_margin": self.viable_margin,
                  "stride": self.stride, "shift_margin": self.shift_margin,
                  "shift_from": self.shift_from, "lift_margin": self.lift_margin,
                  "stride_tol": self.stride_tol, "shift_guard": self.shift_guard,
                  "follow": self.follow}
        if self.kind == "abstract":
            set_ = [k for k, v in motion.items() if v is not None]
            if set_:
                verb = "needs" if len(set_) == 1 else "need"
                raise EnvConfigError(f"{', '.join(set_)} {verb} a robot (env kind pybullet or "
                                     "kinematic), not the abstract env")
        for k in ("swing_speed", "placement_reach"):
            v = getattr(self, k)
            if v is not None and not (math.isfinite(v) and v > 0):
                raise EnvConfigError(f"{k} must be a number > 0, not {v!r}")
        if self.servo_gain is not None:
            if self.kind != "pybullet":
                raise EnvConfigError("servo_gain is the PyBullet joint servos' stiffness: it "
                                     f"needs env kind pybullet, not {self.kind}")
            g = self.servo_gain
            if isinstance(g, bool) or not (isinstance(g, (int, float)) and math.isfinite(g)
                                           and 0.0 < g <= 1.0):
                raise EnvConfigError(f"servo_gain must be a number in (0, 1], not {g!r}")
        if self.shift_guard is not None and not isinstance(self.shift_guard, bool):
            raise EnvConfigError(f"shift_guard must be true or false, not {self.shift_guard!r}")
        if self.shift_guard and self.shift_from != "stance":
            raise EnvConfigError("shift_guard needs shifts to goals that the feet fix "
                                 f"(shift_from 'stance'), not shift_from {self.shift_from!r}")
        if not (math.isfinite(self.delay) and self.delay >= 0):
            raise EnvConfigError(f"delay must be >= 0 (s), not {self.delay!r}")
        if self.kind != "abstract":
            self.goals()  # Goals holds the rules for valid controller goals
            self.thresholds()  # Thresholds holds the rules for valid predicate thresholds
            control = self.control_params()  # ControlParams: the rules for motion settings
            if self.stride_tol is not None:
                from sim.control_params import ControlParams

                tol_foot = (control or ControlParams()).tol_foot
                if self.stride_tol < tol_foot:
                    raise EnvConfigError(
                        f"stride_tol {self.stride_tol!r} m is below the swing's tolerance "
                        f"(ControlParams.tol_foot, {tol_foot} m): a foot that close to its "
                        "foothold is not lifted, so its posture predicate could never "
                        f"become true; use at least {tol_foot}")

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> EnvConfig:
        names = [f.name for f in fields(cls)]
        for k in d:
            if k not in names:
                raise EnvConfigError(f"unknown env config key {k!r}{did_you_mean(k, names)}; "
                                     f"the keys are {', '.join(names)}")
        if "spec" not in d:
            raise EnvConfigError("the env config has no 'spec'")
        kw = dict(d)
        if kw.get("stride") is not None:
            st = kw["stride"]
            if not isinstance(st, (list, tuple)):
                raise EnvConfigError(f"stride must be a list [front, rear] (m), not {st!r}")
            kw["stride"] = tuple(st)
        if kw.get("action_names") is not None:
            kw["action_names"] = tuple(str(a) for a in kw["action_names"])
        return cls(**kw)

    def to_dict(self) -> dict[str, Any]:
        """The set fields, in the order the CLI has always written them."""
        out: dict[str, Any] = {"kind": self.kind, "spec": self.spec}
        for k in ("lift_guard", "swing_speed", "yaw_servo_gain", "placement_reach",
                  "viable_margin", "servo_gain", "stride", "shift_margin", "shift_from",
                  "lift_margin", "stride_tol", "shift_guard", "follow"):
            v = getattr(self, k)
            if v is not None:
                out[k] = list(v) if k == "stride" else v
        if self.kind == "abstract":
            out["world_seed"] = self.world_seed
            if self.delay:
                out["delay"] = self.delay
        if self.actions is not None:
            out["actions"] = self.actions
        if self.action_names is not None:
            out["action_names"] = list(self.action_names)
        return out

    def control_params(self) -> ControlParams | None:
        """The ``ControlParams`` these options ask for (None: the defaults)."""
        motion = (self.lift_guard, self.swing_speed, self.yaw_servo_gain,
                  self.placement_reach, self.viable_margin, self.shift_guard)
        if all(v is None for v in motion):
            return None
        from sim.control_params import ControlParams, MotionOptions
        from sim.kinematics import Reach

        kw: dict[str, Any] = {}
        opts: dict[str, Any] = {}
        if self.swing_speed is not None:
            kw["foot_speed"] = float(self.swing_speed)
        if self.lift_guard is not None:
            opts["lift_guard"] = bool(self.lift_guard)
        if self.yaw_servo_gain is not None:
            opts["yaw_servo_gain"] = float(self.yaw_servo_gain)
        if self.placement_reach is not None:
            opts["placement_reach"] = Reach(r_max=float(self.placement_reach))
        if self.viable_margin is not None:
            opts["viable_margin"] = float(self.viable_margin)
        if self.shift_guard is not None:
            opts["shift_guard"] = self.shift_guard
        try:
            return ControlParams(options=MotionOptions(**opts), **kw)
        except ValueError as exc:
            raise EnvConfigError(str(exc)) from None

    def goals(self) -> Goals | None:
        """The controller ``Goals`` these options ask for (None: the paper's)."""
        if (self.stride is None and self.shift_margin is None and self.shift_from is None
                and self.follow is None):
            return None
        from sim.controllers import Goals

        if self.follow is not None and (isinstance(self.follow, bool)
                                        or not isinstance(self.follow, (int, float))):
            raise EnvConfigError(f"follow must be a distance in m, not {self.follow!r}")
        try:
            return Goals(stride=self.stride, shift_margin=self.shift_margin,
                         shift_from="body" if self.shift_from is None else self.shift_from,
                         follow=self.follow)
        except ValueError as exc:
            raise EnvConfigError(str(exc)) from None

    def thresholds(self) -> Thresholds | None:
        """The predicate ``Thresholds`` these options ask for (None: the defaults)."""
        if self.lift_margin is None and self.stride_tol is None:
            return None
        from sim.predicates import Thresholds

        kw: dict[str, float] = {}
        for key, name in (("lift_margin", "contact_margin_lift"), ("stride_tol", "stride_tol")):
            m = getattr(self, key)
            if m is None:
                continue
            if isinstance(m, bool) or not isinstance(m, (int, float)) or not math.isfinite(m):
                raise EnvConfigError(f"{key} must be a distance in m, not {m!r}")
            kw[name] = float(m)
        try:
            return Thresholds(**kw)
        except ValueError as exc:
            raise EnvConfigError(str(exc)) from None

    def physics_params(self) -> PhysicsParams | None:
        """The ``PhysicsParams`` these options ask for (None: the defaults)."""
        if self.servo_gain is None:
            return None
        from sim.physics import PhysicsParams

        return PhysicsParams(position_gain=float(self.servo_gain))
