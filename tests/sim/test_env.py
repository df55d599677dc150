"""The gymnasium environment and the supervised wrapper."""

from __future__ import annotations

import math

import numpy as np
import pytest
from gymnasium import spaces
from gymnasium.utils.env_checker import check_env

from sim.control_params import ControlParams, MotionOptions
from sim.controllers import CONTACT, POSTURE, Controller, Output
from sim.env import QuadrupedDedsEnv, SupervisedEnv
from sim.errors import DisallowedActionError
from sim.kinematics import Measurement
from sim.observations import FOOT_BANDS
from sim.spec import quadruped_spec
from supervisor import compile_spec
from supervisor.ir import Action, Predicate, Spec
from tests.sim.conftest import FakeSupervisor

TURN = ["phi1[xy|123]", "phi2[phi|0123]<phi1[0|012]", "phi2[phi|0123]<phi1[3|013]"]


def test_env_checker_passes() -> None:
    env = QuadrupedDedsEnv()
    check_env(env, skip_render_check=True)
    env.close()


def test_start_state_and_info(env: QuadrupedDedsEnv) -> None:
    obs, info = env.reset(seed=0)
    assert info["predicates"] == ("p5", "p6", "p7", "p8", "p9", "p10")
    assert obs["state"] == env.state and obs["predicates"].tolist() == [
        0,
        0,
        0,
        0,
        1,
        1,
        1,
        1,
        1,
        1,
    ]
    a = env.spec_.action_index(TURN[0])
    obs, reward, term, trunc, info = env.step(a)
    assert not term and not trunc and reward == 0.0
    for key in (
        "rotation",
        "translation",
        "physics_steps",
        "converged",
        "timed_out",
        "fall",
        "safety",
        "held_throughout",
        "visited",
        "sim_time",
    ):
        assert key in info
    assert info["converged"] and not info["timed_out"] and not info["fall"]
    assert info["predicates"] == ("p1", "p5")
    assert math.hypot(*info["translation"]) > 0.05
    assert info["state"] in info["visited"]
    obs, _, _, _, info = env.step(env.spec_.action_index(TURN[1]))
    assert info["rotation"] > 0.05 and math.hypot(*info["translation"]) < 0.01
    assert info["lifted"] == (0,)
    assert {"p1", "p4", "p5"} <= set(info["predicates"])
    assert info["held_throughout"] & 1  # p1 held while leg 0 was in the air


def _trajectory(seed: int, backend: str = "pybullet") -> list[tuple[object, ...]]:
    env = QuadrupedDedsEnv(init_noise=0.004, backend=backend)
    out: list[tuple[object, ...]] = []
    _, info = env.reset(seed=seed)
    out.append((info["state"], env.measurement))
    for name in TURN:
        _, r, _, _, info = env.step(env.spec_.action_index(name))
        out.append((info["state"], env.measurement, info["physics_steps"], r))
    env.close()
    return out


def test_same_seed_same_trajectory() -> None:
    a, b = _trajectory(5), _trajectory(5)
    assert a == b
    c = _trajectory(6)
    assert c[0][1] != a[0][1]


@pytest.mark.parametrize("backend", ["pybullet", "kinematic"])
def test_a_restored_state_replays_the_same_trajectory(backend: str) -> None:
    # oracle: the uninterrupted run from a fresh reset with the same seed
    plain = _trajectory(5, backend)
    env = QuadrupedDedsEnv(init_noise=0.004, backend=backend)
    env.reset(seed=5)
    env.step(env.spec_.action_index(TURN[0]))
    saved = env.save_state()
    env.step(env.spec_.action_index("phi1[xy|0123]"))  # a detour, then back
    env.step(env.spec_.action_index(TURN[1]))
    env.restore_state(saved)
    assert env.measurement == plain[1][1] and env.state == plain[1][0]
    for k, name in enumerate(TURN[1:], start=2):
        _, r, _, _, info = env.step(env.spec_.action_index(name))
        assert (info["state"], env.measurement, info["physics_steps"], r) == plain[k]
    env.reset(seed=5)
    with pytest.raises(ValueError, match="before the last reset"):
        env.restore_state(saved)
    env.close()


