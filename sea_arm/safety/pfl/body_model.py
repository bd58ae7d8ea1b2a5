"""The ISO/TS 15066:2016 Annex A body model: limits, effective spring constants and masses of
the body regions a social robot's arm can meet, and the power-and-force-limiting formulas.

Numbers from ISO/TS 15066:2016 Annex A, Tables A.2 and A.3: its 12 body regions and 29
specific body areas:

- quasi-static force limits; transient contact is allowed up to 2x the quasi-static value,
  except for the skull, forehead and face, where no transient contact is allowed;
- the body model's effective spring constant :math:`K` and effective mass :math:`m_H`;
- the quasi-static pressure limits of its 29 specific body areas (Table A.2,
  :data:`AREAS`); transient pressure, like force, is 2x the quasi-static value. The pressure a
  contact makes comes from the robot's surfaces (:mod:`.contact`).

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
CM2_PER_M2 = 1.0e4


@dataclass(frozen=True)
class BodyRegion:
    """One body region of the ISO/TS 15066 body model.

    Attributes:
        name: the region's key (``lower_arm``); ``label`` its words (``lower arm``).
        quasi_static_force_n: quasi-static force limit [N].
        spring_constant_n_per_m: effective spring constant K [N/m].
        effective_mass_kg: the body part's effective mass m_H [kg].
        transient_allowed: False for the skull and the face: no transient contact at all.

    Its pressure limit is that of its lowest specific area (:data:`AREAS`).
    """

    name: str
    label: str
    quasi_static_force_n: float
    spring_constant_n_per_m: float
    effective_mass_kg: float
    transient_allowed: bool = True

    @property
    def pressure_limit_n_per_cm2(self) -> float:
        """The quasi-static pressure limit of its lowest area [N/cm^2]."""
        return min(a.pressure_n_per_cm2 for a in areas_of(self.name))

    @property
    def pressure_source(self) -> str:
        """Which of its areas the pressure limit is."""
        return min(areas_of(self.name), key=lambda a: a.pressure_n_per_cm2).label

    @property
    def transient_force_n(self) -> float:
        """The transient force limit [N]: 2x quasi-static, 0 where no transient contact is
        allowed."""
        return TRANSIENT_FACTOR * self.quasi_static_force_n if self.transient_allowed else 0.0

    def force_limit_n(self, transient: bool) -> float:
        return self.transient_force_n if transient else self.quasi_static_force_n

    def pressure_limit(self, transient: bool) -> float:
        """Pressure limit [N/cm^2] of a transient or quasi-static contact, its lowest area's (0
        for a transient contact where none is allowed)."""
        if not transient:
            return self.pressure_limit_n_per_cm2
        return TRANSIENT_FACTOR * self.pressure_limit_n_per_cm2 if self.transient_allowed else 0.0

    def permissible_transient_force_n(self, pressure_force_n: float = math.inf) -> float:
        """The force a transient contact may reach [N]: the transient force limit, or the force
        at which the touching surface reaches the transient pressure limit
        (:func:`~.contact.force_at_pressure`) where that is lower."""
        return min(self.transient_force_n, pressure_force_n)


@dataclass(frozen=True)
class BodyArea:
    """One of ISO/TS 15066's 29 specific body areas (Table A.2).

    Attributes:
        number: its number in Table A.2 (1: middle of forehead ... 29: calf muscle).
        name: its key (``palm_d``); ``label`` its words (``palm (dominant)``).
        region: the key of its body region (``hand``), whose force limit, spring constant and
            effective mass it shares.
        pressure_n_per_cm2: the quasi-static pressure limit [N/cm^2].
        width_m: how wide a robot edge pressed across it can touch it [m]: the length a line
            contact's area is capped at (a modelling choice: an adult's finger, palm, forearm,
            upper arm, torso, head).
    """

    number: int
    name: str
    label: str
    region: str
    pressure_n_per_cm2: float
    width_m: float

    def pressure_limit(self, transient: bool) -> float:
        """Its pressure limit [N/cm^2]: quasi-static, or transient (2x; 0 where its region allows
        no transient contact)."""
        if not transient:
            return self.pressure_n_per_cm2
        return (
            TRANSIENT_FACTOR * self.pressure_n_per_cm2
            if REGIONS[self.region].transient_allowed
            else 0.0
        )


# ISO/TS 15066:2016 Annex A, Table A.2 (force per region, pressure per area, quasi-static) and
# Table A.3 (K in N/mm -> N/m, m_H in kg); D / ND: the dominant / non-dominant side.
REGIONS: dict[str, BodyRegion] = {
    "skull": BodyRegion("skull", "skull and forehead", 130.0, 150e3, 4.4, transient_allowed=False),
    "face": BodyRegion("face", "face", 65.0, 75e3, 4.4, transient_allowed=False),
    "neck": BodyRegion("neck", "neck", 150.0, 50e3, 1.2),
    "back": BodyRegion("back", "back and shoulders", 210.0, 35e3, 40.0),
    "chest": BodyRegion("chest", "chest", 140.0, 25e3, 40.0),
    "abdomen": BodyRegion("abdomen", "abdomen", 110.0, 10e3, 40.0),
    "pelvis": BodyRegion("pelvis", "pelvis", 180.0, 25e3, 40.0),
    "upper_arm": BodyRegion("upper_arm", "upper arm", 150.0, 30e3, 3.0),
    "lower_arm": BodyRegion("lower_arm", "lower arm", 160.0, 40e3, 2.0),
    "hand": BodyRegion("hand", "hand", 140.0, 75e3, 0.6),
    "thigh": BodyRegion("thigh", "thigh and knee", 220.0, 50e3, 75.0),
    "lower_leg": BodyRegion("lower_leg", "lower leg", 130.0, 60e3, 75.0),
}
_W_FINGER, _W_HAND, _W_ARM, _W_TORSO, _W_HEAD = 0.015, 0.08, 0.06, 0.15, 0.06
AREAS: dict[str, BodyArea] = {
    a.name: a
    for a in (
        BodyArea(1, "forehead", "middle of forehead", "skull", 130.0, _W_HEAD),
        BodyArea(2, "temple", "temple", "skull", 110.0, _W_HEAD),
        BodyArea(3, "masticatory_muscle", "masticatory muscle", "face", 110.0, _W_HEAD),
        BodyArea(4, "neck_muscle", "neck muscle", "neck", 140.0, _W_HEAD),
        BodyArea(5, "seventh_neck_muscle", "seventh neck muscle", "neck", 210.0, _W_HEAD),
        BodyArea(6, "shoulder_joint", "shoulder joint", "back", 160.0, _W_TORSO),
        BodyArea(7, "fifth_lumbar_vertebra", "fifth lumbar vertebra", "back", 210.0, _W_TORSO),
        BodyArea(8, "sternum", "sternum", "chest", 120.0, _W_TORSO),
        BodyArea(9, "pectoral_muscle", "pectoral muscle", "chest", 170.0, _W_TORSO),
        BodyArea(10, "abdominal_muscle", "abdominal muscle", "abdomen", 140.0, _W_TORSO),
        BodyArea(11, "pelvic_bone", "pelvic bone", "pelvis", 210.0, _W_TORSO),
        BodyArea(12, "deltoid_muscle", "deltoid muscle", "upper_arm", 190.0, 0.09),
        BodyArea(13, "humerus", "humerus", "upper_arm", 220.0, 0.09),
        BodyArea(14, "radial_bone", "radial bone", "lower_arm", 190.0, _W_ARM),
        BodyArea(15, "forearm_muscle", "forearm muscle", "lower_arm", 180.0, _W_ARM),
        BodyArea(16, "arm_nerve", "arm nerve", "lower_arm", 180.0, _W_ARM),
        BodyArea(17, "forefinger_pad_d", "forefinger pad (dominant)", "hand", 300.0, _W_FINGER),
        BodyArea(18, "forefinger_pad_nd", "forefinger pad (non-dominant)", "hand", 270.0,
                 _W_FINGER),
        BodyArea(19, "forefinger_end_joint_d", "forefinger end joint (dominant)", "hand", 280.0,
                 _W_FINGER),
        BodyArea(20, "forefinger_end_joint_nd", "forefinger end joint (non-dominant)", "hand",
                 220.0, _W_FINGER),
        BodyArea(21, "thenar_eminence", "thenar eminence", "hand", 200.0, _W_HAND),
        BodyArea(22, "palm_d", "palm (dominant)", "hand", 260.0, _W_HAND),
        BodyArea(23, "palm_nd", "palm (non-dominant)", "hand", 260.0, _W_HAND),
        BodyArea(24, "back_of_hand_d", "back of the hand (dominant)", "hand", 200.0, _W_HAND),
        BodyArea(25, "back_of_hand_nd", "back of the hand (non-dominant)", "hand", 190.0, _W_HAND),
        BodyArea(26, "thigh_muscle", "thigh muscle", "thigh", 250.0, 0.12),
        BodyArea(27, "kneecap", "kneecap", "thigh", 220.0, 0.08),
        BodyArea(28, "middle_of_shin", "middle of shin", "lower_leg", 220.0, 0.05),
        BodyArea(29, "calf_muscle", "calf muscle", "lower_leg", 210.0, 0.09),
    )
}  # fmt: skip
AREA_NAMES = tuple(AREAS)


def areas_of(region_name: str) -> list[BodyArea]:
    """The specific body areas of a region, in Table A.2's order."""
    return [a for a in AREAS.values() if a.region == region_name]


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


def permissible_speed_m_s(body: BodyRegion, robot_mass_kg, force_n=None):
    """:math:`v_{rel,max} = F / \\sqrt{\\mu K}` [m/s] for a robot effective mass [kg] (a float or
    a numpy array), with ``force_n`` the permissible transient force (default: the region's
    transient force limit; a surface's pressure can lower it, :mod:`.contact`); 0 where no
    transient contact is allowed (the skull, the face)."""
    import numpy as np

    mass = np.asarray(robot_mass_kg, dtype=float)
    with np.errstate(divide="ignore"):
        inverse = np.where(np.isinf(mass), 0.0, 1.0 / mass)
    mu = 1.0 / (1.0 / body.effective_mass_kg + inverse)
    force = (
        body.transient_force_n if force_n is None else np.minimum(force_n, body.transient_force_n)
    )
    speed = force / np.sqrt(mu * body.spring_constant_n_per_m)
    return float(speed) if np.ndim(speed) == 0 else speed


def transferred_energy_j(force_n: float, body: BodyRegion) -> float:
    """Energy stored in the body region by a contact of peak force ``force_n``:
    :math:`E = F^2 / (2K)` [J]."""
    return force_n * force_n / (2.0 * body.spring_constant_n_per_m)
