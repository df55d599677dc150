"""The kinematic model the controllers reason with, and the measurement the sensors give.

``Reference`` is the commanded configuration (body x, y, yaw at the nominal height, level;
four foot centres in the world). Joint targets are its inverse kinematics. ``Measurement``
is what the physics (or the ideal kinematic backend) reports back; predicates and the
safety monitor only ever look at measurements.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np

from sim.errors import IKError
from sim.robot import (
    IK_STRETCH_SLACK,
    N_LEGS,
    RobotParams,
    com_body,
    com_body_xy,
    leg_fk,
    leg_ik,
)

Vec2 = tuple[float, float]
Vec3 = tuple[float, float, float]
Joints = tuple[float, float, float]


@dataclass(frozen=True)
class Reach:
    """The region a foot may be commanded to, relative to its hip yaw axis (body frame).

    ``r`` is the horizontal distance from the yaw axis, ``yaw`` the direction relative to the
    leg's mount direction. Kept inside the joint limits and away from singularities.
    """

    r_min: float = 0.05
    r_max: float = 0.235
    yaw_max: float = 0.85

    def contains(self, p: RobotParams, leg: int, foot_body_xy: Vec2, slack: float = 0.0) -> bool:
        r, a = self._polar(p, leg, foot_body_xy)
        return self.r_min - slack <= r <= self.r_max + slack and abs(
            a
        ) <= self.yaw_max + slack / max(r, 1e-6)

    def violation(self, p: RobotParams, leg: int, foot_body_xy: Vec2) -> float:
        """How far (m, approximately) a foot is outside the region; 0 inside."""
        radial, angular = self.violations(p, leg, foot_body_xy)
        return radial + angular

    def violations(self, p: RobotParams, leg: int, foot_body_xy: Vec2) -> tuple[float, float]:
        """The radial and the angular part of :meth:`violation` (m each, 0 inside): a motion
        that keeps a foot from going further out must bound both, or it could trade one
        for the other and creep towards the leg's full stretch."""
        r, a = self._polar(p, leg, foot_body_xy)
        return max(0.0, self.r_min - r, r - self.r_max), max(0.0, abs(a) - self.yaw_max) * r

    def project(self, p: RobotParams, leg: int, foot_body_xy: Vec2) -> Vec2:
        """Clamp a body-frame foot position into the region (polar clamping)."""
        r, a = self._polar(p, leg, foot_body_xy)
        r = min(self.r_max, max(self.r_min, r))
        a = min(self.yaw_max, max(-self.yaw_max, a))
        hx, hy = p.hip_position(leg)
        m = p.mount_angle(leg) + a
        return (hx + r * math.cos(m), hy + r * math.sin(m))

    @staticmethod
    def _polar(p: RobotParams, leg: int, xy: Vec2) -> tuple[float, float]:
        hx, hy = p.hip_position(leg)
        dx, dy = xy[0] - hx, xy[1] - hy
        a = math.atan2(dy, dx) - p.mount_angle(leg)
        return math.hypot(dx, dy), math.atan2(math.sin(a), math.cos(a))


@dataclass(frozen=True)
class Measurement:
    """A snapshot of the robot as sensed. Positions in the world frame (m), angles in rad."""

    body: Vec3
    yaw: float
    tilt: float
    joints: tuple[Joints, ...]
    feet: tuple[Vec3, ...]
    contacts: tuple[bool, ...]
    body_contact: bool
    com: Vec3
    time: float = 0.0

    @property
    def com_xy(self) -> Vec2:
        return (self.com[0], self.com[1])

    def feet_xy(self, legs: tuple[int, ...]) -> list[Vec2]:
        return [(self.feet[i][0], self.feet[i][1]) for i in legs]


