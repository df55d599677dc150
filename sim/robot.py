"""The quadruped: geometry in one dataclass, URDF generated from it, analytic leg kinematics.

Frames. World: x forward, y left, z up, ground plane at z = 0. Body frame: origin at the
geometric centre of the body plate, same axes as the world when the body yaw is 0.
Legs are numbered cyclically around the body (clockwise seen from above):

    0 front-left   (+x, +y)        1 front-right  (+x, -y)
    3 back-left    (-x, +y)        2 back-right   (-x, -y)

so the support triangles {1,2,3}/{0,1,3} and {0,2,3}/{0,1,2} share a diagonal.

Each leg has three revolute joints: hip yaw (about body z), hip pitch and knee (both about
the horizontal axis perpendicular to the leg's plane; positive angles raise the distal
link). In the leg plane a foot at horizontal distance ``r`` from the yaw axis and height
``z`` below the hip satisfies::

    r = coxa + femur cos(q2) + tibia cos(q2 + q3)
    z =        femur sin(q2) + tibia sin(q2 + q3)

The knee is kept "up" (q3 < 0, the spider posture of the paper's robot "Thing").
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from sim.errors import IKError

N_LEGS = 4


LEG_NAMES: tuple[str, ...] = ("front_left", "front_right", "back_right", "back_left")


#: Signs of the hip mount point (x, y) of each leg in the body frame.
LEG_SIGNS: tuple[tuple[int, int], ...] = ((1, 1), (1, -1), (-1, -1), (-1, 1))


FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class JointLimits:
    """Joint limits in radians for one leg (identical for all four)."""

    yaw: tuple[float, float] = (-1.05, 1.05)
    pitch: tuple[float, float] = (-0.9, 1.5)
    knee: tuple[float, float] = (-2.7, -0.15)

    def as_tuple(self) -> tuple[tuple[float, float], ...]:
        return (self.yaw, self.pitch, self.knee)


@dataclass(frozen=True)
class RobotParams:
    """Every number that defines the robot. Lengths in m, masses in kg.

    Defaults give a robot in the spirit of "Thing": 1.6 kg, about 0.2 m tall with the knees
    up, feet placed on a circle of radius ~0.21 m around the body.
    """

    body_size: tuple[float, float, float] = (0.14, 0.14, 0.035)
    body_mass: float = 0.796
    hip_offset: float = 0.06  # |x| = |y| of each hip yaw axis in the body frame
    coxa: float = 0.035
    femur: float = 0.11
    tibia: float = 0.15
    foot_radius: float = 0.012
    coxa_mass: float = 0.04
    femur_mass: float = 0.08
    tibia_mass: float = 0.08
    foot_mass: float = 0.001
    link_radius: float = 0.01
    limits: JointLimits = field(default_factory=JointLimits)
    max_torque: float = 4.0  # N m, per joint
    max_joint_velocity: float = 6.0  # rad/s
    stand_height: float = 0.10  # hip-axis (= body centre) height above ground
    neutral_reach: float = 0.13  # horizontal distance yaw axis -> foot in the neutral posture
    foot_friction: float = 1.0

    # ---- derived geometry -------------------------------------------------------------
    @property
    def total_mass(self) -> float:
        return self.body_mass + N_LEGS * (
            self.coxa_mass + self.femur_mass + self.tibia_mass + self.foot_mass
        )

    @cached_property
    def _mounts(self) -> tuple[float, ...]:
        return tuple(math.atan2(sy, sx) for sx, sy in LEG_SIGNS)

    @cached_property
    def _mount_cs(self) -> tuple[tuple[float, float], ...]:
        return tuple((math.cos(a), math.sin(a)) for a in self._mounts)

    @cached_property
    def _hips(self) -> tuple[tuple[float, float], ...]:
        return tuple((sx * self.hip_offset, sy * self.hip_offset) for sx, sy in LEG_SIGNS)

    def mount_angle(self, leg: int) -> float:
        """Direction (rad, body frame) in which leg ``leg`` points at zero hip yaw."""
        return self._mounts[leg]

    def hip_position(self, leg: int) -> tuple[float, float]:
        """Hip yaw axis (x, y) in the body frame."""
        return self._hips[leg]

    def foot_height(self) -> float:
        """Height of the foot sphere's centre when it touches flat ground."""
        return self.foot_radius

    def neutral_foot_body(self, leg: int) -> tuple[float, float, float]:
        """Foot centre (body frame) in the neutral posture at the nominal stand height."""
        hx, hy = self.hip_position(leg)
        a = self.mount_angle(leg)
        return (
            hx + self.neutral_reach * math.cos(a),
            hy + self.neutral_reach * math.sin(a),
            self.foot_height() - self.stand_height,
        )

    def neutral_joints(self) -> tuple[float, float, float]:
        """Joint angles (yaw, pitch, knee) of the neutral posture (same for every leg)."""
        return self._neutral

    @cached_property
    def _neutral(self) -> tuple[float, float, float]:
        return planar_ik(self, self.neutral_reach, self.foot_height() - self.stand_height)