def test_a_tick_observer_sees_every_tick_and_changes_nothing() -> None:
    # oracle: the same trajectory stepped without an observer
    plain = _trajectory(5)
    env = QuadrupedDedsEnv(init_noise=0.004)
    env.reset(seed=5)
    seen: list[Measurement] = []
    with env.watching_ticks(seen.append):
        for k, name in enumerate(TURN, start=1):
            before = len(seen)
            _, r, _, _, info = env.step(env.spec_.action_index(name))
            assert (info["state"], env.measurement, info["physics_steps"], r) == plain[k]
            record = env.last_record
            assert record is not None and len(seen) - before == record.result.ticks
            assert seen[-1] == env.measurement
        with pytest.raises(RuntimeError, match="already watching"), env.watching_ticks(print):
            pass
    n = len(seen)
    env.step(env.spec_.action_index(TURN[0]))
    assert len(seen) == n  # the observer is gone after the block
    env.close()


def test_unsafe_unsupervised_action_is_a_fall() -> None:
    env = QuadrupedDedsEnv(control=ControlParams(options=MotionOptions(lift_guard=False)))
    env.reset(seed=0)
    env.step(env.spec_.action_index("phi1[xy|012]"))  # COM 7 cm on leg 1 side of diagonal 0-2
    falls = env.falls
    _, _, terminated, _, info = env.step(env.spec_.action_index("phi2[1|1]"))  # lift leg 1
    assert terminated and info["fall"] and env.falls == falls + 1
    assert info["safety"]["reason"]
    env.close()


def test_lift_guard_refuses_a_lift_the_other_feet_cannot_carry(env: QuadrupedDedsEnv) -> None:
    env.reset(seed=0)
    env.step(env.spec_.action_index("phi1[xy|012]"))
    _, _, terminated, _, info = env.step(env.spec_.action_index("phi2[1|1]"))
    assert not terminated and not info["fall"]
    assert info["lifted"] == () and info["at_limit"]


def test_supervised_env_raises_on_disallowed(env: QuadrupedDedsEnv) -> None:
    ok = env.spec_.action_index(TURN[0])
    sup = FakeSupervisor(default=(ok,))
    wrapped = SupervisedEnv(env, sup)
    wrapped.reset(seed=0)
    mask = wrapped.action_masks()
    assert mask.dtype == bool and mask.sum() == 1 and mask[ok]
    before = env.measurement
    with pytest.raises(DisallowedActionError):
        wrapped.step(ok + 1)
    assert env.measurement == before  # nothing ran
    _, _, _, trunc, info = wrapped.step(ok)
    assert info["predicted"] and info["supervised"]
    assert not trunc


def test_supervised_env_reports_unpredicted_and_dead_ends(env: QuadrupedDedsEnv) -> None:
    ok = env.spec_.action_index(TURN[0])
    wrapped = SupervisedEnv(env, FakeSupervisor(allowed={1008: (ok,)}, successors={}))
    _, info = wrapped.reset(seed=0)
    assert info["allowed"] == (ok,)
    _, _, _, trunc, info = wrapped.step(ok)
    assert not info["predicted"] and info["allowed"] == () and trunc
    unsupervised = SupervisedEnv(env, FakeSupervisor(default=(ok,), supervised=False))
    unsupervised.reset(seed=0)
    with pytest.raises(DisallowedActionError):
        unsupervised.step(ok)


def _action(c: Controller) -> Action:
    return Action(c.name, bindings=(c.binding(),))


def test_env_accepts_a_spec_using_the_conventions() -> None:
    c = Controller(CONTACT, (1, 2, 3), Output("xy"))
    p = Controller(POSTURE, (0,), Output("leg", 0))
    spec = Spec("mini", quadruped_spec().predicates[:6], (_action(c), _action(p)))
    env = QuadrupedDedsEnv(spec, backend="kinematic")
    env.reset(seed=0)
    assert isinstance(env.observation_space, spaces.Dict)
    state_space = env.observation_space["state"]
    assert isinstance(state_space, spaces.Discrete) and state_space.n == 64
    assert isinstance(env.action_space, spaces.Discrete) and env.action_space.n == 2
    _, _, _, _, info = env.step(0)
    assert info["predicates"] == ("p1", "p5")
    env.close()
    bad = Spec("bad", (Predicate("q", controller="path", inputs=("0",)),), (_action(c),))
    with pytest.raises(ValueError):
        QuadrupedDedsEnv(bad, backend="kinematic")
    with pytest.raises(ValueError):
        QuadrupedDedsEnv(
            Spec("plain", quadruped_spec().predicates, (Action("noop"),)), backend="kinematic"
        )


