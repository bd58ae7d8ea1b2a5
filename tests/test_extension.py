"""sea-arm as a PyBullet extension: seaify, attach to a user's body, independence."""

from __future__ import annotations

import importlib.util
import math
import os

import numpy as np
import pinocchio as pin
import pybullet as pb
import pybullet_data
import pytest

from sea_arm.cli import main
from sea_arm.config import ControllerConfig, ServoConfig, SpringConfig, default_config
from sea_arm.errors import ModelError
from sea_arm.model import ROBOTS, URDF_DIR, RobotModel
from sea_arm.robot import attach, seaify
from sea_arm.robot.seaify import PRESETS, SeaPreset

from .conftest import assert_gravity_agrees

KUKA = os.path.join(pybullet_data.getDataPath(), "kuka_iiwa", "model.urdf")
DYNAMICS_TOL = 1e-9  # M(q), g(q) of the seaified arm vs ours


def _plain_arm(tmp_path):
    spec = importlib.util.spec_from_file_location("generate", URDF_DIR / "generate.py")
    gen = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(gen)
    path = tmp_path / "plain_arm.urdf"
    path.write_text(gen.arm(plain=True))
    return path


def _arm_presets():
    config = default_config("arm")
    return {n: SeaPreset(config.servos[n], config.springs[n]) for n in ("shoulder_pitch", "elbow")}


def _load(client, urdf):
    return pb.loadURDF(
        str(urdf), useFixedBase=True, flags=pb.URDF_USE_INERTIA_FROM_FILE, physicsClientId=client
    )


def test_round_trip_gives_our_arms_dynamics(tmp_path):
    out = tmp_path / "arm_sea.urdf"
    seaify(_plain_arm(tmp_path), _arm_presets(), out)
    ours, theirs = RobotModel(ROBOTS["arm"].urdf), RobotModel(out)
    assert theirs.dof_names == ours.dof_names
    assert [s.name for s in theirs.seas] == [s.name for s in ours.seas]
    assert theirs.total_mass() == pytest.approx(ours.total_mass(), abs=1e-12)
    rng = np.random.default_rng(11)
    for _ in range(20):
        q = np.array([rng.uniform(*ours.position_limits[n]) for n in ours.dof_names])
        np.testing.assert_allclose(theirs.gravity(q), ours.gravity(q), atol=DYNAMICS_TOL)
        m_theirs = pin.crba(theirs.model, theirs.data, q)
        m_ours = pin.crba(ours.model, ours.data, q)
        np.testing.assert_allclose(np.triu(m_theirs), np.triu(m_ours), atol=DYNAMICS_TOL)


def test_seaified_urdf_passes_the_consistency_checks(tmp_path, capfd):
    out = tmp_path / "kuka_sea.urdf"
    seaify(KUKA, {"lbr_iiwa_joint_4": "ph54-100-eq1"}, out)
    capfd.readouterr()
    client = pb.connect(pb.DIRECT)
    try:
        pb.setGravity(0, 0, -9.81, physicsClientId=client)
        body = _load(client, out)
        model = RobotModel(out)
        assert_gravity_agrees(client, body, model, samples=10, seed=5, tol_nm=1e-8)
    finally:
        pb.disconnect(client)
    out_text, err_text = capfd.readouterr()
    assert "warning" not in (out_text + err_text).lower()


def _kuka_world(tmp_path, client=None):
    urdf = tmp_path / "kuka_sea.urdf"
    if not urdf.exists():
        seaify(KUKA, {"lbr_iiwa_joint_4": "ph54-100-eq1"}, urdf)
    client = pb.connect(pb.DIRECT) if client is None else client
    pb.setGravity(0, 0, -9.81, physicsClientId=client)
    pb.setTimeStep(0.001, physicsClientId=client)
    body = _load(client, urdf)
    index = {
        pb.getJointInfo(body, j, physicsClientId=client)[1].decode(): j
        for j in range(pb.getNumJoints(body, physicsClientId=client))
    }
    user = [n for n in index if n.startswith("lbr_iiwa_joint_") and "joint_4" not in n]
    pb.resetJointState(body, index["lbr_iiwa_joint_2"], 1.2, physicsClientId=client)
    return client, body, urdf, index, user


