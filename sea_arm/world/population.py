"""Seeded populations of people shaking the robot's hand.

Each sample draws one person's behaviour from documented ranges (uniform): the hand's grip
impedance (Mussa-Ivaldi et al. 1985; Tsuji et al. 1995), the shake's frequency (2-5 Hz; partners
synchronise near 4 Hz, Melnyk et al. 2014) and amplitude (a few cm), the contact duration
(1.96 s +- 0.45 s, Cabibihan et al. 2022), and a tug: its force (0-6 N, up to six times the
0.9 N at the palm that exceeds the elbow's threshold), direction (towards the person, +-30 deg
in azimuth, -45 to +30 deg in elevation) and timing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..config.schema import PopulationConfig

# (low, high) of each uniform draw, with units in the names; configurable as population.NAME
RANGES = PopulationConfig().ranges()
TUG_RISE_S = TUG_RELEASE_S = 0.2
SHAKE_DELAY_S = 0.25
MAIN_SHAKE_S = 1.3  # Cabibihan et al. 2022


@dataclass(frozen=True)
class Person:
    index: int
    draws: dict[str, float]

    @property
    def tug_force_n(self) -> tuple[float, float, float]:
        d = self.draws
        az, el = math.radians(d["tug_azimuth_deg"]), math.radians(d["tug_elevation_deg"])
        m = d["tug_magnitude_n"]
        return (m * math.cos(el) * math.cos(az), m * math.cos(el) * math.sin(az), m * math.sin(el))

    def scenario_overrides(self, tug_kind: str = "hand") -> dict:
        """The handshake's ``scenario`` table for this person (``population.tug_kind``)."""
        d = self.draws
        contact = d["contact_s"]
        return {
            "grip_stiffness_n_per_m": d["grip_stiffness_n_per_m"],
            "grip_damping_n_s_per_m": d["grip_damping_n_s_per_m"],
            "shake_frequency_hz": d["shake_frequency_hz"],
            "shake_amplitude_m": d["shake_amplitude_m"],
            "contact_s": contact,
            "shake_delay_s": SHAKE_DELAY_S,
            "shake_duration_s": min(MAIN_SHAKE_S, contact - SHAKE_DELAY_S - 0.1),
            "tug_force_n": list(self.tug_force_n),
            # the tug ends within the contact: a short grip brings a late tug forward
            "tug_start_s": min(
                d["tug_start_s"], contact - TUG_RISE_S - d["tug_hold_s"] - TUG_RELEASE_S
            ),
            "tug_rise_s": TUG_RISE_S,
            "tug_hold_s": d["tug_hold_s"],
            "tug_release_s": TUG_RELEASE_S,
            "tug_kind": tug_kind,
        }


def draw_people(
    count: int, seed: int, ranges: dict[str, tuple[float, float]] | None = None
) -> list[Person]:
    """``count`` people from one seed; person k is the same whatever ``count`` is.
    ``ranges``: ``population.*`` of a configuration (default: :data:`RANGES`)."""
    ranges = ranges if ranges is not None else RANGES
    people = []
    for k in range(count):
        rng = np.random.default_rng([seed, k])
        draws = {key: float(rng.uniform(low, high)) for key, (low, high) in ranges.items()}
        people.append(Person(k, draws))
    return people
