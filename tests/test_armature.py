"""Where the reflected rotor inertia goes: a geared flywheel, or the child link of a joint next to
the fixed base (exact there). The mass matrix it gives is checked against MuJoCo in
``sea-arm validate`` (tests/test_validation.py); these tests pin down which joints take which."""

from __future__ import annotations

import numpy as np
import pybullet as pb
import pytest

from sea_arm.actuator.armature import RotorArmature
from sea_arm.config import default_config
from sea_arm.model import RobotModel
from sea_arm.world.simulation import Simulation

LINK = """
  <link name="{name}">
    <inertial><origin xyz="0 0 0.05"/><mass value="0.2"/>
      <inertia ixx="2e-4" iyy="2e-4" izz="1e-4" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>"""
JOINT = """
  <joint name="{name}" type="{kind}">
    <parent link="{parent}"/><child link="{child}"/><origin xyz="0 0 0.1"/>
    <axis xyz="{axis}"/><limit lower="-2" upper="2" effort="5" velocity="5"/>
  </joint>"""


def _chain(tmp_path, first_axis: str = "0 0 1") -> str:
    """base -fixed-> mount -revolute-> upper -revolute-> lower."""
    links = "".join(LINK.format(name=n) for n in ("base", "mount", "upper", "lower"))
    joints = "".join(
        JOINT.format(name=name, kind=kind, parent=parent, child=child, axis=axis)
        for name, kind, parent, child, axis in (
            ("mount_fixed", "fixed", "base", "mount", "0 0 1"),
            ("first", "revolute", "mount", "upper", first_axis),
            ("second", "revolute", "upper", "lower", "0 1 0"),
        )
    )
    path = tmp_path / "chain.urdf"
    path.write_text(f'<?xml version="1.0"?>\n<robot name="chain">{links}{joints}\n</robot>\n')
    return str(path)


@pytest.fixture
def client():
    cid = pb.connect(pb.DIRECT)
    yield cid
    pb.disconnect(cid)


def _load(cid, path):
    return pb.loadURDF(
        path, useFixedBase=True, flags=pb.URDF_USE_INERTIA_FROM_FILE, physicsClientId=cid
    )


def test_a_joint_behind_fixed_joints_only_carries_its_rotor_on_its_link(client, tmp_path):
    body = _load(client, _chain(tmp_path))
    first, second = 1, 2  # PyBullet joint indices (joint 0 is mount_fixed)
    before = pb.getDynamicsInfo(body, first, physicsClientId=client)[2]
    armature = RotorArmature(client, body, [first, second], [0.004, 0.003])
    assert armature.hub_joints == [first] and armature.geared_joints == [second]
    assert pb.getNumJoints(armature.flywheel_id, physicsClientId=client) == 1
    after = pb.getDynamicsInfo(body, first, physicsClientId=client)[2]
    # a thin disc of J_m about the axis (z): J_m axially, J_m / 2 across
    np.testing.assert_allclose(np.subtract(after, before), [0.002, 0.002, 0.004], rtol=1e-12)
    armature.set_inertias([0.01, 0.003])
    after = pb.getDynamicsInfo(body, first, physicsClientId=client)[2]
    np.testing.assert_allclose(np.subtract(after, before), [0.005, 0.005, 0.01], rtol=1e-12)
    armature.remove()  # the link gets its own inertia back
    assert pb.getDynamicsInfo(body, first, physicsClientId=client)[2] == before


def test_the_root_joints_inertia_is_armature(client, tmp_path):
    """PyBullet's one-step response to a unit torque on the root joint (gravity off, at rest)
    against Pinocchio's (M(q) + diag(armature))^-1: the disc is armature, not link inertia."""
    path = _chain(tmp_path)
    body = _load(client, path)
    pb.setGravity(0, 0, 0, physicsClientId=client)
    dt = 1e-3
    pb.setTimeStep(dt, physicsClientId=client)
    joints = [1, 2]
    pb.setJointMotorControlArray(
        body, joints, pb.VELOCITY_CONTROL, forces=[0, 0], physicsClientId=client
    )
    q = [0.3, 0.7]
    for j, angle in zip(joints, q, strict=True):
        pb.resetJointState(body, j, angle, 0.0, physicsClientId=client)
    RotorArmature(client, body, [1], [0.004])  # the root joint only: no flywheel at all
    pb.setJointMotorControlArray(
        body, joints, pb.TORQUE_CONTROL, forces=[1.0, 0.0], physicsClientId=client
    )
    pb.stepSimulation(physicsClientId=client)
    qdd = [s[1] / dt for s in pb.getJointStates(body, joints, physicsClientId=client)]
    model = RobotModel(path)
    model.set_armature({"first": 0.004})
    expected = np.linalg.solve(model.mass_matrix(np.array(q)), [1.0, 0.0])
    np.testing.assert_allclose(qdd, expected, rtol=1e-9)


def test_a_joint_below_another_or_off_its_links_axes_is_geared(client, tmp_path):
    body = _load(client, _chain(tmp_path, first_axis="1 1 0"))  # oblique in the link's frame
    armature = RotorArmature(client, body, [1, 2], [0.004, 0.003])
    assert armature.hub_joints == [] and armature.geared_joints == [1, 2]


def test_the_arm_gears_all_but_its_first_joint_and_the_bench_none():
    with Simulation(default_config("arm")) as sim:
        robot = sim.robot
        index = robot.joint_map.joint_index
        assert robot.armature.hub_joints == [index["shoulder_pitch_motor"]]
        assert sorted(robot.armature.geared_joints) == sorted(
            index[n] for n in ("shoulder_roll", "upper_arm_yaw", "elbow_motor")
        )
    with Simulation(default_config("bench")) as sim:
        assert sim.robot.armature.flywheel_id is None
        assert sim.robot.armature.hub_joints == [sim.robot.joint_map.joint_index["bench_motor"]]
