"""Human models: the forces they produce for a known robot motion."""

from __future__ import annotations

import math

import numpy as np
import pybullet as pb
import pytest

from sea_arm.config import default_config
from sea_arm.world.human import BumpBody, HandCoupling, pull_profile, ramp_weight, shake_motion
from sea_arm.world.simulation import Simulation


def coupling(**changes):
    args = dict(link="palm", offset_m=(0, 0, 0), start_s=1.0, end_s=3.0, grasp_s=0.2,
                release_s=0.4, stiffness_n_per_m=500.0, damping_n_s_per_m=20.0)  # fmt: skip
    args.update(changes)
    return HandCoupling(**args)


def test_grasp_ramps():
    assert ramp_weight(0.9, 1.0, 3.0, 0.2, 0.4) == 0.0
    assert ramp_weight(1.1, 1.0, 3.0, 0.2, 0.4) == pytest.approx(0.5)
    assert ramp_weight(2.0, 1.0, 3.0, 0.2, 0.4) == 1.0
    assert ramp_weight(2.8, 1.0, 3.0, 0.2, 0.4) == pytest.approx(0.5)
    assert ramp_weight(3.0, 1.0, 3.0, 0.2, 0.4) == 0.0


def test_coupling_is_a_spring_damper_to_the_grasp_point():
    hand = coupling()
    grasp = (0.3, -0.2, 0.85)
    assert hand.force(1.2, grasp, (0, 0, 0)) == pytest.approx((0, 0, 0))  # grips where it is
    # the robot then moves 1 cm up at 0.1 m/s: F = -K dz - D v
    force = hand.force(2.0, (0.3, -0.2, 0.86), (0.0, 0.0, 0.1))
    assert force == pytest.approx((0.0, 0.0, -500.0 * 0.01 - 20.0 * 0.1))
    # half-way through the release ramp: half the force
    assert hand.force(2.8, (0.3, -0.2, 0.86), (0, 0, 0))[2] == pytest.approx(-2.5)


def test_shake_leads_a_vertical_oscillation():
    motion = shake_motion(1.0, 1.5, 4.0, 0.02)
    t = np.arange(1.0, 2.5, 0.001)
    z = np.array([motion(x)[0][2] for x in t])
    vz = np.array([motion(x)[1][2] for x in t])
    assert np.abs(z).max() == pytest.approx(0.02, rel=0.02)
    crossings = np.count_nonzero(np.diff(np.sign(z[np.abs(z) > 1e-6])) != 0)
    assert crossings == pytest.approx(2 * 4.0 * 1.5, abs=2)
    np.testing.assert_allclose(np.gradient(z, t)[1:-1], vz[1:-1], atol=2e-3)
    assert motion(0.5) == ((0, 0, 0), (0, 0, 0))
    # a person shaking a hand that does not move: the force is K x the hand's displacement
    hand = coupling(motion_m=motion, damping_n_s_per_m=0.0, start_s=0.9, end_s=3.0)
    hand.force(0.95, (0, 0, 0), (0, 0, 0))  # grasp at the origin
    k = int(np.argmax(z))
    assert hand.force(float(t[k]), (0, 0, 0), (0, 0, 0))[2] == pytest.approx(500.0 * z[k])


def test_tug_profile():
    tug = pull_profile(1.0, 0.2, 0.5, 0.2, (6.0, 0.0, -3.0))
    assert tug(0.9) == (0, 0, 0)
    assert tug(1.1) == pytest.approx((3.0, 0.0, -1.5))
    assert tug(1.5) == pytest.approx((6.0, 0.0, -3.0))
    assert tug(2.0) == (0, 0, 0)


def test_coupling_in_pybullet_acts_at_the_palm():
    """A hand holding the palm with a 4 N pull: at rest, the SEAs' interaction estimates equal
    J^T F of the force the model applies (Pinocchio's palm Jacobian), and the person's spring
    has stretched by what the arm's compliance gave way."""
    import dataclasses

    from sea_arm.config import ControllerConfig, SensorConfig

    config = dataclasses.replace(
        default_config("arm"), sensors=SensorConfig(ideal=True),
        controller=ControllerConfig(mode="sea-pid"),
    )  # fmt: skip
    with Simulation(config) as sim:
        pose = {"shoulder_pitch": 0.35, "shoulder_roll": 0.05, "upper_arm_yaw": 0.05, "elbow": 1.5}
        sim.reset(pose)
        hand = coupling(start_s=0.0, end_s=10.0, grasp_s=0.05, tug_n=lambda t: (4.0, 0.0, 0.0))
        sim.loads.append(hand)
        sim.run(4.0, lambda t: (pose, {}))
        force = np.array(hand.last_force)
        q = sim.robot.q_true()
        jt_f = sim.model.frame_jacobian_translation(q, "palm").T @ force
        for sea in sim.model.seas:
            tau = sim.robot.last_tau_interaction[sea.name]
            assert tau == pytest.approx(jt_f[sim.model.v_index[sea.spring]], abs=0.01)
        palm = sim.model.frame_position(q, "palm")
    stretch = np.asarray(hand.grasp_point) - palm
    np.testing.assert_allclose(force, 500.0 * stretch + (4.0, 0.0, 0.0), atol=5e-3)  # + D v
    assert 0.5 < force[0] < 4.0  # the compliant arm gave way, so the person's spring unloaded


def test_bump_impulse_equals_the_capsules_momentum_change():
    """Contact forces from PyBullet's contact points integrate to m dv of the capsule."""
    config = default_config("arm")
    with Simulation(config) as sim:
        pose = {"shoulder_pitch": 0.0, "shoulder_roll": 0.0, "upper_arm_yaw": 0.0, "elbow": 0.0}
        sim.reset(pose)
        # the forearm hangs at x = 0, z from 0.79 to 0.61; the capsule comes from the front
        bump = BumpBody(2.0, 0.04, 0.2, (0.2, -0.16, 0.7), (-0.5, 0.0, 0.0), 0.0, 40e3,
                        2 * 0.3 * math.sqrt(40e3 * 2.0))  # fmt: skip
        sim.loads.append(bump)
        impulse = 0.0
        for _ in range(1200):
            sim.step(pose)
            impulse += bump.last_force_n * sim.dt
        velocity = pb.getBaseVelocity(bump.body_id, physicsClientId=sim.client_id)[0]
    assert impulse > 0.5  # it hit
    change = 2.0 * math.dist(velocity, (-0.5, 0.0, 0.0))
    assert impulse == pytest.approx(change, rel=0.05)
