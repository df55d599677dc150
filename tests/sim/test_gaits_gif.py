"""Gaits exist, and activation sequences render to PNG/GIF."""

from __future__ import annotations

import dataclasses
import functools
import math
from pathlib import Path

import pytest
from PIL import Image

from sim.control_params import ControlParams, MotionOptions
from sim.env import QuadrupedDedsEnv
from sim.gaits import STRAIGHT_WALK_GAIT, TURN_GAIT, WALK_GAIT, Gait, GaitReport, run_gait
from sim.gif import render_gif
from sim.physics import PhysicsParams
from supervisor import compile_spec, load_spec

SPEC = Path(__file__).resolve().parents[2] / "specs" / "quadruped.toml"


@functools.lru_cache(maxsize=2)
def supervised_gait(gait: Gait, cycles: int) -> GaitReport:
    """The gait on the robot, every action checked against the compiled paper spec."""
    spec = load_spec(SPEC)
    env = QuadrupedDedsEnv(spec)
    try:
        return run_gait(gait, cycles, env=env, supervisor=compile_spec(spec))
    finally:
        env.close()


def test_turning_gait() -> None:
    rep = run_gait(TURN_GAIT, cycles=3)
    assert rep.falls == 0 and rep.timeouts == 0
    assert rep.unsafe_ticks == 0 and rep.disallowed == 0
    assert len(rep.cycles) == 3
    for c in rep.cycles:
        assert math.degrees(c.rotation) > 60.0
        assert math.hypot(*c.translation) < 0.02


def test_walking_gait() -> None:
    rep = run_gait(WALK_GAIT, cycles=3)
    assert rep.falls == 0 and rep.timeouts == 0
    assert rep.unsafe_ticks == 0 and rep.disallowed == 0
    for c in rep.cycles[1:]:  # the first cycle includes the start transient
        assert c.forward > 0.05
        assert abs(c.lateral) < 0.01
        assert abs(math.degrees(c.rotation)) < 2.0


def test_per_activation_rotation_adds_up_to_the_cycles() -> None:
    # the magnitudes of a cycle's per-activation yaw changes (info["rotation"]) sum to at
    # least the magnitude of the cycle's measured yaw change (the triangle inequality)
    rep = run_gait(WALK_GAIT, cycles=3)
    steps: list[float] = []
    for c in rep.cycles:
        assert c.activations == len(WALK_GAIT.cycle)
        assert c.abs_rotation >= abs(c.rotation) - 1e-9
        steps.append(c.abs_rotation)
    assert rep.abs_rotation_per_activation == pytest.approx(
        sum(steps) / (len(steps) * len(WALK_GAIT.cycle)))
    assert rep.abs_rotation_per_activation > 0.0  # the turning shifts turn the body
    for c in rep.cycles:
        assert c.abs_translation >= math.hypot(*c.translation) - 1e-9


def test_straight_gait_never_turns_on_the_ideal_robot() -> None:
    # plain shifts, swings and returns leave the rigid robot's yaw where it was
    env = QuadrupedDedsEnv(load_spec(SPEC), backend="kinematic")
    try:
        rep = run_gait(STRAIGHT_WALK_GAIT, cycles=3, env=env)
    finally:
        env.close()
    assert rep.falls == 0 and len(rep.cycles) == 3
    assert rep.abs_rotation_per_activation < 1e-9
    assert all(c.forward > 0.05 for c in rep.cycles[1:])


def test_gaits_exist_in_the_compiled_paper_spec() -> None:
    # specs/quadruped.toml's supervisor allows every action of both gaits where they are
    # taken, and predicts every outcome the robot shows (the spec is sound for them)
    for gait in (TURN_GAIT, WALK_GAIT):
        rep = supervised_gait(gait, 2)
        assert rep.falls == 0 and rep.unsafe_ticks == 0, gait.name
        assert rep.unsupervised == 0 and rep.unpredicted == 0, (gait.name, rep)
    assert math.degrees(supervised_gait(TURN_GAIT, 2).mean_rotation) > 60.0
    assert supervised_gait(WALK_GAIT, 2).cycles[-1].forward > 0.05


