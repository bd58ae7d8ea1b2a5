"""A designed spring drives the simulation: the CLI's files, springs.NAME.design and curve_csv."""

from __future__ import annotations

import math

import pytest
import tomllib

from sea_arm.actuator.spring import SpringModel, TabulatedSpringModel
from sea_arm.cli import main
from sea_arm.config import SpringConfig
from sea_arm.errors import ConfigError
from sea_arm.runner import build_config, run_scenario

FIT_TOL = 0.02  # bench-stiffness fit vs the design's Ks, relative (the 2 %)
TORQUE_TOL_NM = 1e-12
# a one-point sweep keeps the test fast: the paper's 25/70 mm envelope, 8 spiral arms of 3 mm
ONE_DESIGN = ["--family", "spiral", "--spires", "8", "8", "--coil-mm", "3", "3", "0.4"]


@pytest.fixture(scope="module")
def designed(tmp_path_factory):
    out = tmp_path_factory.mktemp("design")
    code = main(["spring", "design", "--target-ks-nm-per-deg", "0.064", "--max-torque-nm",
                 "0.64", "--out", str(out), "--json", *ONE_DESIGN])  # fmt: skip
    assert code == 0
    return out


def test_design_writes_its_files(designed):
    names = {p.name for p in designed.iterdir()}
    assert {"spring.toml", "spring.stl", "sweep.csv", "curve.csv", "stress.png",
            "torque_deflection.png"} <= names  # fmt: skip
    record = tomllib.loads((designed / "spring.toml").read_text())
    result = record["result"]
    assert result["peak_von_mises_mpa"] < result["allowable_stress_mpa"]
    # the thickness was chosen for the target: within the 0.2 mm layer rounding
    assert abs(result["ks_nm_per_deg"] / 0.064 - 1) < 0.03
    curve = record["curve"]
    slope = curve["torque_nm"][-1] / curve["deflection_deg"][-1]
    assert slope == pytest.approx(result["ks_nm_per_deg"])


def test_bench_stiffness_fits_the_designs_ks(designed, tmp_path):
    spring_toml = str(designed / "spring.toml")
    config = build_config("bench-stiffness", sets=[f"springs.rig.design={spring_toml!r}"])
    ks_design = tomllib.loads((designed / "spring.toml").read_text())["result"]["ks_nm_per_deg"]
    assert config.springs["rig"].ks_nm_per_deg == ks_design
    metrics = run_scenario("bench-stiffness", config, tmp_path / "run", replay=False)
    assert metrics["ks_fit_nm_per_deg"] == pytest.approx(ks_design, rel=FIT_TOL)


def test_design_records_its_inertia(designed):
    record = tomllib.loads((designed / "spring.toml").read_text())
    model = SpringModel.from_config(SpringConfig(design=str(designed / "spring.toml")))
    assert model.inertia_kg_m2 == record["result"]["inertia_kg_m2"]


def test_curve_csv_replaces_the_linear_law(tmp_path):
    """A stiffening curve: interpolated between rows, mirrored for negative deflections, damping
    and the hard stop kept."""
    path = tmp_path / "curve.csv"
    path.write_text("deflection_deg,torque_nm\n0,0\n5,0.3\n10,0.8\n")
    cfg = SpringConfig(curve_csv=str(path), damping_nm_s_per_rad=0.03, hard_stop_deg=12.0)
    model = SpringModel.from_config(cfg)
    assert isinstance(model, TabulatedSpringModel)
    d = math.radians(7.5)
    assert model.torque(d, 0.0) == pytest.approx(-0.55, abs=TORQUE_TOL_NM)
    assert model.torque(-d, 1.0) == pytest.approx(0.55 - 0.03, abs=TORQUE_TOL_NM)
    past = math.radians(13.0)  # linear extrapolation of the last segment + the stop
    stop = model.stop_stiffness_nm_per_rad * math.radians(1.0)
    expected = -(0.8 + 0.5 / math.radians(5.0) * math.radians(3.0)) - stop
    assert model.torque(past, 0.0) == pytest.approx(expected, abs=TORQUE_TOL_NM)
    # Ks: least-squares slope through the origin over +-10 deg, in N m/deg
    x, y = [0, 5, 10], [0, 0.3, 0.8]
    ks = sum(a * b for a, b in zip(x, y, strict=True)) / sum(a * a for a in x)
    assert cfg.ks_nm_per_deg == pytest.approx(ks)


def test_linear_springs_keep_the_plain_model():
    assert type(SpringModel.from_config(SpringConfig())) is SpringModel


@pytest.mark.parametrize(
    ("key", "content", "expected"),
    [
        ("design", None, "no such file"),
        ("design", "x = 1\n", "expected [geometry] and [result] tables"),
        ("curve_csv", None, "no such file"),
        ("curve_csv", "angle,torque\n0,0\n", "columns deflection_deg, torque_nm"),
        ("curve_csv", "deflection_deg,torque_nm\n0,0\n5,-1\n", "increase with deflection"),
    ],
)
def test_bad_design_files_are_one_line_config_errors(tmp_path, key, content, expected):
    path = tmp_path / "file"
    if content is not None:
        path.write_text(content)
    with pytest.raises(ConfigError) as err:
        build_config("bench-stiffness", sets=[f"springs.rig.{key}={str(path)!r}"])
    message = str(err.value)
    assert message.startswith(f"springs.rig.{key}=") and expected in message
    assert "\n" not in message


def test_unreachable_target_is_one_line(tmp_path, capsys):
    code = main(["spring", "design", "--target-ks-nm-per-deg", "1.0", "--max-torque-nm", "1",
                 "--out", str(tmp_path / "d"), "--json", *ONE_DESIGN])  # fmt: skip
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1 and err[0].startswith("error: target 1 N m/deg is outside the envelope")
    assert "designs reach" in err[0]
