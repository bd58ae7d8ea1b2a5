"""Every configuration key is described (unit, range, source), its range is checked before any
work, and ``sea-arm keys`` lists them all."""

from __future__ import annotations

import json
import math

import pytest

from sea_arm import scenarios
from sea_arm.cli import main
from sea_arm.config import to_dict
from sea_arm.config.keys import describe, flatten
from sea_arm.errors import ConfigError
from sea_arm.runner import build_config

NAMES = [s.name for s in scenarios.all_scenarios()]


@pytest.mark.parametrize("name", NAMES)
def test_every_key_of_every_scenario_is_described_with_a_range(name):
    for key, value in flatten(to_dict(build_config(name))).items():
        d = describe(key)
        assert d is not None, f"{name}: {key} has no description in sea_arm/config/keys.py"
        numeric = isinstance(value, (int, float, list)) and not isinstance(value, bool)
        if numeric:
            assert d.unit and d.range_text(), f"{name}: {key} needs a unit and a range"
            d.check(key, value)  # the default is inside its own range


def test_a_value_outside_any_range_is_refused_before_work():
    """Above each numeric key's upper bound (or below its lower): refused, naming the key."""
    config = build_config("bench-fixed")
    for key, value in flatten(to_dict(config)).items():
        d = describe(key)
        if d is None or d.choices or isinstance(value, (bool, str, list)) or d.high is None:
            continue
        bad = d.high * 10 + 1 if d.high > 0 else d.high + 1
        with pytest.raises(ConfigError):  # by its own range, or a check across keys
            build_config("bench-fixed", sets=[f"{key}={bad}"])
        with pytest.raises(ConfigError):
            build_config("bench-fixed", sets=[f"{key}=nan"])


def test_keys_lists_every_key_of_bench_fixed(capsys, tmp_path):
    assert main(["keys", "bench-fixed", "--json"]) == 0
    rows = {r["key"]: r for r in json.loads(capsys.readouterr().out)}
    assert main(["run", "bench-fixed", "--quiet", "--no-replay", "--out", str(tmp_path / "r")]) == 0
    import tomllib

    written = flatten(tomllib.loads((tmp_path / "r" / "config.toml").read_text()))
    assert set(written) == set(rows)
    for key, value in written.items():
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            assert rows[key]["unit"] and rows[key]["range"], key
            if isinstance(value, float) and math.isfinite(value):
                assert rows[key]["default"] == pytest.approx(value), key
