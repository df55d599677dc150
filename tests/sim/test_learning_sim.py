"""A short real PyBullet learning run through the CLI, and resume-by-replay on the physics."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from supervisor import compile_spec, load_spec
from supervisor.cli import main
from supervisor.learning import read_log

ROOT = Path(__file__).resolve().parents[2]
SPEC = ROOT / "specs" / "quadruped.toml"


def _argv(out: Path, steps: int, *extra: str) -> list[str]:
    return ["learn", "--task", "turn", "--spec", str(SPEC), "--steps", str(steps),
            "--explore-until", "10", "--method", "dyna", "--checkpoint-every", "10",
            "--no-progress", "--out", str(out), *extra]


def test_short_supervised_run_on_pybullet(tmp_path: Path) -> None:
    run = tmp_path / "turn"
    assert main(_argv(run, 15)) == 0
    summary = json.loads((run / "summary.json").read_text())
    assert summary["steps"] == 15 and summary["falls"] == 0
    sup = compile_spec(load_spec(SPEC))
    rows = read_log(run)
    assert len(rows) == 15
    for r in rows:
        assert r["a"] in sup.allowed(r["s"])
        assert not r["fall"]
    assert main(["plot", str(run)]) == 0
    assert main(["gait", str(run), "-o", str(tmp_path / "g.dot")]) == 0
    assert "digraph" in (tmp_path / "g.dot").read_text()


@pytest.mark.slow
def test_resume_replays_the_physics_exactly(tmp_path: Path) -> None:
    part, full = tmp_path / "part", tmp_path / "full"
    assert main(_argv(part, 20)) == 0
    assert main(["learn", "--out", str(part), "--resume", "--steps", "40", "--no-progress"]) == 0
    assert main(_argv(full, 40)) == 0
    a, b = np.load(part / "checkpoint.npz"), np.load(full / "checkpoint.npz")
    assert np.array_equal(a["q"], b["q"])
    assert [(r["a"], r["s2"]) for r in read_log(part)] == [
        (r["a"], r["s2"]) for r in read_log(full)]


def test_audit_cli_json(capsys: pytest.CaptureFixture[str]) -> None:
    rc = main(["audit", str(SPEC), "--steps", "3", "--seed", "0", "--json"])
    d = json.loads(capsys.readouterr().out)
    assert d["transitions_observed"] == 3
    assert rc == (1 if (d["unpredicted"] or d["falls"]) else 0)
    assert main(["audit", str(ROOT / "no-such.toml")]) == 2
    assert main(["audit", str(SPEC), "--steps", "3", "--stick", "1.5"]) == 2
    capsys.readouterr()
    assert main(["audit", str(SPEC), "--steps", "4", "--stick", "0.5"]) in (0, 1)
    assert "max foot reach" in capsys.readouterr().out


def test_audit_goals_take_a_value_or_none_as_deds_learn_does(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """``deds audit --stride/--shift-margin`` read like ``deds learn``'s: ``none`` is the
    paper's objective (no goal), a value sets the goal."""
    import sim.audit
    from sim.controllers import Goals

    seen: list[object] = []

    class StopError(Exception):
        pass

    def fake(*args: object, goals: object = None, thresholds: object = None,
             **kw: object) -> object:
        seen.append(goals)
        lifts.append(getattr(thresholds, "contact_margin_lift", None))
        tols.append(getattr(thresholds, "stride_tol", None))
        raise StopError

    lifts: list[object] = []
    tols: list[object] = []

    monkeypatch.setattr(sim.audit, "run_audit", fake)
    for argv, goals in (([], None), (["--stride", "none", "--shift-margin", "none"], None),
                        (["--stride", "0.02,0.04"], Goals(stride=(0.02, 0.04))),
                        (["--stride", "0.02,0.04", "--shift-margin", "none"],
                         Goals(stride=(0.02, 0.04))),
                        (["--shift-margin", "0.02"], Goals(shift_margin=0.02)),
                        (["--shift-margin", "0.02", "--shift-from", "stance"],
                         Goals(shift_margin=0.02, shift_from="stance"))):
        with pytest.raises(StopError):
            main(["audit", str(SPEC), "--steps", "3", *argv])
        assert seen.pop() == goals, argv
    assert main(["audit", str(SPEC), "--shift-margin", "nope"]) == 2
    assert main(["audit", str(SPEC), "--shift-from", "stance"]) == 2  # no margin
    assert set(lifts) == {None}
    for argv, lift in ((["--lift-margin", "0.016"], 0.016), (["--lift-margin", "none"], None)):
        with pytest.raises(StopError):
            main(["audit", str(SPEC), "--steps", "3", *argv])
        assert lifts.pop() == lift, argv
    assert main(["audit", str(SPEC), "--lift-margin", "0.03"]) == 2  # above the strict margin
    tols.clear()
    with pytest.raises(StopError):
        main(["audit", str(SPEC), "--steps", "3", "--stride", "0.02,0.04", "--stride-tol",
              "0.006"])
    assert tols == [0.006]
    assert main(["audit", str(SPEC), "--stride-tol", "0.006"]) == 2  # no stride goals


