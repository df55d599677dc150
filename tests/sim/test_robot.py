"""Robot geometry: IK/FK round trip, Jacobians, URDF against PyBullet."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from sim.errors import IKError
from sim.kinematics import Measurement, Reach, Reference
from sim.robot import (
    RobotParams,
    com_body,
    com_body_of_links,
    leg_fk,
    leg_ik,
    leg_ik_gradient,
    leg_jacobian,
)
from sim.urdf import urdf

P = RobotParams()


def test_mass_and_size_match_the_paper_robot() -> None:
    assert P.total_mass == pytest.approx(1.6)
    q = P.neutral_joints()
    top = P.stand_height + P.femur * math.sin(q[1]) + P.link_radius
    assert 0.15 < top < 0.25


@pytest.mark.parametrize("leg", range(4))
def test_ik_fk_round_trip(leg: int) -> None:
    rng = np.random.default_rng(leg)
    reach = Reach()
    n = 0
    while n < 200:
        r = rng.uniform(reach.r_min, reach.r_max)
        a = P.mount_angle(leg) + rng.uniform(-reach.yaw_max, reach.yaw_max)
        hx, hy = P.hip_position(leg)
        z = rng.uniform(-0.095, -0.05)
        target = (hx + r * math.cos(a), hy + r * math.sin(a), z)
        q = leg_ik(P, leg, target)
        assert np.allclose(leg_fk(P, leg, q), target, atol=1e-9)
        n += 1


@pytest.mark.parametrize("leg", range(4))
def test_fk_ik_round_trip_on_joint_samples(leg: int) -> None:
    rng = np.random.default_rng(10 + leg)
    for _ in range(200):
        q = (rng.uniform(-0.8, 0.8), rng.uniform(-0.2, 1.0), rng.uniform(-2.5, -0.5))
        p = leg_fk(P, leg, q)
        assert np.allclose(leg_ik(P, leg, p), q, atol=1e-9)


def test_ik_rejects_unreachable() -> None:
    with pytest.raises(IKError):
        leg_ik(P, 0, (0.6, 0.6, -0.09))


@pytest.mark.parametrize("leg", range(4))
def test_jacobians_match_finite_differences(leg: int) -> None:
    q = (0.2, 0.5, -1.9)
    jac = leg_jacobian(P, leg, q)
    h = 1e-6
    for k in range(3):
        dq = list(q)
        dq[k] += h
        fd = (np.array(leg_fk(P, leg, tuple(dq))) - np.array(leg_fk(P, leg, q))) / h  # type: ignore[arg-type]
        assert np.allclose(jac[:, k], fd, atol=1e-5)
    grad = np.array(leg_ik_gradient(P, leg, q))
    assert np.allclose(grad, np.linalg.inv(jac)[:, :2], atol=1e-9)


def test_urdf_matches_model_kinematics_and_com() -> None:
    pb = pytest.importorskip("pybullet")
    from sim.physics import urdf_path

    assert "<robot" in urdf(P)
    cid = pb.connect(pb.DIRECT)
    try:
        rob = pb.loadURDF(
            urdf_path(P),
            (0, 0, 0.5),
            useFixedBase=True,
            flags=pb.URDF_USE_INERTIA_FROM_FILE,
            physicsClientId=cid,
        )
        assert pb.getNumJoints(rob, physicsClientId=cid) == 16
        rng = np.random.default_rng(3)
        joints = tuple(
            (rng.uniform(-0.5, 0.5), rng.uniform(0, 1), rng.uniform(-2.4, -1)) for _ in range(4)
        )
        for leg in range(4):
            for j in range(3):
                pb.resetJointState(rob, 4 * leg + j, joints[leg][j], physicsClientId=cid)
        # a fixed base reports mass 0: take the body's from the parameters
        masses = [P.body_mass] + [
            pb.getDynamicsInfo(rob, k, physicsClientId=cid)[0] for k in range(16)
        ]
        states = pb.getLinkStates(
            rob, list(range(16)), computeForwardKinematics=True, physicsClientId=cid
        )
        for leg in range(4):
            foot = states[4 * leg + 3][0]
            model = leg_fk(P, leg, joints[leg])
            assert np.allclose(foot, (model[0], model[1], model[2] + 0.5), atol=1e-6)
        com = np.array([0.0, 0.0, 0.5]) * masses[0]
        for k in range(16):
            com += masses[k + 1] * np.array(states[k][0])
        com /= sum(masses)
        cx, cy, cz = com_body(P, joints)
        assert np.allclose(com, (cx, cy, cz + 0.5), atol=1e-6)
    finally:
        pb.disconnect(cid)


def test_neutral_reference_is_consistent() -> None:
    ref = Reference.neutral(P, 0.1, -0.2, 0.3)
    for leg in range(4):
        assert np.allclose(ref.joints(leg), P.neutral_joints(), atol=1e-9)
    m = ref.measurement()
    assert all(m.contacts)


def test_ik_takes_a_barely_overstretched_foot_as_the_stretched_leg() -> None:
    from sim.robot import IK_STRETCH_SLACK, planar_ik

    p = RobotParams()
    z = -0.09
    full = math.sqrt((p.femur + p.tibia) ** 2 - z * z) + p.coxa
    q = planar_ik(p, full + 0.5 * IK_STRETCH_SLACK, z)
    assert abs(q[2]) < 1e-6  # knee straight
    with pytest.raises(IKError):
        planar_ik(p, full + 2 * IK_STRETCH_SLACK, z)


def _moved(m: Measurement, dx: float, dy: float, ang: float, feet: bool = True) -> Measurement:
    """The measurement of a robot slipped rigidly by (dx, dy) and ``ang`` about the origin
    (the feet too unless ``feet`` is False: then only the body moved - the legs sagged)."""
    c, s = math.cos(ang), math.sin(ang)

    def tf(x: float, y: float) -> tuple[float, float]:
        return c * x - s * y + dx, s * x + c * y + dy

    bx, by = tf(m.body[0], m.body[1])
    new_feet = tuple((*tf(f[0], f[1]), f[2]) for f in m.feet) if feet else m.feet
    return replace(m, body=(bx, by, m.body[2]), yaw=m.yaw + ang, feet=new_feet)


def test_resync_follows_a_rigid_slip_and_keeps_the_leg_geometry() -> None:
    ref = Reference.neutral(P, 0.01, -0.02, 0.3)
    m = _moved(ref.measurement(), 0.003, -0.002, 0.01)
    out = ref.resynced(m, tol=0.005)
    assert math.hypot(out.x - m.body[0], out.y - m.body[1]) < 1e-9
    assert out.phi == pytest.approx(m.yaw, abs=1e-9)
    for leg in range(4):
        assert out.feet[leg][:2] == pytest.approx(list(m.feet[leg][:2]), abs=1e-9)
        assert out.foot_body(leg) == pytest.approx(ref.foot_body(leg), abs=1e-9)


def test_resync_keeps_the_command_when_only_the_body_sagged() -> None:
    # the loaded legs' position error shows as a body offset with the feet where they
    # were commanded: re-reading the body would move the command (the ratchet)
    ref = Reference.neutral(P)
    m = _moved(ref.measurement(), 0.001, 0.0005, 0.002, feet=False)
    out = ref.resynced(m, tol=0.005)
    assert (out.x, out.y, out.phi) == pytest.approx((ref.x, ref.y, ref.phi), abs=1e-12)
    assert out.feet == ref.feet


def test_resync_takes_a_displaced_foot_and_a_disturbed_body_as_measured() -> None:
    ref = Reference.neutral(P)
    m = ref.measurement()
    feet = list(m.feet)
    feet[2] = (feet[2][0] + 0.02, feet[2][1], feet[2][2])
    out = ref.resynced(replace(m, feet=tuple(feet)), tol=0.005)
    assert out.feet[2][:2] == pytest.approx(list(feet[2][:2]), abs=1e-9)
    # the other three feet agree with the command: no slip, body and feet stay
    assert (out.x, out.y, out.phi) == pytest.approx((ref.x, ref.y, ref.phi), abs=1e-9)
    for leg in (0, 1, 3):
        assert out.feet[leg][:2] == pytest.approx(ref.feet[leg][:2], abs=1e-9)
    far = _moved(m, 0.05, 0.0, 0.0, feet=False)  # body 5 cm from where the feet say
    full = ref.resynced(far, tol=0.005)
    assert (full.x, full.y) == pytest.approx((far.body[0], far.body[1]))


#: joint angles of all four legs, within (and a little beyond) the joint limits
_JOINTS4 = st.lists(
    st.tuples(st.floats(-1.0, 1.0), st.floats(-0.9, 1.5), st.floats(-2.7, -0.15)),
    min_size=4,
    max_size=4,
)
#: a body pose near the origin and four planar foot positions around it
_POSE_AND_FEET = (
    st.floats(-0.05, 0.05), st.floats(-0.05, 0.05), st.floats(-3.2, 3.2),
    st.lists(st.tuples(st.floats(-0.3, 0.3), st.floats(-0.3, 0.3)), min_size=4, max_size=4),
)


@given(_JOINTS4)
def test_com_body_is_exactly_the_sum_over_the_link_centres(
        joints: list[tuple[float, float, float]]) -> None:
    # the written-out sums must keep the link-by-link order: trajectories depend on the bits
    assert com_body(P, tuple(joints)) == com_body_of_links(P, tuple(joints))


@given(
    st.integers(0, 3),
    st.floats(-0.02, 0.02),
    st.floats(-0.02, 0.02),
    st.floats(-0.03, 0.03),
    st.floats(-0.2, 0.2),
)
def test_cached_kinematics_equal_fresh_ones_after_any_step(
    leg: int, dx: float, dy: float, dxy: float, dphi: float
) -> None:
    from sim.motion import apply_step

    ref = Reference.neutral(P, 0.01, -0.02, 0.3)
    ref.com()  # fill the caches
    d = np.zeros(11)
    d[3 + 2 * leg], d[4 + 2 * leg] = dx, dy  # one foot
    d[0] = dxy if leg % 2 else 0.0  # sometimes the body too
    d[2] = dphi if leg > 1 else 0.0
    apply_step(ref, d)
    fresh = Reference(P, ref.x, ref.y, ref.phi, [list(f) for f in ref.feet], ref.z)
    assert ref.all_joints() == fresh.all_joints()
    assert ref.com() == fresh.com()


@given(st.integers(0, 3), st.sampled_from([0, 1, 2]), st.floats(1e-6, 1e-2), st.floats(-0.2, 0.2))
def test_a_memoised_body_move_is_that_of_its_own_pose(
    leg: int, axis: int, delta: float, dphi: float
) -> None:
    import sim.motion as act

    d = np.zeros(11)
    d[2] = dphi
    a = Reference.neutral(P, 0.01, -0.02, 0.3)
    b = Reference.neutral(P, 0.01, -0.02, 0.3)
    b.feet[leg][axis] += delta  # another pose, one coordinate apart
    b.invalidate()
    act.MOVED.clear()
    want = act.moved_body(b, d)
    act.MOVED.clear()
    act.moved_body(a, d)  # remembered
    assert act.moved_body(b, d) == want


_foot = st.tuples(st.floats(-0.35, 0.35), st.floats(-0.35, 0.35), st.floats(-0.2, 0.05))


@given(st.integers(0, 3), _foot)
def test_written_out_ik_is_leg_ik_bit_for_bit(leg: int,
                                              foot: tuple[float, float, float]) -> None:
    from sim.kinematics import _leg_ik_xyz

    try:
        want = leg_ik(P, leg, foot)
    except IKError:
        with pytest.raises(IKError):
            _leg_ik_xyz(P, leg, *foot)
        return
    assert _leg_ik_xyz(P, leg, *foot) == want


@given(*_POSE_AND_FEET)
def test_written_out_reach_violations_are_reach_violations(
    x: float, y: float, phi: float, feet: list[tuple[float, float]]
) -> None:
    from sim.motion import foot_violations

    ref = Reference(P, x, y, phi, [[fx, fy, P.foot_height()] for fx, fy in feet])
    reach = Reach()
    want: list[float] = []
    for i in range(4):
        want.extend(reach.violations(P, i, ref.world_to_body((feet[i][0], feet[i][1]))))
    assert foot_violations(reach, P, ref.feet, x, y, phi) == want

    class Wider(Reach):  # a subclass keeps its own region
        def violations(self, p: RobotParams, leg: int,
                       xy: tuple[float, float]) -> tuple[float, float]:
            return (float(leg), 1.0)

    assert foot_violations(Wider(), P, ref.feet, x, y, phi) == [0.0, 1.0, 1.0, 1.0,
                                                                  2.0, 1.0, 3.0, 1.0]


@given(*_POSE_AND_FEET)
def test_cached_com_is_the_frame_change_of_com_body(
    x: float, y: float, phi: float, feet: list[tuple[float, float]]
) -> None:
    ref = Reference(P, x, y, phi, [[fx, fy, P.foot_height()] for fx, fy in feet])
    try:
        joints = tuple(leg_ik(P, leg, ref.foot_body(leg)) for leg in range(4))
    except IKError:
        return
    cx, cy, cz = com_body(P, joints)
    wx, wy = ref.body_to_world((cx, cy))
    assert ref.com() == (wx, wy, ref.z + cz)
    assert all(ref.ground_joints(leg) == leg_ik(P, leg, ref.ground_foot_body(leg))
               for leg in range(4))


@given(st.floats(-0.02, 0.02), st.floats(-0.02, 0.02), st.floats(-0.3, 0.3))
def test_com_at_another_body_pose_is_that_pose_com(dx: float, dy: float, dphi: float) -> None:
    ref = Reference.neutral(P, 0.01, -0.02, 0.3)
    before = ref.com()
    moved = Reference(P, ref.x + dx, ref.y + dy, ref.phi + dphi, [list(f) for f in ref.feet],
                      ref.z)
    try:
        want = moved.com_xy()
    except IKError:
        with pytest.raises(IKError):
            ref.com_xy_at(moved.x, moved.y, moved.phi)
        return
    assert ref.com_xy_at(moved.x, moved.y, moved.phi) == want
    assert ref.com() == before and ref._com is not None  # the reference is untouched


@given(_JOINTS4)
def test_com_body_xy_is_com_body_without_z(joints: list[tuple[float, float, float]]) -> None:
    from sim.robot import com_body_xy

    assert com_body_xy(P, tuple(joints)) == com_body(P, tuple(joints))[:2]
