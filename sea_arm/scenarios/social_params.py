"""The social scenarios' parameters: the person's grip and shake, the tug, the wave, each checked
against its range, and which body regions each gesture can meet (its PFL specification)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..config.schema import _check
from ..safety.metrics import ISO_BODY_MODEL
from ..safety.pfl import PflSpec

# physical ranges of the person's parameters (refused outside them)
GRIP_STIFFNESS_RANGE = (100.0, 3000.0)  # [N/m]
GRIP_DAMPING_RANGE = (1.0, 80.0)  # [N s/m]
SHAKE_FREQUENCY_RANGE = (0.5, 8.0)  # [Hz]
SHAKE_AMPLITUDE_RANGE = (0.0, 0.10)  # [m]
TUG_FORCE_MAX_N = 100.0
TUG_KINDS = ("force", "hand")


def _in(key, value, bounds, unit):
    _check(
        bounds[0] <= value <= bounds[1],
        key,
        value,
        f"within the physical range {bounds[0]}-{bounds[1]} {unit}",
    )


@dataclass(frozen=True)
class PersonParams:
    grip_stiffness_n_per_m: float = 400.0
    grip_damping_n_s_per_m: float = 15.0
    grasp_s: float = 0.15  # grip ramp [s] (modelling choice)
    release_s: float = 0.15

    def check_person(self):
        _in("grip_stiffness_n_per_m", self.grip_stiffness_n_per_m, GRIP_STIFFNESS_RANGE, "N/m")
        _in("grip_damping_n_s_per_m", self.grip_damping_n_s_per_m, GRIP_DAMPING_RANGE, "N s/m")
        for name in ("grasp_s", "release_s"):
            _check(getattr(self, name) > 0, name, getattr(self, name), "must be > 0")


@dataclass(frozen=True)
class HandshakeParams(PersonParams):
    target_m: tuple[float, float, float] = (0.30, -0.20, 0.85)  # palm, world [m]
    reach_s: float = 0.92
    pre_contact_s: float = 0.3  # the robot holds the pose before the person grips [s]
    contact_s: float = 1.96
    return_s: float = 0.75
    # after the return; recovery is measured here: with return_s, 3.25 s after the release, past
    # the 3 s the verdict allows for the return to the gesture (population.RECOVERY_LIMIT_S) [s]
    rest_s: float = 2.5
    # > 0: the run ends once the arm has been settled this long in the rest (SettleStop); the
    # campaigns' fast fidelity uses it [s]
    settle_stop_s: float = 0.0
    shake_frequency_hz: float = 4.0
    shake_amplitude_m: float = 0.02
    shake_duration_s: float = 1.3
    shake_delay_s: float = 0.25  # from the grip to the start of the shake [s]
    # the person's axes (person_frame: x towards the person, z up; the built-in arm's are the
    # world's) [N]
    tug_force_n: tuple[float, float, float] = (0.0, 0.0, 0.0)
    tug_start_s: float = 0.4  # after the grip [s]
    tug_rise_s: float = 0.2
    tug_hold_s: float = 0.6
    tug_release_s: float = 0.2
    # "force": the tug is a force source, whatever the arm does (the worst case); "hand": the
    # person's hand moves towards where the tug would take a rigid arm (tug / grip stiffness)
    # and pulls through its impedance, so an arm that yields feels less
    tug_kind: str = "force"

    def __post_init__(self):
        self.check_person()
        _check(self.tug_kind in TUG_KINDS, "tug_kind", self.tug_kind, "force or hand")
        for name in ("reach_s", "contact_s", "return_s", "tug_rise_s", "tug_release_s"):
            _check(getattr(self, name) > 0, name, getattr(self, name), "must be > 0")
        for name in ("pre_contact_s", "rest_s", "shake_delay_s", "tug_start_s", "tug_hold_s",
                     "settle_stop_s"):  # fmt: skip
            _check(getattr(self, name) >= 0, name, getattr(self, name), "must be >= 0")
        _in("shake_frequency_hz", self.shake_frequency_hz, SHAKE_FREQUENCY_RANGE, "Hz")
        _in("shake_amplitude_m", self.shake_amplitude_m, SHAKE_AMPLITUDE_RANGE, "m")
        _check(
            self.shake_delay_s + self.shake_duration_s <= self.contact_s,
            "shake_duration_s",
            self.shake_duration_s,
            "so that shake_delay_s + shake_duration_s <= contact_s",
        )
        _check(
            math.dist(self.tug_force_n, (0, 0, 0)) <= TUG_FORCE_MAX_N,
            "tug_force_n",
            list(self.tug_force_n),
            f"at most {TUG_FORCE_MAX_N} N (a person's pull)",
        )
        end = self.tug_start_s + self.tug_rise_s + self.tug_hold_s + self.tug_release_s
        _check(
            end <= self.contact_s or not any(self.tug_force_n),
            "tug_start_s",
            self.tug_start_s,
            "so that the tug ends within contact_s",
        )


@dataclass(frozen=True)
class HandshakeTugParams(HandshakeParams):
    # a firm pull towards the person and down, 5.8 N: about 1.3 N m at the elbow, six times its
    # threshold and more than its MX-28 can hold (the rigid arm's elbow servo saturates)
    tug_force_n: tuple[float, float, float] = (5.0, 0.0, -3.0)


@dataclass(frozen=True)
class WaveParams(PersonParams):
    center_m: tuple[float, float, float] = (0.12, -0.34, 1.25)  # raised palm, world [m]
    side_m: float = 0.05  # palm excursion to each side [m]
    frequency_hz: float = 1.0
    cycles: int = 3
    raise_s: float = 1.2
    lower_s: float = 1.2
    rest_s: float = 2.0
    # the person: "hold" grabs the forearm, "bump" knocks into it, "" nobody
    hold_start_s: float = 1.0  # after the wave starts [s]
    hold_duration_s: float = 1.0
    bump_at_s: float = 1.0  # when the bump reaches the forearm, after the wave starts [s]:
    # mid-swing, where the forearm moves fastest
    bump_speed_m_s: float = 0.5  # the person's arm [m/s]
    bump_mass_kg: float = ISO_BODY_MODEL["lower arm"][1]
    bump_stiffness_n_per_m: float = ISO_BODY_MODEL["lower arm"][0]

    def __post_init__(self):
        self.check_person()
        _check(0 < self.side_m <= 0.15, "side_m", self.side_m, "in (0, 0.15] m")
        _check(self.cycles >= 1, "cycles", self.cycles, "an integer >= 1")
        _in("frequency_hz", self.frequency_hz, (0.1, 3.0), "Hz")
        for name in ("raise_s", "lower_s", "hold_duration_s"):
            _check(getattr(self, name) > 0, name, getattr(self, name), "must be > 0")
        _in("bump_speed_m_s", self.bump_speed_m_s, (0.0, 3.0), "m/s")
        _in("bump_mass_kg", self.bump_mass_kg, (0.1, 40.0), "kg")
        _check(
            self.bump_stiffness_n_per_m > 0,
            "bump_stiffness_n_per_m",
            self.bump_stiffness_n_per_m,
            "must be > 0",
        )


def _handshake_slowed(p: HandshakeParams, scale: float) -> dict[str, float]:
    """The robot's reach and return with every speed x ``scale``; the person's grip, shake and
    tug keep their own timing (the arm is held still while gripped)."""
    return {"reach_s": p.reach_s / scale, "return_s": p.return_s / scale}


def _wave_slowed(p: WaveParams, scale: float) -> dict[str, float]:
    """The wave with every speed x ``scale`` (its moves longer, its frequency lower, the same
    poses); the person's hold or bump comes at the same phase of the wave."""
    return {
        "raise_s": p.raise_s / scale,
        "lower_s": p.lower_s / scale,
        "frequency_hz": p.frequency_hz * scale,
        "hold_start_s": p.hold_start_s / scale,
        "bump_at_s": p.bump_at_s / scale,
    }


