"""Bad input is refused before any work starts: a clear one-line error naming the key and the
value, exit status 2, no traceback, no results written."""

from __future__ import annotations

import math

import pytest

from sea_arm.cli import main
from sea_arm.config import default_config, dump_toml, merge, parse_set
from sea_arm.errors import ConfigError, ModelError
from sea_arm.model import ROBOTS, RobotModel

BAD_SETS = [
    ("springs.elbow.ks_nm_per_deg=-1.0", "springs.elbow.ks_nm_per_deg", "-1.0"),
    ("springs.elbow.ks_nm_per_deg=nan", "springs.elbow.ks_nm_per_deg", "nan"),
    ("springs.wrist.ks_nm_per_deg=0.1", "springs.wrist", "wrist"),
    ("servos.knee.model='MX-28'", "servos.knee", "knee"),
    ("springs.elbow.tau0_nm=1.5", "springs.elbow.tau0_nm", "1.5"),
    ("springs.elbow.damping_nm_s_per_rad=abc", "springs.elbow.damping_nm_s_per_rad", "abc"),
    ("physics.rate_hz=fast", "physics.rate_hz", "fast"),
    ("controller.mode=impedance", "controller.mode", "impedance"),
    ("sensors.encoder_resolution_deg=0", "sensors.encoder_resolution_deg", "0"),
    ("controller.rate_hz=-5", "controller.rate_hz", "-5"),
    ("physics.frobnicate=1", "physics.frobnicate", "1"),
    ("probe.hand_force_n=[1, 2]", "probe.hand_force_n", "[1"),
]


@pytest.mark.parametrize(("assignment", "key", "value"), BAD_SETS)
def test_cli_refuses_bad_values(tmp_path, capsys, assignment, key, value):
    out = tmp_path / "run"
    status = main(["run", "arm-hold", "--out", str(out), "--set", assignment])
    err = capsys.readouterr().err
    assert status == 2
    assert err.startswith("error: ") and key in err and value in err
    assert "Traceback" not in err
    assert not out.exists()  # refused before any work


def test_threshold_above_servo_maximum_names_the_servo_limit():
    with pytest.raises(ConfigError, match=r"MX-28's maximum torque 0\.914"):
        merge(default_config("arm"), parse_set("springs.elbow.tau0_nm=0.95"))


def test_unknown_scenario_and_missing_config_file(tmp_path, capsys):
    assert main(["run", "no-such-scenario"]) == 2
    assert "'no-such-scenario'" in capsys.readouterr().err
    assert main(["run", "arm-hold", "--config", str(tmp_path / "missing.toml")]) == 2
    assert "missing.toml" in capsys.readouterr().err


def test_bad_toml_file(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[springs.elbow]\nks_nm_per_deg = -3\n")
    assert main(["run", "arm-hold", "--config", str(bad), "--out", str(tmp_path / "o")]) == 2
    assert "springs.elbow.ks_nm_per_deg=-3" in capsys.readouterr().err


def test_resolved_config_round_trips_through_toml():
    import tomllib

    config = default_config("arm")
    again = merge(default_config("arm"), tomllib.loads(dump_toml(config)))
    assert again == config


def test_every_resolved_key_can_be_set_back():
    import tomllib

    config = default_config("arm")
    flat: list[tuple[str, object]] = []

    def walk(prefix, node):
        for key, value in node.items():
            path = f"{prefix}.{key}" if prefix else key
            if isinstance(value, dict):
                walk(path, value)
            else:
                flat.append((path, value))

    walk("", tomllib.loads(dump_toml(config)))
    assert len(flat) > 40
    for path, value in flat:
        text = repr(value) if not isinstance(value, bool) else str(value).lower()
        if isinstance(value, str):
            text = f'"{value}"'
        merge(config, parse_set(f"{path}={text}"))  # must not raise


def _write_urdf(tmp_path, text):
    path = tmp_path / "robot.urdf"
    path.write_text(text)
    return path


def test_sea_without_spring_partner_is_refused(tmp_path):
    text = ROBOTS["bench"].urdf.read_text().replace("bench_spring", "bench_flex")
    with pytest.raises(ModelError, match="'bench_motor' has no 'bench_spring' partner"):
        RobotModel(_write_urdf(tmp_path, text))


def test_invalid_urdf_is_refused(tmp_path):
    with pytest.raises(ModelError, match="not a valid URDF"):
        RobotModel(_write_urdf(tmp_path, "<robot name='x'><link name='a'></robot"))


def test_nan_is_rejected_everywhere_floats_are_read():
    with pytest.raises(ConfigError, match="finite"):
        merge(default_config("bench"), {"physics": {"gravity_m_per_s2": math.nan}})


def test_population_ranges_are_keys_with_physical_bounds():
    from sea_arm.runner import build_config
    from sea_arm.world.population import RANGES

    config = build_config("handshake", sets=["population.tug_magnitude_n=[0, 12]"])
    assert config.population.tug_magnitude_n == (0.0, 12.0)
    assert build_config("handshake").population.ranges() == RANGES
    for bad in ("[5, 1]", "[0, 1000]", "[1]"):
        with pytest.raises(ConfigError, match="population.tug_magnitude_n"):
            build_config("handshake", sets=[f"population.tug_magnitude_n={bad}"])
    with pytest.raises(ConfigError, match="population.tug_kind"):
        build_config("handshake", sets=["population.tug_kind=spring"])
    with pytest.raises(ConfigError, match="plant.ks_scale"):
        build_config("handshake", sets=["plant.ks_scale=0"])


def test_campaign_people_come_from_the_configured_ranges():
    from sea_arm.campaign import draw_samples
    from sea_arm.world.population import RANGES

    wide = {**RANGES, "tug_magnitude_n": (10.0, 12.0)}
    assert all(10.0 <= s.person.draws["tug_magnitude_n"] <= 12.0
               for s in draw_samples(20, 3, ranges=wide))  # fmt: skip
