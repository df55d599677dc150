"""The robot's URDF, generated from :class:`sim.robot.RobotParams` (links, joints, inertias), and
the joint and link indices PyBullet gives them.
"""

from __future__ import annotations

from sim.robot import N_LEGS, RobotParams


# ---- URDF -------------------------------------------------------------------------------
def _inertia_box(m: float, sx: float, sy: float, sz: float) -> str:
    ixx = m * (sy * sy + sz * sz) / 12.0
    iyy = m * (sx * sx + sz * sz) / 12.0
    izz = m * (sx * sx + sy * sy) / 12.0
    return f'<inertia ixx="{ixx:.8g}" ixy="0" ixz="0" iyy="{iyy:.8g}" iyz="0" izz="{izz:.8g}"/>'


def _inertia_rod(m: float, length: float, radius: float) -> str:
    """A rod along x."""
    ixx = 0.5 * m * radius * radius
    iyy = m * (3 * radius * radius + length * length) / 12.0
    return f'<inertia ixx="{ixx:.8g}" ixy="0" ixz="0" iyy="{iyy:.8g}" iyz="0" izz="{iyy:.8g}"/>'


def _rod_link(
    name: str, length: float, mass: float, radius: float, rgba: str, collide: bool
) -> str:
    geom = (
        f'<origin xyz="{length / 2:.6g} 0 0" rpy="0 1.5707963267949 0"/>'
        f'<geometry><cylinder radius="{radius:.6g}" length="{length:.6g}"/></geometry>'
    )
    coll = f"<collision>{geom}</collision>" if collide else ""
    return (
        f'<link name="{name}"><inertial><origin xyz="{length / 2:.6g} 0 0"/>'
        f'<mass value="{mass:.6g}"/>{_inertia_rod(mass, length, radius)}</inertial>'
        f'<visual>{geom}<material name="{name}_mat"><color rgba="{rgba}"/></material></visual>'
        f"{coll}</link>"
    )


def urdf(p: RobotParams) -> str:
    """The robot as URDF text. Link order (PyBullet link index): for leg i, 4*i + 0..3 =
    coxa, femur, tibia, foot. Joint order: the same (the foot joint is fixed)."""
    bx, by, bz = p.body_size
    parts = [
        '<?xml version="1.0"?>',
        '<robot name="deds_quadruped">',
        '<link name="body"><inertial><origin xyz="0 0 0"/>'
        f'<mass value="{p.body_mass:.6g}"/>{_inertia_box(p.body_mass, bx, by, bz)}</inertial>'
        f'<visual><geometry><box size="{bx:.6g} {by:.6g} {bz:.6g}"/></geometry>'
        '<material name="body_mat"><color rgba="0.25 0.35 0.7 1"/></material></visual>'
        f'<collision><geometry><box size="{bx:.6g} {by:.6g} {bz:.6g}"/></geometry></collision>'
        "</link>",
    ]
    lim = p.limits.as_tuple()
    for leg in range(N_LEGS):
        hx, hy = p.hip_position(leg)
        a = p.mount_angle(leg)
        pre = f"leg{leg}"
        rgba = "0.85 0.45 0.15 1" if leg in (0, 3) else "0.2 0.65 0.3 1"
        parts.append(_rod_link(f"{pre}_coxa", p.coxa, p.coxa_mass, p.link_radius, rgba, False))
        parts.append(_rod_link(f"{pre}_femur", p.femur, p.femur_mass, p.link_radius, rgba, True))
        parts.append(
            _rod_link(f"{pre}_tibia", p.tibia, p.tibia_mass, 0.8 * p.link_radius, rgba, True)
        )
        r = p.foot_radius
        parts.append(
            f'<link name="{pre}_foot"><inertial><origin xyz="0 0 0"/>'
            f'<mass value="{p.foot_mass:.6g}"/>'
            '<inertia ixx="1e-7" ixy="0" ixz="0" iyy="1e-7" iyz="0" izz="1e-7"/></inertial>'
            f'<visual><geometry><sphere radius="{r:.6g}"/></geometry>'
            '<material name="foot_mat"><color rgba="0.1 0.1 0.1 1"/></material></visual>'
            f'<collision><geometry><sphere radius="{r:.6g}"/></geometry></collision></link>'
        )
        joints = (
            (
                "yaw",
                "body",
                f"{pre}_coxa",
                f"{hx:.6g} {hy:.6g} 0",
                f"0 0 {a:.10g}",
                "0 0 1",
                lim[0],
            ),
            (
                "pitch",
                f"{pre}_coxa",
                f"{pre}_femur",
                f"{p.coxa:.6g} 0 0",
                "0 0 0",
                "0 -1 0",
                lim[1],
            ),
            (
                "knee",
                f"{pre}_femur",
                f"{pre}_tibia",
                f"{p.femur:.6g} 0 0",
                "0 0 0",
                "0 -1 0",
                lim[2],
            ),
        )
        for jname, parent, child, xyz, rpy, axis, (lo, hi) in joints:
            parts.append(
                f'<joint name="{pre}_{jname}" type="revolute"><parent link="{parent}"/>'
                f'<child link="{child}"/><origin xyz="{xyz}" rpy="{rpy}"/><axis xyz="{axis}"/>'
                f'<limit lower="{lo:.6g}" upper="{hi:.6g}" effort="{p.max_torque:.6g}" '
                f'velocity="{p.max_joint_velocity:.6g}"/></joint>'
            )
        parts.append(
            f'<joint name="{pre}_foot_fixed" type="fixed"><parent link="{pre}_tibia"/>'
            f'<child link="{pre}_foot"/><origin xyz="{p.tibia:.6g} 0 0"/></joint>'
        )
    parts.append("</robot>")
    return "\n".join(parts)


def joint_index(leg: int, joint: int) -> int:
    """PyBullet joint index of joint ``joint`` (0 yaw, 1 pitch, 2 knee) of ``leg``."""
    return 4 * leg + joint


def foot_link(leg: int) -> int:
    """PyBullet link index of the foot of ``leg``."""
    return 4 * leg + 3


ACTUATED_JOINTS: tuple[int, ...] = tuple(
    joint_index(leg, j) for leg in range(N_LEGS) for j in range(3)
)


FOOT_LINKS: tuple[int, ...] = tuple(foot_link(leg) for leg in range(N_LEGS))