# ---- leg kinematics (pure float math: 3-vectors are faster without numpy) --------------
#: a foot at most this far (m) beyond the stretched leg is taken as the stretched leg: the
#: *measured* foot of a leg at its knee limit exceeds the rigid model's reach by ~0.1 mm
IK_STRETCH_SLACK = 0.003


#: damping (m²) of the inverse planar Jacobian; ~1 % of its determinant at the knee limit
IK_DAMPING = 2e-5


def planar_ik(p: RobotParams, r: float, z: float) -> tuple[float, float, float]:
    """Joint angles with zero yaw for a foot at (r, z) in the leg plane (knee up)."""
    u = r - p.coxa
    d2 = u * u + z * z
    l1, l2 = p.femur, p.tibia
    c3 = (d2 - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
    if c3 < -1.0 - 1e-9 or (c3 > 1.0 + 1e-9 and math.sqrt(d2) > l1 + l2 + IK_STRETCH_SLACK):
        raise IKError(f"foot at r={r:.4f} z={z:.4f} is out of reach")
    c3 = min(1.0, max(-1.0, c3))
    q3 = -math.acos(c3)  # knee up
    q2 = math.atan2(z, u) - math.atan2(l2 * math.sin(q3), l1 + l2 * math.cos(q3))
    return (0.0, q2, q3)


def leg_ik(
    p: RobotParams, leg: int, foot_body: tuple[float, float, float]
) -> tuple[float, float, float]:
    """Analytic inverse kinematics: foot centre in the body frame -> (yaw, pitch, knee)."""
    hx, hy = p._hips[leg]
    dx, dy, dz = foot_body[0] - hx, foot_body[1] - hy, foot_body[2]
    ca, sa = p._mount_cs[leg]
    lx, ly = ca * dx + sa * dy, -sa * dx + ca * dy  # leg-mount frame
    q1 = math.atan2(ly, lx)
    r = math.hypot(lx, ly)
    _, q2, q3 = planar_ik(p, r, dz)
    return (q1, q2, q3)


def leg_fk(p: RobotParams, leg: int, q: tuple[float, float, float]) -> tuple[float, float, float]:
    """Forward kinematics: (yaw, pitch, knee) -> foot centre in the body frame."""
    q1, q2, q3 = q
    r = p.coxa + p.femur * math.cos(q2) + p.tibia * math.cos(q2 + q3)
    z = p.femur * math.sin(q2) + p.tibia * math.sin(q2 + q3)
    a = p.mount_angle(leg) + q1
    hx, hy = p.hip_position(leg)
    return (hx + r * math.cos(a), hy + r * math.sin(a), z)


def leg_jacobian(p: RobotParams, leg: int, q: tuple[float, float, float]) -> FloatArray:
    """d(foot_body)/dq, a 3x3 matrix (columns: yaw, pitch, knee)."""
    q1, q2, q3 = q
    r = p.coxa + p.femur * math.cos(q2) + p.tibia * math.cos(q2 + q3)
    dr2 = -p.femur * math.sin(q2) - p.tibia * math.sin(q2 + q3)
    dr3 = -p.tibia * math.sin(q2 + q3)
    dz2 = p.femur * math.cos(q2) + p.tibia * math.cos(q2 + q3)
    dz3 = p.tibia * math.cos(q2 + q3)
    a = p.mount_angle(leg) + q1
    ca, sa = math.cos(a), math.sin(a)
    return np.array(
        [
            [-r * sa, dr2 * ca, dr3 * ca],
            [r * ca, dr2 * sa, dr3 * sa],
            [0.0, dz2, dz3],
        ]
    )


def leg_ik_gradient(
    p: RobotParams, leg: int, q: tuple[float, float, float]
) -> tuple[tuple[float, float], tuple[float, float], tuple[float, float]]:
    """d(yaw, pitch, knee)/d(foot_body_x, foot_body_y) at fixed foot height (rows per joint).

    The yaw follows the foot's bearing, pitch and knee the horizontal reach ``r`` through
    the inverse of the planar two-link Jacobian.
    """
    q1, q2, q3 = q
    a = p.mount_angle(leg) + q1
    ca, sa = math.cos(a), math.sin(a)
    r = p.coxa + p.femur * math.cos(q2) + p.tibia * math.cos(q2 + q3)
    # planar Jacobian d(r, z)/d(q2, q3)
    j11 = -p.femur * math.sin(q2) - p.tibia * math.sin(q2 + q3)
    j12 = -p.tibia * math.sin(q2 + q3)
    j21 = p.femur * math.cos(q2) + p.tibia * math.cos(q2 + q3)
    j22 = p.tibia * math.cos(q2 + q3)
    det = j11 * j22 - j12 * j21
    # inverse column for r: d(q2, q3)/dr = (j22, -j21) / det, damped (det / (det² + λ²))
    # so that a stretched leg (det -> 0, a measured foot at the knee limit) stays finite
    inv = det / (det * det + IK_DAMPING**2)
    dq2dr, dq3dr = j22 * inv, -j21 * inv
    return (
        (-sa / r, ca / r),
        (dq2dr * ca, dq2dr * sa),
        (dq3dr * ca, dq3dr * sa),
    )


def leg_link_coms(
    p: RobotParams, leg: int, q: tuple[float, float, float]
) -> tuple[tuple[float, float, float], ...]:
    """Centres of mass (body frame) of coxa, femur, tibia (link midpoints) and the foot."""
    q1, q2, q3 = q
    a = p.mount_angle(leg) + q1
    ca, sa = math.cos(a), math.sin(a)
    hx, hy = p.hip_position(leg)
    knee_r = p.coxa + p.femur * math.cos(q2)
    knee_z = p.femur * math.sin(q2)
    pts = (
        (0.5 * p.coxa, 0.0),
        (p.coxa + 0.5 * p.femur * math.cos(q2), 0.5 * p.femur * math.sin(q2)),
        (knee_r + 0.5 * p.tibia * math.cos(q2 + q3), knee_z + 0.5 * p.tibia * math.sin(q2 + q3)),
        (knee_r + p.tibia * math.cos(q2 + q3), knee_z + p.tibia * math.sin(q2 + q3)),
    )
    return tuple((hx + r * ca, hy + r * sa, z) for r, z in pts)


def com_body(
    p: RobotParams, joints: tuple[tuple[float, float, float], ...]
) -> tuple[float, float, float]:
    """Whole-robot centre of mass in the body frame for the given joint angles of 4 legs.

    The same sums as over :func:`leg_link_coms` (body at the origin; coxa, femur, tibia and
    foot of each leg in turn), written out: it is the innermost loop of the controllers.
    """
    m0, m1, m2, m3 = p.coxa_mass, p.femur_mass, p.tibia_mass, p.foot_mass
    coxa, femur, tibia = p.coxa, p.femur, p.tibia
    r0 = 0.5 * coxa
    hf, ht = 0.5 * femur, 0.5 * tibia
    mounts, hips = p._mounts, p._hips
    cos, sin = math.cos, math.sin
    sx = sy = sz = 0.0
    for leg in range(N_LEGS):
        q1, q2, q3 = joints[leg]
        a = mounts[leg] + q1
        ca, sa = cos(a), sin(a)
        hx, hy = hips[leg]
        c2, s2, c23, s23 = cos(q2), sin(q2), cos(q2 + q3), sin(q2 + q3)
        knee_r = coxa + femur * c2
        knee_z = femur * s2
        r1, z1 = coxa + hf * c2, hf * s2
        r2, z2 = knee_r + ht * c23, knee_z + ht * s23
        r3, z3 = knee_r + tibia * c23, knee_z + tibia * s23
        sx += m0 * (hx + r0 * ca)
        sy += m0 * (hy + r0 * sa)
        sz += m0 * 0.0
        sx += m1 * (hx + r1 * ca)
        sy += m1 * (hy + r1 * sa)
        sz += m1 * z1
        sx += m2 * (hx + r2 * ca)
        sy += m2 * (hy + r2 * sa)
        sz += m2 * z2
        sx += m3 * (hx + r3 * ca)
        sy += m3 * (hy + r3 * sa)
        sz += m3 * z3
    mt = p.total_mass
    return (sx / mt, sy / mt, sz / mt)


def com_body_xy(
    p: RobotParams, joints: tuple[tuple[float, float, float], ...]
) -> tuple[float, float]:
    """The x, y of :func:`com_body` (the same sums in the same order; the z sums left out
    for the COM-fixed body move, which needs only the ground projection)."""
    m0, m1, m2, m3 = p.coxa_mass, p.femur_mass, p.tibia_mass, p.foot_mass
    coxa, femur, tibia = p.coxa, p.femur, p.tibia
    r0 = 0.5 * coxa
    hf, ht = 0.5 * femur, 0.5 * tibia
    mounts, hips = p._mounts, p._hips
    cos, sin = math.cos, math.sin
    sx = sy = 0.0
    for leg in range(N_LEGS):
        q1, q2, q3 = joints[leg]
        a = mounts[leg] + q1
        ca, sa = cos(a), sin(a)
        hx, hy = hips[leg]
        c2, c23 = cos(q2), cos(q2 + q3)
        knee_r = coxa + femur * c2
        r1 = coxa + hf * c2
        r2 = knee_r + ht * c23
        r3 = knee_r + tibia * c23
        sx += m0 * (hx + r0 * ca)
        sy += m0 * (hy + r0 * sa)
        sx += m1 * (hx + r1 * ca)
        sy += m1 * (hy + r1 * sa)
        sx += m2 * (hx + r2 * ca)
        sy += m2 * (hy + r2 * sa)
        sx += m3 * (hx + r3 * ca)
        sy += m3 * (hy + r3 * sa)
    mt = p.total_mass
    return (sx / mt, sy / mt)


def com_body_of_links(
    p: RobotParams, joints: tuple[tuple[float, float, float], ...]
) -> tuple[float, float, float]:
    """:func:`com_body` summed over :func:`leg_link_coms` (the reference for its tests)."""
    masses = (p.coxa_mass, p.femur_mass, p.tibia_mass, p.foot_mass)
    sx = sy = sz = 0.0
    for leg in range(N_LEGS):
        for m, (x, y, z) in zip(masses, leg_link_coms(p, leg, joints[leg]), strict=True):
            sx += m * x
            sy += m * y
            sz += m * z
    mt = p.total_mass
    return (sx / mt, sy / mt, sz / mt)


def clip_joints(p: RobotParams, q: tuple[float, float, float]) -> tuple[float, float, float]:
    lim = p.limits.as_tuple()
    return (
        min(lim[0][1], max(lim[0][0], q[0])),
        min(lim[1][1], max(lim[1][0], q[1])),
        min(lim[2][1], max(lim[2][0], q[2])),
    )


def within_limits(p: RobotParams, q: tuple[float, float, float], slack: float = 0.0) -> bool:
    lim = p.limits.as_tuple()
    return all(lo - slack <= v <= hi + slack for v, (lo, hi) in zip(q, lim, strict=True))
