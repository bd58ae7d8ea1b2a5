"""seaify and attach at their edges (issue 16): the design check's refusal, two passes, joints that
cannot become SEAs, bad paths, meshes found through the search path, a time step changed after
attach, an equilibrium past the spring's stop."""

from __future__ import annotations

import os
import warnings

import pybullet as pb
import pybullet_data
import pytest

from sea_arm.cli import main
from sea_arm.config import read_sea_toml
from sea_arm.errors import ConfigError, MeshWarning, ModelError, SeaArmError, SizingError
from sea_arm.model.urdf_refs import resolve_mesh
from sea_arm.robot import attach, seaify

DATA = pybullet_data.getDataPath()
PANDA = os.path.join(DATA, "franka_panda", "panda.urdf")
KUKA = os.path.join(DATA, "kuka_iiwa", "model.urdf")
ELBOW = "panda_joint4"


def _load(urdf, dt=1e-3):
    client = pb.connect(pb.DIRECT)
    pb.setGravity(0, 0, -9.81, physicsClientId=client)
    pb.setTimeStep(dt, physicsClientId=client)
    body = pb.loadURDF(str(urdf), useFixedBase=True, flags=pb.URDF_USE_INERTIA_FROM_FILE,
                       physicsClientId=client)  # fmt: skip
    return client, body


