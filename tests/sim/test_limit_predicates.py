"""The limit predicates (specs/quadruped_limit.toml): a body shift onto a triangle at a
fixed point. Oracles: the env's own next activation (executing the shift and restoring
the env), the crawl spec's supervisor, and the evaluator's rules."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
import pytest

from sim.controllers import CONTACT, LIMIT, controllers_of
from sim.predicates import PredicateEvaluator, Thresholds
from sim.robot import RobotParams
from supervisor import compile_spec, load_spec
from supervisor.ir import Predicate
from tests.paths import ROOT

if TYPE_CHECKING:
    from sim.env import QuadrupedDedsEnv
    from supervisor.ir import Spec

SPECS = ROOT / "specs"


def _env() -> tuple[Spec, QuadrupedDedsEnv]:
    from sim.env_config import EnvConfig
    from sim.runs import robot_env

    path = str(SPECS / "quadruped_limit.toml")
    spec = load_spec(path)
    cfg = EnvConfig(kind="kinematic", spec=path, stride=(0.02, 0.04), shift_margin=0.02,
                    shift_from="stance", lift_margin=0.016)
    return spec, robot_env(cfg, spec, backend="kinematic", task="walk")


def test_a_limit_predicate_says_whether_the_shift_would_move_the_body() -> None:
    """Over uniform supervised activations on the ideal robot: every limit predicate is
    true exactly when executing its stance's body shift next (then undone) moves the body
    less than limit_move, by the env's own measurement."""
    pytest.importorskip("pybullet")  # the env module imports gymnasium and the sim extra
    spec, env = _env()
    sup = compile_spec(spec)
    shift: dict[int, int] = {}  # limit predicate bit -> the action of its stance's shift
    for i, r in enumerate(env.evaluator.rules):
        if r.controller == LIMIT:
            shift[i] = next(
                a for a, act in enumerate(spec.actions)
                for cs in (controllers_of(act),)
                if len(cs) == 1 and cs[0].controller == CONTACT and cs[0].output.kind == "xy"
                and cs[0].legs == r.legs)
    assert len(shift) == 4
    rng = np.random.default_rng(3)
    env.reset(seed=3)
    seen = {True: 0, False: 0}
    try:
        for _ in range(400):
            for bit, a in shift.items():
                if a not in sup.allowed(env.state):
                    continue
                saved = env.save_state()
                _, _, _, _, info = env.step(a)
                moved = math.hypot(*info["translation_body"])
                env.restore_state(saved)
                held = bool(env.state >> bit & 1)
                assert held == (moved < env.thresholds.limit_move), (
                    spec.format_state(env.state), spec.actions[a].name, moved)
                seen[held] += 1
            allowed = tuple(sup.allowed(env.state))
            env.step(int(allowed[int(rng.integers(len(allowed)))]))
    finally:
        env.close()
    assert seen[True] > 20 and seen[False] > 10, seen  # both values were checked


def test_the_limit_predicates_refine_the_walking_basis_and_restrict_nothing() -> None:
    """Oracle: the crawl spec's own supervisor. The same 12 actions; in every state the
    supervisor allows what the crawl's allows in the state's first ten predicates."""
    lim = load_spec(SPECS / "quadruped_limit.toml")
    crawl = load_spec(SPECS / "quadruped_crawl.toml")
    assert [a.bindings for a in lim.actions] == [a.bindings for a in crawl.actions]
    assert lim.predicates[:10] == crawl.predicates
    extra = lim.predicates[10:]
    assert [(p.controller, p.inputs) for p in extra] == [
        ("limit", ("1", "2", "3")), ("limit", ("0", "2", "3")), ("limit", ("0", "1", "3")),
        ("limit", ("0", "1", "2"))]
    a, b = compile_spec(lim), compile_spec(crawl)
    low = (1 << 10) - 1
    assert {s & low for s in a.states} == set(b.states)
    for s in a.states:
        assert a.allowed(s) == b.allowed(s & low), lim.format_state(s)


def test_limit_predicates_keep_their_value_between_activations_and_are_checked() -> None:
    """The evaluator carries a limit bit from the previous state (the env sets it at an
    activation's end); a limit predicate is of three legs; limit_move is positive."""
    p = RobotParams()
    pred = Predicate("q", controller="limit", inputs=("0", "1", "2"))
    ev = PredicateEvaluator([pred], p, Thresholds())
    from sim.backend import KinematicBackend
    from sim.kinematics import Reference

    m = KinematicBackend(Reference.neutral(p), 0.01).measure()
    assert ev.state(m, 1) == 1 and ev.state(m, 0) == 0 and ev.limit_mask == 1
    with pytest.raises(ValueError, match="three legs"):
        PredicateEvaluator([Predicate("q", controller="limit", inputs=("0", "1"))], p,
                           Thresholds())
    with pytest.raises(ValueError, match="limit_move"):
        Thresholds(limit_move=0.0)