HANDSHAKE_REGIONS = ("hand", "lower_arm")
WAVE_REGIONS = ("hand", "lower_arm", "upper_arm", "chest")
# the built-in arm's regions; a robot description's [regions] replace them (pfl_spec)
HANDSHAKE_PFL = PflSpec(HANDSHAKE_REGIONS, "hand", False, _handshake_slowed, "handshake")  # grip
HANDSHAKE_NOMINAL_PFL = PflSpec(HANDSHAKE_REGIONS, None, False, _handshake_slowed, "handshake")
WAVE_PFL = PflSpec(WAVE_REGIONS, None, False, _wave_slowed, "wave")
WAVE_HOLD_PFL = PflSpec(WAVE_REGIONS, "lower_arm", False, _wave_slowed, "wave")  # a held forearm
WAVE_BUMP_PFL = PflSpec(WAVE_REGIONS, "lower_arm", True, _wave_slowed, "wave")  # an impact


def pfl_spec(spec: PflSpec, description) -> PflSpec:
    """``spec`` with the body regions ``description`` says its gesture can meet, and its
    edges' fillet."""
    import dataclasses

    regions = description.regions.get(spec.gesture) or spec.regions
    edge = description.edge_radius_m or spec.edge_radius_m
    return dataclasses.replace(spec, regions=tuple(regions), edge_radius_m=edge)
