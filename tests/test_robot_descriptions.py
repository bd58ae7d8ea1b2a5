"""Robot descriptions (issue 27): the social scenarios, campaigns and PFL on robots that look
nothing like the built-in arm, ``sea-arm robot init`` and the model checks.

The robots: a generated 5-DOF humanoid-style right arm (other joint names and axes, an MX-64
shoulder and an MX-28 elbow SEA, :mod:`sea_arm.model.samples`), and pybullet_data's KUKA iiwa and
Franka Panda with P-series SEAs.
"""

from __future__ import annotations

import json
import math
import os
import stat
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pybullet_data
import pytest

from sea_arm import scenarios
from sea_arm.campaign import run_campaign
from sea_arm.config import default_config
from sea_arm.errors import ConfigError, EstimatorWarning, ModelCheckWarning, SizingWarning
from sea_arm.model import RobotModel
from sea_arm.model.checks import model_problems
from sea_arm.model.description import load
from sea_arm.model.samples import HAND, JOINTS, humanoid_arm_urdf
from sea_arm.robot import seaify
from sea_arm.runner import build_config
from sea_arm.runner.robot_init import init_robot
from sea_arm.safety import palm_positions

DATA = pybullet_data.getDataPath()
SEA_ARM = [sys.executable, "-m", "sea_arm.cli"]


def _quiet(fn, *args, **kwargs):
    """``fn`` with the estimator's and the design check's notes (not what is tested) silenced."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", EstimatorWarning)
        warnings.simplefilter("ignore", SizingWarning)
        return fn(*args, **kwargs)


@pytest.fixture(scope="module")
def humanoid(tmp_path_factory) -> Path:
    """The generated arm, seaified (shoulder pitch MX-64, elbow MX-28) and described by
    ``robot init``, in a folder outside the repository."""
    folder = tmp_path_factory.mktemp("humanoid")
    urdf = humanoid_arm_urdf(folder / "arm.urdf")
    _quiet(seaify, urdf, {"r_sho_pitch": "mx64-eq1", "r_el": "mx28-tpu"}, folder / "arm_sea.urdf")
    out = folder / "arm.robot.toml"
    _quiet(init_robot, folder / "arm_sea.urdf", HAND, out, palm_m=(0.0, 0.0, -0.04))
    return out


def test_the_built_in_robots_are_descriptions_with_the_former_defaults():
    """urdf/arm.robot.toml gives the arm the servos, springs and thresholds its preset had (the
    shoulder's spring is the paper's eq. 1 for its MX-64, damping Ks x 8 ms)."""
    from sea_arm.catalogue import PAPER_KS_NM_PER_DEG, TPU_RETARDATION_TIME_S, eq1_ks_nm_per_deg

    config = default_config("arm")
    assert {n: s.model for n, s in config.servos.items()} == {
        "shoulder_pitch": "MX-64", "shoulder_roll": "MX-64", "upper_arm_yaw": "MX-28",
        "elbow": "MX-28"}  # fmt: skip
    shoulder, elbow = config.springs["shoulder_pitch"], config.springs["elbow"]
    assert shoulder.ks_nm_per_deg == eq1_ks_nm_per_deg("MX-64")
    assert elbow.ks_nm_per_deg == PAPER_KS_NM_PER_DEG
    for spring in (shoulder, elbow):
        ks = spring.ks_nm_per_deg * 180.0 / math.pi
        assert spring.damping_nm_s_per_rad == round(ks * TPU_RETARDATION_TIME_S, 4)
    assert (shoulder.tau0_nm, elbow.tau0_nm) == (0.7, 0.2)
    assert (shoulder.guard_fraction, elbow.guard_fraction) == (1.0, 0.85)
    assert set(default_config("bench").springs) == {"bench"}


def test_no_robot_is_special_cased_in_the_scenarios():
    """The social scenarios read the robot's description, never its name."""
    root = Path(__file__).resolve().parent.parent / "sea_arm"
    for path in [*(root / "scenarios").glob("social*.py"), root / "world" / "simulation.py",
                 root / "runner" / "run.py", root / "envs" / "sea_env.py"]:  # fmt: skip
        text = path.read_text()
        assert '== "arm"' not in text and '"palm"' not in text, path.name
        assert '"shoulder_pitch"' not in text and '"elbow"' not in text, path.name


