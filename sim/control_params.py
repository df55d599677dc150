"""The control loop's settings: tuned constants (:class:`ControlParams`) and the run options and
ablations apart from them (:class:`MotionOptions`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from sim.errors import ControlParamsError
from sim.kinematics import Reach

#: ``--hold-yaw``'s yaw-servo gain (``ControlParams.yaw_servo_gain``): the fraction of the
#: measured yaw drift corrected per tick
HOLD_YAW_GAIN = 0.5


@dataclass(frozen=True)
class MotionOptions:
    """The control loop's run options and ablations, apart from its tuned constants.

    ``yaw_servo_gain``: the fraction of the measured yaw drift corrected per tick in
    activations where no controller turns the body (0: off; ``--hold-yaw`` sets
    ``HOLD_YAW_GAIN``). Ablations: ``lift_guard`` off lets a swing lift a foot although the
    COM is closer than ``support_margin`` to the edge of the other feet;
    ``placement_reach`` (None: ``ControlParams.reach``) is where a swing may put a foot —
    a smaller region leaves every placed foot room for the body to move before the foot
    reaches the edge of ``reach``, which still bounds the body's motion;
    ``viable_margin`` (m, None: no check) stops a swing foot before a placement that would
    leave no support triangle the body can be moved into with this margin (see ``viable``);
    ``shift_guard`` on starts a body shift onto a stance with a goal that the feet fix
    (``Goals.shift_from = "stance"``) only where the same shift, run first on the model,
    ends with the COM inside the stance by the goal's margin (``Goals.shift_margin``;
    ``sim.activation.shift_makes_stance``): a shift then makes its stance or does not
    move, instead of stopping short of it at a foot's reach limit, at a place that
    depends on where the body came from.
    """

    lift_guard: bool = True
    yaw_servo_gain: float = 0.0
    placement_reach: Reach | None = None
    viable_margin: float | None = None
    shift_guard: bool = False

    def __post_init__(self) -> None:
        if not 0.0 <= self.yaw_servo_gain <= 1.0:
            raise ControlParamsError(
                "yaw_servo_gain must be in [0, 1] (the fraction of the measured yaw drift "
                f"corrected per tick), not {self.yaw_servo_gain!r}")
        if self.viable_margin is not None and not self.viable_margin >= 0.0:
            raise ControlParamsError(f"viable_margin must be >= 0 (m), not {self.viable_margin!r}")


@dataclass(frozen=True)
class ControlParams:
    """Gains, speeds, tolerances and time limits of the control loop (SI units)."""

    gain: float = 25.0  # 1/s: fraction gain·dt of the remaining Gauss-Newton step per tick
    body_speed: float = 0.25  # m/s
    body_rate: float = 1.2  # rad/s
    body_accel: float = 1.5  # m/s², quasi-static ramp of body translation
    body_ang_accel: float = 8.0  # rad/s², ramp of body rotation
    foot_speed: float = 0.9  # m/s, planar swing speed
    lift_speed: float = 0.6  # m/s, vertical swing speed
    touchdown_speed: float = 0.12  # m/s, lowering speed in the last ``approach`` metres
    approach: float = 0.008  # m above the contact height
    clearance: float = 0.025  # m, swing height of the foot above the ground
    tol_body: float = 0.002  # m, body translation converged
    tol_phi: float = 0.004  # rad, body rotation converged
    tol_foot: float = 0.005  # m, a foot that would move less is not lifted / stops
    max_time: float = 2.5  # s of simulated time before a time-out
    recover_time: float = 1.0  # s allowed to put lifted feet down after a time-out
    settle_time: float = 0.05  # s hold after convergence before the predicates are read
    settle_max_time: float = 0.3  # s at most, pressing rocked-up feet back onto the ground
    settle_press: float = 0.006  # m, at most this far below the preload depth
    preload: float = 0.001  # m, a placed foot is commanded this far below the contact height
    lower_limit: float = 0.02  # m below the contact height at which lowering gives up
    backtrack: int = 6  # halvings of an infeasible body step / of a disturbing subordinate step
    priority_slack: float = 1e-7  # allowed rise of the dominant's objective per tick
    blocked_ticks: int = 3  # ticks of fully rejected subordinate steps = subordinate converged
    support_margin: float = 0.016  # m, a foot in the air may not bring the COM closer to the
    # edge of the supporting feet than this (the leg's own mass moves the COM)
    com_servo_gain: float = 0.5  # fraction of the measured COM drift corrected per tick
    com_servo_step: float = 0.001  # m, at most this body correction per tick
    com_servo_range: float = 0.005  # m, at most this correction in one activation
    yaw_servo_step: float = 0.002  # rad, at most this correction per tick
    yaw_servo_range: float = 0.05  # rad, at most this correction in one activation
    resync_tol: float = 0.005  # m: a foot or body this far from its command is re-read
    critical_margins: tuple[float, ...] = (0.011, 0.02)  # m: the stance predicates'
    # thresholds (the env passes its Thresholds): the rotation servo protects the margins
    # nearest to them first
    reach: Reach = field(default_factory=Reach)
    options: MotionOptions = field(default_factory=MotionOptions)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.foot_speed) and self.foot_speed > 0.0):
            raise ControlParamsError(
                f"foot_speed must be a speed > 0 (m/s), not {self.foot_speed!r}")
        if not (self.yaw_servo_step >= 0.0 and self.yaw_servo_range >= 0.0):
            raise ControlParamsError("yaw_servo_step and yaw_servo_range must be >= 0 (rad), "
                                     f"not {self.yaw_servo_step!r} and {self.yaw_servo_range!r}")

    @property
    def lift_guard(self) -> bool:
        return self.options.lift_guard

    @property
    def yaw_servo_gain(self) -> float:
        return self.options.yaw_servo_gain

    @property
    def placement_reach(self) -> Reach | None:
        return self.options.placement_reach

    @property
    def viable_margin(self) -> float | None:
        return self.options.viable_margin

    @property
    def shift_guard(self) -> bool:
        return self.options.shift_guard
