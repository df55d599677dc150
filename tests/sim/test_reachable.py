"""sim.reachable: the ideal robot's reachable configurations under the supervisor."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
import pytest

from sim.controllers import Goals
from sim.env import QuadrupedDedsEnv, SupervisorLike
from sim.predicates import Thresholds
from sim.reachable import Reachability, enumerate_reachable, transition_table
from sim.robot import RobotParams
from sim.tasks import task, task_weights
from supervisor import compile_spec, load_spec
from supervisor.learning.tasks import measures
from tests.paths import SPECS

P = RobotParams()
L = 0.06
FOLLOW = Goals(follow=L, shift_margin=0.02, shift_from="stance")
STRIDE = Goals(stride=(0.02, 0.04), shift_margin=0.02, shift_from="stance")
LIFT = Thresholds(contact_margin_lift=0.016)
WALK = task("walk", task_weights("walk").to_dict())


def _env(spec_name: str, goals: Goals) -> tuple[QuadrupedDedsEnv, SupervisorLike]:
    spec = load_spec(SPECS / spec_name)
    return (QuadrupedDedsEnv(spec, goals=goals, thresholds=LIFT, task="walk",
                             backend="kinematic"), compile_spec(spec))


def _reward(info: Mapping[str, Any]) -> float:
    return WALK.reward(measures(info))


@pytest.fixture(scope="module")
def follow() -> tuple[QuadrupedDedsEnv, SupervisorLike, Reachability]:
    env, sup = _env("quadruped_follow.toml", FOLLOW)
    return env, sup, enumerate_reachable(env, sup, reward=_reward)


Found = tuple[QuadrupedDedsEnv, SupervisorLike, Reachability]


def test_footholds_that_follow_give_a_finite_deterministic_abstraction(follow: Found) -> None:
    """The search ends: a few dozen configurations, and each (state, action) has one
    successor state and one reward; no fall, nothing outside the supervisor."""
    r = follow[2]
    assert r.complete and r.deterministic
    assert r.configurations < 200
    assert not r.reward_varies
    assert r.falls == 0 and r.unsupervised == 0


def test_the_table_is_what_the_robot_does_when_it_is_run(follow: Found) -> None:
    """Oracle: a fresh ideal robot run by 600 uniform supervised activations (no saved
    states) meets only (state, action) pairs of the table, each with the table's one
    successor and reward."""
    env, sup, r = follow
    table = transition_table(r)
    run = QuadrupedDedsEnv(env.spec_, goals=FOLLOW, thresholds=LIFT, task="walk",
                           backend="kinematic")
    rng = np.random.default_rng(3)
    run.reset(seed=0)
    for _ in range(600):
        s = run.state
        a = int(rng.choice(sup.allowed(s)))
        _o, _r, _t, _u, info = run.step(a)
        t = table[(s, a)]
        assert t.successors == (run.state,)
        assert t.rewards == pytest.approx((_reward(info),), abs=1e-6)


def test_the_feet_stand_in_one_of_the_four_stances_of_the_crawl(follow: Found) -> None:
    """Oracle from the geometry: in every configuration of a uniform supervised walk the
    feet, relative to foot 2, are the neutral stance with the first k legs of the crawl's
    order (3, 0, 2, 1) moved the stride forward, k = 0..3 (mod a whole cycle)."""
    env, sup, _r = follow
    order = (3, 0, 2, 1)
    shapes = []
    for k in range(4):
        moved = set(order[:k])
        feet = [(P.neutral_foot_body(i)[0] + (L if i in moved else 0.0),
                 P.neutral_foot_body(i)[1]) for i in range(4)]
        shapes.append([(f[0] - feet[2][0], f[1] - feet[2][1]) for f in feet])
    run = QuadrupedDedsEnv(env.spec_, goals=FOLLOW, thresholds=LIFT, task="walk",
                           backend="kinematic")
    rng = np.random.default_rng(5)
    run.reset(seed=0)
    seen = set()
    for _ in range(400):
        run.step(int(rng.choice(sup.allowed(run.state))))
        ref = run.start_reference()
        rel = [(f[0] - ref.feet[2][0], f[1] - ref.feet[2][1]) for f in ref.feet]
        match = [k for k, sh in enumerate(shapes)
                 if all(math.dist(a, b) < 1e-6 for a, b in zip(rel, sh, strict=True))]
        assert len(match) == 1, rel
        seen.add(match[0])
    assert seen == {0, 1, 2, 3}


def test_stride_goals_are_not_a_finite_deterministic_abstraction() -> None:
    """The walking basis with stride goals (footholds fixed in the body frame): the search
    finds more configurations than its limit, and some (state, action) with two outcomes."""
    env, sup = _env("quadruped_crawl.toml", STRIDE)
    r = enumerate_reachable(env, sup, limit=400, reward=_reward)
    assert not r.complete and not r.deterministic
    assert r.nondeterministic


def test_the_enumeration_needs_the_ideal_robot() -> None:
    spec = load_spec(SPECS / "quadruped_follow.toml")
    env = QuadrupedDedsEnv(spec, goals=FOLLOW, task="walk")
    try:
        with pytest.raises(ValueError, match="ideal robot"):
            enumerate_reachable(env, compile_spec(spec))
    finally:
        env.close()
