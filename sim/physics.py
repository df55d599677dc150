"""PyBullet world: the robot on a plane, position-controlled joints, sensing, rendering.

DIRECT mode (headless) by default; ``gui=True`` opens the PyBullet viewer. Each world owns
its own physics client, so several can coexist in one process.
"""

from __future__ import annotations

import contextlib
import hashlib
import math
import os
import tempfile
from dataclasses import dataclass

import numpy as np
import pybullet as pb

from sim.geometry import tilt_from_quaternion, yaw_from_quaternion
from sim.kinematics import Measurement, Reference
from sim.robot import N_LEGS, RobotParams, clip_joints
from sim.urdf import ACTUATED_JOINTS, FOOT_LINKS, urdf


@dataclass(frozen=True)
class PhysicsParams:
    """Simulation settings. The defaults were chosen for speed at quasi-static honesty:
    feet do not creep at rest (friction anchors), bodies settle within a few ticks, and the
    stance feet do not slip while a leg swings at full speed.

    ``position_gain`` is the joint servos' stiffness (PyBullet's position-control gain). At
    0.3 a swing's reaction through the stiff stance legs drags the stance feet (23 mm per
    turning activation at 0.9 m/s, 1.6 mm only at 0.3 m/s); at 0.15 they stay within 2 mm at
    full swing speed (docs/sim.md, "Quasi-static motion")."""

    time_step: float = 1.0 / 240.0
    substeps: int = 6  # physics steps per control tick (control at 40 Hz)
    solver_iterations: int = 10
    position_gain: float = 0.15
    velocity_gain: float = 1.0
    gravity: float = 9.81
    settle_time: float = 0.3  # s of holding the start pose after a reset


def urdf_path(params: RobotParams) -> str:
    """Write (once per parameter set) the robot's URDF to a temporary file; return its path."""
    text = urdf(params)
    digest = hashlib.sha1(text.encode()).hexdigest()[:16]
    path = os.path.join(tempfile.gettempdir(), f"deds_quadruped_{digest}.urdf")
    if not os.path.exists(path):
        tmp = f"{path}.{os.getpid()}.tmp"
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(text)
        os.replace(tmp, path)
    return path


@dataclass(frozen=True)
class WorldState:
    """A saved PyBullet world (:meth:`PyBulletWorld.save`): valid until the world is reset."""

    client: int
    epoch: int
    state_id: int
    steps: int
    last: Measurement | None


