"""The servo catalogue: each family's register conversions, torque caps and torque-speed lines,
from the datasheet values (ROBOTIS e-manual), through the one servo model."""

from __future__ import annotations

import math

import pytest

from sea_arm.actuator.servo import DynamixelServo
from sea_arm.catalogue import DYNAMIXEL, RPM
from sea_arm.config import ServoConfig, from_dict
from sea_arm.errors import ConfigError

REL = 1e-12  # conversions are exact arithmetic on datasheet numbers


def _servo(**changes) -> DynamixelServo:
    return DynamixelServo(ServoConfig(**changes), -math.pi, math.pi, quantised=False, dt_s=1e-3)


def test_protocol1_mx_is_unchanged():
    servo = _servo(model="MX-28", p_gain=32)
    # Kp = P/8 per pulse, duty over 1023, 4096 pulses a turn, 2.5 N m stall at 12 V
    assert servo.stiffness_nm_per_rad == pytest.approx(2.5 * 4.0 * 4096 / (2 * math.pi) / 1023)
    assert servo.max_torque_nm == pytest.approx(2.5 * 374 / 1023, rel=REL)


def test_protocol2_x_gain_and_current_limit():
    servo = _servo(model="XM430-W350")  # defaults: 12 V, P = 800, Current Limit 1193
    pulses_per_rad = 4096 / (2 * math.pi)
    assert servo.kp == pytest.approx(800 / 128, rel=REL)  # K_PP = P / 128
    assert servo.stiffness_nm_per_rad == pytest.approx(4.1 * 6.25 * pulses_per_rad / 885)
    assert servo.max_torque_nm == pytest.approx(4.1, rel=REL)  # 3.2 A > the 2.3 A stall current
    # a lower Current Limit caps the torque at k_t I, k_t = stall torque / stall current
    limited = _servo(model="XM430-W350", torque_limit=400)
    assert limited.max_torque_nm == pytest.approx(4.1 / 2.3 * 400 * 2.69e-3, rel=REL)
    # XM540-W270: the datasheet's 2.409 N m/A at 12 V is its stall torque / stall current
    assert DYNAMIXEL["XM540-W270"].torque_constant(12.0) == pytest.approx(2.409, abs=5e-4)


def test_p_series_line_and_continuous_cap():
    servo = _servo(model="PH54-200-S500-R")  # 24 V, Current Limit = continuous 9.3 A
    assert servo.max_torque_nm == pytest.approx(44.7, rel=1e-9)
    # the torque-speed line runs through no load (33.1 rpm) and the continuous point
    tau = servo.stall_torque_nm * (1.0 - 29.0 * RPM / servo.no_load_speed_rad_s)
    assert tau == pytest.approx(44.7, rel=1e-9)
    assert servo.resolution_rad == pytest.approx(2 * math.pi / 1_003_846, rel=REL)
    assert _servo(model="PH54-100-S500-R").max_torque_nm == pytest.approx(25.3, rel=1e-9)


def test_every_model_holds_a_position_and_has_its_datasheet_defaults():
    for name, sheet in DYNAMIXEL.items():
        cfg = ServoConfig(model=name)
        assert cfg.supply_v == sheet.nominal_supply_v and cfg.p_gain == sheet.default_p_gain
        servo = DynamixelServo(cfg, -1.0, 1.0, quantised=True, dt_s=1e-3)
        servo.set_goal(0.5)
        assert servo.torque(0.0, 0.0) == pytest.approx(servo.max_torque_nm)  # saturated towards
        assert 0 < servo.max_torque_nm <= servo.stall_torque_nm + 1e-12
        assert sheet.armature_kg_m2 > 0 and sheet.mass_kg > 0


def test_each_model_refuses_registers_outside_its_own_range():
    with pytest.raises(ConfigError, match=r"torque_limit=1194: an integer in 1..1193"):
        ServoConfig(model="XM430-W350", torque_limit=1194)
    with pytest.raises(ConfigError, match=r"p_gain=300: .*0..254"):
        ServoConfig(model="MX-28", p_gain=300)
    assert ServoConfig(model="XM540-W270", p_gain=300).p_gain == 300
    with pytest.raises(ConfigError, match=r"supply_v=12.0: within the PH54-200-S500-R"):
        ServoConfig(model="PH54-200-S500-R", supply_v=12.0)


def test_a_new_model_brings_its_own_defaults_over_an_old_table():
    mx = ServoConfig(model="MX-28", torque_limit=200)
    moved = from_dict(ServoConfig, {"model": "PH54-100-S500-R"}, "servos.elbow", mx)
    assert (moved.supply_v, moved.torque_limit, moved.p_gain) == (24.0, 5500, 502)
    kept = from_dict(ServoConfig, {"p_gain": 40}, "servos.elbow", mx)
    assert kept.torque_limit == 200