def test_seaified_third_party_arm_holds_a_pose(tmp_path):
    client, body, urdf, index, user = _kuka_world(tmp_path)
    try:
        robot = attach(client, body, urdf)
        assert robot.servo_names == ["lbr_iiwa_joint_4"]
        robot.reset({"lbr_iiwa_joint_4": -1.95})
        targets = [1.2 if n.endswith("_2") else 0.0 for n in user]
        peak = 0.0
        for step in range(3000):
            pb.setJointMotorControlArray(
                body,
                [index[n] for n in user],
                pb.POSITION_CONTROL,
                targetPositions=targets,
                forces=[500.0] * len(user),
                physicsClientId=client,
            )
            robot.step({"lbr_iiwa_joint_4": -1.95})
            pb.stepSimulation(physicsClientId=client)
            if step > 1000:
                peak = max(peak, abs(robot.last_tau_interaction["lbr_iiwa_joint_4"]))
        spring = robot.config.springs["lbr_iiwa_joint_4"]
        count = spring.ks_nm_per_deg * robot.config.sensors.encoder_resolution_deg
        assert peak <= count
        arm = robot.arm_angles()["lbr_iiwa_joint_4"]
        assert arm == pytest.approx(-1.95, abs=math.radians(1.0))
    finally:
        pb.disconnect(client)


ARM_POSE = {"shoulder_pitch": 0.6, "shoulder_roll": 0.2, "upper_arm_yaw": 0.1, "elbow": 1.0}


def _arm_run(client, base_xyz, push_n, steps=1500):
    body = pb.loadURDF(
        str(ROBOTS["arm"].urdf),
        base_xyz,
        useFixedBase=True,
        flags=pb.URDF_USE_INERTIA_FROM_FILE,
        physicsClientId=client,
    )
    robot = attach(
        client,
        body,
        ROBOTS["arm"].urdf,
        servos=default_config("arm").servos,
        springs=default_config("arm").springs,
    )
    robot.reset(ARM_POSE)
    palm = robot.joint_map.link_index["palm"]
    return robot, body, palm


def _step_all(client, runs, k):
    for robot, body, palm, push in runs:
        if 300 <= k < 800 and push:
            position = pb.getLinkState(body, palm, physicsClientId=client)[4]
            pb.applyExternalForce(
                body, palm, (0.0, 0.0, -push), position, pb.WORLD_FRAME, physicsClientId=client
            )
        robot.step(ARM_POSE)


def _trace(robot):
    return [robot.joint_positions()[n] for n in robot.model.dof_names]


def _new_client():
    client = pb.connect(pb.DIRECT)
    pb.setGravity(0, 0, -9.81, physicsClientId=client)
    pb.setTimeStep(0.001, physicsClientId=client)
    return client


SHARED_SOLVER_TOL_RAD = 1e-3  # < 0.7 servo encoder count (0.0015 rad)


def test_two_robots_in_one_client_and_two_clients_are_independent():
    def alone(base, push):
        client = _new_client()
        robot, body, palm = _arm_run(client, base, push)
        out = []
        for k in range(1500):
            _step_all(client, [(robot, body, palm, push)], k)
            pb.stepSimulation(physicsClientId=client)
            out.append(_trace(robot))
        pb.disconnect(client)
        return np.array(out)

    a_alone, b_alone = alone((0, 0, 0), 3.0), alone((2.0, 0, 0), 0.0)
    # one client, two robots (2 m apart, no contact)
    client = _new_client()
    ra, ba, pa = _arm_run(client, (0, 0, 0), 3.0)
    rb, bb, pbl = _arm_run(client, (2.0, 0, 0), 0.0)
    shared_a, shared_b = [], []
    for k in range(1500):
        _step_all(client, [(ra, ba, pa, 3.0), (rb, bb, pbl, 0.0)], k)
        pb.stepSimulation(physicsClientId=client)
        shared_a.append(_trace(ra))
        shared_b.append(_trace(rb))
    pb.disconnect(client)
    # One client solves both robots' armature gears in one iterative pass (PyBullet's solver stops
    # on a shared residual), so they agree to a fraction of an encoder count, not to the bit.
    np.testing.assert_allclose(np.array(shared_a), a_alone, atol=SHARED_SOLVER_TOL_RAD)
    np.testing.assert_allclose(np.array(shared_b), b_alone, atol=SHARED_SOLVER_TOL_RAD)
    # two clients in one process, stepped in turns
    c1, c2 = _new_client(), _new_client()
    r1, b1, p1 = _arm_run(c1, (0, 0, 0), 3.0)
    r2, b2, p2 = _arm_run(c2, (2.0, 0, 0), 0.0)
    one, two = [], []
    for k in range(1500):
        _step_all(c1, [(r1, b1, p1, 3.0)], k)
        pb.stepSimulation(physicsClientId=c1)
        _step_all(c2, [(r2, b2, p2, 0.0)], k)
        pb.stepSimulation(physicsClientId=c2)
        one.append(_trace(r1))
        two.append(_trace(r2))
    pb.disconnect(c1)
    pb.disconnect(c2)
    np.testing.assert_array_equal(np.array(one), a_alone)
    np.testing.assert_array_equal(np.array(two), b_alone)
    assert np.abs(a_alone - b_alone).max() > 0.01  # the push made a difference


