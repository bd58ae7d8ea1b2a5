"""Safety metrics against hand-computed cases on a synthetic log."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sea_arm.config import default_config
from sea_arm.safety import iso15066, safety_metrics
from sea_arm.world.simulation import Simulation

DT = 0.01


@pytest.fixture(scope="module")
def robot():
    with Simulation(default_config("arm")) as sim:
        yield sim.robot


def synthetic_log(robot, n=400):
    """4 s at rest in the zero pose; contact from 1.0 to 2.0 s."""
    t = np.arange(n) * DT
    log = {"time_s": t}
    for name in robot.servo_names:
        for key in ("arm_rad", "motor_rad", "reference_rad", "reference_modified_rad", "goal_rad"):
            log[f"{name}.{key}"] = np.zeros(n)
        log[f"{name}.mode"] = np.zeros(n)
        log[f"{name}.servo_torque_nm"] = np.zeros(n)
        if name in robot.springs:
            log[f"{name}.spring_rad"] = np.zeros(n)
            log[f"{name}.spring_torque_nm"] = np.zeros(n)
            log[f"{name}.tau_interaction_nm"] = np.zeros(n)
    touching = (t >= 1.0) & (t < 2.0)
    log["human.touching"] = touching.astype(float)
    log["human.force_n"] = np.where(touching, 10.0, 0.0)
    return log


def test_switches_compensation_time_and_false_switches(robot):
    log = synthetic_log(robot)
    mode = log["elbow.mode"]
    mode[120:150] = 1  # during contact: 0.3 s
    mode[205:210] = 1  # 0.05 s after the release: allowed (the spring unloads)
    mode[300:320] = 1  # nobody touching: a false switch
    m = safety_metrics(log, robot, "hand")
    assert m["switch_count"]["elbow"] == 3
    assert m["false_switches"]["elbow"] == 1
    assert m["time_in_compensation_s"]["elbow"] == pytest.approx((30 + 5 + 20) * DT)
    assert m["false_switches"]["shoulder_pitch"] == 0


def _drive(robot, joint_slot_torques: dict[int, list[float]]) -> None:
    """Step the robot's actuator path with scripted torques on some slots (the peak trackers
    see them exactly as they see the models' torques)."""
    robot.reset_peaks()
    saved = list(robot._torque_fns)
    steps = max(len(v) for v in joint_slot_torques.values())
    try:
        for k in range(steps):
            for slot, values in joint_slot_torques.items():
                value = values[k] if k < len(values) else 0.0
                robot._torque_fns[slot] = lambda q, v, value=value: value
            robot.apply_actuators()
    finally:
        robot._torque_fns[:] = saved


def _servo_slot(robot, name):
    return robot._servo_slots[robot.driven.index(name)][0]


def test_overload_is_a_saturation_that_lasts(robot):
    """Saturation is counted every physics step (1 ms), not from the 100 Hz log."""
    cap = robot.servos["elbow"].max_torque_nm
    slot = _servo_slot(robot, "elbow")
    _drive(robot, {slot: [0.0] * 5 + [-cap] * 15 + [0.0] * 5 + [cap] * 19})  # 15 and 19 ms
    m = safety_metrics(synthetic_log(robot), robot, "hand")
    assert not m["servo_overload"]["elbow"]
    assert m["peak_servo_torque_nm"]["elbow"] == pytest.approx(cap)
    _drive(robot, {slot: [0.0] * 5 + [cap] * 21})  # 21 ms at the cap
    assert safety_metrics(synthetic_log(robot), robot, "hand")["servo_overload"]["elbow"]


def test_contact_force_and_iso_margin(robot):
    m = safety_metrics(synthetic_log(robot), robot, "hand")
    assert m["peak_contact_force_n"] == 10.0
    assert m["iso15066"]["quasi_static_limit_n"] == 140.0  # ISO/TS 15066 hand/fingers
    assert m["iso15066"]["transient_limit_n"] == 280.0
    assert m["iso15066"]["margin"] == pytest.approx(14.0)
    assert iso15066("lower arm", 320.0)["transient_margin"] == pytest.approx(1.0)


def test_spring_peaks_limits_and_tracking(robot):
    log = synthetic_log(robot)
    spring_slot = next(k for k, s in robot._spring_slots if s is robot.plant_springs["elbow"])
    _drive(robot, {spring_slot: [0.1, -0.26, 0.2]})  # one 1 ms step at -0.26 N m
    lower = robot.model.position_limits["elbow_motor"][0]
    log["elbow.motor_rad"][330:335] = lower - math.radians(2)  # 5 samples beyond the limit
    log["shoulder_roll.arm_rad"][:] = math.radians(1.0)  # 1 deg tracking error everywhere
    m = safety_metrics(log, robot, "hand")
    assert m["peak_spring_torque_nm"]["elbow"] == pytest.approx(0.26)
    assert m["joint_limit_violations"]["elbow"] == 5
    assert m["tracking_rms_deg"]["shoulder_roll"] == pytest.approx(1.0)


def test_recovery_time_from_the_palm_back_within_two_cm(robot):
    log = synthetic_log(robot)
    # the elbow displaced after the release (t = 2.0 s) until 2.5 s: the palm is 0.23 m from
    # the elbow axis, so 10 deg moves it 4 cm, 3 deg 1.2 cm (inside 2 cm)
    t = log["time_s"]
    log["elbow.motor_rad"][(t >= 1.5) & (t < 2.5)] = math.radians(10.0)
    log["elbow.motor_rad"][(t >= 2.5) & (t < 2.8)] = math.radians(3.0)
    m = safety_metrics(log, robot, "hand", grip_time_s=1.0, target_m=(0.0, -0.2, 0.53))
    assert m["recovery_time_s"] == pytest.approx(0.5)
    assert m["hand_position_error_m"] == pytest.approx(0.0, abs=0.002)  # zero pose: palm there


def test_a_run_that_ends_off_the_gesture_says_how_long_it_looked(robot):
    """Off the gesture at the last sample: no recovery; the verdict names the window when it is
    shorter than the limit (the arm may still have come back) and the limit when it is not."""
    from sea_arm.safety.criteria import RECOVERY_LIMIT_S, recovery_failure
    from sea_arm.safety.verdict import judge

    log = synthetic_log(robot)  # released at 2.0 s, the log ends at 3.99 s
    log["elbow.motor_rad"][log["time_s"] >= 1.5] = math.radians(10.0)  # never back
    m = safety_metrics(log, robot, "hand")
    assert m["recovery_time_s"] is None
    assert m["observed_after_release_s"] == pytest.approx(1.99)
    assert "in the 1.99 s the run went on after the release" in recovery_failure(m)
    assert any("1.99 s" in f for f in judge(m | {"gesture_marks_s": {}}, {}).failures)
    longer = synthetic_log(robot, n=int((2.0 + RECOVERY_LIMIT_S) / DT) + 50)
    longer["elbow.motor_rad"][longer["time_s"] >= 1.5] = math.radians(10.0)
    m = safety_metrics(longer, robot, "hand")
    assert recovery_failure(m) == f"no return to the gesture within {RECOVERY_LIMIT_S:g} s (None)"
    # back in time: passes; the default handshake looks past the limit
    assert recovery_failure({"recovery_time_s": 0.5, "observed_after_release_s": 1.0}) is None
    from sea_arm.scenarios.social import HandshakeParams

    assert HandshakeParams().return_s + HandshakeParams().rest_s > RECOVERY_LIMIT_S