def test_robot_init_infers_a_description(humanoid):
    d = load(str(humanoid))
    assert d.gesture_joints == ("r_sho_pitch", "r_el")  # the SEAs on the chain to the hand
    assert d.hand_link == HAND and d.forearm_link in ("r_forearm", "r_wrist")
    # the person stands in front of the handshake target, facing the robot
    target, person = np.array(d.handshake_target_m), np.array(d.person_position_m)
    assert np.dot(np.array(d.person_facing), target - person) > 0
    assert 0.3 < target[2] < 1.5
    sources = " ".join(d.sources)
    for key in ("gestures.joints", "handshake.target_m", "wave.center_m", "person", "forearm"):
        assert key in sources
    # a built configuration names the robot's own joints and the description's target
    config = build_config("handshake", sets=[f'robot="{humanoid}"'])
    assert set(config.springs) == {"r_sho_pitch", "r_el"}
    assert config.scenario.target_m == d.handshake_target_m


def _run(scenario: str, robot: Path, *sets: str):
    config = build_config(scenario, sets=[f'robot="{robot}"', *sets])
    return _quiet(scenarios.get(scenario).run, config), config


def test_handshake_tug_on_the_humanoid_touches_the_hand_and_names_its_joints(humanoid):
    result, _ = _run("handshake-tug", humanoid)
    metrics = result.metrics
    assert metrics["peak_contact_force_n"] > 1.0  # the person really grips the hand
    assert set(metrics["servo_overload"]) == {"r_sho_pitch", "r_el"}
    assert set(metrics["peak_spring_deflection_deg"]) == {"r_sho_pitch", "r_el"}
    assert metrics["hand_position_error_m"] < 0.03  # the palm was at the target at the grip
    # the joints without a servo were held stiff at rest
    for joint in ("r_sho_roll", "r_arm_yaw", "r_wr_yaw"):
        assert np.ptp(result.log[f"{joint}.arm_rad"]) < 1e-3
    assert "pfl" in metrics and set(metrics["pfl"]["by_region"]) >= {"hand"}


def test_wave_bump_on_the_humanoid_moves_the_hand_and_the_bump_meets_it(humanoid):
    result, config = _run("wave-bump", humanoid)
    metrics = result.metrics
    assert metrics["peak_contact_force_n"] > 1.0
    model = load(str(humanoid)).model()
    log = result.log
    marks = metrics["gesture_marks_s"]
    during = (log["time_s"] >= marks["wave"]) & (log["time_s"] <= marks["wave_end"])
    palm = palm_positions({k: v[during] for k, v in log.items()}, model, "nominal")
    assert float(np.linalg.norm(np.ptp(palm, axis=0))) >= 0.05  # the wave moves the hand


