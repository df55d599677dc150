"""Predicates on constructed poses match their definitions."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from sim.controllers import STANCES, Goals
from sim.geometry import stability_margin
from sim.kinematics import Measurement, Reference
from sim.predicates import PredicateEvaluator, Thresholds, decode, encode, holds
from sim.robot import RobotParams
from sim.spec import quadruped_spec
from supervisor import load_spec
from tests.paths import SPECS

P = RobotParams()
TH = Thresholds()
EV = PredicateEvaluator(quadruped_spec().predicates, P, TH)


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
    strict = dataclasses.replace(TH, contact_margin=0.2, contact_margin_hold=0.2,
                                 contact_margin_all=0.19)
    loose = PredicateEvaluator(quadruped_spec().predicates, P, strict)
    assert not any(loose.values(m)[:5])


def test_thresholds_are_validated() -> None:
    with pytest.raises(ValueError, match="contact_margin_all"):
        Thresholds(contact_margin_all=0.015)  # above the hold margin: 3 ⇒ 4 could fail
    with pytest.raises(ValueError, match="contact_margin_hold"):
        Thresholds(contact_margin_hold=0.03)
    with pytest.raises(ValueError, match="posture_hold"):
        Thresholds(posture_hold=0.5)


def test_contact_hysteresis() -> None:
    # COM inside {1,2,3} by a margin between the hold and the strict threshold
    m = pose(-0.015, -0.015)
    margin = stability_margin(m.com_xy, m.feet_xy((1, 2, 3)))
    assert TH.contact_margin_hold < margin < TH.contact_margin
    bit = 1 << EV.names.index("p1")
    assert not EV.state(m) & bit  # no history: strict
    assert not EV.state(m, previous=0) & bit  # was false: must reach the strict margin
    assert EV.state(m, previous=bit) & bit  # was true: holds down to the hold margin
    inside = pose(-0.004, -0.004)
    assert stability_margin(inside.com_xy, inside.feet_xy((1, 2, 3))) < TH.contact_margin_hold
    assert not EV.state(inside, previous=bit) & bit


def test_a_holding_stance_tolerates_a_rocking_foot() -> None:
    m = pose(-0.05, -0.05)
    bit = 1 << EV.names.index("p1")
    feet = list(m.feet)
    contacts = list(m.contacts)
    rest = P.foot_height()
    for h, holds_if_true in ((0.004, True), (0.008, False)):
        feet[2] = (feet[2][0], feet[2][1], rest + h)  # foot 2 rocked up, no contact force
        contacts[2] = False
        rocked = dataclasses.replace(m, feet=tuple(feet), contacts=tuple(contacts))
        assert not EV.state(rocked) & bit  # p1 needs foot 2 down to become true
        assert bool(EV.state(rocked, previous=bit) & bit) == holds_if_true


def test_posture_hysteresis() -> None:
    m = Reference.neutral(P).measurement()
    qn = P.neutral_joints()
    joints = list(m.joints)
    joints[0] = (qn[0] + 0.22, qn[1], qn[2])  # ½·0.22² = 0.0242: above tol, below 1.5 tol
    m1 = dataclasses.replace(m, joints=tuple(joints))
    bit = 1 << EV.names.index("p6")
    assert TH.posture_tol_leg < 0.5 * 0.22**2 < TH.posture_tol_leg * TH.posture_hold
    assert not EV.state(m1) & bit
    assert EV.state(m1, previous=bit) & bit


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
        # whatever the history (hysteresis), the paper's domain holds with all feet down
        prev = int(rng.integers(1 << len(EV.names)))
        for previous in (None, prev, (1 << len(EV.names)) - 1):
            v = dict(zip(EV.names, EV.values(ref.measurement(), previous), strict=True))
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


@given(st.floats(-0.08, 0.08), st.floats(-0.08, 0.08), st.floats(-0.4, 0.4),
       st.lists(st.floats(-0.002, 0.012), min_size=4, max_size=4),
       st.lists(st.booleans(), min_size=4, max_size=4), st.integers(0, 2**10 - 1))
def test_state_is_every_rule_of_holds(dx: float, dy: float, dphi: float, lift: list[float],
                                      contact: list[bool], previous: int) -> None:
    """The one-pass bitmask equals :func:`holds` rule by rule, with and without history."""
    ref = Reference.neutral(P)
    ref.x, ref.y, ref.phi = dx, dy, dphi
    for leg in range(4):
        ref.feet[leg][2] += lift[leg]
    ref.invalidate()
    try:
        m = ref.measurement()
    except ValueError:  # out of reach
        return
    m = dataclasses.replace(m, contacts=tuple(contact))
    for prev in (None, previous):
        bits = 0 if prev is None else prev
        want = encode([holds(r, m, P, TH, bool(bits >> i & 1)) for i, r in enumerate(EV.rules)])
        assert EV.state(m, prev) == want


def _pose_with_margin_123(lo: float, hi: float) -> Measurement:
    """A pose whose COM lies inside stance {1,2,3} by a margin in (lo, hi) (oracle:
    :func:`stability_margin`)."""
    for d in np.linspace(0.0, 0.06, 6001):
        m = pose(-d, -d)
        if lo < stability_margin(m.com_xy, m.feet_xy((1, 2, 3))) < hi:
            return m
    raise AssertionError(f"no pose with a margin in ({lo}, {hi})")


P1 = 1 << EV.names.index("p1")


def test_latch_a_driven_stance_lost_during_the_motion_needs_its_strict_threshold() -> None:
    m = _pose_with_margin_123(TH.contact_margin_hold, TH.contact_margin)
    # the action drives p1 (in its frame): the last tick decides, as the ticks' trigger
    assert not EV.latch(m, start=P1, last=0, frame=P1) & P1  # lost on the way (a lift)
    assert EV.latch(m, start=P1, last=P1, frame=P1) & P1  # held throughout: hold threshold
    assert not EV.latch(m, start=0, last=0, frame=P1) & P1


def test_latch_a_stance_outside_the_frame_keeps_its_start_hysteresis() -> None:
    m = _pose_with_margin_123(TH.contact_margin_hold, TH.contact_margin)
    assert EV.latch(m, start=P1, last=0, frame=0) & P1  # a dip in passing does not latch
    assert not EV.latch(m, start=0, last=P1, frame=0) & P1


def test_latch_a_stance_outside_the_frame_rises_only_past_the_creep_allowance() -> None:
    strict, drift = TH.contact_margin, TH.frame_drift
    creep = _pose_with_margin_123(strict, strict + drift)
    assert EV.state(creep) & P1  # true on a fresh reading
    assert not EV.latch(creep, start=0, last=P1, frame=0) & P1
    assert EV.latch(creep, start=0, last=P1, frame=P1) & P1  # driven: the strict threshold
    clear = _pose_with_margin_123(strict + drift, strict + 2 * drift)
    assert EV.latch(clear, start=0, last=P1, frame=0) & P1


def test_latch_a_stance_outside_the_frame_falls_only_past_the_creep_allowance() -> None:
    hold, drift = TH.contact_margin_hold, TH.frame_drift
    crept = _pose_with_margin_123(hold - drift, hold)
    assert not EV.state(crept, previous=P1) & P1  # below the hold threshold on a reading
    assert EV.latch(crept, start=P1, last=0, frame=0) & P1  # not driven: kept
    assert not EV.latch(crept, start=P1, last=P1, frame=P1) & P1  # driven: lost
    gone = _pose_with_margin_123(hold - 2 * drift, hold - drift)
    assert not EV.latch(gone, start=P1, last=P1, frame=0) & P1
    # the triangle kept true implies the four-leg stance (the domain), with all feet down
    p5 = 1 << EV.names.index("p5")
    assert EV.latch(crept, start=P1 | p5, last=0, frame=p5) & p5


def test_thresholds_keep_the_four_leg_stance_below_a_crept_triangle() -> None:
    with pytest.raises(ValueError, match="frame_drift"):
        Thresholds(contact_margin_all=0.0105)


# ---- with stride goals: a single leg's posture predicate is its foot at its foothold -------
GOALS = Goals(stride=(0.04, 0.08))
EVS = PredicateEvaluator(quadruped_spec().predicates, P, TH, GOALS)


def strided(dx: float, dy: float, dphi: float, offsets: list[tuple[float, float]],
            contact: list[bool], stride: tuple[float, float] = (0.04, 0.08)
            ) -> Measurement | None:
    """Body at (dx, dy, dphi); each foot at its stride foothold (``stride``, front and rear;
    (0, 0): its neutral place) plus ``offsets[leg]`` (body frame, m), the rotation written
    out; None where a foot is out of reach."""
    ref = Reference.neutral(P)
    ref.x, ref.y, ref.phi = dx, dy, dphi
    c, s = np.cos(dphi), np.sin(dphi)
    for leg in range(4):
        nx, ny, _ = P.neutral_foot_body(leg)
        bx = nx + stride[0 if leg < 2 else 1] + offsets[leg][0]
        by = ny + offsets[leg][1]
        ref.feet[leg][0] = dx + c * bx - s * by
        ref.feet[leg][1] = dy + s * bx + c * by
    ref.invalidate()
    try:
        m = ref.measurement()
    except ValueError:
        return None
    return dataclasses.replace(m, contacts=tuple(contact))


offsets = st.lists(st.tuples(st.floats(-0.025, 0.025), st.floats(-0.025, 0.025)),
                   min_size=4, max_size=4)


@given(st.floats(-0.05, 0.05), st.floats(-0.05, 0.05), st.floats(-0.3, 0.3), offsets,
       st.lists(st.booleans(), min_size=4, max_size=4), st.integers(0, 2**10 - 1))
def test_stride_predicates_are_the_feet_at_their_footholds(
        dx: float, dy: float, dphi: float, off: list[tuple[float, float]],
        contact: list[bool], previous: int) -> None:
    """p6..p9 under stride goals against the offsets the feet were put at: true exactly when
    the foot is down within stride_tol (stride_tol × posture_hold while it holds); the
    one-pass state equals :func:`holds` on every rule."""
    _check_foot_predicates(EVS, ("p6", "p7", "p8", "p9"), dx, dy, dphi, off, contact,
                           previous, lambda held: TH.stride_tol * (TH.posture_hold
                                                                   if held else 1.0))


TH_TIGHT = Thresholds(stride_tol=0.005)
EVS_TIGHT = PredicateEvaluator(quadruped_spec().predicates, P, TH_TIGHT, GOALS)


@given(st.floats(-0.05, 0.05), st.floats(-0.05, 0.05), st.floats(-0.3, 0.3), offsets,
       st.lists(st.booleans(), min_size=4, max_size=4), st.integers(0, 2**10 - 1))
def test_a_tighter_stride_tolerance_is_the_one_the_predicates_read(
        dx: float, dy: float, dphi: float, off: list[tuple[float, float]],
        contact: list[bool], previous: int) -> None:
    """``Thresholds.stride_tol`` (``--stride-tol``) is what p6..p9 read: 5 mm, 7.5 mm while
    held, against the offsets the feet were put at."""
    _check_foot_predicates(EVS_TIGHT, ("p6", "p7", "p8", "p9"), dx, dy, dphi, off, contact,
                           previous, lambda held: 0.005 * (1.5 if held else 1.0), TH_TIGHT)


def _check_foot_predicates(ev: PredicateEvaluator, names: tuple[str, ...], dx: float,
                           dy: float, dphi: float, off: list[tuple[float, float]],
                           contact: list[bool], previous: int,
                           tolerance: Callable[[bool], float],
                           th: Thresholds = TH) -> None:
    """Each named foot predicate (leg order) is its foot down within ``tolerance(held)`` of
    where :func:`strided` put it from; the one-pass state equals :func:`holds`."""
    m = strided(dx, dy, dphi, off, contact)
    if m is None:
        return
    for prev in (None, previous):
        bits = 0 if prev is None else prev
        got = ev.state(m, prev)
        for leg, name in enumerate(names):
            i = ev.names.index(name)
            tol = tolerance(bool(bits >> i & 1))
            d = float(np.hypot(*off[leg]))
            if abs(d - tol) < 1e-9:
                continue
            assert bool(got >> i & 1) == (contact[leg] and d <= tol), (name, d, tol)
        want = encode([holds(r, m, P, th, bool(bits >> i & 1), GOALS)
                       for i, r in enumerate(ev.rules)])
        assert got == want


def test_stride_goals_leave_the_other_predicates_alone() -> None:
    """Stances and the all-legs posture read the same with and without stride goals."""
    m = pose(0.03, -0.02)
    keep = [n for n in EV.names if n not in ("p6", "p7", "p8", "p9")]
    a = dict(zip(EV.names, EV.values(m), strict=True))
    b = dict(zip(EVS.names, EVS.values(m), strict=True))
    assert {n: a[n] for n in keep} == {n: b[n] for n in keep}
    assert not any(b[n] for n in ("p6", "p7", "p8", "p9"))  # neutral feet: not at a stride


# ---- reach predicates: a foot within reach of its posture goal -----------------------------
WALK = load_spec(SPECS / "quadruped_walk.toml")
EVW = PredicateEvaluator(WALK.predicates, P, TH, GOALS)
EVW_PAPER = PredicateEvaluator(WALK.predicates, P, TH)
reach_offsets = st.lists(st.tuples(st.floats(-0.12, 0.05), st.floats(-0.03, 0.03)),
                         min_size=4, max_size=4)


@given(st.floats(-0.03, 0.03), st.floats(-0.03, 0.03), st.floats(-0.2, 0.2), reach_offsets,
       st.lists(st.booleans(), min_size=4, max_size=4), st.integers(0, 2**14 - 1))
def test_reach_predicates_are_the_feet_within_reach_of_their_posture_goals(
        dx: float, dy: float, dphi: float, off: list[tuple[float, float]],
        contact: list[bool], previous: int) -> None:
    """p11..p14 against the offsets the feet were put at from their stride footholds: true
    exactly when the foot is down within reach_tol (reach_hold while it holds); the
    one-pass state equals :func:`holds` on every rule."""
    _check_foot_predicates(EVW, ("p11", "p12", "p13", "p14"), dx, dy, dphi, off, contact,
                           previous, lambda held: TH.reach_hold if held else TH.reach_tol)


def test_reach_without_stride_goals_is_measured_from_the_neutral_place() -> None:
    """Oracle: the body moved by d with the feet left where they are puts every foot d
    from its neutral place (body frame)."""
    names = ("p11", "p12", "p13", "p14")
    for d, within in ((TH.reach_tol - 0.005, True), (TH.reach_tol + 0.005, False)):
        m = pose(d, 0.0)
        got = dict(zip(EVW_PAPER.names, EVW_PAPER.values(m), strict=True))
        assert all(got[n] is within for n in names), (d, got)
    lifted = dict(zip(EVW_PAPER.names, EVW_PAPER.values(pose(lifted=(2,))), strict=True))
    assert not lifted["p13"] and lifted["p11"]  # a lifted foot is not within reach


def test_reach_predicates_are_of_one_leg_and_their_thresholds_are_checked() -> None:
    from supervisor.ir import Predicate

    with pytest.raises(ValueError, match="one leg"):
        PredicateEvaluator([Predicate("q", controller="reach", inputs=("0", "1"))], P, TH)
    with pytest.raises(ValueError, match="reach_tol"):
        Thresholds(reach_tol=0.01)  # below a held stride foothold: p6 would not imply p11
    with pytest.raises(ValueError, match="reach_hold"):
        Thresholds(reach_tol=0.08, reach_hold=0.07)


# ---- the lift margin: a stance that holds at the end of a body motion can carry a swing ----
LIFT = Thresholds(contact_margin_lift=0.016)
EVL = PredicateEvaluator(quadruped_spec().predicates, P, LIFT)


def test_lift_margin_a_driven_stance_needs_it_at_the_end() -> None:
    band = _pose_with_margin_123(LIFT.contact_margin_hold, 0.016)
    ok = _pose_with_margin_123(0.016, LIFT.contact_margin)
    # driven and held at the last tick: kept at the hold threshold without the option ...
    assert EV.latch(band, start=P1, last=P1, frame=P1) & P1
    # ... and only from the lift margin with it
    assert not EVL.latch(band, start=P1, last=P1, frame=P1) & P1
    assert EVL.latch(ok, start=P1, last=P1, frame=P1) & P1
    # the ticks keep the hold threshold: a stance held during a motion is not lost there
    assert EVL.state(band, previous=P1) & P1
    # a stance outside the frame (its free leg's own swing) keeps the frame-drift rule
    assert EVL.latch(band, start=P1, last=P1, frame=0) & P1


def test_lift_margin_is_the_swing_guard_and_is_checked() -> None:
    from sim.env import QuadrupedDedsEnv

    env = QuadrupedDedsEnv(backend="kinematic", thresholds=Thresholds(contact_margin_lift=0.013))
    try:
        assert env.control.support_margin == 0.013
    finally:
        env.close()
    for bad in (0.005, 0.025):
        with pytest.raises(ValueError, match="contact_margin_lift"):
            Thresholds(contact_margin_lift=bad)


# ---- with follow goals: a single leg's posture predicate is its foot at its offset from the
# foot it follows ----------------------------------------------------------------------------
FOLLOW = Goals(follow=0.06)
EVF = PredicateEvaluator(quadruped_spec().predicates, P, TH, FOLLOW)
#: each leg's lead foot and its offset from it (body frame, m), written out from the crawl's
#: order 3, 0, 2, 1 and the neutral stance: leg 3 steps the stride ahead of its place
A = P.neutral_foot_body(0)[0]
LEADS = {0: (3, 2 * A, 0.0), 2: (0, -2 * A, -2 * A), 1: (2, 2 * A, 0.0),
         3: (1, 0.06 - 2 * A, 2 * A)}


@given(st.floats(-0.05, 0.05), st.floats(-0.05, 0.05), st.floats(-0.3, 0.3),
       st.lists(st.tuples(st.floats(-0.03, 0.03), st.floats(-0.03, 0.03)), min_size=4,
                max_size=4),
       st.lists(st.booleans(), min_size=4, max_size=4), st.integers(0, 2**10 - 1))
def test_follow_predicates_are_the_feet_at_their_offsets_from_their_leads(
        dx: float, dy: float, dphi: float, jitter: list[tuple[float, float]],
        contact: list[bool], previous: int) -> None:
    """p6..p9 under follow goals against the feet's offsets from their lead feet, computed
    here from the placed feet: true exactly when both feet are down and the offset is
    within stride_tol of the crawl's (× posture_hold while held); the one-pass state equals
    :func:`holds` on every rule."""
    m = strided(dx, dy, dphi, jitter, contact, stride=(0.0, 0.0))
    if m is None:
        return
    for prev in (None, previous):
        bits = 0 if prev is None else prev
        got = EVF.state(m, prev)
        for leg in range(4):
            lead, ox, oy = LEADS[leg]
            i = EVF.names.index(f"p{6 + leg}")
            tol = TH.stride_tol * (TH.posture_hold if bits >> i & 1 else 1.0)
            # the offset in the body frame, from the jitters the feet were placed with
            ex = (P.neutral_foot_body(leg)[0] + jitter[leg][0]
                  - P.neutral_foot_body(lead)[0] - jitter[lead][0]) - ox
            ey = (P.neutral_foot_body(leg)[1] + jitter[leg][1]
                  - P.neutral_foot_body(lead)[1] - jitter[lead][1]) - oy
            d = float(np.hypot(ex, ey))
            if abs(d - tol) < 1e-9:
                continue
            want = contact[leg] and contact[lead] and d <= tol
            assert bool(got >> i & 1) == want, (leg, d, tol)
        assert got == encode([holds(r, m, P, TH, bool(bits >> i & 1), FOLLOW)
                              for i, r in enumerate(EVF.rules)])


def test_the_neutral_stance_holds_every_follow_offset_but_leg_3s() -> None:
    """From the neutral stance each foot stands at its offset from its lead but foot 3,
    which the stride puts 60 mm ahead: p6, p7, p8 hold, p9 does not."""
    m = Reference.neutral(P).measurement()
    b = dict(zip(EVF.names, decode(EVF.state(m), len(EVF.names)), strict=True))
    assert (b["p6"], b["p7"], b["p8"], b["p9"]) == (True, True, True, False)


def test_follow_goals_have_no_reach_predicates() -> None:
    walk = load_spec(SPECS / "quadruped_walk.toml")
    with pytest.raises(ValueError, match="follow goals"):
        PredicateEvaluator(walk.predicates, P, TH, FOLLOW)
