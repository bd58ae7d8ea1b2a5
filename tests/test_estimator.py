"""The interaction-torque estimate on ``arm-hold``: gravity removed, J^T F recovered.

The reference values are independent of the estimator: the encoder's torque resolution
(Ks x resolution) and Pinocchio's frame Jacobian times the applied force.
"""

from __future__ import annotations

import pytest

from sea_arm.runner import build_config, run_scenario

MODEL_TOL_NM = 0.005  # allowance beyond one encoder count [N m]
IDEAL_TOL_NM = 0.001  # ideal sensors [N m]
JTF_REL_TOL = 0.05  # relative allowance against J^T F


def _run(tmp_path, *sets, name="run"):
    config = build_config("arm-hold", sets=list(sets))
    return config, run_scenario("arm-hold", config, tmp_path / name)


@pytest.fixture(scope="module")
def default_run(tmp_path_factory):
    return _run(tmp_path_factory.mktemp("hold"))


def test_estimate_within_one_encoder_count(default_run):
    config, metrics = default_run
    assert len(metrics["poses"]) >= 20
    for name, peak in metrics["max_abs_tau_interaction_nm"].items():
        count = config.springs[name].ks_nm_per_deg * config.sensors.encoder_resolution_deg
        assert peak <= count + MODEL_TOL_NM, name
    assert max(metrics["max_abs_spring_torque_nm"].values()) >= 0.2  # the springs carry load


def test_estimate_with_ideal_sensors(tmp_path):
    _, metrics = _run(tmp_path, "sensors.ideal=true")
    for name, peak in metrics["max_abs_tau_interaction_nm"].items():
        assert peak <= IDEAL_TOL_NM, name


def test_without_gravity_term_the_estimate_is_wrong(tmp_path):
    _, metrics = _run(tmp_path, "estimator.gravity=false", "scenario.poses=8")
    assert max(metrics["max_abs_tau_interaction_nm"].values()) > 0.1


@pytest.mark.parametrize("force", [[2, 0, 0], [0, 0, -2], [0, 2, 0], [-1.2, 0.8, 1.4]])
def test_palm_force_recovered_as_jt_f(tmp_path, force):
    config, metrics = _run(tmp_path, f"probe.hand_force_n={force}", "scenario.poses=6")
    for name, error in metrics["max_abs_tau_interaction_error_nm"].items():
        count = config.springs[name].ks_nm_per_deg * config.sensors.encoder_resolution_deg
        expected = metrics["max_abs_jt_f_nm"][name]
        assert error <= count + JTF_REL_TOL * expected, (name, error, expected)
