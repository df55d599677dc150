"""``deds learn --task T`` without flags: the task's defaults (sim.tasks.TASK_DEFAULTS)."""

from __future__ import annotations

import dataclasses

import pytest

from sim.action_sets import action_subset
from sim.cli.learn import config_of
from sim.env_config import EnvConfig
from sim.errors import EnvConfigError, LearnArgsError, TaskError
from sim.predicates import Thresholds
from sim.runs import resolve_spec, robot_env
from sim.spec import SHIPPED_SPECS, shipped_spec_path
from sim.tasks import DEFAULT_WEIGHTS, TASK_DEFAULTS, TaskDefaults, task_weights
from supervisor import compile_spec, load_spec
from supervisor.cli import build_parser
from supervisor.errors import RunError
from supervisor.learning import LearnConfig
from tests.paths import SPECS


def _config(*flags: str) -> LearnConfig:
    args = build_parser().parse_args(["learn", "--out", "unused", *flags])
    return config_of(args)


def test_every_shipped_spec_is_its_repository_file() -> None:
    for name in SHIPPED_SPECS:
        assert load_spec(shipped_spec_path(name)) == load_spec(SPECS / f"{name}.toml")


def test_the_walking_basis_generates_exactly_the_crawl_subset_of_the_full_basis() -> None:
    """Oracle: the crawl's bindings picked out of the full basis's 482 actions by
    sim.action_sets; the walking spec generates them from its own control basis."""
    walking = load_spec(SPECS / "quadruped_crawl.toml")
    crawl = action_subset(load_spec(SPECS / "quadruped.toml"), "crawl")
    assert len(walking.actions) == 12
    assert walking.actions == crawl.actions
    assert walking.predicates == crawl.predicates
    assert (walking.domain, walking.safety, walking.initial) == (
        crawl.domain, crawl.safety, crawl.initial)
    a, b = compile_spec(walking), compile_spec(crawl)
    assert a.states == b.states
    assert {s: a.allowed(s) for s in a.states} == {s: b.allowed(s) for s in b.states}


def test_the_reach_predicates_refine_the_walking_basis_and_restrict_nothing() -> None:
    """Oracle: the crawl spec's own supervisor. The walking spec with reach predicates has
    the same 12 actions; its supervisor allows in each state exactly what the crawl's allows
    in the state's first ten predicates (the reach predicates restrict no action), and
    reaches every crawl state."""
    walk = load_spec(SPECS / "quadruped_walk.toml")
    crawl = load_spec(SPECS / "quadruped_crawl.toml")
    assert [a.name for a in walk.actions] == [a.name for a in crawl.actions]
    assert [a.bindings for a in walk.actions] == [a.bindings for a in crawl.actions]
    assert walk.predicates[:10] == crawl.predicates
    reach = walk.predicates[10:]
    assert [(p.controller, p.inputs) for p in reach] == [("reach", (str(i),)) for i in range(4)]
    a, b = compile_spec(walk), compile_spec(crawl)
    low = (1 << 10) - 1
    assert {s & low for s in a.states} == set(b.states)
    for s in a.states:
        assert a.allowed(s) == b.allowed(s & low), walk.format_state(s)
        # a foot at its posture goal is within reach of it (the domain constraint)
        assert all(s >> (10 + leg) & 1 for leg in range(4) if s >> (5 + leg) & 1)


def test_walk_defaults_are_the_walking_basis_footholds_that_follow_stance_reward_and_optimism(
) -> None:
    cfg = _config("--task", "walk")
    assert cfg.env["spec"] == resolve_spec(SPECS / "quadruped_follow.toml")
    assert cfg.env["follow"] == 0.06 and "stride" not in cfg.env
    assert cfg.env["shift_margin"] == 0.02 and cfg.env["shift_from"] == "stance"
    assert cfg.env["lift_margin"] == 0.016
    assert "actions" not in cfg.env  # every action of the spec: no subset
    assert cfg.q0 == 20.0
    assert cfg.method == "q" and cfg.memory == "none" and cfg.feature == "none"
    assert (cfg.explore_until, cfg.steps) == (40_000, 45_000)
    expected = {**DEFAULT_WEIGHTS.to_dict(), "walk_forward": 0.0, "walk_stance": 100.0}
    assert cfg.weights == expected