class PyBulletWorld:
    """A :class:`~sim.activation.Backend` backed by PyBullet."""

    def __init__(
        self,
        params: RobotParams,
        physics: PhysicsParams | None = None,
        contact_force: float = 0.2,
        gui: bool = False,
        contact_height: float = 0.003,
    ) -> None:
        self.params = params
        self.physics = physics or PhysicsParams()
        self.contact_force = contact_force
        self.contact_height = contact_height
        self.client = pb.connect(pb.GUI if gui else pb.DIRECT)
        # the constant motor arguments of _set_targets, with the values they were made from
        self._gains: tuple[tuple[float, float, float, int], list[float], list[float],
                           list[float]] | None = None
        self.robot = -1
        self.plane = -1
        self._steps = 0
        self._epoch = 0  # counts resets: a saved state belongs to one epoch
        self._masses: list[float] = []
        self._last: Measurement | None = None
        self._joint_idx = list(ACTUATED_JOINTS)
        self._link_idx = list(range(4 * N_LEGS))

    # ---- Backend protocol -------------------------------------------------------------
    @property
    def control_dt(self) -> float:
        return self.physics.time_step * self.physics.substeps

    @property
    def physics_steps(self) -> int:
        return self._steps

    @property
    def time(self) -> float:
        return self._steps * self.physics.time_step

    def command(self, ref: Reference) -> Measurement:
        """Hold joint targets = IK(ref) for one control tick."""
        targets: list[float] = []
        for leg in range(N_LEGS):
            targets.extend(clip_joints(self.params, ref.joints(leg)))
        self._set_targets(targets)
        for _ in range(self.physics.substeps):
            pb.stepSimulation(physicsClientId=self.client)
        self._steps += self.physics.substeps
        return self.measure()

    def measure(self) -> Measurement:
        c = self.client
        pos, orn = pb.getBasePositionAndOrientation(self.robot, physicsClientId=c)
        js = pb.getJointStates(self.robot, self._joint_idx, physicsClientId=c)
        links = pb.getLinkStates(self.robot, self._link_idx, physicsClientId=c)
        contacts = pb.getContactPoints(self.robot, self.plane, physicsClientId=c)
        force = [0.0] * (4 * N_LEGS)
        body_contact = False
        for cp in contacts:
            link = cp[3]
            if link < 0:
                body_contact = True
            else:
                force[link] += cp[9]
        m = self._masses
        mx = m[0] * pos[0]
        my = m[0] * pos[1]
        mz = m[0] * pos[2]
        for k, ls in enumerate(links):
            w = m[k + 1]
            mx += w * ls[0][0]
            my += w * ls[0][1]
            mz += w * ls[0][2]
        mt = sum(m)
        q = [s[0] for s in js]
        rest = self.params.foot_height()
        meas = Measurement(
            body=(pos[0], pos[1], pos[2]),
            yaw=yaw_from_quaternion(orn),
            tilt=tilt_from_quaternion(orn),
            joints=tuple((q[3 * i], q[3 * i + 1], q[3 * i + 2]) for i in range(N_LEGS)),
            feet=tuple((links[f][0][0], links[f][0][1], links[f][0][2]) for f in FOOT_LINKS),
            contacts=tuple(
                force[f] >= self.contact_force or links[f][0][2] <= rest + self.contact_height
                for f in FOOT_LINKS
            ),
            body_contact=body_contact,
            com=(mx / mt, my / mt, mz / mt),
            time=self.time,
        )
        self._last = meas
        return meas

    # ---- life cycle -------------------------------------------------------------------
    def save(self) -> WorldState:
        """The world as it is now (PyBullet's in-memory ``saveState``: positions,
        velocities, contacts and solver warm start), to :meth:`restore` later."""
        sid = pb.saveState(physicsClientId=self.client)
        return WorldState(self.client, self._epoch, sid, self._steps, self._last)

    def restore(self, state: WorldState) -> None:
        """Put the world back into a state saved since the last :meth:`reset`."""
        if state.client != self.client or state.epoch != self._epoch:
            raise ValueError("the saved world state belongs to another world or was made "
                             "before the last reset")
        pb.restoreState(stateId=state.state_id, physicsClientId=self.client)
        self._steps = state.steps
        self._last = state.last

    def copy_from(self, other: PyBulletWorld, ref: Reference) -> None:
        """Make this world a copy of ``other`` as it is now, through a ``.bullet`` snapshot
        (positions, velocities, contacts); ``other`` is not touched. Built with ``ref`` the
        first time. The copy is exact in what PyBullet reports, not in the solver's hidden
        state, so its continuation may differ from ``other``'s in the last digits."""
        if self.robot < 0:
            self.reset(ref)
        fd, path = tempfile.mkstemp(suffix=".bullet", prefix="deds-fork-")
        os.close(fd)
        try:
            pb.saveBullet(path, physicsClientId=other.client)
            pb.restoreState(fileName=path, physicsClientId=self.client)
        finally:
            with contextlib.suppress(OSError):
                os.remove(path)
        self._steps = other._steps
        self._last = other._last

    def discard(self, state: WorldState) -> None:
        """Free a saved state (PyBullet keeps it in memory until then or a reset)."""
        if state.client == self.client and state.epoch == self._epoch:
            pb.removeState(state.state_id, physicsClientId=self.client)

    def reset(self, ref: Reference) -> Measurement:
        """Rebuild the world with the robot in configuration ``ref`` and let it settle."""
        c = self.client
        ph = self.physics
        self._epoch += 1
        pb.resetSimulation(physicsClientId=c)
        pb.setGravity(0.0, 0.0, -ph.gravity, physicsClientId=c)
        pb.setPhysicsEngineParameter(
            fixedTimeStep=ph.time_step,
            numSolverIterations=ph.solver_iterations,
            deterministicOverlappingPairs=1,
            physicsClientId=c,
        )
        plane_shape = pb.createCollisionShape(pb.GEOM_PLANE, physicsClientId=c)
        self.plane = pb.createMultiBody(0.0, plane_shape, physicsClientId=c)
        pb.changeDynamics(
            self.plane, -1, lateralFriction=self.params.foot_friction, physicsClientId=c
        )
        orn = pb.getQuaternionFromEuler((0.0, 0.0, ref.phi))
        self.robot = pb.loadURDF(
            urdf_path(self.params),
            (ref.x, ref.y, ref.z + 0.002),
            orn,
            flags=pb.URDF_USE_INERTIA_FROM_FILE,
            physicsClientId=c,
        )
        for f in FOOT_LINKS:
            pb.changeDynamics(
                self.robot,
                f,
                lateralFriction=self.params.foot_friction,
                frictionAnchor=1,
                physicsClientId=c,
            )
        self._masses = [pb.getDynamicsInfo(self.robot, -1, physicsClientId=c)[0]] + [
            pb.getDynamicsInfo(self.robot, k, physicsClientId=c)[0] for k in self._link_idx
        ]
        for leg in range(N_LEGS):
            for j, v in enumerate(ref.joints(leg)):
                pb.resetJointState(self.robot, 4 * leg + j, v, physicsClientId=c)
        self._steps = 0
        n = max(1, round(ph.settle_time / self.control_dt))
        for _ in range(n):
            self.command(ref)
        self._steps = 0
        return self.measure()

    def _set_targets(self, targets: list[float]) -> None:
        ph, n = self.physics, len(targets)
        key = (self.params.max_torque, ph.position_gain, ph.velocity_gain, n)
        if self._gains is None or self._gains[0] != key:
            self._gains = (key, [key[0]] * n, [key[1]] * n, [key[2]] * n)
        gains = self._gains[1:]
        pb.setJointMotorControlArray(
            self.robot,
            self._joint_idx,
            pb.POSITION_CONTROL,
            targetPositions=targets,
            forces=gains[0],
            positionGains=gains[1],
            velocityGains=gains[2],
            physicsClientId=self.client,
        )

    def render(
        self,
        width: int = 320,
        height: int = 240,
        distance: float = 0.75,
        yaw: float = 35.0,
        pitch: float = -35.0,
    ) -> np.ndarray:
        """An RGB image (height x width x 3, uint8) from TinyRenderer, camera on the robot."""
        c = self.client
        pos, _ = pb.getBasePositionAndOrientation(self.robot, physicsClientId=c)
        view = pb.computeViewMatrixFromYawPitchRoll(
            (pos[0], pos[1], 0.05), distance, yaw, pitch, 0.0, 2, physicsClientId=c
        )
        proj = pb.computeProjectionMatrixFOV(50.0, width / height, 0.02, 5.0, physicsClientId=c)
        _, _, rgba, _, _ = pb.getCameraImage(
            width, height, view, proj, renderer=pb.ER_TINY_RENDERER, physicsClientId=c
        )
        img = np.reshape(np.asarray(rgba, dtype=np.uint8), (height, width, 4))
        return img[:, :, :3].copy()

    def close(self) -> None:
        if self.client >= 0:
            with contextlib.suppress(pb.error):
                pb.disconnect(physicsClientId=self.client)
            self.client = -1

    def __del__(self) -> None:  # pragma: no cover - best effort
        with contextlib.suppress(Exception):
            self.close()


def heading_delta(a: float, b: float) -> float:
    """Signed smallest rotation from yaw a to yaw b."""
    return math.atan2(math.sin(b - a), math.cos(b - a))
