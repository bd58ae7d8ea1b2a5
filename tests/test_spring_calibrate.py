"""The loop back from the bench (issue 29, item 4): a spring is designed, "printed" on a hidden
material 1.6x stiffer than designed (the bench plant's ``plant.ks_scale``), measured by
``sea-arm identify`` on a simulated bench recording, and redesigned with ``spring design
--calibrate``. The redesigned spring's Ks on the hidden material, by an FEA the design never
saw (the hidden modulus), lands within 3 % of the target. A one-geometry sweep keeps it fast."""

from __future__ import annotations

import json
import math

import pytest
import tomllib

from sea_arm.cli import main
from sea_arm.design.fea import analyse_torsion
from sea_arm.design.geometry import SpringGeometry
from sea_arm.design.material import Material
from sea_arm.runner import build_config, run_scenario

HIDDEN_FACTOR = 1.6  # the printed material's modulus / the design's (unknown to the tool)
TARGET_KS_NM_PER_DEG = 0.066  # the paper's
TOL = 0.03  # the issue
# a spiral of 2.8 mm arms: low enough stress to stay allowed on the 1.6x stiffer material
SMALL_SWEEP = ["--family", "spiral", "--spires", "10", "10", "--coil-mm", "2.8", "2.8", "1"]


def test_identify_calibrate_redesign_lands_on_the_target(tmp_path, capsys):
    first = tmp_path / "first"
    assert (
        main(
            [
                "spring",
                "design",
                "--target-ks-nm-per-deg",
                str(TARGET_KS_NM_PER_DEG),
                "--max-torque-nm",
                "0.64",
                *SMALL_SWEEP,
                "--out",
                str(first),
                "--json",
            ]
        )
        == 0
    )
    designed = tomllib.loads((first / "spring.toml").read_text())
    capsys.readouterr()
    # the bench with the printed spring: the belief is the design, the plant 1.6x stiffer
    config = build_config("bench-identify", sets=[
        f"springs.bench.design={first / 'spring.toml'}", f"plant.ks_scale={HIDDEN_FACTOR}",
        "sensors.noise_std_deg=0.05",
        # Ks is what calibrates: no friction ramps, reversals, nor more than one goal step
        "scenario.ramp_speeds_deg_s=[]", "scenario.reversals=0", "scenario.goal_steps=1"],
        seed=5)  # fmt: skip
    run = tmp_path / "bench"
    run_scenario("bench-identify", config, run, replay=False, report=False)
    identified = tmp_path / "identified"
    assert main(["identify", str(run), "--out", str(identified), "--replicates", "50"]) == 0
    capsys.readouterr()
    second = tmp_path / "second"
    assert main(["spring", "design", "--calibrate", str(identified / "identified.toml"),
                 "--printed", str(first / "spring.toml"), *SMALL_SWEEP, "--out", str(second),
                 "--json"]) == 0  # fmt: skip
    record = json.loads(capsys.readouterr().out)
    calibration = record["calibration"]
    # the measurement saw the hidden material (identify's own 3 % on Ks)
    assert calibration["ratio"] == pytest.approx(HIDDEN_FACTOR, rel=TOL)
    assert record["design"]["target_ks_nm_per_deg"] == pytest.approx(TARGET_KS_NM_PER_DEG)
    # the redesign changed the spring (thinner print), and on the hidden material it lands
    redesigned = tomllib.loads((second / "spring.toml").read_text())
    assert redesigned["geometry"]["thickness_mm"] < designed["geometry"]["thickness_mm"]
    geometry = SpringGeometry.from_file_dict(redesigned["geometry"])
    hidden = Material(effective_modulus_factor=HIDDEN_FACTOR)
    ks = analyse_torsion(geometry, hidden).stiffness_nm_per_rad * math.pi / 180.0
    assert ks == pytest.approx(TARGET_KS_NM_PER_DEG, rel=TOL)
    # without the loop, the first print on the hidden material misses by the hidden factor
    first_geometry = SpringGeometry.from_file_dict(designed["geometry"])
    ks_first = analyse_torsion(first_geometry, hidden).stiffness_nm_per_rad * math.pi / 180.0
    assert ks_first > 1.5 * TARGET_KS_NM_PER_DEG


def test_calibrate_refuses_bad_inputs_in_one_line(tmp_path, capsys):
    bad = tmp_path / "identified.toml"
    bad.write_text('[servos.bench]\nmodel = "MX-28"\n')
    printed = tmp_path / "spring.toml"
    printed.write_text("x = 1\n")
    cases = [
        (["--calibrate", str(bad)], "--printed"),
        (["--calibrate", str(bad), "--printed", str(printed)], "springs"),
        (["--calibrate", str(tmp_path / "none.toml"), "--printed", str(printed)], "no such file"),
        (
            ["--calibrate", str(bad), "--printed", str(printed), "--modulus-factor", "2"],
            "--modulus-factor",
        ),
    ]
    for extra, word in cases:
        code = main(["spring", "design", *extra, "--out", str(tmp_path / "o")])
        err = capsys.readouterr().err
        assert code == 2, extra
        assert word in err and "Traceback" not in err, err
        assert len(err.strip().splitlines()) == 1, err
        assert not (tmp_path / "o").exists()
