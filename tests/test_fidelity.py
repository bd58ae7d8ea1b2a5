"""The fast campaign fidelity against the exact model: 200 seeded people (the safety population,
hand tugs 0-6 N included), the same verdicts and the same safety peaks within tolerance."""

from __future__ import annotations

import pytest

from sea_arm.campaign import read_rows, run_campaign
from sea_arm.population import peak_servo_load
from sea_arm.presets import servo_max_torque_nm
from sea_arm.runner import build_config

PEOPLE = 200
SEED = 7
SERVO_TOL = 0.03  # of the servo's cap (the load fraction the verdict judges)
DEFLECTION_TOL = 0.03  # relative
FORCE_TOL, FORCE_FLOOR_N = 0.03, 0.2  # relative, or 0.2 N: 0.5 mm of a 400 N/m grip


@pytest.fixture(scope="module")
def both(tmp_path_factory):
    rows = {}
    for fidelity in ("exact", "fast"):
        out = tmp_path_factory.mktemp(fidelity)
        summary = run_campaign("handshake", PEOPLE, SEED, out, workers=2, fidelity=fidelity)
        assert summary["rows"] == PEOPLE and summary["errors"] == 0
        rows[fidelity] = read_rows(out / "rows.jsonl")
    return rows["exact"], rows["fast"]


def test_fast_runs_at_its_own_physics_rate():
    assert build_config("handshake", sets=["physics.rate_hz=500"]).physics.rate_hz == 500.0


def test_same_verdicts(both):
    exact, fast = both
    assert any(r["params"]["tug_magnitude_n"] > 4.0 for r in exact.values())  # tugs included
    assert {k: r["failures"] for k, r in exact.items()} == {
        k: r["failures"] for k, r in fast.items()
    }


def test_same_safety_peaks(both):
    exact, fast = both
    config = build_config("handshake")
    caps = {
        name: servo_max_torque_nm(s.model, s.supply_v, s.torque_limit)
        for name, s in config.servos.items()
    }
    for k, e in exact.items():
        f = fast[k]
        for joint, torque in e["metrics"]["peak_servo_torque_nm"].items():
            fast_torque = f["metrics"]["peak_servo_torque_nm"][joint]
            assert abs(fast_torque - torque) <= SERVO_TOL * caps[joint], (k, joint)
        for joint, peak in e["metrics"]["peak_spring_deflection_deg"].items():
            assert f["metrics"]["peak_spring_deflection_deg"][joint] == pytest.approx(
                peak, rel=DEFLECTION_TOL
            ), (k, joint)
        force, fast_force = (
            e["metrics"]["peak_contact_force_n"],
            f["metrics"]["peak_contact_force_n"],
        )
        assert abs(fast_force - force) <= max(FORCE_TOL * force, FORCE_FLOOR_N), k
        assert peak_servo_load(f["metrics"] | {"servo_max_torque_nm": caps}) == pytest.approx(
            peak_servo_load(e["metrics"] | {"servo_max_torque_nm": caps}), abs=SERVO_TOL
        )
