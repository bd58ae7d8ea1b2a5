"""Single-joint mode: the paper's 1-DOF experiments on each SEA joint of the arm."""

from __future__ import annotations

import math

import pytest

from sea_arm.catalogue.dynamixel import DYNAMIXEL
from sea_arm.cli import main
from sea_arm.model import ROBOTS, RobotModel
from sea_arm.runner import build_config, run_scenario
from sea_arm.runner.compare import compare

SEAS = sorted(ROBOTS["arm"].default_ks_nm_per_deg)
ROBOTS_MODEL = RobotModel(ROBOTS["arm"].urdf)
SCENARIOS = ["bench-load-test", "bench-stiffness", "bench-fixed", "bench-sine",
             "bench-sine-disturbed"]  # fmt: skip
HELD_MOTION_TOL_DEG = 0.5  # the bound on the locked joints
FIT_TOL = 0.03


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    out = {}
    root = tmp_path_factory.mktemp("single")
    for joint in SEAS:
        for name in SCENARIOS:
            config = build_config(name, sets=[f"arm.single_joint={joint}"])
            out[(joint, name)] = (config, run_scenario(name, config, root / joint / name))
    return out


@pytest.mark.parametrize("joint", SEAS)
@pytest.mark.parametrize("name", SCENARIOS)
def test_held_joints_stay_put(runs, joint, name):
    config, metrics = runs[(joint, name)]
    assert config.robot == "arm" and metrics["joint"] == joint
    motion = metrics["held_joint_motion_deg"]
    assert set(motion) == set(ROBOTS["arm"].servo_models) - {joint}
    assert max(motion.values()) < HELD_MOTION_TOL_DEG


@pytest.mark.parametrize("joint", SEAS)
def test_stiffness_fit_matches_the_joints_spring(runs, joint):
    config, metrics = runs[(joint, "bench-stiffness")]
    assert metrics["ks_fit_nm_per_deg"] == pytest.approx(
        config.springs[joint].ks_nm_per_deg, rel=FIT_TOL
    )
    assert metrics["r2"] > 0.99


@pytest.mark.parametrize("joint", SEAS)
def test_load_test_finds_the_joints_servo_limit(runs, joint):
    config, metrics = runs[(joint, "bench-load-test")]
    assert metrics["yielded"]
    # the cap, plus the gear train's friction its creeping yield engages (at most Coulomb's)
    servo = config.servos[joint]
    coulomb = DYNAMIXEL[servo.model].coulomb_friction_nm
    assert metrics["tmax_nm"] <= servo.max_torque_nm + coulomb
    assert metrics["tmax_nm"] > servo.max_torque_nm - metrics["torque_per_mass_nm"]


@pytest.mark.parametrize("joint", SEAS)
def test_sine_does_not_switch_and_disturbed_respects_the_upper_limit(runs, joint):
    config, sine = runs[(joint, "bench-sine")]
    # the estimate never reaches tau0; the shoulder, carrying the outstretched arm at 9.8 deg of
    # its 10, may meet its deflection guard once at the top of a swing
    assert sine["max_abs_tau_interaction_nm"] < config.springs[joint].tau0_nm
    assert sine["switch_count"] <= (1 if joint == "shoulder_pitch" else 0)
    assert sine["peak_spring_deflection_deg"] < config.springs[joint].design_deflection_deg
    config, disturbed = runs[(joint, "bench-sine-disturbed")]
    assert disturbed["switch_count"] >= 1
    assert disturbed["ref_mod_max_deg"] <= disturbed["upper_limit_deg"] + 1e-6
    assert disturbed["max_reference_shift_deg"] > 5.0


@pytest.mark.parametrize("joint", SEAS)
def test_fixed_reference_switches_only_on_strong_pushes(runs, joint):
    _, metrics = runs[(joint, "bench-fixed")]
    assert metrics["reference_shift_below_threshold_deg"] == 0.0
    assert metrics["switch_count"] >= 2


@pytest.mark.parametrize(
    ("joint", "expected"),
    [("shoulder_roll", "an SEA joint, not the rigid joint 'shoulder_roll'"),
     ("knee", "an SEA joint of the arm")],
)  # fmt: skip
def test_rigid_or_unknown_joint_is_refused(tmp_path, capsys, joint, expected):
    out = tmp_path / "x"
    status = main(["run", "bench-fixed", "--set", f"arm.single_joint={joint}", "--out", str(out)])
    err = capsys.readouterr().err
    assert status == 2 and expected in err and "arm.single_joint" in err
    assert "Traceback" not in err and not out.exists()


def test_single_joint_mode_is_refused_where_it_has_no_meaning(capsys):
    assert main(["run", "arm-hold", "--set", "arm.single_joint=elbow"]) == 2
    assert "not supported by arm-hold" in capsys.readouterr().err


def test_compare_by_joint(tmp_path):
    table = compare("bench-stiffness", "joint", tmp_path)
    assert list(table) == ["rig", *[f"arm.{j}" for j in ROBOTS["arm"].default_ks_nm_per_deg]]
    assert table["arm.shoulder_pitch"]["ks_fit_nm_per_deg"] > 2 * table["rig"]["ks_fit_nm_per_deg"]
    assert (tmp_path / "compare.csv").read_text().startswith("metric,rig,arm.shoulder_pitch")


@pytest.mark.parametrize("joint", SEAS)
def test_fixed_reference_stays_off_the_motor_limit_and_the_spring_stop(runs, joint):
    """Pushes scaled to the joint's threshold, the held angle chosen so gravity plus the push fit
    the spring's design range: the arm's SEAs yield like the bench's without running away."""
    config, metrics = runs[(joint, "bench-fixed")]
    assert metrics["switch_count"] == 2  # the two pushes above tau0, not the two below
    assert metrics["peak_spring_deflection_deg"] < config.springs[joint].design_deflection_deg
    # the modified reference is clipped at the limit: a deviation short of the distance from the
    # held angle to the nearer limit means the motor never reached it
    lower, upper = (math.degrees(v) for v in ROBOTS_MODEL.position_limits[f"{joint}_motor"])
    held = config.scenario.reference_deg
    room = min(held - lower, upper - held)
    assert metrics["max_deviation_deg"] - metrics["peak_spring_deflection_deg"] < room


def test_compare_quiet_prints_where_the_results_are_only(tmp_path, capsys):
    from sea_arm.cli import main

    assert main(["compare", "bench-fixed", "--out", str(tmp_path / "c"), "--quiet"]) == 0
    out = capsys.readouterr().out
    folder = tmp_path / "c"
    assert out == f"results in {folder}/: compare.json, compare.csv and one folder per run\n"
    assert (tmp_path / "c" / "compare.json").is_file()
