"""The URDFs: committed files match the generator, PyBullet and Pinocchio agree on them."""

from __future__ import annotations

import importlib.util
import math

import numpy as np
import pybullet as pb
import pytest

from sea_arm.model import ROBOTS, URDF_DIR

from .conftest import assert_gravity_agrees, config_for, load

GRAVITY_TOL_NM = 1e-9  # PyBullet vs Pinocchio gravity torques [N m]
MASS_TOL_KG = 1e-9


def _generator():
    spec = importlib.util.spec_from_file_location("generate", URDF_DIR / "generate.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_committed_urdfs_match_generator():
    gen = _generator()
    assert (URDF_DIR / "sea_bench.urdf").read_text() == gen.bench()
    assert (URDF_DIR / "social_arm.urdf").read_text() == gen.arm()
    assert (URDF_DIR / "sea_rig.urdf").read_text() == gen.rig()


def test_every_link_has_an_inertial(robot_name):
    text = ROBOTS[robot_name].urdf.read_text()
    assert text.count("<link ") == text.count("<inertial>")


def test_joint_names_and_masses_agree(client, robot_name):
    body, model = load(client, robot_name)
    movable, masses = [], []  # the fixed base: 0 kg in PyBullet, the universe body in Pinocchio
    for j in range(pb.getNumJoints(body, physicsClientId=client)):
        info = pb.getJointInfo(body, j, physicsClientId=client)
        if info[2] != pb.JOINT_FIXED:
            movable.append(info[1].decode())
        masses.append(pb.getDynamicsInfo(body, j, physicsClientId=client)[0])
    assert sorted(movable) == sorted(model.dof_names)
    moving_pin = sum(inertia.mass for inertia in model.model.inertias[1:])
    assert sum(masses) == pytest.approx(moving_pin, abs=MASS_TOL_KG)


def test_gravity_torques_agree_at_random_configurations(client, robot_name):
    body, model = load(client, robot_name)
    pb.setGravity(0, 0, -9.81, physicsClientId=client)
    assert_gravity_agrees(client, body, model, samples=25, seed=7, tol_nm=GRAVITY_TOL_NM)


def test_random_servo_commands_for_one_second(capfd, robot_name):
    """mujoco_menagerie-style smoke test: seeded random goals, no NaN, no simulator warning."""
    from sea_arm.world.simulation import Simulation

    capfd.readouterr()
    config = config_for(robot_name)
    rng = np.random.default_rng(3)
    with Simulation(config) as sim:
        names = sim.robot.servo_names
        sim.reset(dict.fromkeys(names, 0.3))
        for _ in range(10):  # a new random goal every 0.1 s
            refs = {}
            for name in names:
                lower, upper = sim.model.position_limits[sim.model.servo_joints[name]]
                refs[name] = float(rng.uniform(lower, upper))
            sim.run(0.1, lambda t, r=refs: (r, {}))
            values = list(sim.robot.joint_positions().values())
            assert all(math.isfinite(v) for v in values)
    out, err = capfd.readouterr()
    assert "warning" not in (out + err).lower()