def test_bad_inputs_are_refused(tmp_path, capsys):
    with pytest.raises(ModelError, match="not revolute"):
        seaify(ROBOTS["arm"].urdf, {"wrist_fixed": "mx28-tpu"}, tmp_path / "x.urdf")
    with pytest.raises(ModelError, match="'knee' is not in"):
        seaify(KUKA, {"knee": "mx28-tpu"}, tmp_path / "x.urdf")
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot><link name='a'></robot>")
    with pytest.raises(ModelError, match="not a valid URDF"):
        seaify(bad, {"j": "mx28-tpu"}, tmp_path / "x.urdf")
    out = tmp_path / "cli.urdf"
    assert main(["seaify", KUKA, "--joint", "lbr_iiwa_joint_4=nope", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "nope" in err and "mx28-tpu" in err and "Traceback" not in err
    # the default preset (the paper's MX-28) on a joint it can hold: the KUKA's last one
    assert main(["seaify", KUKA, "--joint", "lbr_iiwa_joint_7", "--out", str(out)]) == 0
    assert out.with_suffix(".sea.toml").exists()


def test_presets_file(tmp_path):
    presets = tmp_path / "p.toml"
    presets.write_text(
        '[soft]\nhub_mass_kg = 0.03\nservo = { model = "MX-64" }\n'
        "spring = { ks_nm_per_deg = 0.05, tau0_nm = 0.3 }\n"
    )
    out = tmp_path / "k.urdf"
    used = seaify(KUKA, {"lbr_iiwa_joint_6": "soft"}, out, presets)
    assert used["lbr_iiwa_joint_6"].spring.ks_nm_per_deg == 0.05
    client = pb.connect(pb.DIRECT)
    pb.setTimeStep(0.001, physicsClientId=client)
    try:
        robot = attach(client, _load(client, out), out)
        assert robot.config.springs["lbr_iiwa_joint_6"].tau0_nm == 0.3
        assert robot.servos["lbr_iiwa_joint_6"].model == "MX-64"
    finally:
        pb.disconnect(client)
    presets.write_text("[soft]\nspring = { ks_nm_per_deg = -1 }\n")
    from sea_arm.errors import ConfigError

    with pytest.raises(ConfigError, match="soft.spring.ks_nm_per_deg"):
        seaify(KUKA, {"lbr_iiwa_joint_6": "soft"}, out, presets)


def test_attach_refuses_a_slow_physics_rate():
    from sea_arm.errors import ConfigError

    client = pb.connect(pb.DIRECT)  # PyBullet's default 240 Hz
    try:
        body = _load(client, ROBOTS["bench"].urdf)
        with pytest.raises(ConfigError, match="setTimeStep"):
            attach(
                client,
                body,
                ROBOTS["bench"].urdf,
                servos={"bench": ServoConfig()},
                springs={"bench": SpringConfig()},
            )
    finally:
        pb.disconnect(client)


def test_presets_are_consistent():
    for name, preset in PRESETS.items():
        assert preset.spring.tau0_nm < preset.servo.max_torque_nm, name
    assert PRESETS["mx28-tpu"].spring.ks_nm_per_deg == 0.066
    assert ControllerConfig().mode == "sea-hybrid"


def test_attach_api_errors_are_clear(tmp_path):
    """step() before reset(), an unknown joint name and an angle outside the joint's limits each
    get one clear error."""
    import pybullet as pb
    import pybullet_data

    from sea_arm.errors import ConfigError, SeaArmError
    from sea_arm.robot import attach, seaify

    urdf = tmp_path / "kuka_sea.urdf"
    kuka = f"{pybullet_data.getDataPath()}/kuka_iiwa/model.urdf"
    seaify(kuka, {"lbr_iiwa_joint_4": "ph54-100-eq1"}, urdf)
    client = pb.connect(pb.DIRECT)
    try:
        pb.setTimeStep(0.001, physicsClientId=client)
        pb.setGravity(0, 0, -9.81, physicsClientId=client)
        body = pb.loadURDF(str(urdf), useFixedBase=True, flags=pb.URDF_USE_INERTIA_FROM_FILE,
                           physicsClientId=client)  # fmt: skip
        robot = attach(client, body, urdf)
        with pytest.raises(SeaArmError, match=r"step\(\) before reset\(\)"):
            robot.step({})
        with pytest.raises(ConfigError, match="'elbw'.*a servo joint"):
            robot.reset({"elbw": 0.3})
        with pytest.raises(ConfigError, match="within the joint's limits"):
            robot.reset({"lbr_iiwa_joint_4": 12.0})
        robot.reset({"lbr_iiwa_joint_4": -1.0})
        with pytest.raises(ConfigError, match="references\\['nope'\\]"):
            robot.step({"nope": 0.0})
        assert robot.step({"lbr_iiwa_joint_4": -1.0}) is True
    finally:
        pb.disconnect(client)