def test_rewards_follow_the_task() -> None:
    env = QuadrupedDedsEnv(task="turn")
    env.reset(seed=0)
    env.step(env.spec_.action_index(TURN[0]))
    _, r, _, _, info = env.step(env.spec_.action_index(TURN[1]))
    # the learner's reward (sim.tasks): 10 per rad of rotation, -50 per m of translation
    assert r == pytest.approx(10 * info["rotation"] - 50 * math.hypot(*info["translation_body"]))
    assert math.isfinite(float(r))
    env.close()


def test_idle_activations_do_not_ratchet_the_body(env: QuadrupedDedsEnv) -> None:
    """Activations that move nothing leave the robot where it is: the command is carried
    from one activation to the next, not rebuilt from the (sagging) measured pose."""
    env.reset(seed=0)
    idle = env.spec_.action_index("phi2[0|0]")  # leg 0 is already in its neutral posture
    m0 = env.measurement
    for _ in range(150):
        _, _, terminated, _, info = env.step(idle)
        assert not terminated and info["lifted"] == ()
    m1 = env.measurement
    drift = math.hypot(m1.body[0] - m0.body[0], m1.body[1] - m0.body[1])
    feet = max(
        math.hypot(a[0] - b[0], a[1] - b[1]) for a, b in zip(m0.feet, m1.feet, strict=True)
    )
    assert drift < 2e-4 and feet < 2e-4, (drift, feet)


def test_a_pure_rotation_keeps_the_stance_margins(env: QuadrupedDedsEnv) -> None:
    """Φ2 on φ turns the body about the COM: the feet roll a fraction of a mm as the legs
    re-pose, and the COM servo follows the margins of the near-stable stances, so a stance
    predicate cannot flip at its threshold."""
    import itertools

    from sim.geometry import stability_margin

    env.reset(seed=0)
    spec = env.spec_
    for name in ("phi1[xy|123]", "phi1[0|012]", "phi1[3|013]"):
        env.step(spec.action_variants(name)[0])
    m0 = env.measurement
    _, _, _, _, info = env.step(spec.action_variants("phi2[phi|0123]")[0])
    m1 = env.measurement
    assert abs(info["rotation"]) > 0.2  # a real rotation (~18°)
    stances = (*itertools.combinations(range(4), 3), (0, 1, 2, 3))
    change = [abs(stability_margin(m1.com_xy, m1.feet_xy(s))
                  - stability_margin(m0.com_xy, m0.feet_xy(s)))
              for s in stances if stability_margin(m0.com_xy, m0.feet_xy(s)) > -0.01]
    assert change and max(change) < 5e-4, change  # 0.66 mm holding the world COM only


