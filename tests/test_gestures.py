"""Gestures: the hand reaches the handshake target, limits and servo speeds are respected, the
references are smooth, and bad gestures are refused."""

from __future__ import annotations

import numpy as np
import pytest

from sea_arm.cli import main
from sea_arm.runner import build_config, run_scenario
from sea_arm.scenarios.social import handshake_trajectory, wave_trajectory
from sea_arm.world.simulation import Simulation

HAND_TOL_M = 0.01  # the issue: palm within 1 cm of the handshake target, untouched


@pytest.fixture(scope="module")
def nominal(tmp_path_factory):
    out = {}
    for name in ("handshake-nominal", "wave"):
        config = build_config(name)
        out[name] = (config, run_scenario(name, config, tmp_path_factory.mktemp(name)))
    return out


def test_handshake_hand_reaches_the_target(nominal):
    config, metrics = nominal["handshake-nominal"]
    assert metrics["hand_position_error_m"] < HAND_TOL_M
    # the timing of human handshakes (Cabibihan et al. 2022)
    assert metrics["gesture_marks_s"]["grip"] == pytest.approx(0.92 + 0.3)


@pytest.mark.parametrize("name", ["handshake-nominal", "wave"])
def test_nominal_gestures_trigger_nothing(nominal, name):
    _, metrics = nominal[name]
    assert sum(metrics["false_switches"].values()) == 0
    assert sum(metrics["switch_count"].values()) == 0
    assert sum(metrics["joint_limit_violations"].values()) == 0
    assert not any(metrics["servo_overload"].values())
    assert max(metrics["peak_speed_fraction"].values()) <= 0.8


def _references(name):
    config = build_config(name)
    with Simulation(config) as sim:
        build = handshake_trajectory if name.startswith("handshake") else wave_trajectory
        trajectory = build(sim, config.scenario)
        limits = {
            n: sim.model.position_limits[sim.model.servo_joints[n]] for n in sim.robot.servo_names
        }
        model = sim.model
    t = np.arange(0.0, trajectory.duration_s, 0.001)
    refs = [trajectory(x) for x in t]
    return model, trajectory, limits, t, refs


@pytest.mark.parametrize("name", ["handshake", "wave"])
def test_references_are_smooth_and_inside_the_limits(name):
    _, trajectory, limits, t, refs = _references(name)
    for joint, (lower, upper) in limits.items():
        angle = np.array([r[0][joint] for r in refs])
        rate = np.array([r[1][joint] for r in refs])
        assert angle.min() >= lower and angle.max() <= upper
        # the analytic velocity is the derivative of the angle (finite differences)
        np.testing.assert_allclose(np.gradient(angle, t)[1:-1], rate[1:-1], atol=2e-3)
        # continuous velocity and acceleration (minimum jerk): no step anywhere. A velocity step
        # (say a sine starting at full speed) would be ~1 rad/s in one ms.
        acceleration = np.gradient(rate, t)
        assert np.abs(np.diff(rate)).max() < 0.05  # [rad/s per ms]
        assert np.abs(np.diff(acceleration)).max() < 1.0  # [rad/s^2 per ms]: jerk < 1000


def test_wave_raises_the_forearm_and_waves_at_one_hertz():
    model, trajectory, _, t, refs = _references("wave")
    start, end = trajectory.marks["wave"], trajectory.marks["wave_end"]
    inside = (t > start) & (t < end)
    palm_y = []
    for k in np.flatnonzero(inside)[::10]:
        q = model.q_from_dict({model.servo_joints[n]: v for n, v in refs[k][0].items()})
        palm, elbow = model.frame_position(q, "palm"), model.frame_position(q, "forearm_link")
        assert palm[2] > elbow[2] + 0.15  # forearm up
        palm_y.append(palm[1])
    palm_y = np.array(palm_y) - np.mean(palm_y)
    crossings = np.count_nonzero(np.diff(np.sign(palm_y)) != 0)
    assert crossings == pytest.approx(2 * 3, abs=1)  # three side-to-side cycles
    assert (end - start) == pytest.approx(3.0)


@pytest.mark.parametrize(
    ("assignment", "key"),
    [
        ("scenario.target_m=[0.9, -0.2, 0.85]", "scenario.target_m"),
        ("scenario.reach_s=0.2", "scenario.reach_s"),
        ("scenario.grip_stiffness_n_per_m=50000", "grip_stiffness_n_per_m"),
        ("scenario.shake_frequency_hz=20", "shake_frequency_hz"),
        ("scenario.tug_force_n=[500, 0, 0]", "tug_force_n"),
    ],
)
def test_bad_gestures_and_people_are_refused(tmp_path, capsys, assignment, key):
    status = main(["run", "handshake", "--set", assignment, "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert status == 2 and key in err and "Traceback" not in err


def test_too_fast_wave_is_refused(capsys):
    assert main(["run", "wave", "--set", "scenario.raise_s=0.3"]) == 2
    err = capsys.readouterr().err
    assert "scenario.raise_s=0.3" in err and "no-load speed" in err


def test_the_shared_ik_solver_answers_as_a_fresh_one():
    """One placo solver per URDF (placo never frees one): a solve after others is bit-identical
    to a fresh solver's."""
    from sea_arm.control.gestures import ArmIK, shared_arm_ik
    from sea_arm.model import ROBOTS, RobotModel

    arm = ROBOTS["arm"]
    HANDSHAKE_SEED, wave_seed = arm.handshake_seed_rad, arm.wave_seed_rad
    model = RobotModel(arm.urdf)
    shared = shared_arm_ik(model)
    assert shared_arm_ik(RobotModel(arm.urdf)) is shared
    handshake, wave = build_config("handshake").scenario, build_config("wave").scenario
    shared.solve(wave.center_m, wave_seed)  # history the next solve must not depend on
    assert shared.solve(handshake.target_m, HANDSHAKE_SEED) == ArmIK(model).solve(
        handshake.target_m, HANDSHAKE_SEED
    )
    with pytest.raises(ValueError, match="every servo joint"):
        shared.solve(handshake.target_m, {"elbow": 1.0})