def test_a_campaign_and_pfl_run_on_the_humanoid(humanoid, tmp_path):
    summary = _quiet(run_campaign, "handshake", 6, 0, tmp_path / "c", workers=1,
                     sets=[f'robot="{humanoid}"'])  # fmt: skip
    assert summary["samples"] == 6 and summary["errors"] == 0
    rows = [json.loads(line) for line in (tmp_path / "c" / "rows.jsonl").read_text().splitlines()]
    assert all(set(r["metrics"]["servo_overload"]) == {"r_sho_pitch", "r_el"} for r in rows)
    assert all(r["metrics"]["peak_contact_force_n"] > 0 for r in rows)
    manifest = json.loads((tmp_path / "c" / "campaign.json").read_text())
    assert manifest["fidelity_check"]["used"] == "exact"
    command = [*SEA_ARM, "pfl", "wave", "--set", f"robot={humanoid}", "--json"]
    command += ["--out", str(tmp_path / "pfl")]  # never into the checkout
    done = subprocess.run(command, capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    table = json.loads(done.stdout)
    assert set(table["regions_judged"]) == {"hand", "lower_arm", "upper_arm", "chest"}


def test_a_fast_campaign_on_another_robot_checks_its_fidelity_first(humanoid, tmp_path):
    """The fast fidelity was validated on the built-in arm only: elsewhere a seeded handful runs
    at both fidelities, and the manifest records which one the campaign used and why."""
    from sea_arm.errors import FidelityWarning

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        summary = run_campaign("handshake", 3, 0, tmp_path / "f", workers=1, fidelity="fast",
                               sets=[f'robot="{humanoid}"'])  # fmt: skip
    check = json.loads((tmp_path / "f" / "campaign.json").read_text())["fidelity_check"]
    assert check["checked"] and check["samples"] == 3 and check["requested"] == "fast"
    assert summary["fidelity"] == check["used"]
    disagreed = bool(check["differences"])
    assert (check["used"] == "exact") == disagreed
    assert any(issubclass(w.category, FidelityWarning) for w in caught) == disagreed


def test_robot_init_refuses_in_one_line(tmp_path, humanoid):
    urdf = humanoid.parent / "arm_sea.urdf"
    with pytest.raises(ConfigError, match="a link of arm_sea.urdf"):
        init_robot(urdf, "no_such_link", tmp_path / "x.robot.toml")
    with pytest.raises(ConfigError, match="handshake height"):
        _quiet(init_robot, urdf, HAND, tmp_path / "x.robot.toml", height_m=2.5)
    # a hand on a chain without an SEA: only the wrist seaified, the hand link is r_wrist's...
    plain = humanoid_arm_urdf(tmp_path / "plain.urdf")
    _quiet(seaify, plain, {"r_sho_pitch": "mx64-eq1"}, tmp_path / "one.urdf")
    with pytest.raises(ConfigError, match="chain with an SEA"):
        init_robot(tmp_path / "one.urdf", "torso", tmp_path / "x.robot.toml")
    command = [*SEA_ARM, "robot", "init", str(urdf), "--hand", "nope"]
    command += ["--out", str(tmp_path / "y.robot.toml")]
    done = subprocess.run(command, capture_output=True, text=True)
    assert done.returncode == 2 and done.stderr.count("\n") == 1 and "Traceback" not in done.stderr
    assert not (tmp_path / "x.robot.toml").exists()


def test_a_link_without_inertial_is_named_by_every_entry_point(tmp_path):
    """seaify, attach, check and robot init say which link has no <inertial> and what PyBullet
    (1 kg) and Pinocchio (0 kg) each assume."""
    import pybullet as pb

    from sea_arm.robot import attach

    urdf = humanoid_arm_urdf(tmp_path / "arm.urdf", inertial_less="r_wrist")
    expected = r"r_wrist.*PyBullet gives it 1 kg.*Pinocchio 0 kg"
    with pytest.warns(ModelCheckWarning, match=expected):
        _quiet(seaify, urdf, {"r_sho_pitch": "mx64-eq1", "r_el": "mx28-tpu"}, tmp_path / "s.urdf")
    sea = tmp_path / "s.urdf"
    done = subprocess.run([*SEA_ARM, "check", str(sea)], capture_output=True, text=True)
    assert "r_wrist" in done.stdout and "Pinocchio 0 kg" in done.stdout
    client = pb.connect(pb.DIRECT)
    try:
        pb.setTimeStep(1e-3, physicsClientId=client)
        body = pb.loadURDF(str(sea), useFixedBase=True, flags=pb.URDF_USE_INERTIA_FROM_FILE,
                           physicsClientId=client)  # fmt: skip
        with pytest.warns(ModelCheckWarning, match=expected):
            _quiet(attach, client, body, sea)
    finally:
        pb.disconnect(client)
    found = _quiet(init_robot, sea, HAND, tmp_path / "r.robot.toml")
    assert any("r_wrist" in line and "Pinocchio 0 kg" in line for line in found["warnings"])


def test_a_mesh_that_differs_only_in_case_names_the_file_that_exists(tmp_path):
    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes" / "part.stl").write_bytes(b"solid x\nendsolid x\n")
    urdf = humanoid_arm_urdf(tmp_path / "arm.urdf")
    text = urdf.read_text().replace(
        '<visual><origin xyz="0 0 -0.035"/><geometry><box size="0.03 0.06 0.07"/>',
        '<visual><origin xyz="0 0 -0.035"/><geometry><mesh filename="meshes/PART.STL"/>',
        1,
    )
    urdf.write_text(text)
    problems = model_problems(urdf)
    assert any("PART.STL" in p and str(tmp_path / "meshes" / "part.stl") in p for p in problems)


def test_the_design_checks_worst_load_is_the_true_maximum_whatever_the_seed(humanoid):
    """The reported maximum gravity load (refined by a local search) matches a dense grid over
    the two joints that carry the elbow's load to 0.5 %, and neither it nor its angle moves
    with the seed."""
    from sea_arm.config import read_sea_toml
    from sea_arm.robot.sizing import check_design

    urdf = humanoid.parent / "arm_sea.urdf"
    model = RobotModel(urdf)
    servos, springs = read_sea_toml(urdf.with_suffix(".sea.toml"))
    checks = [check_design(model, servos, springs, other_poses=16, seed=s) for s in (0, 1, 2)]
    for name in ("r_sho_pitch", "r_el"):
        loads = {c[name].load_max_nm for c in checks}
        angles = {round(c[name].worst_pose_deg[name], 6) for c in checks}
        assert len(loads) == 1 and len(angles) == 1, name
    # independent: a dense grid of the shoulder pitch x the elbow (the roll and yaw at 0 hold
    # the arm in the plane where both loads peak), Pinocchio's gravity
    v = model.v_index["r_el_spring"]
    lo_s, hi_s = model.position_limits["r_sho_pitch_motor"]
    lo_e, hi_e = model.position_limits["r_el_motor"]
    best = 0.0
    for a in np.linspace(lo_s, hi_s, 241):
        for b in np.linspace(lo_e, hi_e, 241):
            q = model.q_from_dict({"r_sho_pitch_motor": a, "r_el_motor": b})
            best = max(best, abs(float(model.gravity(q)[v])))
    assert checks[0]["r_el"].load_max_nm == pytest.approx(best, rel=0.005)
    assert checks[0]["r_el"].load_max_nm >= best * (1 - 1e-6)


@pytest.mark.parametrize(
    "name, source, seas, hand",
    [
        ("iiwa", "kuka_iiwa/model.urdf",
         {"lbr_iiwa_joint_4": "ph54-100-eq1", "lbr_iiwa_joint_6": "xm540-eq1"}, "lbr_iiwa_link_7"),
        ("panda", "franka_panda/panda.urdf",
         {"panda_joint4": "ph54-200-eq1", "panda_joint6": "xm430-eq1"}, "panda_hand"),
    ],
)  # fmt: skip
def test_pybullet_data_arms_get_a_description_and_a_handshake(tmp_path, name, source, seas, hand):
    """robot init on two published arms (mesh links, joints without servos held stiff), then a
    handshake in which the person touches the hand and the verdict names their joints."""
    urdf = tmp_path / f"{name}_sea.urdf"
    _quiet(seaify, os.path.join(DATA, source), seas, urdf)
    out = tmp_path / f"{name}.robot.toml"
    _quiet(init_robot, urdf, hand, out)
    result, _ = _run("handshake", out)
    metrics = result.metrics
    assert metrics["peak_contact_force_n"] > 1.0
    assert set(metrics["servo_overload"]) == set(seas)
    assert metrics["hand_position_error_m"] < 0.05


def test_outputs_honour_the_umask(tmp_path, humanoid):
    """Under umask 022 a run's files are 0644 and its folder 0755, as are seaify's and robot
    init's outputs (not tempfile's 0600 / 0700)."""
    old = os.umask(0o022)
    try:
        done = subprocess.run([*SEA_ARM, "run", "wave", "--set", f"robot={humanoid}", "--out",
                               str(tmp_path / "run"), "--quiet", "--no-replay"],
                              capture_output=True, text=True, timeout=300)  # fmt: skip
        assert done.returncode == 0, done.stderr
        urdf = humanoid_arm_urdf(tmp_path / "a.urdf")
        _quiet(seaify, urdf, {"r_el": "mx28-tpu"}, tmp_path / "b.urdf")
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "run").stat().st_mode) == 0o755
    for path in (tmp_path / "run").iterdir():
        assert stat.S_IMODE(path.stat().st_mode) == 0o644, path.name
    for path in (humanoid, tmp_path / "b.urdf", tmp_path / "b.sea.toml"):
        assert stat.S_IMODE(path.stat().st_mode) in (0o644,), path.name


