"""The typed configuration of a run: one frozen dataclass per section, each value checked against
its range when it is made (a :class:`~sea_arm.errors.ConfigError` names the key, the value and
what is expected)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, ClassVar

from ..catalogue.bus_timing import BusTiming
from ..catalogue.dynamixel import DYNAMIXEL
from ..catalogue.paper import (
    PAPER_DESIGN_DEFLECTION_DEG,
    PAPER_ENCODER_RESOLUTION_DEG,
    servo_max_torque_nm,
)
from ..errors import ConfigError
from ..model.description import ROBOTS
from ..model.description import load as load_description

CONTROLLER_MODES = ("sea-hybrid", "sea-pid", "rigid")
CUSTOM_ROBOT = (
    "custom"  # a user's URDF (sea_arm.robot.attach): joint names checked against the model
)


def _check(ok: bool, key: str, value: object, expected: str) -> None:
    if not ok:
        raise ConfigError(key, value, expected)


@dataclass(frozen=True)
class PhysicsConfig:
    # 1 kHz: the explicit servo model is stable there when every servo joint carries its reflected
    # rotor inertia; 240-500 Hz oscillates (urdf/README.md).
    rate_hz: float = 1000.0
    gravity_m_per_s2: float = 9.81  # standard gravity

    def __post_init__(self):
        _check(self.rate_hz >= 200.0, "rate_hz", self.rate_hz, "must be >= 200 (explicit servo)")
        _check(
            self.gravity_m_per_s2 >= 0.0, "gravity_m_per_s2", self.gravity_m_per_s2, "must be >= 0"
        )


@dataclass(frozen=True)
class SensorConfig:
    ideal: bool = False  # true: no quantisation and no noise anywhere (servo and spring encoders)
    encoder_resolution_deg: float = PAPER_ENCODER_RESOLUTION_DEG  # spring encoder, paper 4.1
    servo_quantisation: bool = True  # servo present/goal position in 4096 ticks/rev (e-manual)
    noise_std_deg: float = 0.0  # seeded Gaussian noise on both angle readings [deg]

    def __post_init__(self):
        _check(
            self.encoder_resolution_deg > 0.0 and math.isfinite(self.encoder_resolution_deg),
            "encoder_resolution_deg",
            self.encoder_resolution_deg,
            "must be a finite number > 0",
        )
        _check(self.noise_std_deg >= 0.0, "noise_std_deg", self.noise_std_deg, "must be >= 0")


@dataclass(frozen=True)
class EstimatorConfig:
    gravity: bool = True  # subtract the Pinocchio gravity load from the spring torque
    inertial: bool = False  # add M(q) qdd + C(q, qd) qd from filtered measured velocities (RNEA)
    velocity_filter_hz: float = 20.0  # first-order low-pass on differentiated angles [Hz]

    def __post_init__(self):
        _check(
            self.velocity_filter_hz > 0,
            "velocity_filter_hz",
            self.velocity_filter_hz,
            "must be > 0",
        )


@dataclass(frozen=True)
class ControllerConfig:
    mode: str = "sea-hybrid"
    # 100 Hz: a Dynamixel bus reading and writing a handful of servos at 1 Mbps runs at 50-200 Hz;
    # the middle of that range. Independent of the physics rate.
    rate_hz: float = 100.0
    # Outer PID on the arm angle (goal-position correction per rad of error). Low gains: the
    # gravity feedforward does the work; higher gains excite the arm's lightly damped spring mode
    # and, with the 0.088 deg goal quantisation, limit-cycle (kp = 0.2 already doubles the jitter).
    kp: float = 0.1  # [-]
    ki_per_s: float = 0.5  # [1/s]
    kd_s: float = 0.0  # [s]
    integral_limit_deg: float = 3.0  # anti-windup bound on the integral's contribution [deg]
    # Compensation: the reference offset moves at gain x (|tau| - tau0) [rad/s per N m], bounded
    # by the servo's no-load speed x max_speed_fraction.
    compensation_gain_rad_per_s_per_nm: float = 5.0
    max_speed_fraction: float = 0.8
    recovery_time_constant_s: float = 0.5  # offset decays exp(-t/T) once |tau| <= tau0
    hysteresis_nm: float = 0.0  # leave compensation only below tau0 - hysteresis (0: off)
    min_dwell_s: float = 0.0  # minimum time in a mode before switching again (0: off)
    gravity_feedforward: bool = True  # pre-deflect springs and servos by the Pinocchio gravity load
    velocity_feedforward: bool = True  # lead the goal by the servo's P-loop time constant
    # the deflection guard judges a deflection that grows at least guard_min_rate_deg_per_s fast
    # where it will be guard_prediction_s later (0: as measured). 40 ms: an MX-28 turns round
    # from holding against a tug to yielding at full speed in 25-35 ms (the hard tugs that
    # passed 10 deg), with a period's margin; 45 deg/s: 1.5 spring-encoder counts a controller
    # period (modelling choices, issue 33; 90 deg/s and 30 ms still let 1 in 300 hard people
    # through)
    guard_prediction_s: float = 0.04
    guard_min_rate_deg_per_s: float = 45.0

    def __post_init__(self):
        _check(
            self.mode in CONTROLLER_MODES,
            "mode",
            self.mode,
            f"one of {', '.join(CONTROLLER_MODES)}",
        )
        _check(self.rate_hz > 0, "rate_hz", self.rate_hz, "must be > 0")
        for name in (
            "kp",
            "ki_per_s",
            "kd_s",
            "hysteresis_nm",
            "min_dwell_s",
            "integral_limit_deg",
            "guard_prediction_s",
            "guard_min_rate_deg_per_s",
        ):
            value = getattr(self, name)
            _check(value >= 0, name, value, "must be >= 0")
        for name in ("compensation_gain_rad_per_s_per_nm", "recovery_time_constant_s"):
            value = getattr(self, name)
            _check(value > 0, name, value, "must be > 0")
        _check(
            0 < self.max_speed_fraction <= 1,
            "max_speed_fraction",
            self.max_speed_fraction,
            "must be in (0, 1]",
        )


@dataclass(frozen=True)
class ServoConfig:
    """A Dynamixel servo of the catalogue (:mod:`sea_arm.catalogue`) and its registers.

    ``supply_v``, ``torque_limit`` and ``p_gain`` left out (``None``) take the model's own
    defaults: its recommended supply; the paper's calibrated Torque Limit 374 on the MX series
    (presets.py), the factory Current Limit on the X series and the continuous current on the
    P series; the factory Position P Gain. ``torque_limit`` is the Torque Limit register on the
    MX series (protocol 1.0, 0-1023) and the Current Limit register on the X and P series
    (protocol 2.0; 2.69 mA and 1 mA a unit).
    """

    model: str = "MX-28"
    supply_v: float | None = None  # [V] a datasheet operating point (default: recommended)
    torque_limit: int | None = None  # the torque-cap register (see above)
    p_gain: int | None = None  # Position P Gain register (MX Kp = P/8; X, P: K_PP = P/128)
    i_gain: int = 0  # MX Ki = I x 1000/2048; X, P: K_PI = I/65536
    d_gain: int = 0  # MX Kd = D x 4/1000; X, P: K_PD = D/16
    # The hardware beyond the ideal servo (plant only: the controller's belief has none of it).
    # Gear-train friction at the output (DynamixelServo.friction_nm): Coulomb, viscous, a
    # Stribeck breakaway excess fading over stribeck_velocity_rad_s and a load-dependent share of
    # the motor's torque; 0 (the ideal servo) unless set, or plant.published_friction gives a
    # servo without its own the model's published values (catalogue: identified for the MX-64
    # and MX-106, a modelling choice for the rest).
    coulomb_friction_nm: float = 0.0
    viscous_friction_nm_s_per_rad: float = 0.0
    stribeck_friction_nm: float = 0.0
    stribeck_velocity_rad_s: float = 0.1
    load_friction_ratio: float = 0.0
    # the gear train's dead band between rotor and horn (the datasheet's MX backlash is 0.33 deg;
    # 0: none), the supply's internal resistance seen by this servo [ohm] (0: a stiff supply) and
    # the winding's first-order temperature (thermal resistance to ambient [K/W], 0: off; time
    # constant [s]), which shuts the servo's torque off at the Temperature Limit
    backlash_deg: float = 0.0
    supply_resistance_ohm: float = 0.0
    winding_thermal_resistance_k_per_w: float = 0.0
    winding_thermal_time_constant_s: float = 60.0
    ambient_temperature_c: float = 25.0
    temperature_limit_c: float | None = None
    # the keys that follow the model when it changes (config.from_dict)
    MODEL_DEPENDENT: ClassVar[tuple[str, ...]] = (
        "supply_v",
        "torque_limit",
        "p_gain",
        "temperature_limit_c",
    )

    def __post_init__(self):
        _check(self.model in DYNAMIXEL, "model", self.model, f"one of {', '.join(DYNAMIXEL)}")
        sheet = DYNAMIXEL[self.model]
        defaults = {
            "supply_v": sheet.nominal_supply_v,
            "torque_limit": sheet.default_limit,
            "p_gain": sheet.default_p_gain,
            "temperature_limit_c": sheet.temperature_limit_c,
        }
        for name, value in defaults.items():
            if getattr(self, name) is None:
                object.__setattr__(self, name, value)
        _check(
            sheet.supply_v[0] <= self.supply_v <= sheet.supply_v[-1],
            "supply_v",
            self.supply_v,
            f"within the {self.model} datasheet's {sheet.supply_v[0]}-{sheet.supply_v[-1]} V",
        )
        register = sheet.table.limit_register
        _check(
            0 < self.torque_limit <= sheet.limit_register_max,
            "torque_limit",
            self.torque_limit,
            f"an integer in 1..{sheet.limit_register_max} (the {self.model}'s {register} register)",
        )
        highest = sheet.table.gain_register_max
        for name in ("p_gain", "i_gain", "d_gain"):
            value = getattr(self, name)
            _check(
                0 <= value <= highest,
                name,
                value,
                f"an integer register value in 0..{highest} ({sheet.family})",
            )
        _check(self.p_gain > 0, "p_gain", self.p_gain, "must be > 0 to hold a position")
        for name in ("coulomb_friction_nm", "viscous_friction_nm_s_per_rad",
                     "stribeck_friction_nm", "load_friction_ratio", "backlash_deg",
                     "supply_resistance_ohm", "winding_thermal_resistance_k_per_w"):  # fmt: skip
            value = getattr(self, name)
            _check(value >= 0 and math.isfinite(value), name, value, "a finite number >= 0")
        _check(self.load_friction_ratio < 1.0, "load_friction_ratio", self.load_friction_ratio,
               "below 1 (a share of the motor's torque)")  # fmt: skip
        _check(self.backlash_deg <= 10.0, "backlash_deg", self.backlash_deg,
               "at most 10 deg (a gear train, not a clutch)")  # fmt: skip
        _check(self.winding_thermal_time_constant_s > 0, "winding_thermal_time_constant_s",
               self.winding_thermal_time_constant_s, "a number > 0 [s]")  # fmt: skip
        _check(-40.0 <= self.ambient_temperature_c < self.temperature_limit_c,
               "ambient_temperature_c", self.ambient_temperature_c,
               f"from -40 to below temperature_limit_c ({self.temperature_limit_c:g})")  # fmt: skip
        if self.supply_resistance_ohm > 0:
            _check(math.isfinite(sheet.winding_resistance_ohm(self.supply_v)),
                   "supply_resistance_ohm", self.supply_resistance_ohm,
                   f"0: the {self.model}'s datasheet gives no stall current")  # fmt: skip
        _check(self.stribeck_velocity_rad_s > 0 and math.isfinite(self.stribeck_velocity_rad_s),
               "stribeck_velocity_rad_s", self.stribeck_velocity_rad_s, "a number > 0")  # fmt: skip

    @property
    def max_torque_nm(self) -> float:
        return servo_max_torque_nm(self.model, self.supply_v, self.torque_limit)


def _design_error(key: str, value: str, err: Exception) -> ConfigError:
    # DesignError messages read "key='value': expectation"
    return ConfigError(key, value, str(err).split(": ", 1)[-1])


def _design_ks(path: str) -> float:
    from ..design.files import read_design
    from ..errors import DesignError

    try:
        return float(read_design(path)["result"]["ks_nm_per_deg"])
    except DesignError as err:
        raise _design_error("design", path, err) from None


def _curve_ks(path: str, range_deg: float) -> float:
    """Least-squares slope through the origin of the curve over |deflection| <= range [N m/deg]."""
    from ..design.files import read_curve_csv
    from ..errors import DesignError

    try:
        x, y = read_curve_csv(path)
    except DesignError as err:
        raise _design_error("curve_csv", path, err) from None
    pairs = [(math.degrees(a), b) for a, b in zip(x, y, strict=True)]
    pairs = [(a, b) for a, b in pairs if abs(a) <= range_deg + 1e-9]
    sxx = sum(a * a for a, _ in pairs)
    _check(sxx > 0, "curve_csv", path, f"rows with deflections within +-{range_deg} deg")
    return sum(a * b for a, b in pairs) / sxx


@dataclass(frozen=True)
class SpringConfig:
    ks_nm_per_deg: float = 0.066  # paper, section 4.1 (measured)
    # TPU damping: the paper gives none. Kelvin-Voigt with an 8 ms retardation time
    # (presets.TPU_RETARDATION_TIME_S x Ks): 0.03 N m s/rad for the paper's spring, a damping ratio
    # of about 0.27 on the bench; see README "Spring".
    damping_nm_s_per_rad: float = 0.03
    design_deflection_deg: float = PAPER_DESIGN_DEFLECTION_DEG  # paper, Table 2
    hard_stop_deg: float = 12.0  # coils touch: modelling choice, a little past the design range
    hard_stop_stiffness_ratio: float = 30.0  # stop stiffness / Ks: modelling choice
    tau0_nm: float = 0.2  # interaction-torque threshold of the hybrid controller
    # A designed spring (``sea-arm spring design``): its spring.toml sets ks_nm_per_deg (and the
    # spring model records the design's inertia). "" = off.
    design: str = ""
    # A torque-deflection curve replacing the linear law (CSV columns deflection_deg, torque_nm;
    # from FEA or a measurement): ks_nm_per_deg becomes its least-squares slope over the design
    # deflection range. "" = off.
    curve_csv: str = ""
    # deflection guard (not in the paper): the hybrid controller also yields, at full speed, when
    # the measured deflection passes this share of the design deflection (0: off).
    # 85 %: a fast tug needs that margin for the servo to carry the motor away (hand tugs of
    # 9-12 N took the elbow's spring to 11.6 deg with the guard at 100 %); presets.py sets the
    # shoulder's
    guard_fraction: float = 0.85

    def __post_init__(self):
        if self.design:
            object.__setattr__(self, "ks_nm_per_deg", _design_ks(self.design))
        if self.curve_csv:
            object.__setattr__(
                self, "ks_nm_per_deg", _curve_ks(self.curve_csv, self.design_deflection_deg)
            )
        for name in (
            "ks_nm_per_deg",
            "design_deflection_deg",
            "tau0_nm",
            "hard_stop_stiffness_ratio",
        ):
            value = getattr(self, name)
            _check(value > 0 and math.isfinite(value), name, value, "must be a finite number > 0")
        _check(
            self.damping_nm_s_per_rad >= 0 and math.isfinite(self.damping_nm_s_per_rad),
            "damping_nm_s_per_rad",
            self.damping_nm_s_per_rad,
            "must be a finite number >= 0",
        )
        _check(
            0.0 <= self.guard_fraction <= 1.0,
            "guard_fraction",
            self.guard_fraction,
            "in [0, 1] (0: off)",
        )
        _check(
            self.hard_stop_deg >= self.design_deflection_deg,
            "hard_stop_deg",
            self.hard_stop_deg,
            f"must be >= design_deflection_deg ({self.design_deflection_deg})",
        )


@dataclass(frozen=True)
class ProbeConfig:
    # A known force at the palm (arm) or tip (bench) in world axes [N], for checking the estimator
    # against J^T F. Zero: no probe.
    hand_force_n: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self):
        _check(len(self.hand_force_n) == 3, "hand_force_n", list(self.hand_force_n), "[fx, fy, fz]")
        _check(
            all(math.isfinite(v) for v in self.hand_force_n),
            "hand_force_n",
            list(self.hand_force_n),
            "finite numbers",
        )


PLANT_SCALE_RANGE = (0.2, 5.0)  # a part 5x off its datasheet is a different part
PAYLOAD_RANGE_KG = (0.0, 2.0)  # a social robot's hand carries an object of a few hundred grams


@dataclass(frozen=True)
class PlantConfig:
    """The simulated hardware as it really is, vs the nominal values the estimator and the
    controller believe (every other table). Factors on the simulated hardware only."""

    ks_scale: float = 1.0  # x every spring's stiffness and hard stop (printing, TPU batch)
    damping_scale: float = 1.0  # x every spring's damping
    servo_torque_scale: float = 1.0  # x every servo's torque cap (unit spread, supply sag)
    mass_scale: float = 1.0  # x every link's mass and inertia
    payload_kg: float = 0.0  # a point mass in the hand (arm: palm; bench: arm tip)
    # the servos as they really are (campaign factors; the defaults leave them ideal):
    # true: a servo with no friction of its own gets its model's published friction (catalogue)
    published_friction: bool = True
    friction_scale: float = 1.0  # x every servo's friction (0: frictionless)
    backlash_deg: float = 0.0  # + every servo's backlash_deg
    latency_ms: float = 0.0  # + every reading's age when the controller gets it (the bus's own)
    # the supply sags by this much when a servo draws its stall current (each servo's supply
    # resistance + this / its stall current)
    supply_drop_v: float = 0.0

    def __post_init__(self):
        low, high = PLANT_SCALE_RANGE
        for name in ("ks_scale", "damping_scale", "servo_torque_scale", "mass_scale"):
            value = getattr(self, name)
            _check(low <= value <= high, name, value, f"within {low}-{high}")
        _check(
            PAYLOAD_RANGE_KG[0] <= self.payload_kg <= PAYLOAD_RANGE_KG[1],
            "payload_kg",
            self.payload_kg,
            f"within {PAYLOAD_RANGE_KG[0]}-{PAYLOAD_RANGE_KG[1]} kg",
        )
        for name, high in (("friction_scale", 5.0), ("backlash_deg", 10.0), ("latency_ms", 200.0),
                           ("supply_drop_v", 6.0)):  # fmt: skip
            value = getattr(self, name)
            _check(math.isfinite(value) and 0.0 <= value <= high, name, value, f"within 0-{high:g}")


# The safety population's uniform ranges (sources in sea_arm/world/population.py), each [low, high];
# campaigns and the pytest safety population draw from them. Physical bounds refused outside.
POPULATION_DEFAULTS = {
    "grip_stiffness_n_per_m": ((200.0, 1000.0), (100.0, 3000.0)),
    "grip_damping_n_s_per_m": ((5.0, 30.0), (1.0, 80.0)),
    "shake_frequency_hz": ((2.0, 5.0), (0.5, 8.0)),
    "shake_amplitude_m": ((0.01, 0.025), (0.0, 0.10)),
    "contact_s": ((1.5, 2.4), (0.8, 5.0)),
    "tug_magnitude_n": ((0.0, 6.0), (0.0, 100.0)),
    "tug_azimuth_deg": ((-30.0, 30.0), (-180.0, 180.0)),
    "tug_elevation_deg": ((-45.0, 30.0), (-90.0, 90.0)),
    "tug_start_s": ((0.2, 0.7), (0.0, 2.0)),
    "tug_hold_s": ((0.2, 0.5), (0.05, 2.0)),
}


@dataclass(frozen=True)
class PopulationConfig:
    grip_stiffness_n_per_m: tuple[float, float] = POPULATION_DEFAULTS["grip_stiffness_n_per_m"][0]
    grip_damping_n_s_per_m: tuple[float, float] = POPULATION_DEFAULTS["grip_damping_n_s_per_m"][0]
    shake_frequency_hz: tuple[float, float] = POPULATION_DEFAULTS["shake_frequency_hz"][0]
    shake_amplitude_m: tuple[float, float] = POPULATION_DEFAULTS["shake_amplitude_m"][0]
    contact_s: tuple[float, float] = POPULATION_DEFAULTS["contact_s"][0]
    tug_magnitude_n: tuple[float, float] = POPULATION_DEFAULTS["tug_magnitude_n"][0]
    tug_azimuth_deg: tuple[float, float] = POPULATION_DEFAULTS["tug_azimuth_deg"][0]
    tug_elevation_deg: tuple[float, float] = POPULATION_DEFAULTS["tug_elevation_deg"][0]
    tug_start_s: tuple[float, float] = POPULATION_DEFAULTS["tug_start_s"][0]
    tug_hold_s: tuple[float, float] = POPULATION_DEFAULTS["tug_hold_s"][0]
    # a person's tug: "hand" (through the hand's impedance, so yielding lowers it) or "force"
    # (a force source whatever the arm does: the worst case)
    tug_kind: str = "hand"

    def __post_init__(self):
        _check(self.tug_kind in ("force", "hand"), "tug_kind", self.tug_kind, "force or hand")
        for name, (_, (lowest, highest)) in POPULATION_DEFAULTS.items():
            low, high = getattr(self, name)
            _check(
                lowest <= low <= high <= highest,
                name,
                [low, high],
                f"[low, high] with {lowest} <= low <= high <= {highest}",
            )

    def ranges(self) -> dict[str, tuple[float, float]]:
        return {name: tuple(getattr(self, name)) for name in POPULATION_DEFAULTS}


@dataclass(frozen=True)
class LogConfig:
    # Rate of log.npz [Hz]: 100 = the controller rate. Metrics never depend on it: safety peaks
    # are taken every physics step, the rest from the controller-period rows.
    rate_hz: float = 100.0

    def __post_init__(self):
        _check(
            self.rate_hz > 0 and math.isfinite(self.rate_hz),
            "rate_hz",
            self.rate_hz,
            "a finite number > 0",
        )


@dataclass(frozen=True)
class BusConfig:
    """The Dynamixel bus between the controller and the servos (catalogue/bus_timing.py).
    ``timed = false``: an ideal bus, readings and goals without delay. The defaults are a tuned
    bench (1 Mbps, Return Delay Time 0, the adapter's latency timer set to 1 ms); the factory's
    are 57,600 bps (MX), 500 us and 16 ms, too slow for a 100 Hz loop."""

    timed: bool = False
    baud_rate: float = 1_000_000.0  # [bit/s]
    return_delay_us: float = 0.0  # the Return Delay Time register x 2 us
    latency_timer_ms: float = 1.0  # the USB-serial adapter's (FTDI default 16)

    def __post_init__(self):
        _check(isinstance(self.timed, bool), "timed", self.timed, "true or false")
        _check(math.isfinite(self.baud_rate) and 9600 <= self.baud_rate <= 10_500_000,
               "baud_rate", self.baud_rate,
               "a Dynamixel baud rate, 9600-10500000 bit/s")  # fmt: skip
        _check(0 <= self.return_delay_us <= 508, "return_delay_us", self.return_delay_us,
               "0-508 us (the register's 0-254 x 2 us)")  # fmt: skip
        _check(0 <= self.latency_timer_ms <= 255, "latency_timer_ms", self.latency_timer_ms,
               "0-255 ms (the adapter's range)")  # fmt: skip

    def timing(self, servos: dict[str, ServoConfig], springs: int) -> BusTiming:
        protocol = max((int(float(DYNAMIXEL[s.model].table.protocol)) for s in servos.values()),
                       default=1)  # fmt: skip
        return BusTiming.of(protocol, len(servos) + springs, len(servos), self.baud_rate,
                            self.return_delay_us, self.latency_timer_ms)  # fmt: skip


@dataclass(frozen=True)
class ArmConfig:
    # Single-joint mode of the bench scenarios: run the paper's 1-DOF experiment on this SEA joint
    # of the arm, every other joint held in the zero pose (both SEA axes horizontal). "" = off.
    single_joint: str = ""


@dataclass(frozen=True)
class Config:
    """A full run configuration; ``scenario`` holds the chosen scenario's own parameters."""

    robot: str = "arm"
    seed: int = 0
    physics: PhysicsConfig = field(default_factory=PhysicsConfig)
    sensors: SensorConfig = field(default_factory=SensorConfig)
    estimator: EstimatorConfig = field(default_factory=EstimatorConfig)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    servos: dict[str, ServoConfig] = field(default_factory=dict)
    springs: dict[str, SpringConfig] = field(default_factory=dict)
    probe: ProbeConfig = field(default_factory=ProbeConfig)
    arm: ArmConfig = field(default_factory=ArmConfig)
    log: LogConfig = field(default_factory=LogConfig)
    plant: PlantConfig = field(default_factory=PlantConfig)
    bus: BusConfig = field(default_factory=BusConfig)
    population: PopulationConfig = field(default_factory=PopulationConfig)
    scenario: Any = None

    def __post_init__(self):
        _check(isinstance(self.robot, str), "robot", self.robot, "a robot name or robot.toml path")
        if self.robot != CUSTOM_ROBOT:
            load_description(self.robot)  # refuses an unknown name or a bad description
        for name, spring in self.springs.items():
            servo = self.servos.get(name)
            if servo is not None:
                _check(
                    spring.tau0_nm < servo.max_torque_nm,
                    f"springs.{name}.tau0_nm",
                    spring.tau0_nm,
                    f"must be below the {servo.model}'s maximum torque "
                    f"{servo.max_torque_nm:.3f} N m",
                )
        _check(isinstance(self.seed, int) and self.seed >= 0, "seed", self.seed, "an integer >= 0")
        ratio = self.physics.rate_hz / self.controller.rate_hz
        _check(
            ratio >= 1 and abs(ratio - round(ratio)) < 1e-9,
            "physics.rate_hz",
            self.physics.rate_hz,
            f"a whole multiple of controller.rate_hz ({self.controller.rate_hz:g} Hz)",
        )
        if self.bus.timed and self.servos:
            timing = self.bus.timing(self.servos, len(self.springs))
            period_ms = 1e3 / self.controller.rate_hz
            _check(
                timing.cycle_s * 1e3 <= period_ms,
                "bus.latency_timer_ms",
                self.bus.latency_timer_ms,
                f"a bus that keeps the controller's {period_ms:g} ms period: a period's reads "
                f"and writes take {timing.cycle_s * 1e3:.2f} ms at {self.bus.baud_rate:g} bit/s "
                "(set the adapter's latency timer to 1 ms, a faster baud rate, or a lower "
                "controller.rate_hz)",
            )
        per_log = self.physics.rate_hz / self.log.rate_hz
        per_control = self.log.rate_hz / self.controller.rate_hz
        _check(
            per_log >= 1
            and abs(per_log - round(per_log)) < 1e-9
            and per_control >= 1
            and abs(per_control - round(per_control)) < 1e-9,
            "log.rate_hz",
            self.log.rate_hz,
            f"the physics rate ({self.physics.rate_hz:g} Hz) divided by a whole number, and a "
            f"whole multiple of the controller rate ({self.controller.rate_hz:g} Hz)",
        )
        if self.robot == CUSTOM_ROBOT:  # attached to a user's URDF: SeaRobot checks the names
            return
        preset = load_description(self.robot)
        seas = set(preset.default_ks_nm_per_deg)
        joint = self.arm.single_joint
        if joint:
            arm = ROBOTS["arm"]
            _check(
                joint in arm.servo_models,
                "arm.single_joint",
                joint,
                f"an SEA joint of the arm: {', '.join(sorted(arm.default_ks_nm_per_deg))}",
            )
            _check(
                joint in arm.default_ks_nm_per_deg,
                "arm.single_joint",
                joint,
                f"an SEA joint, not the rigid joint '{joint}': "
                f"{', '.join(sorted(arm.default_ks_nm_per_deg))}",
            )
            _check(self.robot == "arm", "arm.single_joint", joint, "used with the arm")
        for name in self.servos:
            _check(
                name in preset.servo_models,
                f"servos.{name}",
                name,
                f"a servo joint of '{preset.name}': {', '.join(preset.servo_models)}",
            )
        for name in self.springs:
            _check(
                name in seas,
                f"springs.{name}",
                name,
                f"an SEA joint of '{preset.name}': {', '.join(sorted(seas))}",
            )
