"""Hand-written gaits: cycles of control-basis actions that turn in place or walk.

Every action of a gait is checked against the paper's safety rule (with
:class:`~sim.audit.HeuristicSupervisor`: a leg is lifted only while the other three legs hold
a stable stance) and, when a compiled supervisor is given, against it (the variant allowed in
the current state is taken, and its outcome is checked against the predicted successors);
every control tick of every activation is checked for ``p1 | p2 | p3 | p4 | p5``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from typing import Any

from sim.audit import HeuristicSupervisor
from sim.control_params import HOLD_YAW_GAIN, ControlParams, MotionOptions
from sim.controllers import CONTACT
from sim.env import QuadrupedDedsEnv, SupervisorLike
from sim.geometry import wrap_angle


@dataclass(frozen=True)
class Gait:
    """``prelude`` runs once from the start stance, then ``cycle`` repeats."""

    name: str
    prelude: tuple[str, ...]
    cycle: tuple[str, ...]
    doc: str = ""


#: Counter-clockwise turning in place: each activation lifts one leg (in the order 0, 3, 2, 1)
#: and places it so that the *next* support triangle is centred on the COM (Φ1), while the
#: body turns to balance the posture of all four legs (Φ2 on φ in Φ1's nullspace).
TURN_GAIT = Gait(
    "turn",
    prelude=("phi1[xy|123]",),
    cycle=(
        "phi2[phi|0123]<phi1[0|012]",
        "phi2[phi|0123]<phi1[3|013]",
        "phi2[phi|0123]<phi1[2|023]",
        "phi2[phi|0123]<phi1[1|123]",
    ),
    doc="paper's composite Φ2[φ|0123] ◁ Φ1[i|S] around the body; ~90° per cycle",
)

#: Walking forward (+x), a creep gait that keeps the paper's safety rule. Per side (left
#: half, then the mirrored right half): the body shifts towards the support triangle of the
#: back leg (Φ1 on xy, Φ2 re-balancing the posture by φ in its nullspace); the back leg swings
#: forward and is placed so that the *front* leg's support triangle is centred on the COM
#: (Φ1 on that leg, the same rule as in the turning gait); the front leg swings to its neutral
#: position relative to the advanced body (Φ2); the back leg returns to neutral (Φ2).
WALK_GAIT = Gait(
    "walk",
    prelude=(),
    cycle=(
        "phi2[phi|0123]<phi1[xy|012]",
        "phi1[3|123]",
        "phi2[0|0]",
        "phi2[3|3]",
        "phi2[phi|0123]<phi1[xy|013]",
        "phi1[2|023]",
        "phi2[1|1]",
        "phi2[2|2]",
    ),
    doc="creep gait, legs 3-0-3 then 2-1-2; ~7.5 cm forward per cycle, < 1 deg rotation",
)

#: ``WALK_GAIT`` with plain body shifts (no ``Φ2[φ|0123]`` subordinate): the body does not
#: turn during the shifts, so on the ideal robot no activation rotates it at all
STRAIGHT_WALK_GAIT = Gait(
    "straight-walk",
    prelude=(),
    cycle=(
        "phi1[xy|012]",
        "phi1[3|123]",
        "phi2[0|0]",
        "phi2[3|3]",
        "phi1[xy|013]",
        "phi1[2|023]",
        "phi2[1|1]",
        "phi2[2|2]",
    ),
    doc="WALK_GAIT with plain shifts; ~7 cm forward per cycle, no turning shift",
)


@dataclass(frozen=True)
class CycleStats:
    rotation: float  # rad, body yaw change over the cycle
    translation: tuple[float, float]  # m, world frame
    forward: float  # m, along the body x axis at the cycle's start
    lateral: float  # m, along the body y axis at the cycle's start
    physics_steps: int
    abs_rotation: float = 0.0  # rad, sum of |yaw change| of the cycle's activations
    abs_translation: float = 0.0  # m, sum of the activations' ‖body displacement‖
    activations: int = 0
    slip: float = 0.0  # m, sum of the activations' stance slip (info["stance_slip"])
    max_slip: float = 0.0  # m, the largest stance slip of an activation of the cycle


@dataclass(frozen=True)
class GaitReport:
    gait: str
    cycles: tuple[CycleStats, ...]
    activations: int
    falls: int
    timeouts: int
    unsafe_ticks: int  # activations with a control tick where no stance predicate held
    disallowed: int  # actions the paper's safety rule would not have allowed
    wall_time: float
    physics_steps: int = 0
    unsupervised: int = 0  # actions the given compiled supervisor did not allow
    unpredicted: int = 0  # outcomes outside the given supervisor's predicted successors
    step_time: float = 0.0  # s of wall-clock time inside env.step (the activations alone)
    step_cpu: float = 0.0  # s of this process's CPU time inside env.step

    @property
    def mean_rotation(self) -> float:
        return sum(c.rotation for c in self.cycles) / max(1, len(self.cycles))

    @property
    def abs_rotation_per_activation(self) -> float:
        """Mean |yaw change| of one activation: what the walk task punishes, and what a gait
        that turns back and forth shows although its cycles do not turn."""
        n = sum(c.activations for c in self.cycles)
        return sum(c.abs_rotation for c in self.cycles) / max(1, n)

    @property
    def stance_slip_per_activation(self) -> float:
        """Mean of the activations' stance slip (m): 0 on the ideal robot."""
        return sum(c.slip for c in self.cycles) / max(1, sum(c.activations for c in self.cycles))

    @property
    def max_stance_slip(self) -> float:
        return max((c.max_slip for c in self.cycles), default=0.0)

    @property
    def abs_translation_per_activation(self) -> float:
        """Mean ‖body displacement‖ of one activation (what the turn task punishes)."""
        n = sum(c.activations for c in self.cycles)
        return sum(c.abs_translation for c in self.cycles) / max(1, n)

    @property
    def mean_translation(self) -> float:
        return sum(math.hypot(*c.translation) for c in self.cycles) / max(1, len(self.cycles))

    @property
    def mean_forward(self) -> float:
        return sum(c.forward for c in self.cycles) / max(1, len(self.cycles))

    @property
    def mean_lateral(self) -> float:
        return sum(c.lateral for c in self.cycles) / max(1, len(self.cycles))

    def to_dict(self) -> dict[str, Any]:
        return {
            "gait": self.gait,
            "activations": self.activations,
            "falls": self.falls,
            "timeouts": self.timeouts,
            "unsafe_ticks": self.unsafe_ticks,
            "disallowed": self.disallowed,
            "unsupervised": self.unsupervised,
            "unpredicted": self.unpredicted,
            "mean_rotation_deg": math.degrees(self.mean_rotation),
            "mean_translation_m": self.mean_translation,
            "mean_forward_m": self.mean_forward,
            "mean_lateral_m": self.mean_lateral,
            "abs_rotation_per_activation_deg": math.degrees(self.abs_rotation_per_activation),
            "abs_translation_per_activation_m": self.abs_translation_per_activation,
            "stance_slip_per_activation_m": self.stance_slip_per_activation,
            "max_stance_slip_m": self.max_stance_slip,
            "wall_time": self.wall_time,
            "step_time": self.step_time,
            "step_cpu": self.step_cpu,
            "physics_steps": self.physics_steps,
            "cycles": [
                {
                    "rotation_deg": math.degrees(c.rotation),
                    "translation_m": list(c.translation),
                    "forward_m": c.forward,
                    "lateral_m": c.lateral,
                    "physics_steps": c.physics_steps,
                    "abs_rotation_deg": math.degrees(c.abs_rotation),
                    "abs_translation_m": c.abs_translation,
                    "activations": c.activations,
                    "slip_m": c.slip,
                    "max_slip_m": c.max_slip,
                }
                for c in self.cycles
            ],
        }