def test_a_tug_is_given_in_the_persons_axes():
    """x towards the person, z up: on the built-in arm (the person faces -x) the world's axes."""
    from sea_arm.scenarios.social import person_frame, person_to_world

    assert np.array_equal(person_frame(load("arm")), np.eye(3))

    class Facing:
        person_facing = (0.0, 1.0, 0.0)  # a person on the robot's -y side, facing +y

    assert person_to_world(Facing, (5.0, 0.0, -3.0)) == pytest.approx((0.0, -5.0, -3.0))


def test_keys_follow_the_described_robot(humanoid):
    done = subprocess.run([*SEA_ARM, "keys", "handshake", "--set", f"robot={humanoid}", "--json"],
                          capture_output=True, text=True, timeout=120)  # fmt: skip
    assert done.returncode == 0, done.stderr
    keys = {row["key"] for row in json.loads(done.stdout)}
    assert "springs.r_el.tau0_nm" in keys and "servos.r_sho_pitch.model" in keys
    assert not any(k.startswith("springs.elbow") for k in keys)
    assert JOINTS[3] == "r_el"


def test_gym_and_validate_take_a_description(humanoid):
    """The Gym handshake steps the described robot's joints; `validate --robot` compares its
    gravity, mass matrix and spring modes with MuJoCo's, and they agree."""
    import gymnasium as gym

    import sea_arm.envs  # noqa: F401  (registers the environments)
    from sea_arm.validation import run_validation

    env = _quiet(gym.make, "sea_arm/Handshake-v0", robot=str(humanoid))
    try:
        observation, _ = _quiet(env.reset, seed=0)
        assert env.unwrapped.joint_names == ["r_sho_pitch", "r_el"]
        _quiet(env.step, np.zeros(env.action_space.shape, dtype=np.float32))
    finally:
        env.close()
    results = _quiet(run_validation, 0, 3, 2000.0, str(humanoid))
    names = [c["name"] for c in results["checks"]]
    assert any("mass matrix" in n for n in names) and any("r_el spring mode" in n for n in names)
    assert results["passed"], [c for c in results["checks"] if not c["pass"]]
