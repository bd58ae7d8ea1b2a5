"""The paper's experiments reproduced with the default configuration (README "Reproducing the
paper"), and the direction in which results move when a parameter changes."""

from __future__ import annotations

import math

import pytest

from sea_arm.runner import build_config, run_scenario

PAPER_TMAX_NM = 0.64 / 0.7  # Table 2 max output torque over the 0.7 safety factor
PAPER_KD_NM_PER_DEG = 0.064  # Table 2
MASS_TORQUE_NM = 0.05 * 9.81 * 0.05  # one 50 g mass at 0.05 m: the load test's resolution
FIT_TOL = 0.03  # the fitted Ks within 3 % of the model (paper: FEA vs experiment < 3 %)
UPPER_LIMIT_DEG = 210.0  # paper Fig. 8


def run(tmp_path, name, *sets):
    config = build_config(name, sets=list(sets))
    return run_scenario(name, config, tmp_path / name.replace("/", "_"))


def test_load_test_finds_the_papers_tmax_and_kd(tmp_path):
    m = run(tmp_path, "bench-load-test")
    assert m["yielded"]
    assert abs(m["tmax_nm"] - PAPER_TMAX_NM) <= MASS_TORQUE_NM
    assert m["kd_nm_per_deg"] == pytest.approx(PAPER_KD_NM_PER_DEG, abs=0.7 * MASS_TORQUE_NM / 10)
    assert (tmp_path / "bench-load-test" / "load_test.png").stat().st_size > 10_000


def test_load_test_follows_the_torque_limit(tmp_path):
    # the load held is the cap plus the gear train's friction the creeping yield engages (at
    # most its Coulomb friction, the MX-28's published value), to one mass
    from sea_arm.catalogue.dynamixel import DYNAMIXEL

    low = run(tmp_path, "bench-load-test", "servos.rig.torque_limit=200")
    cap, coulomb = 2.5 * 200 / 1023, DYNAMIXEL["MX-28"].coulomb_friction_nm
    assert cap - MASS_TORQUE_NM <= low["tmax_nm"] <= cap + coulomb + MASS_TORQUE_NM
    ideal = run(tmp_path, "bench-load-test", "servos.rig.torque_limit=200",
                "plant.published_friction=false")  # fmt: skip
    assert ideal["tmax_nm"] == pytest.approx(cap, abs=MASS_TORQUE_NM)


def test_stiffness_fit(tmp_path):
    m = run(tmp_path, "bench-stiffness")
    assert m["ks_fit_nm_per_deg"] == pytest.approx(m["ks_model_nm_per_deg"], rel=FIT_TOL)
    assert m["r2"] > 0.99
    assert max(m["points"]["deflection_deg"]) <= 10.0 + 0.3
    assert len(m["points"]["torque_nm"]) == m["steps"] + 1


def test_stiffer_spring_deflects_less_per_step(tmp_path):
    soft = run(tmp_path, "bench-stiffness", "scenario.range_deg=5")
    stiff = run(tmp_path / "s", "bench-stiffness", "springs.rig.ks_nm_per_deg=0.132",
                "scenario.range_deg=5")  # fmt: skip
    per_step = [max(m["points"]["deflection_deg"]) / m["steps"] for m in (soft, stiff)]
    assert per_step[1] < 0.6 * per_step[0]
    assert stiff["ks_fit_nm_per_deg"] == pytest.approx(0.132, rel=FIT_TOL)


@pytest.fixture(scope="module")
def fixed(tmp_path_factory):
    return run(tmp_path_factory.mktemp("fixed"), "bench-fixed")


def test_fixed_reference_yields_only_above_threshold(fixed):
    m = fixed
    assert m["switch_count"] == 2  # the two pushes above tau0, none of the two below
    assert m["reference_shift_below_threshold_deg"] == 0.0  # reference untouched below tau0
    # below tau0 the arm moves by the spring's measured deflection plus the servo's P-loop
    # compliance (0.09 N m / 6.37 N m/rad = 0.8 deg), not more
    servo_compliance_deg = math.degrees(0.09 / (4 * 4096 / (2 * math.pi) / 1023 * 2.5))
    spring = m["spring_change_below_threshold_deg"]
    assert spring == pytest.approx(
        m["passive_deflection_deg"], abs=0.3
    )  # tau / Ks, 0.3 deg encoder
    assert m["deviation_below_threshold_deg"] <= spring + servo_compliance_deg + 0.2
    assert m["max_deviation_deg"] > 10.0  # and it does yield above
    assert m["recovery_time_s"] is not None and m["recovery_time_s"] < 3.0


def test_higher_threshold_fewer_switches(tmp_path, fixed):
    high = run(tmp_path, "bench-fixed", "springs.bench.tau0_nm=0.5")
    assert high["switch_count"] < fixed["switch_count"]
    assert high["switch_count"] == 0


def test_sine_tracks_without_switching(tmp_path):
    m = run(tmp_path, "bench-sine")
    assert m["switch_count"] == 0
    assert m["tracking_rms_deg"] < 3.0
    assert abs(m["phase_lag_deg"]) < 5.0
    assert m["peak_reference_speed_deg_s"] > 200.0  # the servo near its 330 deg/s top speed


def test_sine_disturbed_respects_the_upper_limit(tmp_path):
    m = run(tmp_path, "bench-sine-disturbed")
    assert m["switch_count"] >= 1
    assert m["ref_mod_max_deg"] <= UPPER_LIMIT_DEG + 1e-6
    assert m["ref_mod_max_deg"] > UPPER_LIMIT_DEG - 0.5  # the push did drive it to the limit
    assert m["max_reference_shift_deg"] > 5.0
    assert m["reconverge_time_s"] is not None and m["reconverge_time_s"] < 3.0


def test_damping_smooths_switching(tmp_path):
    m = run(tmp_path, "bench-damping")
    cases = m["cases"]
    for name in ("bench-fixed", "bench-sine-disturbed"):
        default, undamped = cases[f"{name}/default"], cases[f"{name}/compare"]
        assert undamped["hf_fraction"] > default["hf_fraction"]
        assert undamped["threshold_crossings"] >= default["threshold_crossings"]
        assert undamped["switch_count"] >= default["switch_count"]


def test_rigid_baseline_does_not_yield(tmp_path, fixed):
    rigid = run(tmp_path, "bench-fixed", "controller.mode=rigid")
    assert rigid["switch_count"] == 0
    assert rigid["max_deviation_deg"] < 0.3 * fixed["max_deviation_deg"]