def test_a_threshold_crossed_only_in_passing_does_not_latch(
    env: QuadrupedDedsEnv, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The outcome is read from the settled robot with the start state's hysteresis; a
    tick that crosses the strict threshold on the way shows in ``visited`` only."""
    import dataclasses

    import sim.env as env_mod
    from sim.activation import run_activation as real_run

    env.reset(seed=0)
    idle = env.spec_.action_index("phi2[0|0]")
    s0 = env.state
    p1 = env.spec_.bit("p1")  # the predicate's bit mask
    assert not s0 & p1  # four legs down, no triangle stable at the start

    from sim.predicates import contact_margin_of

    def com_at(m: Measurement, margin: float) -> Measurement:
        """``m`` with the COM moved so that triangle {1,2,3} has this margin."""
        hull = m.feet_xy((1, 2, 3))
        cx, cy = sum(p[0] for p in hull) / 3, sum(p[1] for p in hull) / 3
        ox, oy = m.com[0], m.com[1]  # on the diagonal: margin 0
        lo, hi = 0.0, 1.0
        for _ in range(60):  # bisection on the segment COM -> centroid
            t = (lo + hi) / 2
            trial = dataclasses.replace(m, com=(ox + t * (cx - ox), oy + t * (cy - oy), m.com[2]))
            lo, hi = (t, hi) if contact_margin_of(trial, (1, 2, 3)) < margin else (lo, t)
        return trial

    def fake_run(backend, ctrls, ref, cp, on_tick=None):  # type: ignore[no-untyped-def]
        result = real_run(backend, ctrls, ref, cp, on_tick)
        assert on_tick is not None
        # one tick past the strict threshold (25 mm > 20), then the robot settles at
        # 15 mm: inside the hold band, below the strict threshold
        on_tick(com_at(result.final, 0.025))
        band = com_at(result.final, 0.015)
        on_tick(band)
        return dataclasses.replace(result, final=band)

    monkeypatch.setattr(env_mod, "run_activation", fake_run)
    _, _, _, _, info = env.step(idle)
    assert any(v & p1 for v in info["visited"])  # the transient saw p1
    assert not env.state & p1  # ... the settled outcome, 15 mm < 20 mm, does not


def _bands_by_hand(env: QuadrupedDedsEnv) -> int:
    """foot_bands from the measurement with a rotation matrix (the second implementation)."""
    m = env.measurement
    rot = np.array([[np.cos(m.yaw), np.sin(m.yaw)], [-np.sin(m.yaw), np.cos(m.yaw)]])
    value = 0
    for leg in range(4):
        rel = rot @ (np.array(m.feet[leg][:2]) - np.array(m.body[:2]))
        ex = rel[0] - env.robot.neutral_foot_body(leg)[0]
        band = int(np.searchsorted(np.array(FOOT_BANDS), ex, side="right"))
        value = value * 4 + band
    return value


def test_foot_bands_say_where_the_feet_stand_relative_to_the_body() -> None:
    env = QuadrupedDedsEnv(backend="kinematic")
    _, info = env.reset(seed=0)
    # the neutral stance: every foot within 25 mm of its neutral position (band 2)
    assert info["foot_bands"] == 0b10_10_10_10 == _bands_by_hand(env)
    rng = np.random.default_rng(3)
    seen = {info["foot_bands"]}
    sup = compile_spec(env.spec_)
    for _ in range(40):
        allowed = list(sup.allowed(env.state))
        _, _, _, _, info = env.step(int(rng.choice(allowed)))
        assert info["foot_bands"] == _bands_by_hand(env)
        seen.add(info["foot_bands"])
    assert len(seen) > 3  # the configuration does change
    env.close()


@pytest.mark.parametrize(("field", "value"), [
    ("foot_speed", 0.0), ("foot_speed", float("nan")), ("yaw_servo_step", -0.001),
    ("yaw_servo_range", -1.0)])
def test_control_params_refuse_bad_motion_settings(field: str, value: float) -> None:
    with pytest.raises(ValueError, match=field):
        ControlParams(**{field: value})  # type: ignore[arg-type]


@pytest.mark.parametrize(("field", "value"), [
    ("yaw_servo_gain", 1.5), ("yaw_servo_gain", -0.1), ("viable_margin", -0.01)])
def test_motion_options_refuse_bad_values(field: str, value: float) -> None:
    with pytest.raises(ValueError, match=field):
        MotionOptions(**{field: value})  # type: ignore[arg-type]


def test_stance_slip_is_the_largest_move_of_a_foot_that_stayed_down() -> None:
    import dataclasses

    from sim.observations import stance_slip

    env = QuadrupedDedsEnv(backend="kinematic")
    env.reset(seed=0)
    m0 = env.measurement
    moved = [(0.003, 0.004), (0.0, 0.01), (0.05, 0.0), (0.0, 0.0)]  # 5 mm, 10 mm, 50 mm, 0
    feet = tuple((f[0] + d[0], f[1] + d[1], f[2]) for f, d in zip(m0.feet, moved, strict=True))
    m1 = dataclasses.replace(m0, feet=feet)
    assert stance_slip(m0, m1, ()) == pytest.approx(0.05)
    assert stance_slip(m0, m1, (2,)) == pytest.approx(0.01)  # leg 2 was lifted: its move is a step
    up = dataclasses.replace(m1, contacts=(True, False, False, True))
    assert stance_slip(m0, up, ()) == pytest.approx(0.005)  # legs 1, 2 are not down at the end
    assert stance_slip(m0, m0, ()) == 0.0
    env.close()


def test_stance_shift_is_the_mean_move_of_the_feet() -> None:
    import dataclasses

    from sim.observations import stance_shift

    env = QuadrupedDedsEnv(backend="kinematic")
    env.reset(seed=0)
    m0 = env.measurement
    moved = np.array([(0.003, 0.004), (0.0, 0.01), (0.05, -0.02), (0.0, 0.0)])
    feet = tuple((f[0] + d[0], f[1] + d[1], f[2]) for f, d in zip(m0.feet, moved, strict=True))
    m1 = dataclasses.replace(m0, feet=feet, body=(m0.body[0] + 1.0, m0.body[1], m0.body[2]))
    assert stance_shift(m0, m1) == pytest.approx(tuple(moved.mean(axis=0)))  # body ignored
    assert stance_shift(m0, m0) == (0.0, 0.0)
    env.close()


def test_the_stance_does_not_move_in_a_body_shift_and_moves_a_quarter_of_a_step() -> None:
    """``info["translation_stance"]`` on the ideal robot, where a stance foot stays put: a
    body shift moves the body and not the stance; a stride moves the stance by a quarter of
    the foot's move (the feet's positions before and after, turned into the body frame)."""
    from sim.controllers import Goals

    env = QuadrupedDedsEnv(backend="kinematic", goals=Goals(stride=(0.02, 0.04),
                                                            shift_margin=0.02))
    env.reset(seed=0)
    _, _, _, _, info = env.step(env.spec_.action_index("phi1[xy|012]"))
    assert math.hypot(*info["translation_body"]) > 0.005
    assert info["translation_stance"] == pytest.approx((0.0, 0.0), abs=1e-9)
    before = env.measurement
    _, _, _, _, info = env.step(env.spec_.action_index("phi2[3|3]"))
    after = env.measurement
    c, s = math.cos(before.yaw), math.sin(before.yaw)
    dx = after.feet[3][0] - before.feet[3][0]
    dy = after.feet[3][1] - before.feet[3][1]
    assert c * dx + s * dy > 0.02  # the rear foot went to its foothold ahead
    assert info["translation_stance"] == pytest.approx(
        ((c * dx + s * dy) / 4, (-s * dx + c * dy) / 4), abs=1e-9)
    env.close()


def _shift_outcomes(guard: bool, steps: int = 500) -> tuple[int, int, int]:
    """Uniform supervised exploration of the walking defaults on the ideal robot, with or
    without the shift guard: of the body shifts onto a triangle, (moved the body and left
    their stance true, moved it and left the stance false, did not move it)."""
    from sim.controllers import controllers_of
    from sim.env_config import EnvConfig
    from sim.runs import robot_env
    from sim.spec import shipped_spec_path
    from supervisor import load_spec

    path = str(shipped_spec_path("quadruped_crawl"))
    cfg = EnvConfig(kind="kinematic", spec=path, stride=(0.02, 0.04), shift_margin=0.02,
                    shift_from="stance", lift_margin=0.016, shift_guard=True if guard else None)
    spec = load_spec(path)
    sup = compile_spec(spec)
    env = robot_env(cfg, spec, backend="kinematic", task="walk")
    bit: dict[int, int] = {}  # a shift action -> its stance's predicate bit
    for a, act in enumerate(spec.actions):
        (c, *rest) = controllers_of(act)
        if not rest and c.controller == CONTACT and c.output.kind == "xy":
            bit[a] = next(i for i, r in enumerate(env.evaluator.rules)
                          if r.controller == CONTACT and r.legs == c.legs)
    counts = [0, 0, 0]
    rng = np.random.default_rng(7)
    env.reset(seed=7)
    try:
        for _ in range(steps):
            allowed = tuple(sup.allowed(env.state))
            a = int(allowed[int(rng.integers(len(allowed)))])
            _, _, _, _, info = env.step(a)
            if a in bit:
                if math.hypot(*info["translation_body"]) < 1e-4:
                    counts[2] += 1
                else:
                    counts[0 if env.state >> bit[a] & 1 else 1] += 1
    finally:
        env.close()
    return counts[0], counts[1], counts[2]


def test_the_shift_guard_leaves_no_shift_short_of_its_stance() -> None:
    """With the guard every body shift that moves the body makes its stance true (the
    env's own predicates, with the lift margin); without it some stop short."""
    made, short, still = _shift_outcomes(guard=True)
    assert short == 0 and made > 20 and still > 0
    assert _shift_outcomes(guard=False)[1] > 0