def test_turn_defaults_are_the_full_basis_and_the_paper_objectives() -> None:
    cfg = _config("--task", "turn")
    assert cfg.env["spec"] == resolve_spec(SPECS / "quadruped.toml")
    assert not {"stride", "shift_margin", "shift_from", "lift_margin"} & set(cfg.env)
    assert cfg.q0 == 2.0
    assert cfg.weights == DEFAULT_WEIGHTS.to_dict()
    assert (cfg.explore_until, cfg.steps) == (20_000, 25_000)


def test_flags_override_the_walk_defaults_and_none_restores_the_paper_objectives() -> None:
    cfg = _config("--task", "walk", "--spec", "quadruped", "--stride", "none",
                  "--shift-margin", "none", "--lift-margin", "none", "--q0", "2",
                  "--weight", "walk_forward=100", "--weight", "walk_stance=0")
    assert cfg.env["spec"] == resolve_spec(SPECS / "quadruped.toml")
    assert not {"stride", "shift_margin", "shift_from", "lift_margin"} & set(cfg.env)
    assert cfg.q0 == 2.0
    assert cfg.weights == DEFAULT_WEIGHTS.to_dict()
    cfg = _config("--task", "walk", "--stride", "0.04,0.08", "--weight", "walk_rotation=3")
    assert tuple(cfg.env["stride"]) == (0.04, 0.08) and cfg.env["shift_margin"] == 0.02
    assert "follow" not in cfg.env  # a stride drops the default footholds that follow
    assert cfg.weights["walk_rotation"] == 3.0 and cfg.weights["walk_stance"] == 100.0
    # "body" is the env config's default, and runs made before the option had it
    assert "shift_from" not in _config("--task", "walk", "--shift-from", "body").env
    assert _config("--task", "turn", "--shift-margin", "0.02",
                   "--shift-from", "stance").env["shift_from"] == "stance"
    with pytest.raises(LearnArgsError, match="--shift-from stance needs a shift margin"):
        _config("--task", "walk", "--shift-margin", "none", "--shift-from", "stance")
    assert _config("--task", "walk", "--lift-margin", "0.012").env["lift_margin"] == 0.012
    assert _config("--task", "turn", "--lift-margin", "0.02").env["lift_margin"] == 0.02
    with pytest.raises(LearnArgsError, match="contact_margin_lift"):  # above the strict margin
        _config("--task", "walk", "--lift-margin", "0.03")


def test_the_shift_guard_flag() -> None:
    assert "shift_guard" not in _config("--task", "walk").env  # off by default
    assert "shift_guard" not in _config("--task", "walk", "--shift-guard", "off").env
    assert _config("--task", "walk", "--shift-guard", "on").env["shift_guard"] is True
    with pytest.raises(LearnArgsError, match="shift_guard needs shifts to goals that the feet"):
        _config("--task", "walk", "--shift-from", "body", "--shift-guard", "on")
    with pytest.raises(LearnArgsError, match="--shift-guard needs a robot"):
        _config("--task", "walk", "--env", "abstract", "--shift-guard", "on")


def test_the_stride_tolerance_flag() -> None:
    assert "stride_tol" not in _config("--task", "walk").env  # the threshold's default
    cfg = _config("--task", "walk", "--stride-tol", "0.006")
    assert cfg.env["stride_tol"] == 0.006
    env = EnvConfig.from_dict(cfg.env)
    assert env.thresholds() == Thresholds(contact_margin_lift=0.016, stride_tol=0.006)
    assert EnvConfig.from_dict(env.to_dict()) == env
    with pytest.raises(LearnArgsError, match=r"below the swing's tolerance.*0\.005"):
        _config("--task", "walk", "--stride-tol", "0.003")
    with pytest.raises(LearnArgsError,
                       match=r"--stride-tol 0\.006 needs stride or follow goals"):
        _config("--task", "walk", "--stride", "none", "--stride-tol", "0.006")
    with pytest.raises(LearnArgsError, match="--stride-tol needs a robot"):
        _config("--task", "walk", "--env", "abstract", "--stride-tol", "0.006")
    robot = robot_env(env, load_spec(env.spec), backend="kinematic", task="walk")
    try:  # the env's predicates read it
        assert robot.thresholds.stride_tol == 0.006
        assert {(lo, hi) for _, _, _, lo, hi in robot.evaluator._follow} == {(0.006, 0.006 * 1.5)}
    finally:
        robot.close()
    with pytest.raises(EnvConfigError, match="stride_tol must be a distance in m"):
        EnvConfig(spec=env.spec, stride=(0.02, 0.04), stride_tol=True)


