"""Dynamixel servo: no-load speed, stall torque, the Torque Limit register, quantisation and the
paper's calibration (section 3.1)."""

from __future__ import annotations

import dataclasses
import math

import pytest

from sea_arm.actuator.servo import TICKS_PER_RAD, DynamixelServo
from sea_arm.catalogue import DYNAMIXEL, eq1_stiffness_nm_per_deg
from sea_arm.config import ControllerConfig, PhysicsConfig, ServoConfig
from sea_arm.world.simulation import AxisTorque, Simulation

from .conftest import config_for

SPEED_TOL = 0.03  # relative, measured no-load speed vs datasheet
DT = 1e-3


def _servo(**changes) -> DynamixelServo:
    return DynamixelServo(ServoConfig(**changes), -math.pi, math.pi, quantised=True, dt_s=DT)


def test_stall_torque_and_torque_limit():
    full = _servo(torque_limit=1023)
    full.set_goal(1.0)
    assert full.torque(0.0, 0.0) == pytest.approx(2.5)  # MX-28 at 12 V, e-manual
    limited = _servo(torque_limit=512)
    limited.set_goal(-1.0)
    assert limited.torque(0.0, 0.0) == pytest.approx(-2.5 * 512 / 1023)


def test_torque_speed_line():
    servo = _servo(torque_limit=1023)
    servo.set_goal(2.0)
    no_load = DYNAMIXEL["MX-28"].at_supply(12.0)[1]
    assert servo.torque(0.0, no_load) == pytest.approx(0.0, abs=1e-12)
    assert servo.torque(0.0, no_load / 2) == pytest.approx(1.25)
    # back-driven: the load turns the output against the goal; the cap bounds the torque
    assert servo.torque(0.0, -no_load) == pytest.approx(2.5)


def test_supply_voltage_interpolates_the_datasheet():
    stall, speed = DYNAMIXEL["MX-28"].at_supply(14.8)
    assert (stall, speed) == pytest.approx((3.1, 67 * 2 * math.pi / 60))


def test_goal_is_quantised_and_clamped():
    servo = DynamixelServo(ServoConfig(), -1.0, 1.0, quantised=True, dt_s=DT)
    held = servo.set_goal(0.123456)
    assert held * TICKS_PER_RAD == pytest.approx(round(0.123456 * TICKS_PER_RAD))
    # a position within half a tick of the goal produces no torque
    assert servo.torque(held + 0.4 / TICKS_PER_RAD, 0.0) == 0.0
    assert servo.torque(held + 0.6 / TICKS_PER_RAD, 0.0) < 0.0
    assert servo.set_goal(5.0) == pytest.approx(round(1.0 * TICKS_PER_RAD) / TICKS_PER_RAD)


def test_p_gain_holding_stiffness_from_registers():
    servo = _servo(p_gain=32)
    # Kp = P/8 = 4 duty-units per tick over 1023: 4 * 651.9 / 1023 * 2.5 N m per rad
    assert servo.stiffness_nm_per_rad == pytest.approx(4 * 4096 / (2 * math.pi) / 1023 * 2.5)


def test_no_load_speed_in_pybullet():
    config = config_for(
        "bench",
        physics=PhysicsConfig(gravity_m_per_s2=0.0),
        controller=ControllerConfig(gravity_feedforward=False, velocity_feedforward=False),
    )
    with Simulation(config) as sim:
        sim.reset({"bench": 0.0})
        peak = 0.0
        for _ in range(60):
            sim.run(0.01, lambda t: ({"bench": math.radians(200)}, {}))
            peak = max(peak, sim.robot.joint_velocities()["bench_motor"])
    no_load = DYNAMIXEL["MX-28"].at_supply(12.0)[1]
    assert peak == pytest.approx(no_load, rel=SPEED_TOL)


def _holds(load_nm: float) -> bool:
    """Rigid bench (spring locked), arm hanging, a constant load on the output for 3 s: does the
    servo hold (the output moves less than 10 deg)?"""
    config = config_for(
        "bench",
        physics=PhysicsConfig(gravity_m_per_s2=0.0),
        controller=ControllerConfig(mode="rigid"),
    )
    with Simulation(config) as sim:
        sim.reset({"bench": math.radians(90)})
        sim.loads.append(AxisTorque("bench_spring", lambda t: -load_nm))
        sim.run(3.0, lambda t: ({"bench": math.radians(90)}, {}))
        moved = abs(sim.robot.arm_angles()["bench"] - math.radians(90))
    return moved < math.radians(10)


def test_default_calibration_reproduces_the_papers_max_torque():
    """The paper: T_max = 0.64 / 0.7 = 0.914 N m; Kd = 0.7 T_max / 10 deg = 0.064 N m/deg."""
    assert ServoConfig().max_torque_nm == pytest.approx(0.914, abs=0.002)
    assert eq1_stiffness_nm_per_deg(ServoConfig().max_torque_nm) == pytest.approx(0.064, abs=5e-4)
    assert _holds(0.88)
    assert not _holds(0.95)


def test_servo_config_rejects_bad_registers():
    from sea_arm.errors import ConfigError

    with pytest.raises(ConfigError, match="torque_limit"):
        ServoConfig(torque_limit=2000)
    with pytest.raises(ConfigError, match="model"):
        dataclasses.replace(ServoConfig(), model="XM-430")