def test_a_run_with_a_feature_resumes_exactly_and_draws_its_gait(tmp_path: Path) -> None:
    from supervisor.learning.memory import feature_of

    def argv(out: Path, steps: int) -> list[str]:
        return ["learn", "--task", "walk", "--env", "kinematic", "--feature", "feet+moved",
                "--memory", "state", "--spec", str(SPEC), "--steps", str(steps),
                "--explore-until", "30", "--method", "dyna", "--checkpoint-every", "10",
                "--no-progress", "--out", str(out)]

    part, full = tmp_path / "part", tmp_path / "full"
    assert main(argv(part, 25)) == 0
    assert main(["learn", "--out", str(part), "--resume", "--steps", "50", "--no-progress"]) == 0
    assert main(argv(full, 50)) == 0
    a, b = np.load(part / "checkpoint.npz"), np.load(full / "checkpoint.npz")
    assert np.array_equal(a["q"], b["q"]) and np.array_equal(a["row_states"], b["row_states"])
    rows = read_log(full)
    assert [(r["a"], r["s2"], r["f"]) for r in read_log(part)] == [
        (r["a"], r["s2"], r["f"]) for r in rows]
    # the logged feature is the bands the env reported and whether the body moved
    assert all(0 <= r["f"] < 512 for r in rows)
    assert all((r["f"] >> 8) == (np.hypot(r["fwd"], r["lat"]) >= 5e-4) for r in rows
               if abs(np.hypot(r["fwd"], r["lat"]) - 5e-4) > 1e-6)
    assert len({feature_of(int(k)) for k in b["row_states"]}) > 1
    summary = json.loads((full / "summary.json").read_text())
    assert summary["feature"] == "feet+moved" and summary["falls"] == 0
    assert main(["gait", str(full), "-o", str(tmp_path / "g.dot")]) == 0
    assert "feet " in (tmp_path / "g.dot").read_text()


