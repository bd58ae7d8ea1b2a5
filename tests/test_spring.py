"""Spring: static deflection tau/Ks, the hard stop, and damping's energy dissipation."""

from __future__ import annotations

import dataclasses
import math

import pybullet as pb
import pytest

from sea_arm.actuator.spring import SpringModel
from sea_arm.config import PhysicsConfig, SpringConfig
from sea_arm.world.simulation import AxisTorque, Simulation

from .conftest import config_for

STATIC_TOL_RAD = math.radians(0.02)  # settled static deflection vs tau/Ks
ENERGY_TOL = 0.03  # relative error of the energy balance


def _bench_without_gravity(rate_hz: float = 1000.0, **spring_changes):
    config = config_for("bench", physics=PhysicsConfig(rate_hz=rate_hz, gravity_m_per_s2=0.0))
    springs = {"bench": dataclasses.replace(config.springs["bench"], **spring_changes)}
    return dataclasses.replace(config, springs=springs)


def test_spring_model_is_linear_and_damped():
    spring = SpringModel.from_config(SpringConfig(ks_nm_per_deg=0.066, damping_nm_s_per_rad=0.03))
    ks = 0.066 * 180 / math.pi
    assert spring.torque(0.1, 0.0) == pytest.approx(-ks * 0.1)
    assert spring.torque(-0.05, 2.0) == pytest.approx(ks * 0.05 - 0.03 * 2.0)


@pytest.mark.parametrize("load_nm", [0.1, -0.3, 0.6])
def test_static_load_gives_tau_over_ks(load_nm):
    config = _bench_without_gravity()
    with Simulation(config) as sim:
        sim.reset({"bench": 0.0})
        sim.loads.append(AxisTorque("bench_spring", lambda t: load_nm))
        sim.run(2.0)
        deflection = sim.robot.joint_positions()["bench_spring"]
    ks = config.springs["bench"].ks_nm_per_deg * 180 / math.pi
    assert deflection == pytest.approx(load_nm / ks, abs=STATIC_TOL_RAD)


@pytest.mark.parametrize("ratio", [30.0, 5.0])
def test_hard_stop_holds_twice_the_design_torque(ratio):
    """Settled deflection under twice the design torque = the closed form of the stop model,
    theta = (tau + K_stop theta_stop) / (Ks + K_stop), K_stop = ratio Ks; a linear spring would
    sit at 20 deg."""
    config = _bench_without_gravity(hard_stop_stiffness_ratio=ratio)
    spring = config.springs["bench"]
    ks = spring.ks_nm_per_deg * 180 / math.pi
    torque = 2.0 * spring.ks_nm_per_deg * spring.design_deflection_deg
    with Simulation(config) as sim:
        sim.reset({"bench": 0.0})
        sim.loads.append(AxisTorque("bench_spring", lambda t: torque))
        sim.run(3.0)
        settled = sim.robot.joint_positions()["bench_spring"]
    stop = math.radians(spring.hard_stop_deg)
    expected = (torque + ratio * ks * stop) / (ks + ratio * ks)
    assert settled == pytest.approx(expected, abs=math.radians(0.05))
    assert math.degrees(settled) < 20.0


def _mechanical_energy(sim, velocities):
    """Kinetic energy from Pinocchio's mass matrix plus the spring's elastic energy [J]."""
    import pinocchio as pin

    model = sim.model
    positions = sim.robot.joint_positions()
    q = model.q_from_dict(positions)
    v = model.q_from_dict(velocities)
    mass = pin.crba(model.model, model.data, q)
    ks = sim.robot.springs["bench"].stiffness_nm_per_rad
    return 0.5 * v @ mass @ v + 0.5 * ks * positions["bench_spring"] ** 2


@pytest.mark.parametrize("damping", [0.0, 0.03, 0.1])
def test_damping_dissipates_energy_at_the_predicted_rate(damping):
    """E(T) - E(0) = int tau_servo d(theta_m) - int c (d theta_s)^2 dt, energies from Pinocchio.

    At 10 kHz, so that the integrator's own energy error (O(omega dt)) stays far below the
    tolerance."""
    config = _bench_without_gravity(rate_hz=10000.0, damping_nm_s_per_rad=damping)
    with Simulation(config) as sim:
        sim.reset({"bench": 0.0})
        cid, body = sim.client_id, sim.body_id
        spring_j = sim.robot.joint_map.joint_index["bench_spring"]
        pb.resetJointState(body, spring_j, 0.0, 3.0, physicsClientId=cid)  # kick the arm
        velocities = sim.robot.joint_velocities()
        energy_start = _mechanical_energy(sim, velocities)
        servo_work = damping_loss = 0.0
        dt = sim.dt
        for _ in range(1500):
            before = velocities["bench_spring"]
            sim.step({})
            velocities = sim.robot.joint_velocities()
            # semi-implicit Euler: a step moves each joint by v_after * dt under the torques
            # computed from v_before
            servo_work += sim.robot.servo_torques()["bench"] * velocities["bench_motor"] * dt
            damping_loss += damping * before * velocities["bench_spring"] * dt
        energy_end = _mechanical_energy(sim, velocities)
    assert energy_end - energy_start == pytest.approx(
        servo_work - damping_loss, abs=ENERGY_TOL * energy_start
    )
    if damping > 0:
        assert damping_loss > 0.1 * energy_start  # the damping term matters in this test
