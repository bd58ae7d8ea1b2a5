"""The fast campaign fidelity against the exact model: 200 seeded people (the safety population,
hand tugs 0-6 N included), the same verdicts and the same safety peaks within tolerance; and the
shared prefix every campaign sample continues from, against a run from the start."""

from __future__ import annotations

import pytest

from sea_arm.campaign import FIDELITIES, World, draw_samples, read_rows, run_campaign, sample_config
from sea_arm.catalogue import servo_max_torque_nm
from sea_arm.runner import build_config
from sea_arm.safety.criteria import peak_servo_load

pytestmark = pytest.mark.slow  # fast vs exact over a population: about 2 minutes (make test-all)

PEOPLE = 200
SEED = 7
SERVO_TOL = 0.03  # of the servo's cap (the load fraction the verdict judges)
DEFLECTION_TOL = 0.03  # relative
# validated on the ideal servo: with the published gear-train friction (smoothed over a speed
# that scales with the physics step) one of 200 deflections came out 7 % off, so a fast campaign
# with friction checks a handful against exact first (campaign/fidelity.py)
IDEAL = ["plant.published_friction=false"]
FORCE_TOL, FORCE_FLOOR_N = 0.03, 0.2  # relative, or 0.2 N: 0.5 mm of a 400 N/m grip
CAP_TOUCH_FLIPS = 2  # runs whose brief cap touch happens at one fidelity only (1 %)


@pytest.fixture(scope="module")
def both(tmp_path_factory):
    rows = {}
    for fidelity in ("exact", "fast"):
        out = tmp_path_factory.mktemp(fidelity)
        summary = run_campaign("handshake", PEOPLE, SEED, out, workers=2, fidelity=fidelity,
                               sets=IDEAL)  # fmt: skip
        assert summary["rows"] == PEOPLE and summary["errors"] == 0
        rows[fidelity] = read_rows(out / "rows.jsonl")
    return rows["exact"], rows["fast"]


def test_fast_runs_at_its_own_physics_rate():
    assert build_config("handshake", sets=["physics.rate_hz=500"]).physics.rate_hz == 500.0


def test_fast_runs_end_once_settled(both):
    """The settle stop shortens the runs (or the fast fidelity would be 500 Hz alone), never
    before the recovery, and the exact runs go to the end of the gesture."""
    exact, fast = both
    shortened = 0
    for k, e in exact.items():
        f = fast[k]["metrics"]
        assert e["metrics"]["simulated_s"] > f["simulated_s"] - 1e-9
        if f["simulated_s"] < e["metrics"]["simulated_s"] - 0.5:
            shortened += 1
            # the recovery (when there is one) is over before the run ends
            if f["recovery_time_s"] is not None:
                assert f["recovery_time_s"] < f["simulated_s"]
    assert shortened >= 0.9 * len(exact)


def test_the_shared_prefix_continues_bit_for_bit():
    """A campaign sample continued from the snapshot of the shared reach is the run from the
    start, to the last bit (exact fidelity: 1 kHz, whole runs)."""
    from sea_arm.scenarios.social import _hand_person, handshake_trajectory, simulate

    world = World("handshake", FIDELITIES["exact"])
    people = draw_samples(3, 11)
    continued = [world.run(p) for p in people]  # the first builds the prefix, two reuse it
    assert world._prefix is not None
    for person, metrics in zip(people, continued, strict=True):
        config = sample_config(world.base, person)
        world.sim.reconfigure(config)
        trajectory = handshake_trajectory(
            world.sim, config.scenario, world.pose, world.speed_fractions
        )
        whole = simulate(world.sim, trajectory, _hand_person, "hand", "grip").metrics
        for key in ("peak_servo_torque_nm", "peak_spring_deflection_deg", "switch_count",
                    "time_in_compensation_s", "tracking_rms_deg", "recovery_time_s",
                    "peak_contact_force_n", "max_hand_deviation_m", "simulated_s"):  # fmt: skip
            assert metrics[key] == whole[key], key
    assert continued[1]["peak_contact_force_n"] != continued[2]["peak_contact_force_n"]


def test_same_verdicts(both):
    exact, fast = both
    assert any(r["params"]["tug_magnitude_n"] > 4.0 for r in exact.values())  # tugs included
    assert {k: r["failures"] for k, r in exact.items()} == {
        k: r["failures"] for k, r in fast.items()
    }