def test_learn_on_an_action_set_with_a_weight(tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    from sim.action_sets import NAMES, action_subset
    from supervisor.cli import build_parser

    run = tmp_path / "walk"
    argv = ["learn", "--task", "walk", "--env", "kinematic", "--actions", "gait",
            "--weight", "walk_rotation=3", "--feature", "feet+moved", "--spec", str(SPEC),
            "--steps", "15", "--explore-until", "10", "--no-progress", "--out", str(run)]
    assert main(argv) == 0
    cfg = json.loads((run / "config.json").read_text())
    gait = action_subset(load_spec(SPEC), "gait")
    assert cfg["env"]["action_names"] == [a.name for a in gait.actions]
    assert cfg["weights"]["walk_rotation"] == 3.0
    sup = compile_spec(gait)
    for r in read_log(run):  # indices into the subset, allowed by its supervisor
        assert r["a"] in sup.allowed(r["s"])
    assert main(["gait", str(run), "-o", str(tmp_path / "g.dot")]) == 0
    capsys.readouterr()
    assert main([*argv[:-1], str(tmp_path / "x"), "--weight", "walk_rotaton=2"]) == 2
    assert "did you mean 'walk_rotation'" in capsys.readouterr().err
    assert main([*argv[:-1], str(tmp_path / "y"), "--weight", "walk_rotation"]) == 2
    # the CLI's choices are the library's sets
    learn = build_parser()._subparsers._group_actions[0].choices["learn"]  # type: ignore[union-attr,index]
    acts = next(a for a in learn._actions if a.dest == "actions")
    assert tuple(acts.choices) == NAMES


@pytest.mark.parametrize("backend", ["kinematic", "pybullet"])
def test_the_logged_steps_chain_to_the_robots_path(backend: str) -> None:
    # body_path chains the per-activation body-frame displacements the log holds; the
    # robot's own start and end poses (an independent measurement) must agree
    import math

    from sim import WALK_GAIT, QuadrupedDedsEnv
    from supervisor.learning.summary import body_path

    env = QuadrupedDedsEnv(load_spec(SPEC), task="walk", backend=backend)
    try:
        env.reset(seed=0)
        m0 = env.measurement
        rows = []
        for name in WALK_GAIT.cycle * 2:
            _, _, _, _, info = env.step(env.spec_.action_variants(name)[0])
            fwd, lat = info["translation_body"]
            rows.append({"fwd": fwd, "lat": lat, "rot": info["rotation"]})
        m1 = env.measurement
    finally:
        env.close()
    yaw, dist = body_path(rows)
    assert dist > 0.05  # it walked
    assert dist == pytest.approx(math.hypot(m1.body[0] - m0.body[0], m1.body[1] - m0.body[1]),
                                 abs=1e-6)
    assert math.remainder(yaw - (m1.yaw - m0.yaw), 2 * math.pi) == pytest.approx(0.0, abs=1e-6)


def test_swing_speed_is_recorded_and_rebuilt(tmp_path: Path,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    from sim.env_config import EnvConfig
    from sim.runs import make_env
    from supervisor.learning import read_config

    run = tmp_path / "slow"
    assert main(_argv(run, 4, "--swing-speed", "0.3", "--env", "kinematic")) == 0
    cfg = read_config(run)
    assert cfg.env["swing_speed"] == 0.3
    spec = load_spec(SPEC)
    env = make_env(EnvConfig.from_dict(cfg.env), spec, compile_spec(spec), supervised=False)
    try:  # the env a resumed run, a replay or a gait reading of the run is built with
        assert env.control.foot_speed == 0.3
        assert env.control.lift_guard and env.control.placement_reach is None
    finally:
        env.close()
    capsys.readouterr()
    for bad in ("0", "-1", "nan"):
        assert main(_argv(tmp_path / f"bad{bad}", 4, "--swing-speed", bad)) == 2
        assert "--swing-speed" in capsys.readouterr().err
    assert main(_argv(tmp_path / "abs", 4, "--swing-speed", "0.3", "--env", "abstract")) == 2
    assert "needs a robot" in capsys.readouterr().err


def test_controller_goals_are_recorded_and_rebuilt(tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    """--stride / --shift-margin reach the run's env config, and the env a resumed run or a
    replay is built with has controllers and predicates with those goals."""
    from sim.controllers import POSTURE, Goals
    from sim.env_config import EnvConfig
    from sim.runs import make_env
    from supervisor.learning import read_config

    run = tmp_path / "crawl"
    assert main(_argv(run, 4, "--stride", "0.04,0.08", "--shift-margin", "0.02",
                      "--env", "kinematic")) == 0
    cfg = read_config(run)
    assert cfg.env["stride"] == [0.04, 0.08] and cfg.env["shift_margin"] == 0.02
    spec = load_spec(SPEC)
    env = make_env(EnvConfig.from_dict(cfg.env), spec, compile_spec(spec), supervised=False)
    try:
        assert env.goals == Goals(stride=(0.04, 0.08), shift_margin=0.02)
        assert env.evaluator.goals == env.goals
        legs = {c.legs[0]: c.stride for cs in env.controllers for c in cs
                if c.controller == POSTURE and len(c.legs) == 1 and c.output.kind == "leg"}
        assert legs == {0: 0.04, 1: 0.04, 2: 0.08, 3: 0.08}
    finally:
        env.close()
    capsys.readouterr()
    for flag, bad in (("--stride", "0.04"), ("--stride", "0.04,x"), ("--stride", "-0.1,0.1"),
                      ("--shift-margin", "0")):
        assert main(_argv(tmp_path / "bad", 4, flag, bad)) == 2
        assert flag in capsys.readouterr().err
    assert main(_argv(tmp_path / "big", 4, "--stride", "0.2,0.04")) == 2
    assert "stride must be two forward offsets" in capsys.readouterr().err
    assert main(_argv(tmp_path / "abs", 4, "--stride", "0.04,0.08", "--env", "abstract")) == 2
    assert "--stride needs a robot" in capsys.readouterr().err


def test_servo_gain_is_recorded_and_refused_off_pybullet(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from supervisor.learning import read_config

    run = tmp_path / "stiff"
    assert main(_argv(run, 3, "--servo-gain", "0.3")) == 0
    assert read_config(run).env["servo_gain"] == 0.3
    capsys.readouterr()
    for bad in ("0", "1.5", "x"):
        assert main(_argv(tmp_path / f"bad{bad}", 3, "--servo-gain", bad)) == 2
        assert "--servo-gain" in capsys.readouterr().err
    assert main(_argv(tmp_path / "kin", 3, "--servo-gain", "0.3", "--env", "kinematic")) == 2
    assert "needs --env pybullet" in capsys.readouterr().err


def test_replay_renders_the_greedy_gait_with_the_runs_motion(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from PIL import Image

    import sim.env

    run = tmp_path / "slow"
    assert main(_argv(run, 12, "--swing-speed", "0.4", "--hold-yaw")) == 0
    built: list[float] = []
    real = sim.env.QuadrupedDedsEnv

    class Recording(real):  # type: ignore[misc, valid-type]
        def __init__(self, *a: object, **kw: object) -> None:
            super().__init__(*a, **kw)
            built.append(self.control.foot_speed)
            built.append(self.control.yaw_servo_gain)

    monkeypatch.setattr(sim.env, "QuadrupedDedsEnv", Recording)
    gif = tmp_path / "gait.gif"
    assert main(["replay", str(run), "--gif", str(gif), "--steps", "3", "--every", "4"]) == 0
    with Image.open(gif) as im:
        assert getattr(im, "n_frames", 1) >= 2
    # both the policy's env and the rendering env are the run's robot
    assert built == [0.4, 0.5, 0.4, 0.5]


def test_the_default_learner_is_the_papers_plain_q(tmp_path: Path) -> None:
    from supervisor.learning import read_config

    run = tmp_path / "default"
    assert main(["learn", "--task", "walk", "--env", "abstract", "--steps", "20",
                 "--no-progress", "--out", str(run)]) == 0
    cfg = read_config(run)
    assert cfg.method == "q" and cfg.explore_until == 40_000 and cfg.memory == "none"
    assert cfg.feature == "none" and "actions" not in cfg.env


@pytest.mark.slow
def test_plain_q_walks_on_the_ideal_robot_when_the_stance_is_rewarded(tmp_path: Path) -> None:
    """``deds learn --task walk`` with its defaults on the ideal robot, seed 0: the greedy
    phase of the trial walks (≥ 5 mm per activation, measured on the body), and so does the
    same trial rewarding the body's progress instead: with footholds that follow the model
    is exact, whichever progress is rewarded. With stride goals (footholds fixed in the
    body frame) the trial rewarding the body stands still."""
    def argv(out: Path, *extra: str) -> list[str]:
        return ["learn", "--task", "walk", "--env", "kinematic", "--seed", "0",
                "--no-progress", "--out", str(out), *extra]

    body_reward = ("--weight", "walk_forward=100", "--weight", "walk_stance=0")
    assert main(argv(tmp_path / "stance")) == 0
    assert main(argv(tmp_path / "body", *body_reward)) == 0
    assert main(argv(tmp_path / "stride-body", "--spec", "quadruped_crawl", "--stride",
                     "0.02,0.04", *body_reward)) == 0
    stance, body, stride_body = (json.loads((tmp_path / n / "summary.json").read_text())
                                 for n in ("stance", "body", "stride-body"))
    assert stance["falls"] == body["falls"] == stride_body["falls"] == 0
    assert stance["greedy"]["progress"] >= 0.005 and body["greedy"]["progress"] >= 0.005
    assert abs(stance["greedy"]["error"]) < 1e-3 and abs(body["greedy"]["error"]) < 1e-3
    assert stride_body["greedy"]["progress"] < 0.001
