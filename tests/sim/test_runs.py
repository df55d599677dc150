"""A run's pieces rebuilt from its config (sim.runs, sim.env_config)."""

from __future__ import annotations

import dataclasses

import pytest

from sim.control_params import ControlParams, MotionOptions
from sim.env_config import EnvConfig
from sim.errors import EnvConfigError
from sim.kinematics import Reach
from sim.runs import control_params, run_spec
from sim.spec import default_spec_path
from supervisor import compile_spec, load_spec
from supervisor.learning import RunError
from tests.paths import SPECS


def test_a_run_on_a_subset_of_the_actions_is_read_back_with_that_subset() -> None:
    spec_path = str(SPECS / "quadruped_small.toml")
    full = load_spec(spec_path)
    keep = tuple(a.name for a in full.actions[::2])
    sub = run_spec(EnvConfig(spec_path, action_names=keep))
    assert tuple(a.name for a in sub.actions) == keep
    assert sub == dataclasses.replace(full, actions=tuple(full.actions[::2]))
    compile_spec(sub)
    assert run_spec(EnvConfig(spec_path)) == full
    with pytest.raises(RunError, match="not in the spec"):
        run_spec(EnvConfig(spec_path, action_names=(*keep, "fly")))


def test_env_config_keys_map_onto_the_motion_settings() -> None:
    spec = default_spec_path()
    assert control_params(EnvConfig.from_dict({"kind": "pybullet", "spec": spec})) is None
    cfg = EnvConfig.from_dict({"spec": spec, "lift_guard": False, "swing_speed": 0.5,
                               "placement_reach": 0.2, "viable_margin": 0.01})
    assert control_params(cfg) == ControlParams(
        foot_speed=0.5, options=MotionOptions(lift_guard=False, placement_reach=Reach(r_max=0.2),
                                              viable_margin=0.01))
    # written back as it was read: only the fields that are set
    assert EnvConfig.from_dict(cfg.to_dict()) == cfg
    assert set(cfg.to_dict()) == {"kind", "spec", "lift_guard", "swing_speed",
                                  "placement_reach", "viable_margin"}


def test_env_config_refuses_unknown_keys_and_bad_values() -> None:
    spec = default_spec_path()
    with pytest.raises(EnvConfigError, match="did you mean 'swing_speed'"):
        EnvConfig.from_dict({"spec": spec, "swing_sped": 0.3})
    with pytest.raises(EnvConfigError, match="swing_speed needs a robot"):
        EnvConfig(spec, kind="abstract", swing_speed=0.3)
    with pytest.raises(EnvConfigError, match="yaw_servo_gain"):
        EnvConfig(spec, yaw_servo_gain=2.0)
    with pytest.raises(EnvConfigError, match="did you mean 'kinematic'"):
        EnvConfig(spec, kind="kinematc")  # type: ignore[arg-type]


def test_the_shift_guard_is_a_motion_option_of_stance_shifts_only() -> None:
    spec = default_spec_path()
    goals = {"spec": spec, "shift_margin": 0.02, "shift_from": "stance"}
    cfg = EnvConfig.from_dict({**goals, "shift_guard": True})
    assert control_params(cfg) == ControlParams(options=MotionOptions(shift_guard=True))
    assert EnvConfig.from_dict(cfg.to_dict()) == cfg and cfg.to_dict()["shift_guard"] is True
    assert "shift_guard" not in EnvConfig.from_dict(goals).to_dict()
    with pytest.raises(EnvConfigError, match=r"shift_guard needs .*'stance'.*not shift_from None"):
        EnvConfig(spec, shift_guard=True, shift_margin=0.02)
    with pytest.raises(EnvConfigError, match="shift_guard must be true or false, not 'yes'"):
        EnvConfig.from_dict({**goals, "shift_guard": "yes"})
    with pytest.raises(EnvConfigError, match="shift_guard needs a robot"):
        EnvConfig(spec, kind="abstract", shift_guard=True)


def test_servo_gain_sets_the_pybullet_joint_servos_of_the_run() -> None:
    from sim.physics import PhysicsParams
    from sim.runs import make_env

    spec_path = default_spec_path()
    assert EnvConfig(spec_path).physics_params() is None
    cfg = EnvConfig.from_dict({"spec": spec_path, "servo_gain": 0.3})
    assert cfg.physics_params() == PhysicsParams(position_gain=0.3)
    assert EnvConfig.from_dict(cfg.to_dict()) == cfg
    spec = load_spec(spec_path)
    env = make_env(cfg, spec, compile_spec(spec), supervised=False)
    try:
        assert env.physics.position_gain == 0.3
    finally:
        env.close()
    for bad in (0.0, -0.1, 1.5, float("nan"), True):
        with pytest.raises(EnvConfigError, match="servo_gain"):
            EnvConfig(spec_path, servo_gain=bad)
    with pytest.raises(EnvConfigError, match="needs env kind pybullet"):
        EnvConfig(spec_path, kind="kinematic", servo_gain=0.3)
