"""sea-arm identify: the hidden plant of a simulated bench recording comes back (Ks within 3 %,
the servo's cap within 5 %, damping within 25 %, intervals holding the truth), with quantised
and noisy sensors; its TOML is a --config file; a CSV of the same recording gives the same fit;
the ring-down model's discretisations are checked against independent references."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.linalg import expm

from sea_arm.cli import main
from sea_arm.identify.procedure import identify, motor_cap
from sea_arm.identify.recording import read_recording
from sea_arm.identify.ringdown import continuous_step, simulator_step
from sea_arm.runner import build_config, run_scenario

KS_TOL = 0.03  # relative (the issue)
CAP_TOL = 0.05
DAMPING_TOL = 0.25
P_GAIN_TOL = 1.0  # [register]: the P register written is recovered to within one
CSV_TOL = 1e-4  # relative: the CSV holds the angles to 9 digits, in degrees
DISCRETE_TOL = 1e-12  # closed form vs scipy.linalg.expm, and vs a step-by-step loop
# Two hidden plants, each with quantised encoders (0.088 deg servo, 0.3 deg spring) and noise.
PLANTS = {
    "stiff-damped-weak": dict(ks_scale=1.1, damping_scale=1.5, servo_torque_scale=0.9,
                              noise_std_deg=0.05, seed=0),
    "soft-strong": dict(ks_scale=0.85, damping_scale=1.0, servo_torque_scale=1.15,
                        noise_std_deg=0.1, seed=3),
}  # fmt: skip


@pytest.fixture(scope="module")
def recordings(tmp_path_factory):
    out = {}
    for name, p in PLANTS.items():
        # the ideal servo (no gear-train friction), as the table in docs/identification.md was
        # measured; with the published friction the damping fit of soft-strong comes out 1.2 %
        # high, its interval 0.1 % short of the truth (tests/test_identify_gear.py fits the
        # friction itself)
        sets = [f"plant.ks_scale={p['ks_scale']}", f"plant.damping_scale={p['damping_scale']}",
                f"plant.servo_torque_scale={p['servo_torque_scale']}",
                f"sensors.noise_std_deg={p['noise_std_deg']}",
                "plant.published_friction=false",
                # the gear train's phases are tests/test_identify_gear.py's (slow): one step
                "scenario.ramp_speeds_deg_s=[]", "scenario.reversals=0",
                "scenario.goal_steps=1"]  # fmt: skip
        config = build_config("bench-identify", sets=sets, seed=p["seed"])
        folder = tmp_path_factory.mktemp(name) / "run"
        metrics = run_scenario("bench-identify", config, folder, replay=False, report=False)
        out[name] = (folder, metrics["plant"])
    return out


@pytest.mark.parametrize("name", sorted(PLANTS))
def test_identify_recovers_the_hidden_plant(recordings, name):
    folder, truth = recordings[name]
    ident = identify(read_recording(folder), seed=PLANTS[name]["seed"])
    # nothing missing but the gear train's friction and backlash, which were not recorded
    assert [m.split(":")[0] for m in ident.missing] == ["friction", "backlash"]
    assert not ident.warnings
    deg = math.pi / 180.0
    ks = ident.stiffness.ks
    cap = motor_cap(ident)  # the load test's yield less the friction it overcame
    checks = [
        ("Ks", ks.value * deg, ks.low * deg, ks.high * deg, truth["ks_nm_per_deg"], KS_TOL),
        ("cap", cap.value, cap.low, cap.high, truth["torque_cap_nm"], CAP_TOL),
        ("damping", ident.damping.damping.value, ident.damping.damping.low,
         ident.damping.damping.high, truth["damping_nm_s_per_rad"], DAMPING_TOL),
    ]  # fmt: skip
    for label, value, low, high, true, tol in checks:
        assert value == pytest.approx(true, rel=tol), label
        assert low <= true <= high, f"{label}: {true} outside [{low}, {high}]"
    assert ident.servo.p_gain.value == pytest.approx(truth["p_gain"], abs=P_GAIN_TOL)
    assert ident.p_gain_register() == truth["p_gain"]
    # the fitted model replays the recording closely (quantisation alone is 0.3 / sqrt(12))
    assert ident.replay_rms_deg["spring_deg"] < 0.3


def test_identified_toml_is_a_config_file(recordings, tmp_path, capsys):
    folder, truth = recordings["stiff-damped-weak"]
    out = tmp_path / "identified"
    assert main(["identify", str(folder), "--out", str(out), "--json", "--replicates", "50"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert sorted(p.name for p in out.iterdir() if p.name != ".sea-arm") == [
        "identification.json", "identification.png", "identified.toml"]  # fmt: skip
    assert (out / "identification.png").stat().st_size > 20_000
    config = build_config("bench-fixed", config_file=out / "identified.toml")
    registers = summary["registers"]
    assert config.servos["bench"].p_gain == registers["p_gain"]
    assert config.servos["bench"].torque_limit == registers["torque_limit"]
    # the register nearest the identified motor cap, which is the hidden cap to CAP_TOL
    cap = summary["identified"]["torque_cap_nm"]["value"]
    assert config.servos["bench"].max_torque_nm == pytest.approx(cap, abs=2.5 / 1023)
    assert cap == pytest.approx(truth["torque_cap_nm"], rel=CAP_TOL)
    assert config.springs["bench"].ks_nm_per_deg == pytest.approx(
        summary["identified"]["ks_nm_per_deg"]["value"], rel=1e-3
    )
    # the plant table of the recording's config.toml is never read: identified.toml's holds
    # only what identify measured (the readings' latency)
    import tomllib

    plant = tomllib.loads((out / "identified.toml").read_text()).get("plant", {})
    assert set(plant) <= {"latency_ms", "published_friction"}


def test_a_csv_of_the_recording_gives_the_same_fit(recordings, tmp_path):
    folder, _ = recordings["stiff-damped-weak"]
    log = dict(np.load(folder / "log.npz"))
    rows = np.column_stack([log["time_s"], np.degrees(log["bench.goal_rad"]),
                            np.degrees(log["bench.servo_reading_rad"]),
                            np.degrees(log["bench.spring_reading_rad"]),
                            log["applied_torque_nm"]])  # fmt: skip
    csv = tmp_path / "bench.csv"
    header = "# a bench recording\ntime_s,goal_deg,servo_deg,spring_deg,applied_torque_nm\n"
    csv.write_text(header + "\n".join(",".join(f"{v:.9g}" for v in row) for row in rows) + "\n")
    from_run = identify(read_recording(folder), replicates=20)
    from_csv = identify(read_recording(csv), replicates=20)
    assert from_csv.stiffness.ks.value == pytest.approx(from_run.stiffness.ks.value, rel=CSV_TOL)
    assert from_csv.cap.value == pytest.approx(from_run.cap.value, rel=CSV_TOL)
    # a CSV is a real bench: its ring-downs are fitted as a continuous plant, not the simulator's
    assert from_csv.damping.plant_model.startswith("continuous")
    assert from_csv.damping.damping.value == pytest.approx(from_run.damping.damping.value, rel=0.05)


def test_a_recording_without_torques_says_what_is_missing(tmp_path, capsys):
    t = np.arange(0.0, 1.0, 0.01)
    csv = tmp_path / "free.csv"
    csv.write_text("time_s,goal_deg,servo_deg,spring_deg\n"
                   + "\n".join(f"{x},90,90,0" for x in t) + "\n")  # fmt: skip
    # nothing identified: exit 1, say what is missing, and write nothing --config would take
    assert main(["identify", str(csv), "--out", str(tmp_path / "o"), "--json"]) == 1
    err = capsys.readouterr().err
    assert "identified nothing" in err and "no applied torque" in err
    assert not (tmp_path / "o").exists()


def test_bad_recordings_are_refused_in_one_line(tmp_path, capsys):
    (tmp_path / "bad.csv").write_text("time_s,goal_deg\n0,1\n")
    for log in (tmp_path / "nothing-here", tmp_path / "bad.csv"):
        assert main(["identify", str(log), "--out", str(tmp_path / "o")]) == 2
        err = capsys.readouterr().err
        assert err.startswith("error: LOG=") and err.count("\n") == 1
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("w2, a1, h", [(5000.0, 55.0, 0.002), (5000.0, 1e-4, 0.002),
                                       (100.0, 30.0, 0.01), (5000.0, 300.0, 0.002)])  # fmt: skip
def test_closed_form_ring_step_matches_the_matrix_exponential(w2, a1, h):
    """Under-, barely and over-damped: Phi and the first-order-hold input matrices against
    scipy's expm of the augmented system (u' = s, s' = 0)."""
    m = np.zeros((4, 4))
    m[0, 1] = 1.0
    m[1, 0], m[1, 1], m[1, 2], m[1, 3] = -w2, -a1, w2, a1
    m[2, 3] = 1.0
    e = expm(m * h)
    phi, gu, gs, gp = continuous_step(w2, a1, h)
    np.testing.assert_allclose(phi, e[:2, :2], atol=DISCRETE_TOL)
    np.testing.assert_allclose(gu, e[:2, 2], atol=DISCRETE_TOL)
    np.testing.assert_allclose(gs, e[:2, 3], atol=DISCRETE_TOL)
    assert not gp.any()


def test_simulator_step_is_semi_implicit_euler():
    """Two semi-implicit Euler steps per sample with the servo's speed the backward difference,
    step by step, against the sample map."""
    w2, a1, h, dt = 5000.0, 55.0, 0.002, 0.001
    rng = np.random.default_rng(0)
    u = np.cumsum(rng.normal(0, 1e-3, 40))  # servo angle at the samples
    slope = np.append(np.diff(u) / h, 0.0)
    phi, gu, gs, gp = simulator_step(w2, a1, h, dt)
    x = np.array([0.05, -0.3])
    x_loop = x.copy()
    previous = u[0]
    for k in range(len(u) - 1):
        x = phi @ x + gu * u[k] + gs * slope[k] + gp * (slope[k - 1] if k else 0.0)
        for j in range(2):
            angle = u[k] + slope[k] * j * dt
            speed = (angle - previous) / dt if (k or j) else 0.0
            previous = angle
            rate = x_loop[1] + dt * (-w2 * (x_loop[0] - angle) - a1 * (x_loop[1] - speed))
            x_loop = np.array([x_loop[0] + dt * rate, rate])
        np.testing.assert_allclose(x, x_loop, atol=DISCRETE_TOL)
