"""The servo beyond the ideal (issue 30), each model against a closed form of its own: backlash
against the dead band's free oscillation, the supply's sag against the resistive divider at
stall, the winding temperature against the first-order step response and its shutdown, the
bus's latency against the readings' age and its timing against the packets counted by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sea_arm.actuator.lumped import LumpedSea
from sea_arm.actuator.servo import DynamixelServo, plant_servo_config
from sea_arm.actuator.spring import SpringModel
from sea_arm.catalogue.bus_timing import BusTiming
from sea_arm.catalogue.dynamixel import DYNAMIXEL
from sea_arm.config import PlantConfig, ServoConfig
from sea_arm.errors import ConfigError
from sea_arm.runner import build_config


def _servo(**keys) -> DynamixelServo:
    cfg = ServoConfig(model="MX-28", torque_limit=1023, **keys)
    return DynamixelServo(cfg, -math.inf, math.inf, quantised=False, dt_s=1e-3)


@pytest.mark.parametrize("backlash_deg", [0.5, 2.0])
def test_backlash_oscillation_period_is_the_dead_bands_closed_form(backlash_deg):
    # the rotor pinned, the arm released from A: it swings on the spring about each side of the
    # dead band (half a period pi/w each) and crosses the band of width b at w (A - b/2)
    ks, inertia, amplitude = 3.78, 0.005, math.radians(6.0)
    b = math.radians(backlash_deg)
    spring = SpringModel(ks, 0.0, math.radians(45.0), 30 * ks, math.radians(10.0))
    sea = LumpedSea(_servo(backlash_deg=backlash_deg), spring, 0.004, inertia,
                    motor_limits_rad=(0.0, 0.0))  # fmt: skip
    sea.reset(0.0, amplitude)
    sea.motor_rad = 0.0  # the rotor pinned at 0 (reset put it half the band behind the horn)
    dt, arm, times = 1e-5, [], []
    for k in range(int(1.0 / dt)):
        sea.step(dt)
        arm.append(sea.arm_rad)
        times.append((k + 1) * dt)
    arm, times = np.array(arm), np.array(times)
    up = np.flatnonzero((arm[:-1] < 0) & (arm[1:] >= 0))
    crossings = times[up] - arm[up] / (arm[up + 1] - arm[up]) * dt
    period = float(np.mean(np.diff(crossings)))
    wn = math.sqrt(ks / inertia)
    closed = 2 * math.pi / wn + 2 * b / (wn * (amplitude - b / 2))
    assert period == pytest.approx(closed, rel=2e-3)
    # and without the band, the plain spring's period: the band is what lengthens it
    assert closed > 2 * math.pi / wn * 1.02


def test_a_static_hold_hides_the_backlash_from_the_servo_s_encoder():
    # the servo's encoder is on the horn: holding a load, it reads the same with or without a
    # dead band, and the rotor sits half the band behind (PyBullet, the bench)
    from sea_arm.world.simulation import AxisTorque, Simulation

    def hold(backlash_deg: float):
        sets = ["physics.gravity_m_per_s2=0", f"servos.bench.backlash_deg={backlash_deg}",
                "controller.mode=sea-pid", "controller.kp=0", "controller.ki_per_s=0",
                "controller.gravity_feedforward=false", "controller.velocity_feedforward=false",
                "sensors.ideal=true"]  # fmt: skip
        config = build_config("bench-fixed", sets=sets)
        with Simulation(config) as sim:
            sim.reset({"bench": math.radians(90.0)})
            sim.loads.append(AxisTorque("bench_spring", lambda t: 0.2 if t > 0.1 else 0.0))
            sim.run(1.5, lambda t: ({"bench": math.radians(90.0)}, {}))
            reading = sim.robot.last_readings["bench"]
            rotor = sim.robot.joint_positions()["bench_motor"]
        return reading.motor_rad, reading.spring_rad, rotor

    servo0, spring0, rotor0 = hold(0.0)
    servo1, spring1, rotor1 = hold(1.0)
    assert servo1 == pytest.approx(servo0, abs=math.radians(0.03))
    assert spring1 == pytest.approx(spring0, abs=math.radians(0.03))
    assert spring0 == pytest.approx(0.2 / (0.066 * 180 / math.pi), rel=0.02)
    assert rotor0 - rotor1 == pytest.approx(math.radians(0.5), abs=math.radians(0.03))


def test_a_sagging_supply_stalls_at_the_resistive_divider():
    # at stall the motor current is V / (R_m + R_s): the torque k_t V / (R_m + R_s)
    sheet = DYNAMIXEL["MX-28"]
    r_m = sheet.winding_resistance_ohm(12.0)  # 12 V / 1.4 A
    assert r_m == pytest.approx(12.0 / 1.4)
    stiff = _servo()
    stiff.set_goal(1.0)
    assert stiff.torque(0.0, 0.0) == pytest.approx(2.5)
    for r_s in (0.5, 2.0, 8.0):
        servo = _servo(supply_resistance_ohm=r_s)
        servo.set_goal(1.0)
        kt = 2.5 / 1.4
        assert servo.torque(0.0, 0.0) == pytest.approx(kt * 12.0 / (r_m + r_s), rel=1e-9)
    # plant.supply_drop_v: the drop at the stall current, R_s = drop / I_stall
    cfg = plant_servo_config(ServoConfig(model="MX-28"), PlantConfig(supply_drop_v=1.4))
    assert cfg.supply_resistance_ohm == pytest.approx(1.0)


def test_winding_temperature_is_first_order_and_the_servo_shuts_down_at_its_limit():
    r_th, tau = 20.0, 60.0
    servo = _servo(winding_thermal_resistance_k_per_w=r_th, winding_thermal_time_constant_s=tau)
    servo.set_goal(1.0)  # stall: 1.4 A through 12/1.4 ohm
    power = 1.4**2 * (12.0 / 1.4)
    rise = power * r_th
    steps_5s = 5000
    for _ in range(steps_5s):
        servo.torque(0.0, 0.0)
    assert servo.temperature_c == pytest.approx(25.0 + rise * (1 - math.exp(-5.0 / tau)), rel=2e-3)
    k = steps_5s
    while not servo.shutdown:
        servo.torque(0.0, 0.0)
        k += 1
    assert k * 1e-3 == pytest.approx(-tau * math.log(1 - (80.0 - 25.0) / rise), rel=2e-3)
    assert servo.torque(0.0, 0.0) == 0.0  # torque off


def test_the_bus_times_are_the_packets_bytes():
    # protocol 1.0, one servo and one encoder at 1 Mbps: bulk read 6 + 1 + 3 x 2 = 13 bytes, two
    # statuses of 6 + 6 bytes, the latency timer; the sync write 6 + 2 + 1 x 3 = 11 bytes
    t = BusTiming.of(1, 2, 1, 1e6, 0.0, 1.0)
    assert t.read_s == pytest.approx((13 + 24) * 1e-5 + 1e-3)
    assert t.age_s == pytest.approx(24e-5 + 1e-3)
    assert t.write_s == pytest.approx(11e-5)
    # the factory's 57,600 bps, 500 us return delay and 16 ms timer
    slow = BusTiming.of(1, 2, 1, 57_600, 500.0, 16.0)
    assert slow.cycle_s > 0.016 + 2 * 500e-6
    with pytest.raises(ConfigError, match="bus.latency_timer_ms=16.0: a bus that keeps"):
        build_config("bench-fixed", sets=["bus.timed=true", "bus.latency_timer_ms=16"])
    build_config("bench-fixed", sets=["controller.rate_hz=50", "bus.timed=true",
                                      "bus.latency_timer_ms=16"])  # fmt: skip


def test_readings_reach_the_controller_latency_late():
    from sea_arm.world.simulation import Simulation

    sets = ["plant.latency_ms=20", "sensors.ideal=true"]
    config = build_config("bench-sine", sets=sets)
    with Simulation(config) as sim:
        sim.reset({"bench": math.radians(90.0)})
        truth, read = [], []

        def watch(s):
            truth.append((s.time_s, s.robot.joint_positions()["bench_motor"]))
            read.append((s.time_s, s.robot.last_readings["bench"].motor_rad))

        sim.run(2.0, lambda t: ({"bench": math.radians(90 + 30 * math.sin(4 * t))}, {}),
                on_tick=watch)  # fmt: skip
    t_true, q_true = np.array(truth).T
    t_read, q_read = np.array(read).T
    # each reading is the true angle 20 ms before (the tick's state, 20 physics steps back)
    expected = np.interp(t_read[50:] - 0.020, t_true, q_true)
    assert np.max(np.abs(q_read[50:] - expected)) < math.radians(0.3)
    assert np.max(np.abs(q_read[50:] - q_true[50:])) > math.radians(2.0)  # not the present


def test_campaigns_vary_the_servo_models_and_bin_their_effects():
    from sea_arm.campaign.samples import draw_samples, sample_config
    from sea_arm.campaign.summary import by_variation

    with pytest.raises(ConfigError, match="each variation once"):
        draw_samples(2, 0, ["latency_ms", "latency_ms"])
    samples = draw_samples(30, 0, ["friction_scale", "latency_ms", "backlash_deg",
                                   "supply_drop_v"])  # fmt: skip
    base = build_config("handshake")
    config = sample_config(base, samples[0])
    v = samples[0].variation
    assert config.plant.friction_scale == v["friction_scale"] and config.plant.published_friction
    assert config.plant.latency_ms == v["latency_ms"] and config.plant.backlash_deg == v[
        "backlash_deg"] and config.plant.supply_drop_v == v["supply_drop_v"]  # fmt: skip

    # rows whose deflection grows with the latency: the thirds show it
    def row(s):
        latency = s.variation["latency_ms"]
        metrics = {"servo_overload": {"elbow": False}, "peak_contact_force_n": 2.0,
                   "peak_spring_deflection_deg": {"elbow": 5.0 + latency / 5}}  # fmt: skip
        return {"params": s.params(), "ok": latency < 13.0, "metrics": metrics}

    rows = [row(s) for s in samples]
    bins = by_variation(rows)["latency_ms"]
    edges = [edge for b in bins for edge in b["range"]]
    assert edges == pytest.approx([0, 20 / 3, 20 / 3, 40 / 3, 40 / 3, 20])
    assert sum(b["rows"] for b in bins) == 30
    assert bins[0]["safe"] == bins[0]["rows"] and bins[2]["safe"] == 0
    assert bins[0]["peak_spring_deflection_deg"] < bins[2]["median_spring_deflection_deg"]