def test_panda_elbow_with_an_mx106_is_refused_in_one_line(tmp_path, capsys):
    out = tmp_path / "panda_mx106.urdf"
    with pytest.raises(SizingError) as refused:
        seaify(PANDA, {ELBOW: "mx106-full"}, out)
    message = str(refused.value)
    assert "\n" not in message and "--force" in message
    assert "panda_joint4: refused (the load exceeds the cap" in message
    assert "MX-106's 10 N m cap" in message and "past its stop" in message
    assert not out.exists() and not out.with_suffix(".sea.toml").exists()  # nothing written
    # the CLI: one error line, status 2; with --force it writes and `check` reports the overload
    assert main(["seaify", PANDA, "--joint", f"{ELBOW}=mx106-full", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: 1 SEA joint(s) cannot hold")
    argv = ["seaify", PANDA, "--joint", f"{ELBOW}=mx106-full", "--out", str(out), "--force"]
    assert main(argv) == 0
    capsys.readouterr()
    assert main(["check", str(out)]) == 1
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("panda_joint4: refused")
    assert "gravity up to 21" in lines[0] and "vs the MX-106's 10 N m cap" in lines[0]
    # attach refuses it too, unless forced; reset refuses a pose past the spring's stop
    client, body = _load(out)
    try:
        with pytest.raises(SizingError, match="force=True"):
            attach(client, body, out)
        with pytest.warns(Warning):
            robot = attach(client, body, out, force=True)
        past_stop = r"16\.2 N m there, past its 12 deg stop .*would need -23\.2 deg"
        with pytest.raises(ConfigError, match=past_stop):
            robot.reset({ELBOW: -1.6})  # the forearm level with the shoulder joints at 0
    finally:
        pb.disconnect(client)


def test_a_second_pass_keeps_the_first_sea(tmp_path):
    first, second = tmp_path / "a" / "one.urdf", tmp_path / "b" / "two.urdf"
    first.parent.mkdir()
    second.parent.mkdir()
    seaify(PANDA, {ELBOW: "ph54-200-eq1"}, first)
    result = seaify(first, {"panda_joint6": "xm430-eq1"}, second)
    servos, springs = read_sea_toml(second.with_suffix(".sea.toml"))
    assert set(servos) == set(springs) == {ELBOW, "panda_joint6"}
    assert servos[ELBOW].model == "PH54-200-S500-R"
    assert set(result.checks) == {ELBOW, "panda_joint6"}
    assert any("kept the SEAs panda_joint4" in note for note in result.notes)
    # and the result attaches with both
    client, body = _load(second)
    try:
        robot = attach(client, body, second)
        assert set(robot.springs) == {ELBOW, "panda_joint6"}
        robot.reset({ELBOW: -1.8, "panda_joint6": 1.9})
        for _ in range(20):
            robot.step({})
            pb.stepSimulation(physicsClientId=client)
        # a third pass may not touch an SEA's joints again
        for name in (f"{ELBOW}_motor", f"{ELBOW}_spring", ELBOW):
            with pytest.raises(ModelError, match="already"):
                seaify(second, {name: "mx28-tpu"}, tmp_path / "three.urdf")
    finally:
        pb.disconnect(client)


def test_bad_joint_lists_and_paths_are_one_line(tmp_path, capsys):
    out = tmp_path / "x.urdf"
    argv = ["seaify", KUKA, "--joint", "lbr_iiwa_joint_7", "--joint", "lbr_iiwa_joint_7=mx64-eq1"]
    assert main([*argv, "--out", str(out)]) == 2
    assert "given twice" in capsys.readouterr().err
    missing = tmp_path / "no" / "such" / "x.urdf"
    assert main(["seaify", KUKA, "--joint", "lbr_iiwa_joint_7", "--out", str(missing)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "an existing folder" in err[0]  # refused, not created
    assert not missing.parent.exists()
    assert main(["seaify", str(tmp_path / "nope.urdf"), "--joint", "j", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no such file" in err[0]
    with pytest.raises(ModelError, match="no such file"):
        seaify(tmp_path / "nope.urdf", {"j": "mx28-tpu"}, out)
    mimic = tmp_path / "mimic.urdf"
    mimic.write_text(
        "<robot name='m'><link name='a'/><link name='b'/><link name='c'/>"
        "<joint name='j1' type='revolute'><parent link='a'/><child link='b'/>"
        "<limit lower='-1' upper='1' effort='1' velocity='1'/></joint>"
        "<joint name='j2' type='revolute'><parent link='b'/><child link='c'/><mimic joint='j1'/>"
        "<limit lower='-1' upper='1' effort='1' velocity='1'/></joint></robot>"
    )
    with pytest.raises(ModelError, match="mimics 'j1'"):
        seaify(mimic, {"j2": "mx28-tpu"}, out)


def test_time_step_or_gravity_changed_after_attach_is_an_error(tmp_path):
    urdf = tmp_path / "kuka.urdf"
    seaify(KUKA, {"lbr_iiwa_joint_6": "mx28-tpu"}, urdf)
    client, body = _load(urdf)
    try:
        robot = attach(client, body, urdf)
        robot.reset({"lbr_iiwa_joint_6": 0.2})
        assert robot.step({}) is True
        pb.setTimeStep(0.002, physicsClientId=client)
        with pytest.raises(SeaArmError, match="time step changed after attach: 0.002 s"):
            robot.step({})
        pb.setTimeStep(0.001, physicsClientId=client)
        robot.step({})
        pb.setGravity(0, 0, -3.7, physicsClientId=client)
        with pytest.raises(SeaArmError, match="gravity changed after attach"):
            robot.step({})
    finally:
        pb.disconnect(client)


def _mesh_package(root):
    """A ROS-style package ``root/arm_pkg`` (urdf/ and meshes/) whose URDF uses package://."""
    package = root / "arm_pkg"
    (package / "urdf").mkdir(parents=True)
    (package / "meshes").mkdir()
    (package / "meshes" / "box.obj").write_text(
        "v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nv 0 0 0.1\nf 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\n"
    )
    urdf = package / "urdf" / "arm.urdf"
    urdf.write_text(
        "<robot name='arm'><link name='base'/>"
        "<link name='l1'><inertial><mass value='0.3'/><origin xyz='0.1 0 0'/>"
        "<inertia ixx='1e-3' iyy='1e-3' izz='1e-3' ixy='0' ixz='0' iyz='0'/></inertial>"
        "<visual><geometry><mesh filename='package://arm_pkg/meshes/box.obj'/></geometry></visual>"
        "<collision><geometry><mesh filename='package://arm_pkg/meshes/box.obj'/></geometry>"
        "</collision></link>"
        "<joint name='j1' type='revolute'><parent link='base'/><child link='l1'/>"
        "<axis xyz='0 1 0'/><limit lower='-1' upper='1' effort='5' velocity='1'/></joint>"
        "</robot>"
    )
    return package, urdf


def test_package_meshes_resolve_through_the_search_path(tmp_path, monkeypatch):
    package, urdf = _mesh_package(tmp_path / "src")
    mesh = package / "meshes" / "box.obj"
    # the package is an ancestor of the URDF (ROS layout): found
    assert resolve_mesh("package://arm_pkg/meshes/box.obj", urdf.parent) == mesh.resolve()
    # elsewhere: found through package_dirs or ROS_PACKAGE_PATH, else reported
    moved = tmp_path / "moved.urdf"
    moved.write_text(urdf.read_text())
    assert resolve_mesh("package://arm_pkg/meshes/box.obj", tmp_path) is None
    assert resolve_mesh("package://arm_pkg/meshes/box.obj", tmp_path, [tmp_path / "src"])
    monkeypatch.setenv("ROS_PACKAGE_PATH", str(package))
    assert resolve_mesh("package://arm_pkg/meshes/box.obj", tmp_path) == mesh.resolve()
    monkeypatch.delenv("ROS_PACKAGE_PATH")
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    with pytest.warns(MeshWarning, match="found nowhere .*--package-path"):
        seaify(moved, {"j1": "mx28-tpu"}, out_dir / "lost.urdf")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        seaify(moved, {"j1": "mx28-tpu"}, out_dir / "found.urdf", package_dirs=[package])
        seaify(urdf, {"j1": "mx28-tpu"}, out_dir / "arm.urdf")
    # the output loads in PyBullet from a third folder
    monkeypatch.chdir(tmp_path)
    client, body = _load(out_dir / "arm.urdf")
    try:
        assert pb.getVisualShapeData(body, physicsClientId=client)
    finally:
        pb.disconnect(client)
    assert str(mesh.resolve()) in (out_dir / "found.urdf").read_text()
    assert "package://arm_pkg/meshes/box.obj" in (out_dir / "lost.urdf").read_text()  # kept