@dataclass(frozen=True)
class _Rigid:
    """A planar rigid motion: rotate by ``angle`` about ``src``, then move ``src`` to ``dst``."""

    src: Vec2
    dst: Vec2
    angle: float

    def apply(self, x: float, y: float) -> tuple[float, float]:
        c, s = math.cos(self.angle), math.sin(self.angle)
        dx, dy = x - self.src[0], y - self.src[1]
        return self.dst[0] + c * dx - s * dy, self.dst[1] + s * dx + c * dy

    def residual(self, cmd: list[float], meas: Vec3) -> float:
        x, y = self.apply(cmd[0], cmd[1])
        return math.hypot(meas[0] - x, meas[1] - y)


_Q_KEYS: tuple[tuple[str, int], ...] = tuple(("q", leg) for leg in range(N_LEGS))
_G_KEYS: tuple[tuple[str, int], ...] = tuple(("g", leg) for leg in range(N_LEGS))


def _leg_ik_xyz(p: RobotParams, leg: int, fx: float, fy: float, fz: float) -> Joints:
    """:func:`~sim.robot.leg_ik` with :func:`~sim.robot.planar_ik` inlined: the same
    operations in the same order, so the same bits."""
    hx, hy = p._hips[leg]
    dx, dy, dz = fx - hx, fy - hy, fz
    ca, sa = p._mount_cs[leg]
    lx, ly = ca * dx + sa * dy, -sa * dx + ca * dy
    q1 = math.atan2(ly, lx)
    r = math.hypot(lx, ly)
    u = r - p.coxa
    d2 = u * u + dz * dz
    l1, l2 = p.femur, p.tibia
    c3 = (d2 - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
    if c3 < -1.0 - 1e-9 or (c3 > 1.0 + 1e-9 and math.sqrt(d2) > l1 + l2 + IK_STRETCH_SLACK):
        raise IKError(f"foot at r={r:.4f} z={dz:.4f} is out of reach")
    c3 = min(1.0, max(-1.0, c3))
    q3 = -math.acos(c3)
    q2 = math.atan2(dz, u) - math.atan2(l2 * math.sin(q3), l1 + l2 * math.cos(q3))
    return (q1, q2, q3)


@dataclass
class Reference:
    """The commanded configuration (mutable work buffer of one activation)."""

    params: RobotParams
    x: float
    y: float
    phi: float
    feet: list[list[float]]
    z: float = 0.0
    _cache: dict[tuple[str, int], Joints] = field(default_factory=dict, repr=False)
    _com: Vec3 | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        if self.z == 0.0:
            self.z = self.params.stand_height

    @classmethod
    def neutral(
        cls, params: RobotParams, x: float = 0.0, y: float = 0.0, phi: float = 0.0
    ) -> Reference:
        """All feet on the ground in the neutral posture around a body at (x, y, phi)."""
        ref = cls(params, x, y, phi, [[0.0, 0.0, 0.0] for _ in range(N_LEGS)])
        for leg in range(N_LEGS):
            bx, by, _ = params.neutral_foot_body(leg)
            wx, wy = ref.body_to_world((bx, by))
            ref.feet[leg] = [wx, wy, params.foot_height()]
        return ref

    @classmethod
    def from_measurement(cls, params: RobotParams, m: Measurement) -> Reference:
        """Resynchronise: body x, y, yaw and foot centres as measured, nominal height."""
        return cls(params, m.body[0], m.body[1], m.yaw, [list(f) for f in m.feet])

    def resynced(self, m: Measurement, tol: float) -> Reference:
        """The next activation's start: this command, moved with the robot.

        The command is the controller's state. Rebuilding it from the measurement every
        activation would feed the position error of the loaded legs back into the command,
        and the body would ratchet (measured: ~0.03 mm per resync at rest, ~1 mm per
        activation in motion, towards the legs' full stretch). What the robot really did -
        the whole robot slipping on the ground - is the rigid planar motion that takes the
        commanded feet in contact to the measured ones (least squares); the command is
        moved by it, body and feet together, so its leg geometry is kept. A foot still more
        than ``tol`` (m) from its moved command is taken as measured; a body more than
        ``4 tol`` from its moved command (a disturbance) resynchronises everything.
        """
        down = [i for i in range(N_LEGS) if m.contacts[i]]
        fit = self._slip(m, down)
        if fit is None:
            return Reference.from_measurement(self.params, m)
        # a foot that moved on its own (it slid, or it was put down elsewhere) is not part
        # of the robot's rigid slip: fit again without the feet that disagree
        agree = [i for i in down if fit.residual(self.feet[i], m.feet[i]) <= tol]
        if len(agree) < len(down):
            fit = self._slip(m, agree) or fit
        move = fit.apply
        out = self.copy()
        out.x, out.y = move(self.x, self.y)
        out.phi = self.phi + fit.angle
        if (
            math.hypot(m.body[0] - out.x, m.body[1] - out.y) > 4.0 * tol
            or abs(math.remainder(m.yaw - out.phi, math.tau)) > 10.0 * tol
        ):
            return Reference.from_measurement(self.params, m)
        for leg, f in enumerate(out.feet):
            f[0], f[1] = move(f[0], f[1])
            mf = m.feet[leg]
            if math.hypot(mf[0] - f[0], mf[1] - f[1]) > tol:
                out.feet[leg] = [mf[0], mf[1], min(mf[2], f[2])]
        out.invalidate()
        return out

    def _slip(self, m: Measurement, legs: list[int]) -> _Rigid | None:
        """Least-squares rigid planar motion of the commanded feet ``legs`` onto the measured
        ones (Kabsch in 2D); None with fewer than two feet."""
        if len(legs) < 2:
            return None
        cmd = np.array([self.feet[i][:2] for i in legs])
        meas = np.array([m.feet[i][:2] for i in legs])
        pc, qc = cmd.mean(axis=0), meas.mean(axis=0)
        u, v = cmd - pc, meas - qc
        ang = math.atan2(
            float(np.sum(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0])),
            float(np.sum(u[:, 0] * v[:, 0] + u[:, 1] * v[:, 1])),
        )
        return _Rigid((float(pc[0]), float(pc[1])), (float(qc[0]), float(qc[1])), ang)

    def copy(self) -> Reference:
        """An independent copy; it shares the (immutable) cached kinematics of this pose."""
        out = Reference(
            self.params, self.x, self.y, self.phi, [list(f) for f in self.feet], self.z
        )
        out._cache = dict(self._cache)
        out._com = self._com
        return out

    def invalidate(self) -> None:
        """Forget cached kinematics; call after changing the body pose or a foot."""
        self._cache.clear()
        self._com = None

    def invalidate_legs(self, legs: Iterable[int]) -> None:
        """Forget the kinematics of ``legs`` only; call after moving just those feet (the
        body pose unchanged)."""
        cache = self._cache
        for leg in legs:
            cache.pop(("q", leg), None)
            cache.pop(("g", leg), None)
        self._com = None

    # ---- frames -----------------------------------------------------------------------
    def body_to_world(self, xy: Vec2) -> Vec2:
        c, s = math.cos(self.phi), math.sin(self.phi)
        return (self.x + c * xy[0] - s * xy[1], self.y + s * xy[0] + c * xy[1])

    def world_to_body(self, xy: Vec2) -> Vec2:
        c, s = math.cos(self.phi), math.sin(self.phi)
        dx, dy = xy[0] - self.x, xy[1] - self.y
        return (c * dx + s * dy, -s * dx + c * dy)

    def foot_body(self, leg: int) -> Vec3:
        bx, by = self.world_to_body((self.feet[leg][0], self.feet[leg][1]))
        return (bx, by, self.feet[leg][2] - self.z)

    def ground_foot_body(self, leg: int) -> Vec3:
        """The foot projected onto the ground, in the body frame (where it will stand)."""
        bx, by = self.world_to_body((self.feet[leg][0], self.feet[leg][1]))
        return (bx, by, self.params.foot_height() - self.z)

    # ---- kinematics -------------------------------------------------------------------
    def joints(self, leg: int) -> Joints:
        key = ("q", leg)
        q = self._cache.get(key)
        if q is None:
            q = leg_ik(self.params, leg, self.foot_body(leg))
            self._cache[key] = q
        return q

    def ground_joints(self, leg: int) -> Joints:
        key = _G_KEYS[leg]
        q = self._cache.get(key)
        if q is None:
            c, s = math.cos(self.phi), math.sin(self.phi)
            f = self.feet[leg]
            dx, dy = f[0] - self.x, f[1] - self.y
            # = leg_ik(params, leg, ground_foot_body(leg)), written out
            q = _leg_ik_xyz(self.params, leg, c * dx + s * dy, -s * dx + c * dy,
                            self.params.foot_height() - self.z)
            self._cache[key] = q
        return q

    def all_joints(self) -> tuple[Joints, ...]:
        cache = self._cache
        out = []
        cs: tuple[float, float] | None = None
        p = self.params
        for leg, key in enumerate(_Q_KEYS):
            q = cache.get(key)
            if q is None:
                if cs is None:
                    cs = (math.cos(self.phi), math.sin(self.phi))
                c, s = cs
                f = self.feet[leg]
                dx, dy = f[0] - self.x, f[1] - self.y
                # = leg_ik(p, leg, foot_body(leg)), written out (the controllers' hot path;
                # a test compares it with the two functions)
                q = _leg_ik_xyz(p, leg, c * dx + s * dy, -s * dx + c * dy, f[2] - self.z)
                cache[key] = q
            out.append(q)
        return tuple(out)

    def com_xy(self) -> Vec2:
        c = self.com()
        return (c[0], c[1])

    def com(self) -> Vec3:
        """Whole-robot centre of mass (world) of the model configuration (cached)."""
        cached = self._com
        if cached is None:
            cx, cy, cz = com_body(self.params, self.all_joints())
            c, s = math.cos(self.phi), math.sin(self.phi)  # = body_to_world((cx, cy))
            cached = self._com = (self.x + c * cx - s * cy, self.y + s * cx + c * cy,
                                  self.z + cz)
        return cached

    def com_xy_at(self, x: float, y: float, phi: float) -> Vec2:
        """The COM (world x, y) with the body at (x, y, phi) and the feet where they are:
        :meth:`com_xy` of that pose, without touching this reference or its caches."""
        p = self.params
        c, s = math.cos(phi), math.sin(phi)
        joints = []
        for leg in range(N_LEGS):
            f = self.feet[leg]
            dx, dy = f[0] - x, f[1] - y
            joints.append(_leg_ik_xyz(p, leg, c * dx + s * dy, -s * dx + c * dy, f[2] - self.z))
        cx, cy = com_body_xy(p, tuple(joints))
        return (x + c * cx - s * cy, y + s * cx + c * cy)

    def feasible(self) -> bool:
        """True when every foot's inverse kinematics has a solution."""
        try:
            self.all_joints()
        except IKError:
            return False
        return True

    def measurement(self, time: float = 0.0, contact_tol: float = 1e-6) -> Measurement:
        """The measurement an ideal (rigid, kinematic) robot in this configuration gives."""
        joints = self.all_joints()
        feet = []
        for leg in range(N_LEGS):
            bx, by, bz = leg_fk(self.params, leg, joints[leg])
            wx, wy = self.body_to_world((bx, by))
            feet.append((wx, wy, self.z + bz))
        ground = self.params.foot_height() + contact_tol
        return Measurement(
            body=(self.x, self.y, self.z),
            yaw=self.phi,
            tilt=0.0,
            joints=joints,
            feet=tuple(feet),
            contacts=tuple(f[2] <= ground for f in feet),
            body_contact=False,
            com=self.com(),
            time=time,
        )