def test_the_follow_flag() -> None:
    """--follow L sets footholds that follow (m per crawl cycle), replacing the default's;
    --stride drops it; both at once, or on the abstract env, are refused."""
    cfg = _config("--task", "walk", "--follow", "0.05")
    assert cfg.env["follow"] == 0.05 and "stride" not in cfg.env
    env = EnvConfig.from_dict(cfg.env)
    goals = env.goals()
    assert goals is not None and goals.follow == 0.05 and goals.stride is None
    assert EnvConfig.from_dict(env.to_dict()) == env
    assert not {"follow", "stride"} & set(_config("--task", "walk", "--follow", "none").env)
    assert not {"follow", "stride"} & set(_config("--task", "walk", "--stride", "none").env)
    assert "follow" not in _config("--task", "turn").env
    assert _config("--task", "turn", "--follow", "0.06").env["follow"] == 0.06
    with pytest.raises(LearnArgsError, match="two kinds of foothold"):
        _config("--task", "walk", "--follow", "0.06", "--stride", "0.02,0.04")
    with pytest.raises(LearnArgsError, match="--follow needs a robot"):
        _config("--task", "walk", "--env", "abstract", "--follow", "0.06")
    with pytest.raises(LearnArgsError, match="follow must be a stride per crawl cycle"):
        _config("--task", "walk", "--follow", "0.5")
    with pytest.raises(EnvConfigError, match="follow must be a distance in m"):
        EnvConfig(spec=env.spec, follow=True)
    with pytest.raises(EnvConfigError, match="reach predicates"):
        robot_env(EnvConfig(spec=shipped_spec_path("quadruped_walk"), kind="kinematic",
                            follow=0.06), load_spec(shipped_spec_path("quadruped_walk")))


def test_the_abstract_env_takes_no_controller_goals() -> None:
    cfg = _config("--task", "walk", "--env", "abstract")
    assert not {"stride", "shift_margin", "shift_from", "lift_margin"} & set(cfg.env)
    with pytest.raises(LearnArgsError, match="needs a robot"):
        _config("--task", "walk", "--env", "abstract", "--stride", "0.02,0.04")
    with pytest.raises(LearnArgsError, match="--lift-margin needs a robot"):
        _config("--task", "walk", "--env", "abstract", "--lift-margin", "0.016")
    _config("--task", "walk", "--env", "abstract", "--stride", "none")  # nothing to refuse


def test_a_spec_is_a_file_or_a_shipped_name_with_a_suggestion() -> None:
    assert resolve_spec("quadruped_crawl") == shipped_spec_path("quadruped_crawl")
    assert resolve_spec(None, "walk") == shipped_spec_path("quadruped_follow")
    assert resolve_spec(None, "turn") == shipped_spec_path("quadruped")
    assert resolve_spec(None) == shipped_spec_path("quadruped")
    with pytest.raises(RunError, match="did you mean 'quadruped'"):
        resolve_spec("quadrupd")
    with pytest.raises(RunError, match=r"spec file not found: nowhere/x\.toml"):
        resolve_spec("nowhere/x.toml")


def test_task_weights_layer_the_task_defaults_and_the_overrides() -> None:
    assert task_weights("turn") == DEFAULT_WEIGHTS
    w = task_weights("walk", {"walk_rotation": 5.0})
    assert (w.walk_forward, w.walk_stance, w.walk_rotation) == (0.0, 100.0, 5.0)
    assert w.turn_rotation == DEFAULT_WEIGHTS.turn_rotation
    with pytest.raises(TaskError, match="unknown task 'wlak'"):
        task_weights("wlak")


def test_task_defaults_are_validated_and_immutable() -> None:
    with pytest.raises(TaskError, match="walk_stnce"):
        TaskDefaults(spec="quadruped", q0=1.0, weights=(("walk_stnce", 1.0),))
    with pytest.raises(dataclasses.FrozenInstanceError):
        TASK_DEFAULTS["walk"].q0 = 3.0  # type: ignore[misc]