def run_gait(
    gait: Gait,
    cycles: int = 4,
    *,
    env: QuadrupedDedsEnv | None = None,
    seed: int = 0,
    supervisor: SupervisorLike | None = None,
    **env_kwargs: Any,
) -> GaitReport:
    """Reset, run the prelude, then ``cycles`` cycles; stop at a fall.

    With ``supervisor`` (compiled from the env's spec) each gait action is resolved to its
    variant allowed in the current state; the report counts actions it did not allow and
    outcomes it did not predict.
    """
    own = env is None
    if env is None:
        env = QuadrupedDedsEnv(**env_kwargs)
    spec = env.spec_
    heuristic = HeuristicSupervisor(spec)
    contact_bits = [i for i, r in enumerate(env.evaluator.rules) if r.controller == CONTACT]
    stance_mask = sum(1 << b for b in contact_bits)
    t0 = time.perf_counter()
    env.reset(seed=seed)
    falls = timeouts = unsafe = disallowed = n = total_steps = unsup = unpred = 0
    step_time = step_cpu = 0.0

    def do(name: str) -> tuple[bool, int, float, float, float]:
        nonlocal falls, timeouts, unsafe, disallowed, n, total_steps, unsup, unpred
        nonlocal step_time, step_cpu
        s = env.state
        variants = spec.action_variants(name)
        a = variants[0]
        supervised = False
        if supervisor is not None:
            ok = [v for v in variants
                  if supervisor.is_supervised(s) and v in tuple(supervisor.allowed(s))]
            if ok:
                a = ok[0]
                supervised = True
            else:
                unsup += 1
        if a not in heuristic.allowed(s):
            disallowed += 1
        w0, c0 = time.perf_counter(), time.process_time()
        _, _, terminated, _, info = env.step(a)
        step_time += time.perf_counter() - w0
        step_cpu += time.process_time() - c0
        # (an action the supervisor did not allow has no predicted successors to check)
        if supervised and supervisor is not None and env.state not in tuple(
                supervisor.successors(s, a)):
            unpred += 1
        n += 1
        falls += bool(info["fall"])
        timeouts += bool(info["timed_out"])
        if any(not v & stance_mask for v in info["visited"]):
            unsafe += 1
        total_steps += int(info["physics_steps"])
        return (terminated, int(info["physics_steps"]), abs(float(info["rotation"])),
                math.hypot(*info["translation"]), float(info["stance_slip"]))

    stats: list[CycleStats] = []
    stop = False
    for name in gait.prelude:
        stop = do(name)[0]
        if stop:
            break
    for _ in range(cycles if not stop else 0):
        m0 = env.measurement
        steps = 0
        turned = moved = slipped = max_slip = 0.0
        for name in gait.cycle:
            stop, k, rot, tr, sl = do(name)
            steps += k
            turned += rot
            moved += tr
            slipped += sl
            max_slip = max(max_slip, sl)
            if stop:
                break
        if stop:
            break
        m1 = env.measurement
        dx, dy = m1.body[0] - m0.body[0], m1.body[1] - m0.body[1]
        c, s = math.cos(m0.yaw), math.sin(m0.yaw)
        stats.append(
            CycleStats(
                wrap_angle(m1.yaw - m0.yaw), (dx, dy), c * dx + s * dy, -s * dx + c * dy, steps,
                turned, moved, len(gait.cycle), slipped, max_slip,
            )
        )
    report = GaitReport(
        gait.name,
        tuple(stats),
        n,
        falls,
        timeouts,
        unsafe,
        disallowed,
        time.perf_counter() - t0,
        total_steps,
        unsup,
        unpred,
        step_time,
        step_cpu,
    )
    if own:
        env.close()
    return report


