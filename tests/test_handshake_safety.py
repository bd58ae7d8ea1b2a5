"""Automated handshake safety tests: a seeded population of people, the hybrid controller must
keep every one of them safe, and yield where the rigid baseline would not."""

from __future__ import annotations

import numpy as np
import pytest

from sea_arm import scenarios
from sea_arm.campaign.samples import handshake_config
from sea_arm.runner import build_config
from sea_arm.safety.criteria import TUG_CASE_MIN_N, peak_servo_load, verdict
from sea_arm.world.population import draw_people

pytestmark = pytest.mark.slow  # the population sweep: about 80 s of handshakes (make test-all)

POPULATION = 50
SEED = 2026


@pytest.fixture(scope="module")
def population():
    base = build_config("handshake")
    people = draw_people(POPULATION, SEED, base.population.ranges())  # population.* keys
    run = scenarios.get("handshake").run
    hybrid = {p.index: run(handshake_config("sea-hybrid", p, base)).metrics for p in people}
    tugs = [p for p in people if p.draws["tug_magnitude_n"] >= TUG_CASE_MIN_N]
    rigid = {p.index: run(handshake_config("rigid", p, base)).metrics for p in tugs}
    return people, hybrid, rigid


def test_population_spans_the_documented_ranges(population):
    people, _, _ = population
    stiffness = [p.draws["grip_stiffness_n_per_m"] for p in people]
    frequency = [p.draws["shake_frequency_hz"] for p in people]
    assert min(stiffness) < 350 and max(stiffness) > 850
    assert min(frequency) < 2.5 and max(frequency) > 4.5
    assert len({round(p.draws["tug_magnitude_n"], 6) for p in people}) == POPULATION


def test_every_person_is_safe_with_the_hybrid_controller(population):
    people, hybrid, _ = population
    failures = {p.index: verdict(hybrid[p.index]) for p in people}
    failures = {k: v for k, v in failures.items() if v}
    assert not failures, failures
    for metrics in hybrid.values():
        assert metrics["peak_contact_force_n"] > 0  # the person did hold the hand


def test_hybrid_loads_the_servos_no_more_than_the_rigid_arm_in_tugs(population, capsys):
    """In every tug the hybrid arm's peak servo load is at most the rigid arm's, and typically
    well under it. Equality happens: when the deflection guard yields it commands its servo up
    to the Torque Limit cap for a few milliseconds (never the 20 ms of an overload), a cap the
    rigid arm's servo also reaches, held there by the person."""
    _, hybrid, rigid = population
    assert len(rigid) >= 15
    ratios = np.array([peak_servo_load(hybrid[k]) / peak_servo_load(rigid[k]) for k in rigid])
    with capsys.disabled():
        print(
            f"\nhandshake tugs: peak servo torque hybrid / rigid over {len(rigid)} cases: "
            f"median {np.median(ratios):.2f}, max {ratios.max():.2f}; rigid overloads in "
            f"{sum(any(m['servo_overload'].values()) for m in rigid.values())} of {len(rigid)}"
        )
    assert np.all(ratios <= 1.0 + 1e-9)
    assert np.median(ratios) < 0.75


def test_same_person_same_result():
    person = draw_people(3, SEED)[2]
    run = scenarios.get("handshake").run
    first = run(handshake_config("sea-hybrid", person)).log
    second = run(handshake_config("sea-hybrid", person)).log
    for key in first:
        np.testing.assert_array_equal(first[key], second[key])
    assert draw_people(3, SEED)[2] == draw_people(60, SEED)[2]
