"""The ISO/TS 15066:2016 Annex A body model: limits, effective spring constants and masses of
the body regions a social robot's arm can meet, and the power-and-force-limiting formulas.

Numbers from ISO/TS 15066:2016 Annex A (as collected in ``../shared/REFERENCE.md``):

- quasi-static force limits; transient contact is allowed up to 2x the quasi-static value,
  except for the skull, forehead and face, where no transient contact is allowed;
- the body model's effective spring constant :math:`K` and effective mass :math:`m_H`;
- quasi-static pressure limits (hand and forearm only are tabulated in our reference; a region
  without one is reported as "not tabulated", never as a pass); transient pressure, like force,
  is 2x the quasi-static value.

Formulas (Annex A): the two-body reduced mass :math:`\\mu = (1/m_H + 1/m_R)^{-1}`, the energy a
contact of peak force :math:`F` stores in the body, :math:`E = F^2 / (2K)`, and the largest relative
speed whose transient contact stays within the force limit,

.. math:: v_{rel,max} = \\frac{F_{max}}{\\sqrt{\\mu K}}

with :math:`m_R` the robot's effective mass at the contact, along the contact direction
(:mod:`sea_arm.safety.pfl.effective_mass`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

TRANSIENT_FACTOR = 2.0  # transient limits = 2x quasi-static (ISO/TS 15066 Annex A)
# Contact area for pressures [m^2]: a modelling choice, not a measurement. 1 cm^2 is far smaller
# than the patch a 22-25 mm radius printed tube or the flat 30 x 70 mm palm plate presses into
# soft tissue at these forces, so the pressure F / A it gives is an over-estimate (conservative).
CONTACT_AREA_M2 = 1.0e-4
CM2_PER_M2 = 1.0e4


@dataclass(frozen=True)
class BodyRegion:
    """One body region of the ISO/TS 15066 body model.

    Attributes:
        name: the region's key (``lower_arm``); ``label`` its words (``lower arm``).
        quasi_static_force_n: quasi-static force limit [N].
        spring_constant_n_per_m: effective spring constant K [N/m].
        effective_mass_kg: the body part's effective mass m_H [kg].
        transient_allowed: False for the face: no transient contact at all.
        pressure_limit_n_per_cm2: quasi-static pressure limit [N/cm^2], the lowest of the
            region's tabulated areas; None where our reference tabulates none.
        pressure_source: which areas the pressure limit is the lowest of.
    """

    name: str
    label: str
    quasi_static_force_n: float
    spring_constant_n_per_m: float
    effective_mass_kg: float
    transient_allowed: bool = True
    pressure_limit_n_per_cm2: float | None = None
    pressure_source: str = ""

    @property
    def transient_force_n(self) -> float:
        """The transient force limit [N]: 2x quasi-static, 0 where no transient contact is
        allowed."""
        return TRANSIENT_FACTOR * self.quasi_static_force_n if self.transient_allowed else 0.0

    def force_limit_n(self, transient: bool) -> float:
        return self.transient_force_n if transient else self.quasi_static_force_n

    def pressure_limit(self, transient: bool) -> float | None:
        """Pressure limit [N/cm^2] of a transient or quasi-static contact (None: not tabulated;
        0 for a transient contact where none is allowed)."""
        if self.pressure_limit_n_per_cm2 is None:
            return None
        if not transient:
            return self.pressure_limit_n_per_cm2
        return TRANSIENT_FACTOR * self.pressure_limit_n_per_cm2 if self.transient_allowed else 0.0

    def permissible_transient_force_n(self, area_m2: float = CONTACT_AREA_M2) -> float:
        """The force a transient contact may reach [N]: the transient force limit, or the
        transient pressure limit over ``area_m2`` where that is lower."""
        force = self.transient_force_n
        pressure = self.pressure_limit(transient=True)
        if pressure is not None:
            force = min(force, pressure * area_m2 * CM2_PER_M2)
        return force


# ISO/TS 15066:2016 Annex A (REFERENCE.md): K in N/mm -> N/m; pressures: hand = thenar and back
# of hand (200; palm 260, forefinger 280-300), lower arm = muscle and arm nerve (180; radial
# bone 190).
REGIONS: dict[str, BodyRegion] = {
    "hand": BodyRegion(
        "hand",
        "hand",
        140.0,
        75e3,
        0.6,
        True,
        200.0,
        "thenar / back of hand (palm 260, forefinger 280-300)",
    ),
    "lower_arm": BodyRegion(
        "lower_arm",
        "lower arm",
        160.0,
        40e3,
        2.0,
        True,
        180.0,
        "forearm muscle / arm nerve (radial bone 190)",
    ),
    "upper_arm": BodyRegion("upper_arm", "upper arm", 150.0, 30e3, 3.0),
    "chest": BodyRegion("chest", "chest", 140.0, 25e3, 40.0),
    "face": BodyRegion("face", "face", 65.0, 75e3, 4.4, transient_allowed=False),
}
REGION_NAMES = tuple(REGIONS)


def region(name: str) -> BodyRegion:
    """The region ``name`` (``lower_arm`` or ``lower arm``)."""
    key = name.replace(" ", "_")
    if key not in REGIONS:
        raise KeyError(f"body region {name!r}: one of {', '.join(REGIONS)}")
    return REGIONS[key]


def reduced_mass_kg(human_kg: float, robot_kg: float) -> float:
    """Two-body reduced mass :math:`\\mu = (1/m_H + 1/m_R)^{-1}` [kg]; an infinite robot mass
    (a direction the contact point cannot move in) gives :math:`m_H`."""
    return 1.0 / (1.0 / human_kg + (0.0 if math.isinf(robot_kg) else 1.0 / robot_kg))


def permissible_speed_m_s(body: BodyRegion, robot_mass_kg, area_m2: float = CONTACT_AREA_M2):
    """:math:`v_{rel,max} = F / \\sqrt{\\mu K}` [m/s] for a robot effective mass [kg] (a float or
    a numpy array); 0 where no transient contact is allowed (the face)."""
    import numpy as np

    mass = np.asarray(robot_mass_kg, dtype=float)
    with np.errstate(divide="ignore"):
        inverse = np.where(np.isinf(mass), 0.0, 1.0 / mass)
    mu = 1.0 / (1.0 / body.effective_mass_kg + inverse)
    speed = body.permissible_transient_force_n(area_m2) / np.sqrt(mu * body.spring_constant_n_per_m)
    return float(speed) if speed.ndim == 0 else speed


def transferred_energy_j(force_n: float, body: BodyRegion) -> float:
    """Energy stored in the body region by a contact of peak force ``force_n``:
    :math:`E = F^2 / (2K)` [J]."""
    return force_n * force_n / (2.0 * body.spring_constant_n_per_m)