def test_render_png_and_gif(tmp_path: Path) -> None:
    res = render_gif(
        ["phi1[xy|123]"],
        str(tmp_path / "a.gif"),
        str(tmp_path / "png"),
        every=8,
        width=96,
        height=72,
    )
    assert res.frames >= 3 and len(res.png_paths) == res.frames
    with Image.open(tmp_path / "a.gif") as im:
        assert getattr(im, "n_frames", 1) == res.frames
    with Image.open(res.png_paths[0]) as im:
        assert im.size == (96, 72)


def test_gaits_command_reports_both_gaits(capsys: pytest.CaptureFixture[str]) -> None:
    from sim.gaits import main

    assert main(["--spec", str(SPEC), "--cycles", "2"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert [ln.split(":")[0] for ln in out] == ["turn", "walk", "straight-walk"]
    assert all("falls 0," in ln and "unpredicted 0;" in ln for ln in out)


def _gait_per_activation(gait: Gait, backend: str, foot_speed: float = ControlParams.foot_speed,
                         yaw_servo_gain: float = 0.0,
                         physics: PhysicsParams | None = None) -> GaitReport:
    control = ControlParams(foot_speed=foot_speed,
                            options=MotionOptions(yaw_servo_gain=yaw_servo_gain))
    env = QuadrupedDedsEnv(backend=backend, control=control,
                           physics=physics)
    try:
        rep = run_gait(gait, 3, env=env)
    finally:
        env.close()
    assert rep.falls == 0 and rep.timeouts == 0 and rep.unsafe_ticks == 0
    return dataclasses.replace(rep, cycles=rep.cycles[1:])


def test_the_default_servos_keep_the_stance_feet_where_the_ideal_robot_keeps_them() -> None:
    # a fast swing's reaction through stiff joint servos drags PyBullet's stance feet (the
    # ideal robot's cannot move); the default servo stiffness keeps them anchored at full
    # swing speed, so the turning gait's translation per activation is near the ideal
    # robot's, as quasi-static swings (--swing-speed 0.3) bring the stiff servos near it
    ideal = _gait_per_activation(TURN_GAIT, "kinematic")
    stiff = PhysicsParams(position_gain=0.3)
    dragged = _gait_per_activation(TURN_GAIT, "pybullet", physics=stiff)
    default = _gait_per_activation(TURN_GAIT, "pybullet")
    slow = _gait_per_activation(TURN_GAIT, "pybullet", foot_speed=0.3, physics=stiff)
    ideal_tr = ideal.abs_translation_per_activation
    for anchored in (default, slow):
        assert abs(anchored.abs_translation_per_activation - ideal_tr) < 0.5 * abs(
            dragged.abs_translation_per_activation - ideal_tr)
        assert anchored.max_stance_slip < 0.5 * dragged.max_stance_slip
    assert ideal.max_stance_slip < 1e-12  # the ideal robot's stance feet never move
    # the default keeps the fast swings: no more physics per activation than the stiff
    # servos at the same swing speed, far less than the quasi-static swings
    assert default.physics_steps <= 1.1 * dragged.physics_steps < slow.physics_steps


def test_the_yaw_servo_holds_the_straight_gait_near_the_ideal_robots_zero_rotation() -> None:
    # the compliant stance rocks the body's yaw as the load moves; the yaw servo (--hold-yaw)
    # keeps the straight gait's rotation per activation near the ideal robot's 0
    straight = _gait_per_activation(STRAIGHT_WALK_GAIT, "kinematic")
    assert straight.abs_rotation_per_activation < 1e-12 and straight.max_stance_slip < 1e-12
    rocking = _gait_per_activation(STRAIGHT_WALK_GAIT, "pybullet")
    held = _gait_per_activation(STRAIGHT_WALK_GAIT, "pybullet", yaw_servo_gain=0.5)
    assert held.abs_rotation_per_activation < 0.5 * rocking.abs_rotation_per_activation
    assert held.mean_forward > 0.05  # and it still walks


def test_the_yaw_servo_does_nothing_on_the_ideal_robot() -> None:
    # the ideal robot's measured yaw is its command: there is no drift to correct
    plain = _gait_per_activation(WALK_GAIT, "kinematic")
    held = _gait_per_activation(WALK_GAIT, "kinematic", yaw_servo_gain=0.5)
    assert held.cycles == plain.cycles