def main(argv: list[str] | None = None) -> int:
    """``python -m sim.gaits``: the gaits under the compiled paper spec, cycles 2..N."""
    import argparse
    import statistics

    from supervisor import compile_spec, load_spec

    ap = argparse.ArgumentParser(description=main.__doc__)
    ap.add_argument("--spec", default="specs/quadruped.toml")
    ap.add_argument("--cycles", type=int, default=10)
    ap.add_argument("--backend", default="pybullet", choices=("pybullet", "kinematic"),
                    help="kinematic: the ideal rigid robot")
    ap.add_argument("--swing-speed", type=float, metavar="M/S",
                    help="planar speed of a swinging foot (ControlParams.foot_speed, "
                         "default 0.9)")
    ap.add_argument("--hold-yaw", action="store_true",
                    help="servo the measured body yaw in activations that do not turn it "
                         f"(ControlParams.yaw_servo_gain = {HOLD_YAW_GAIN})")
    args = ap.parse_args(argv)
    try:
        control = ControlParams(
            foot_speed=ControlParams.foot_speed if args.swing_speed is None else args.swing_speed,
            options=MotionOptions(yaw_servo_gain=HOLD_YAW_GAIN if args.hold_yaw else 0.0))
    except ValueError as exc:
        ap.error(f"--swing-speed {args.swing_speed!r}: {exc}")
    spec = load_spec(args.spec)
    sup = compile_spec(spec)
    for gait in (TURN_GAIT, WALK_GAIT, STRAIGHT_WALK_GAIT):
        env = QuadrupedDedsEnv(spec, backend=args.backend, control=control)
        try:
            r = run_gait(gait, args.cycles, env=env, supervisor=sup)
        finally:
            env.close()
        cyc = r.cycles[1:] or r.cycles  # the first cycle holds the start transient
        rot = [math.degrees(c.rotation) for c in cyc]
        tr = [1000 * math.hypot(*c.translation) for c in cyc]
        steady = replace(r, cycles=tuple(cyc))
        per_act = steady.abs_rotation_per_activation
        per_act_tr = 1000 * steady.abs_translation_per_activation
        print(f"{gait.name}: falls {r.falls}, time-outs {r.timeouts}, unsafe ticks "
              f"{r.unsafe_ticks}, disallowed {r.disallowed}, unsupervised {r.unsupervised}, "
              f"unpredicted {r.unpredicted}; per cycle: rotation {statistics.mean(rot):+.1f}° "
              f"({min(rot):+.1f}..{max(rot):+.1f}), translation {statistics.mean(tr):.1f} mm "
              f"({min(tr):.1f}..{max(tr):.1f}), forward "
              f"{1000 * statistics.mean(c.forward for c in cyc):+.1f} mm, lateral "
              f"{1000 * statistics.mean(c.lateral for c in cyc):+.1f} mm, physics steps "
              f"{statistics.mean(c.physics_steps for c in cyc):.0f}; per activation: "
              f"|rotation| {per_act:.4f} rad, translation {per_act_tr:.1f} mm, stance slip "
              f"{1000 * steady.stance_slip_per_activation:.1f} mm (max "
              f"{1000 * steady.max_stance_slip:.1f})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
