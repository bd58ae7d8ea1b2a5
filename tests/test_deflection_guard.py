"""The deflection guard holds on the hard corner of the safety population (issue 33): hand tugs
of 9-12 N, grips of 200-300 N/m, shakes of 4.5-5 Hz, at the exact fidelity.

The seeded sub-population (seed 1) has people who took the elbow's spring past its 10 deg design
deflection with the guard judging the measured deflection only (#213: 10.14 deg, #244: 10.09
deg; found by a 300-person campaign of this corner). With the guard's look-ahead on a
fast-growing deflection they stay inside it; with the look-ahead off (the old guard) they do not,
so this test fails when the property breaks.
"""

from __future__ import annotations

import pytest

from sea_arm.campaign import draw_samples, run_sample
from sea_arm.runner import build_config

HARD = [
    "population.tug_magnitude_n=[9, 12]",
    "population.grip_stiffness_n_per_m=[200, 300]",
    "population.shake_frequency_hz=[4.5, 5]",
]
SEED, DRAWN = 1, 300
KNOWN_HARD = (213, 244)  # the people the measured-only guard let past 10 deg
OTHERS = (0, 1, 2, 3, 182)  # and a few more of the same corner


def _people(indices):
    ranges = build_config("handshake", sets=HARD).population.ranges()
    drawn = draw_samples(DRAWN, SEED, (), ranges)
    return [drawn[k] for k in indices]


def _peak_elbow(sets, sample) -> float:
    row = run_sample("handshake", tuple(sets), sample)
    assert row["error"] is None, row["error"]
    return row["metrics"]["peak_spring_deflection_deg"]["elbow"], row


@pytest.mark.parametrize("index", KNOWN_HARD + OTHERS)
def test_the_hard_corner_stays_inside_the_design_deflection(index):
    (sample,) = _people([index])
    peak, row = _peak_elbow(HARD, sample)
    assert peak < 10.0, (index, peak)
    assert not any(row["metrics"]["servo_overload"].values())


def test_without_the_look_ahead_the_known_hard_people_pass_10_deg():
    """The guard judging the measured deflection only (controller.guard_prediction_s=0) lets the
    two known people past the design deflection on the ideal servo: the look-ahead is what
    holds them. (The published gear-train friction brakes the yield a little and keeps them
    at 9.99 deg without it: too close to call a margin.)"""
    for sample in _people(KNOWN_HARD):
        sets = [*HARD, "controller.guard_prediction_s=0", "plant.published_friction=false"]
        peak, _ = _peak_elbow(sets, sample)
        assert peak > 10.0, (sample.index, peak)
