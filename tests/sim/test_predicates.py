"""Predicates on constructed poses match their definitions."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sim.control_basis import STANCES, default_predicates
from sim.geometry import stability_margin
from sim.model import Measurement, Reference
from sim.predicates import PredicateEvaluator, Thresholds, decode, encode
from sim.robot import RobotParams

P = RobotParams()
TH = Thresholds()
EV = PredicateEvaluator(default_predicates(), P, TH)


def pose(dx: float = 0.0, dy: float = 0.0, lifted: tuple[int, ...] = ()) -> Measurement:
    """Neutral feet, body (and so the COM) shifted by (dx, dy); ``lifted`` feet in the air."""
    ref = Reference.neutral(P)
    ref.x, ref.y = dx, dy
    for leg in lifted:
        ref.feet[leg][2] += 0.02
    ref.invalidate()
    return ref.measurement()


def true(m: Measurement) -> set[str]:
    return {n for n, v in zip(EV.names, EV.values(m), strict=True) if v}


def test_start_pose_is_a_stable_four_legged_stance_in_neutral_posture() -> None:
    assert true(pose()) == {"p5", "p6", "p7", "p8", "p9", "p10"}


def test_contact_predicates_follow_the_margin() -> None:
    m = pose(-0.05, -0.05)  # COM towards legs 1,2,3 (away from leg 0)
    margin = stability_margin(m.com_xy, m.feet_xy((1, 2, 3)))
    assert margin > TH.contact_margin
    assert {"p1", "p5"} <= true(m)
    assert not {"p2", "p3", "p4"} & true(m)
    # a small shift: inside {1,2,3} but by less than the margin
    m2 = pose(-0.01, -0.01)
    assert 0 < stability_margin(m2.com_xy, m2.feet_xy((1, 2, 3))) < TH.contact_margin
    assert "p1" not in true(m2)


def test_lifted_foot_breaks_its_stances_only() -> None:
    m = pose(-0.05, -0.05, lifted=(0,))
    assert not m.contacts[0]
    t = true(m)
    assert "p1" in t and not {"p2", "p3", "p4", "p5"} & t


def test_thresholds_are_used() -> None:
    m = pose(-0.05, -0.05)
    loose = PredicateEvaluator(default_predicates(), P, dataclasses.replace(TH, contact_margin=0.2))
    assert not any(loose.values(m)[:5])


def test_posture_predicates() -> None:
    ref = Reference.neutral(P)
    m = ref.measurement()
    qn = P.neutral_joints()
    joints = list(m.joints)
    joints[2] = (qn[0] + 0.25, qn[1], qn[2])  # ½·0.25² = 0.031 > tol_leg, < tol_all
    m1 = dataclasses.replace(m, joints=tuple(joints))
    t = true(m1)
    assert "p8" not in t and {"p6", "p7", "p9", "p10"} <= t
    joints[1] = (qn[0] - 0.25, qn[1], qn[2])
    m2 = dataclasses.replace(m, joints=tuple(joints))
    assert not {"p7", "p8", "p10"} & true(m2)


def test_opposing_triangles_are_never_both_stable_and_three_implies_four() -> None:
    rng = np.random.default_rng(0)
    for _ in range(400):
        ref = Reference.neutral(P)
        for leg in range(4):
            ref.feet[leg][0] += float(rng.uniform(-0.04, 0.04))
            ref.feet[leg][1] += float(rng.uniform(-0.04, 0.04))
        ref.x, ref.y = (float(v) for v in rng.uniform(-0.07, 0.07, 2))
        ref.invalidate()
        if not ref.feasible():
            continue
        v = dict(zip(EV.names, EV.values(ref.measurement()), strict=True))
        assert not (v["p1"] and v["p3"]) and not (v["p2"] and v["p4"])
        if v["p1"] or v["p2"] or v["p3"] or v["p4"]:
            assert v["p5"]


def test_encoding_round_trip() -> None:
    vals = (True, False, True, True, False)
    assert decode(encode(vals), 5) == vals
    assert encode(vals) == 0b01101


def test_only_control_basis_predicates_are_accepted() -> None:
    from supervisor.ir import Predicate

    with pytest.raises(ValueError):
        PredicateEvaluator([Predicate("q", controller="path")], P, TH)
    with pytest.raises(ValueError):
        PredicateEvaluator([Predicate("q", controller="contact", inputs=("0", "1"))], P, TH)
    assert len(STANCES) == 5
