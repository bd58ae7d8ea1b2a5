"""Identification of the gear train and the bus (issue 30): a bench recording made on a servo
with hidden friction, backlash and latency gives them back (friction within 15 %, backlash
within one encoder count, latency within its interval), and the identified.toml reproduces the
hidden plant's bench-fixed switches and recovery within 10 %. The fit's pieces on synthetic
data in the fast suite: the friction line from ramps and the ramps' detection."""

from __future__ import annotations

import json

import numpy as np
import pytest

from sea_arm.cli import main
from sea_arm.identify import gear
from sea_arm.identify.recording import BenchFacts, Recording
from sea_arm.runner import build_config, run_scenario

COUNT_DEG = 360.0 / 4096


def _recording(t, goal, servo, spring, torque) -> Recording:
    return Recording(time_s=t, goal_rad=goal, servo_rad=servo, spring_rad=spring,
                     applied_torque_nm=torque, facts=BenchFacts(), source="synthetic")  # fmt: skip


def test_steady_ramps_give_the_friction_line_back():
    # a servo lagging its ramps by what holds friction and back-EMF: e = (F(w) + c w) / k_h
    k_h, back_emf, coulomb, viscous, latency = 6.4, 0.43, 0.05, 0.015, 0.006
    t = np.arange(0.0, 50.0, 0.002)
    goal = np.full_like(t, 1.5)
    pieces, start = [], 0.5
    for speed in (0.1, 0.3, 0.7, 1.2):
        for sign in (1.0, -1.0):
            length = 1.2 / speed
            pieces.append((start, start + length, sign * speed))
            start += length + 0.5
    for a, b, w in pieces:
        inside = (t >= a) & (t < b)
        base = goal[np.searchsorted(t, a) - 1]
        goal[inside] = base + w * (t[inside] - a)
        goal[t >= b] = base + w * (b - a)
    speed = np.gradient(goal, t)
    friction = coulomb * np.sign(speed) * (np.abs(speed) > 1e-6) + viscous * speed
    error = (friction + back_emf * speed) / k_h
    # the servo follows the written goals as a staircase: on average half a period behind them
    lag = latency + 0.5 * (t[1] - t[0])
    servo = np.interp(t - lag, t, goal) - np.interp(t - lag, t, error)
    rec = _recording(t, goal, servo, np.zeros_like(t), np.zeros_like(t))
    found = gear.ramps(rec, 1e-4)
    assert len(found) == 8
    assert sorted(round(abs(w), 3) for _, _, w in found) == [0.1, 0.1, 0.3, 0.3, 0.7, 0.7, 1.2,
                                                              1.2]  # fmt: skip
    c, v, points = gear.fit_friction(rec, found, k_h, back_emf, latency,
                                     np.random.default_rng(0), 200)  # fmt: skip
    assert c.value == pytest.approx(coulomb, rel=0.01) and c.contains(coulomb)
    assert v.value == pytest.approx(viscous, rel=0.02)
    # without the latency the readings' lag reads as viscous friction: the latency matters
    _, biased, _ = gear.fit_friction(rec, found, k_h, back_emf, 0.0,
                                     np.random.default_rng(0), 50)  # fmt: skip
    assert biased.value == pytest.approx(viscous + k_h * latency, rel=0.05)


def test_a_recording_without_ramps_says_what_to_record():
    t = np.arange(0.0, 2.0, 0.002)
    rec = _recording(t, np.zeros_like(t), np.zeros_like(t), np.zeros_like(t), np.zeros_like(t))
    with pytest.raises(gear.MissingDataError, match="ramp_speeds_deg_s"):
        gear.fit_friction(rec, gear.ramps(rec, 1e-4), 6.4, 0.43, 0.0,
                          np.random.default_rng(0), 10)  # fmt: skip
    with pytest.raises(gear.MissingDataError, match="reversals"):
        gear.fit_backlash(rec, gear.crossings(rec, 1e-4), None, 0.0)


HIDDEN = [
    # the MX-64's identified friction share on an MX-28, the datasheet's backlash, a 1 ms timer
    {"coulomb_friction_nm": 0.06, "viscous_friction_nm_s_per_rad": 0.02, "backlash_deg": 0.5,
     "latency_ms": 8.0},
    # a smoother gear train, a worn one, FTDI's default 16 ms
    {"coulomb_friction_nm": 0.03, "viscous_friction_nm_s_per_rad": 0.012, "backlash_deg": 1.0,
     "latency_ms": 15.0},
]  # fmt: skip


def _sets(hidden: dict) -> list[str]:
    return [f"servos.bench.{k}={v}" for k, v in hidden.items() if k != "latency_ms"] + [
        f"plant.latency_ms={hidden['latency_ms']}"
    ]


@pytest.mark.slow
@pytest.mark.parametrize("hidden", HIDDEN, ids=["mx64-share", "worn-ftdi"])
def test_identify_recovers_hidden_friction_backlash_latency_and_bench_fixed(hidden, tmp_path,
                                                                            capsys):  # fmt: skip
    sets = _sets(hidden)
    run_scenario("bench-identify", build_config("bench-identify", sets=sets), tmp_path / "rec",
                 replay=False, report=False)  # fmt: skip
    assert main(["identify", str(tmp_path / "rec"), "--out", str(tmp_path / "id"), "--json"]) == 0
    found = json.loads(capsys.readouterr().out)["identified"]
    coulomb, viscous = found["coulomb_friction_nm"], found["viscous_friction_nm_s_per_rad"]
    assert coulomb["value"] == pytest.approx(hidden["coulomb_friction_nm"], rel=0.15)
    assert coulomb["low"] <= hidden["coulomb_friction_nm"] <= coulomb["high"]
    assert viscous["low"] <= hidden["viscous_friction_nm_s_per_rad"] <= viscous["high"]
    assert abs(found["backlash_deg"]["value"] - hidden["backlash_deg"]) < COUNT_DEG
    assert found["backlash_deg"]["low"] <= hidden["backlash_deg"] <= found["backlash_deg"]["high"]
    assert found["latency_ms"]["low"] <= hidden["latency_ms"] <= found["latency_ms"]["high"]
    # the identified.toml drives bench-fixed as the hidden hardware does
    truth = run_scenario("bench-fixed", build_config("bench-fixed", sets=sets), tmp_path / "t",
                         replay=False, report=False)  # fmt: skip
    fitted = run_scenario("bench-fixed", build_config(
        "bench-fixed", config_file=tmp_path / "id" / "identified.toml"), tmp_path / "f",
        replay=False, report=False)  # fmt: skip
    assert fitted["switch_count"] == pytest.approx(truth["switch_count"], rel=0.10)
    assert fitted["recovery_time_s"] == pytest.approx(truth["recovery_time_s"], rel=0.10)