def test_same_safety_peaks(both):
    """Peaks within tolerance, but for the rare run in which the deflection guard's look-ahead
    (a threshold on how fast the deflection grows) engaged at one fidelity and not the other:
    there the guard yields with all the servo's torque, so that run touches its cap (for less
    than the 20 ms overload rule) at one fidelity only. At most CAP_TOUCH_FLIPS of the runs, each
    a touch shorter than the rule at both fidelities (seed 7: 1 of 200, the elbow of #157)."""
    from sea_arm.safety import OVERLOAD_MIN_S

    exact, fast = both
    config = build_config("handshake")
    caps = {
        name: servo_max_torque_nm(s.model, s.supply_v, s.torque_limit)
        for name, s in config.servos.items()
    }
    flips = []
    for k, e in exact.items():
        f = fast[k]
        for joint, torque in e["metrics"]["peak_servo_torque_nm"].items():
            fast_torque = f["metrics"]["peak_servo_torque_nm"][joint]
            if abs(fast_torque - torque) > SERVO_TOL * caps[joint]:
                at_cap = (
                    e["metrics"]["servo_at_cap_s"][joint],
                    f["metrics"]["servo_at_cap_s"][joint],
                )
                assert max(at_cap) > 0.0 and max(at_cap) < OVERLOAD_MIN_S, (k, joint, at_cap)
                assert max(torque, fast_torque) >= 0.999 * caps[joint], (k, joint)
                flips.append((k, joint))
        for joint, peak in e["metrics"]["peak_spring_deflection_deg"].items():
            assert f["metrics"]["peak_spring_deflection_deg"][joint] == pytest.approx(
                peak, rel=DEFLECTION_TOL
            ), (k, joint)
        force, fast_force = (
            e["metrics"]["peak_contact_force_n"],
            f["metrics"]["peak_contact_force_n"],
        )
        assert abs(fast_force - force) <= max(FORCE_TOL * force, FORCE_FLOOR_N), k
        if not any(flip[0] == k for flip in flips):
            assert peak_servo_load(f["metrics"] | {"servo_max_torque_nm": caps}) == (
                pytest.approx(peak_servo_load(e["metrics"] | {"servo_max_torque_nm": caps}),
                              abs=SERVO_TOL)
            )  # fmt: skip
    assert len(flips) <= CAP_TOUCH_FLIPS, flips


def test_fast_outside_its_validation_says_so(tmp_path):
    """A fast campaign on another population or arm than the validated one warns, naming what
    changed; the default one does not (warnings are errors in the suite)."""
    from sea_arm.errors import FidelityWarning

    with pytest.warns(FidelityWarning, match=r"changes population, --vary ks_scale"):
        run_campaign("handshake", 1, 0, tmp_path / "a", workers=1, fidelity="fast",
                     sets=["population.tug_magnitude_n=[0, 12]"], vary=["ks_scale"])  # fmt: skip
    run_campaign("handshake", 1, 0, tmp_path / "b", workers=1, fidelity="fast", sets=IDEAL)


def test_the_settle_stop_alone_changes_no_peak_but_a_holding_servos_count_flips(both, tmp_path):
    """The fast fidelity's runs against the same 500 Hz runs taken to the end of the gesture: the
    stop leaves every verdict, deflection, contact force and recovery as it is; a servo's peak
    torque can only be higher in the whole run, by at most two encoder counts of its P loop (the
    counts it flips while holding in the rest, after the person has gone)."""
    from sea_arm.world.simulation import Simulation

    _, fast = both
    summary = run_campaign("handshake", PEOPLE, SEED, tmp_path / "whole", workers=2,
                           sets=["physics.rate_hz=500", *IDEAL])  # fmt: skip
    assert summary["rows"] == PEOPLE and summary["errors"] == 0
    whole = read_rows(tmp_path / "whole" / "rows.jsonl")
    config = build_config("handshake")
    with Simulation(config) as sim:
        count = {n: s.stiffness_nm_per_rad * s.resolution_rad for n, s in sim.robot.servos.items()}
    for k, w in whole.items():
        f = fast[k]
        assert f["failures"] == w["failures"], k
        for key in ("peak_spring_deflection_deg", "peak_contact_force_n", "recovery_time_s",
                    "switch_count", "false_switches"):  # fmt: skip
            assert f["metrics"][key] == w["metrics"][key], (k, key)
        for joint, torque in w["metrics"]["peak_servo_torque_nm"].items():
            stopped = f["metrics"]["peak_servo_torque_nm"][joint]
            assert stopped <= torque <= stopped + 2.0 * count[joint], (k, joint)
