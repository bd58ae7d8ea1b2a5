"""Plant vs belief: scale factors on the simulated hardware only (``plant.*``)."""

from __future__ import annotations

import math

import numpy as np
import pybullet as pb
import pytest

from sea_arm.config import PlantConfig
from sea_arm.runner import build_config, run_scenario
from sea_arm.world.simulation import Simulation

from .conftest import config_for

THIRD_TOL = 0.25  # relative: the estimate error vs a third of the believed spring torque
PAYLOAD = 0.3  # [kg]


def test_a_soft_spring_reads_as_a_third_of_the_gravity_load(tmp_path):
    """Ks x 0.75: the spring deflects g / (0.75 Ks); the estimator, believing Ks, reads
    g / 0.75 - g = g / 3 with nobody touching."""
    config = build_config("arm-hold", sets=["plant.ks_scale=0.75"])
    metrics = run_scenario("arm-hold", config, tmp_path / "run", replay=False)
    believed = metrics["max_abs_spring_torque_nm"]["shoulder_pitch"]  # = g / 0.75 at worst
    error = metrics["max_abs_tau_interaction_nm"]["shoulder_pitch"]
    assert error == pytest.approx(believed * 0.25, rel=THIRD_TOL)
    assert "ks_nm_per_deg = 0.1535" in (tmp_path / "run" / "config.toml").read_text()
    assert config.springs["shoulder_pitch"].ks_nm_per_deg == pytest.approx(0.1535)


def test_plant_factors_reach_the_hardware_and_not_the_belief():
    nominal = config_for("bench")
    plant = PlantConfig(ks_scale=0.8, damping_scale=2.0, servo_torque_scale=0.5,
                        payload_kg=PAYLOAD)  # fmt: skip
    with Simulation(nominal) as a, Simulation(config_for("bench", plant=plant)) as b:
        ra, rb = a.robot, b.robot
        assert rb.springs["bench"] == ra.springs["bench"]  # the belief
        assert rb.plant_springs["bench"].stiffness_nm_per_rad == pytest.approx(
            0.8 * ra.springs["bench"].stiffness_nm_per_rad
        )
        assert rb.plant_springs["bench"].damping_nm_s_per_rad == pytest.approx(
            2.0 * ra.springs["bench"].damping_nm_s_per_rad
        )
        assert rb.servos["bench"].max_torque_nm == pytest.approx(
            0.5 * ra.servos["bench"].max_torque_nm
        )
        # the payload pulls in PyBullet (0.3 kg at 0.15 m, arm horizontal) and not in Pinocchio
        q = [math.pi / 2, 0.0]
        idx = ra.joint_map.indices(a.model.dof_names)
        for sim in (a, b):
            for j, v in zip(idx, q, strict=True):
                pb.resetJointState(sim.body_id, j, v, 0.0, physicsClientId=sim.client_id)
        tau = [np.array(pb.calculateInverseDynamics(s.body_id, q, [0, 0], [0, 0],
                                                    physicsClientId=s.client_id))
               for s in (a, b)]  # fmt: skip
        assert abs(tau[1][0] - tau[0][0]) == pytest.approx(PAYLOAD * 9.81 * 0.15, rel=1e-6)
        np.testing.assert_allclose(b.model.gravity(np.array(q)), a.model.gravity(np.array(q)))


def test_reconfigure_restores_the_nominal_plant():
    with Simulation(config_for("arm", plant=PlantConfig(mass_scale=1.5, payload_kg=0.2))) as sim:
        heavy = pb.getDynamicsInfo(sim.body_id, 3, physicsClientId=sim.client_id)[0]
        sim.reconfigure(config_for("arm"))
        light = pb.getDynamicsInfo(sim.body_id, 3, physicsClientId=sim.client_id)[0]
    with Simulation(config_for("arm")) as fresh:
        assert light == pytest.approx(
            pb.getDynamicsInfo(fresh.body_id, 3, physicsClientId=fresh.client_id)[0]
        )
    assert heavy == pytest.approx(1.5 * light)
