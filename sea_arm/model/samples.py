"""A generated robot unlike the built-in arm, to try sea-arm on a robot of one's own.

:func:`humanoid_arm_urdf` writes a small humanoid's right arm: a torso, shoulder pitch (about
-y), shoulder roll (about x), upper-arm yaw (about z), an elbow (about -y) and a wrist (about
z), with other joint names than the built-in arm and the proportions of a 1.2 m social robot
(upper arm 0.16 m, forearm 0.14 m, hand 0.07 m; 0.25 / 0.15 / 0.08 kg). Its links are capsule-
like cylinders and a box hand (so the PFL outer points have shapes), with solid-body inertias.
``inertial_less`` leaves one link without ``<inertial>`` (as third-party URDFs do) to see the
model checks' warning. It is data for tests and the tour, not a robot anyone measured.
"""

from __future__ import annotations

from pathlib import Path

JOINTS = ("r_sho_pitch", "r_sho_roll", "r_arm_yaw", "r_el", "r_wr_yaw")
HAND = "r_hand"


def _cylinder_inertia(mass: float, radius: float, length: float) -> tuple[float, float, float]:
    side = mass * (3 * radius**2 + length**2) / 12.0
    return side, side, 0.5 * mass * radius**2


def _link(name: str, mass: float, radius: float, length: float, inertial: bool = True) -> str:
    """A link hanging down its own -z: a cylinder of ``length`` from its origin."""
    ixx, iyy, izz = _cylinder_inertia(mass, radius, length)
    geometry = f'<cylinder radius="{radius}" length="{length}"/>'
    origin = f'<origin xyz="0 0 {-length / 2:.4f}" rpy="0 0 0"/>'
    body = (
        f'    <inertial>{origin}<mass value="{mass}"/>'
        f'<inertia ixx="{ixx:.6g}" ixy="0" ixz="0" iyy="{iyy:.6g}" iyz="0" izz="{izz:.6g}"/>'
        "</inertial>\n"
        if inertial
        else ""
    )
    return (
        f'  <link name="{name}">\n{body}'
        f"    <visual>{origin}<geometry>{geometry}</geometry></visual>\n"
        f"    <collision>{origin}<geometry>{geometry}</geometry></collision>\n"
        "  </link>\n"
    )


def _joint(name, parent, child, xyz, axis, lower, upper, effort=5.0, velocity=6.0) -> str:
    return (
        f'  <joint name="{name}" type="revolute">\n'
        f'    <parent link="{parent}"/><child link="{child}"/>\n'
        f'    <origin xyz="{xyz}" rpy="0 0 0"/><axis xyz="{axis}"/>\n'
        f'    <limit lower="{lower}" upper="{upper}" effort="{effort}" velocity="{velocity}"/>\n'
        "  </joint>\n"
    )


def humanoid_arm_urdf(path: str | Path, inertial_less: str = "") -> Path:
    """Write the arm's URDF to ``path``; ``inertial_less``: a link to leave without
    ``<inertial>`` (one of the link names, e.g. ``r_wrist``)."""
    path = Path(path)
    links = [
        ("r_shoulder", 0.05, 0.025, 0.03),
        ("r_shoulder_roll_link", 0.05, 0.025, 0.03),
        ("r_upper_arm", 0.25, 0.025, 0.16),
        ("r_forearm", 0.15, 0.022, 0.14),
        ("r_wrist", 0.02, 0.018, 0.02),
    ]
    text = ['<?xml version="1.0"?>\n<robot name="humanoid_right_arm">\n',
            '  <link name="torso">\n    <inertial><mass value="3.0"/>'
            '<inertia ixx="0.05" ixy="0" ixz="0" iyy="0.05" iyz="0" izz="0.03"/></inertial>\n'
            '    <visual><origin xyz="0 0.12 0.85"/><geometry><box size="0.16 0.24 0.36"/>'
            "</geometry></visual>\n  </link>\n"]  # fmt: skip
    for name, mass, radius, length in links:
        text.append(_link(name, mass, radius, length, name != inertial_less))
    hand_mass = 0.08
    sx, sy, sz = 0.03, 0.06, 0.07
    hand_inertial = (
        f'    <inertial><origin xyz="0 0 -0.035"/><mass value="{hand_mass}"/>'
        f'<inertia ixx="{hand_mass * (sy**2 + sz**2) / 12:.6g}" ixy="0" ixz="0" '
        f'iyy="{hand_mass * (sx**2 + sz**2) / 12:.6g}" iyz="0" '
        f'izz="{hand_mass * (sx**2 + sy**2) / 12:.6g}"/></inertial>\n'
        if inertial_less != HAND
        else ""
    )
    text.append(
        f'  <link name="{HAND}">\n{hand_inertial}'
        f'    <visual><origin xyz="0 0 -0.035"/><geometry><box size="{sx} {sy} {sz}"/>'
        "</geometry></visual>\n"
        f'    <collision><origin xyz="0 0 -0.035"/><geometry><box size="{sx} {sy} {sz}"/>'
        "</geometry></collision>\n  </link>\n"
    )
    chain = [
        (JOINTS[0], "torso", "r_shoulder", "0 -0.05 1.05", "0 -1 0", -1.0, 2.6),
        (JOINTS[1], "r_shoulder", "r_shoulder_roll_link", "0 -0.03 -0.03", "1 0 0", -1.6, 0.3),
        (JOINTS[2], "r_shoulder_roll_link", "r_upper_arm", "0 0 -0.03", "0 0 1", -1.5, 1.5),
        (JOINTS[3], "r_upper_arm", "r_forearm", "0 0 -0.16", "0 -1 0", 0.0, 2.4),
        (JOINTS[4], "r_forearm", "r_wrist", "0 0 -0.14", "0 0 1", -1.5, 1.5),
    ]
    for name, parent, child, xyz, axis, lower, upper in chain:
        text.append(_joint(name, parent, child, xyz, axis, lower, upper))
    text.append('  <joint name="r_hand_fixed" type="fixed">\n'
                f'    <parent link="r_wrist"/><child link="{HAND}"/>\n'
                '    <origin xyz="0 0 -0.02" rpy="0 0 0"/>\n  </joint>\n</robot>\n')  # fmt: skip
    path.write_text("".join(text))
    return path
