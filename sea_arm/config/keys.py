"""Every configuration key: its unit, default, allowed range and where the range comes from.

:data:`KEYS` describes each key of a run's ``config.toml`` (``*`` stands for a joint name);
:func:`check_ranges` refuses a value outside its range before any work, naming the key, the
value and the range; ``sea-arm keys [SCENARIO]`` prints the table (``--json`` for tools). A test
checks that every key of every scenario's configuration is described here.

The ranges are physical (a datasheet, the paper, ISO/TS 15066, human data) or numerical (what
the integrator and the explicit servo model stay accurate for), never a taste: a value inside
is one a real SEA, servo or person can have.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

from ..catalogue.dynamixel import DYNAMIXEL
from ..errors import ConfigError


@dataclass(frozen=True)
class Key:
    unit: str
    what: str
    source: str = ""
    low: float | None = None  # inclusive unless low_open
    high: float | None = None  # inclusive
    low_open: bool = False
    choices: tuple[str, ...] = ()
    length: int | None = None  # a list of exactly this many numbers
    or_toml: bool = False  # besides the choices, the path of a .toml file (a robot description)

    def range_text(self) -> str:
        if self.choices and self.or_toml:
            return "one of " + ", ".join(self.choices) + ", or the path of a robot.toml"
        if self.choices:
            return "one of " + ", ".join(self.choices)
        if self.low is None and self.high is None:
            return ""
        low = "-inf" if self.low is None else f"{self.low:g}"
        high = "inf" if self.high is None else f"{self.high:g}"
        return f"{'(' if self.low_open else '['}{low}, {high}]"

    def check(self, key: str, value) -> None:
        if self.choices:
            is_toml = self.or_toml and isinstance(value, str) and value.endswith(".toml")
            if value not in self.choices and not is_toml:
                raise ConfigError(key, value, self.range_text())
            return
        values = value if isinstance(value, (list, tuple)) else [value]
        if self.length is not None and len(values) != self.length:
            raise ConfigError(key, list(values), f"a list of {self.length} numbers [{self.unit}]")
        for item in values:
            if isinstance(item, bool) or not isinstance(item, (int, float)):
                continue  # types are the dataclasses' business
            unit = f" {self.unit}" if self.unit and self.unit != "-" else ""
            where = f" ({self.source})" if self.source else ""
            expected = f"a finite number in {self.range_text()}{unit}{where}"
            if not math.isfinite(item):
                raise ConfigError(key, value, expected)
            if self.low is not None and (item <= self.low if self.low_open else item < self.low):
                raise ConfigError(key, value, expected)
            if self.high is not None and item > self.high:
                raise ConfigError(key, value, expected)


HUMAN = "human data, sea_arm/world/population.py"
ISO = "ISO/TS 15066 Annex A"
DATASHEET = "ROBOTIS e-manual"
NUMERICAL = "numerical: the explicit servo model and integrator"
PERSON_TIME = "a handshake gesture's timing (Cabibihan et al. 2022), with margin"
SCENE = "the scenario's time line"
RECOVERY_WINDOW = "with the return, longer than the verdict's 3 s for the return to the gesture"
BENCH_PUSH = "a person's push at the bench tip, a few times the threshold"

KEYS: dict[str, Key] = {
    "robot": Key(
        "-",
        "the robot the scenario runs on (a social scenario: any robot description)",
        "urdf/*.robot.toml, sea-arm robot init",
        choices=("arm", "bench", "rig"),
        or_toml=True,
    ),
    "seed": Key("-", "seed of every random draw (noise, jitter)", "", 0, 2**32 - 1),
    "physics.rate_hz": Key(
        "Hz",
        "physics step rate",
        NUMERICAL + " (stable from 200 Hz; above 20 kHz a run takes hours)",
        200,
        20_000,
    ),  # fmt: skip
    "physics.gravity_m_per_s2": Key("m/s^2", "gravity", "0 (space) to 2 g", 0, 19.62),
    "sensors.ideal": Key("-", "no quantisation and no noise on any reading"),
    "sensors.encoder_resolution_deg": Key(
        "deg",
        "spring encoder resolution",
        "paper 4.1: 0.3 deg; 12-bit to 6-bit encoders",
        0.0,
        6.0,
        low_open=True,
    ),  # fmt: skip
    "sensors.servo_quantisation": Key("-", "servo positions in 4096 ticks/rev (" + DATASHEET + ")"),
    "sensors.noise_std_deg": Key(
        "deg", "Gaussian noise on both angle readings", "at most a few encoder counts", 0, 2.0
    ),  # fmt: skip
    "estimator.gravity": Key("-", "subtract the Pinocchio gravity load from the spring torque"),
    "estimator.inertial": Key("-", "add the arm's inertial torque (RNEA) to the estimate"),
    "estimator.velocity_filter_hz": Key(
        "Hz",
        "low-pass on differentiated angles",
        "below the 50 Hz Nyquist of a 100 Hz controller",
        0.1,
        50.0,
    ),  # fmt: skip
    "controller.mode": Key(
        "-",
        "hybrid (the paper), PID only, or rigid (spring locked)",
        choices=("sea-hybrid", "sea-pid", "rigid"),
    ),  # fmt: skip
    "controller.rate_hz": Key(
        "Hz", "controller period rate", "a Dynamixel bus: 10-1000 Hz at 1 Mbps", 10, 1000
    ),  # fmt: skip
    "controller.kp": Key("-", "outer PID proportional gain", "stable range on the arm", 0, 2.0),
    "controller.ki_per_s": Key("1/s", "outer PID integral gain", "stable range on the arm", 0, 10),
    "controller.kd_s": Key("s", "outer PID derivative gain", "stable range on the arm", 0, 0.1),
    "controller.integral_limit_deg": Key(
        "deg", "anti-windup bound", "within a joint's travel", 0, 30
    ),  # fmt: skip
    "controller.compensation_gain_rad_per_s_per_nm": Key(
        "rad/(s N m)",
        "reference offset speed per N m over the threshold",
        "paper eq. 3; bounded by the servo speed anyway",
        0,
        1000,
        low_open=True,
    ),  # fmt: skip
    "controller.max_speed_fraction": Key(
        "-",
        "offset speed bound / servo no-load speed",
        "a fraction of the datasheet speed",
        0,
        1,
        low_open=True,
    ),  # fmt: skip
    "controller.recovery_time_constant_s": Key(
        "s", "return to the reference after yielding", "paper 3.5: gradual", 0.01, 30
    ),  # fmt: skip
    "controller.hysteresis_nm": Key(
        "N m", "leave compensation below tau0 minus this", "below a servo's torque", 0, 5
    ),  # fmt: skip
    "controller.min_dwell_s": Key("s", "minimum time in a mode", "up to a gesture's length", 0, 5),
    "controller.guard_prediction_s": Key(
        "s",
        "the deflection guard's look-ahead on a fast-growing deflection (0: off)",
        "a servo's turn-round time (issue 33)",
        0,
        0.2,
    ),  # fmt: skip
    "controller.guard_min_rate_deg_per_s": Key(
        "deg/s",
        "growth from which the guard looks ahead",
        "three encoder counts a period",
        0,
        10000,
    ),  # fmt: skip
    "controller.gravity_feedforward": Key("-", "pre-deflect springs and servos by gravity"),
    "controller.velocity_feedforward": Key("-", "lead the goal by the servo's time constant"),
    "servos.*.model": Key(
        "-", "Dynamixel model (sea_arm/catalogue/dynamixel.py)", DATASHEET, choices=tuple(DYNAMIXEL)
    ),  # fmt: skip
    "servos.*.supply_v": Key(
        "V",
        "supply voltage",
        DATASHEET + ": MX and X series 11.1-14.8 V, XH540-V and P series 24 V (each model's "
        "own range checked too)",
        10.0,
        24.0,
    ),  # fmt: skip
    "servos.*.torque_limit": Key(
        "-",
        "torque-cap register: MX Torque Limit (cap = stall x limit / 1023); X, P Current Limit "
        "(2.69 mA, 1 mA a unit)",
        DATASHEET + " (each model's own maximum checked too)",
        1,
        22_740,
    ),  # fmt: skip
    "servos.*.p_gain": Key(
        "-", "Position P Gain register (MX Kp = P/8; X, P K_PP = P/128)", DATASHEET, 1, 32_767
    ),  # fmt: skip
    "servos.*.i_gain": Key(
        "-",
        "Position I Gain register (MX Ki = I x 1000/2048; X, P I/65536)",
        DATASHEET,
        0,
        32_767,
    ),  # fmt: skip
    "servos.*.d_gain": Key(
        "-", "Position D Gain register (MX Kd = D x 4/1000; X, P D/16)", DATASHEET, 0, 32_767
    ),  # fmt: skip
    "servos.*.coulomb_friction_nm": Key(
        "N m",
        "gear-train Coulomb friction at the output (plant only)",
        "0 (ideal); plant.published_friction: Rhoban/bam m1 identified (MX-64 0.0904, MX-106 "
        "0.1035), the others a modelling choice (the MX-64's x stall-torque ratio)",
        0.0,
        20.0,
    ),  # fmt: skip
    "servos.*.viscous_friction_nm_s_per_rad": Key(
        "N m s/rad",
        "gear-train viscous friction at the output, beyond the motor's back-EMF (plant only)",
        "0 (ideal); published: Rhoban/bam m1 (MX-64 0.0117, MX-106 0.0352), others a modelling "
        "choice",
        0.0,
        20.0,
    ),  # fmt: skip
    "servos.*.load_friction_ratio": Key(
        "-",
        "extra Coulomb friction per N m of the motor's torque (plant only)",
        "modelling choice: 0; bam's load-dependent models (m3-m6) fit 0-0.23",
        0.0,
        0.99,
    ),  # fmt: skip
    "servos.*.backlash_deg": Key(
        "deg",
        "dead band between rotor and horn; the servo's encoder reads the horn (plant only)",
        "0 (ideal); the MX datasheets give 20 arcmin (0.33 deg)",
        0.0,
        10.0,
    ),  # fmt: skip
    "servos.*.supply_resistance_ohm": Key(
        "ohm",
        "the supply's internal resistance seen by this servo: the line and the cap sag with "
        "current (plant only)",
        "0: a stiff supply; a bench supply's leads 0.1-0.5 ohm",
        0.0,
        100.0,
    ),  # fmt: skip
    "servos.*.winding_thermal_resistance_k_per_w": Key(
        "K/W",
        "winding-to-ambient thermal resistance of the first-order temperature (0: off)",
        "modelling choice: 0 (off); small coreless motors 10-30 K/W",
        0.0,
        1000.0,
    ),  # fmt: skip
    "servos.*.winding_thermal_time_constant_s": Key(
        "s",
        "the winding temperature's time constant",
        "modelling choice: 60 s",
        0.0,
        1e5,
        low_open=True,
    ),  # fmt: skip
    "servos.*.ambient_temperature_c": Key(
        "degC", "ambient (and starting) temperature", "a room", -40.0, 79.0
    ),  # fmt: skip
    "servos.*.temperature_limit_c": Key(
        "degC",
        "Temperature Limit: the servo shuts its torque off above it",
        "e-manual: 80 degC by default",
        0.0,
        100.0,
    ),  # fmt: skip
    "servos.*.stribeck_friction_nm": Key(
        "N m",
        "breakaway friction above Coulomb, fading with speed (plant only)",
        "modelling choice: 0 (ideal)",
        0.0,
        20.0,
    ),  # fmt: skip
    "servos.*.stribeck_velocity_rad_s": Key(
        "rad/s",
        "speed over which the Stribeck excess fades",
        "modelling choice",
        0.0,
        100.0,
        low_open=True,
    ),  # fmt: skip
    "springs.*.ks_nm_per_deg": Key(
        "N m/deg",
        "spring stiffness",
        "paper: 0.066; printable TPU springs 0.005-1 N m/deg; eq. 1 for a 45 N m servo: 3.1",
        0.005,
        10.0,
    ),  # fmt: skip
    "springs.*.damping_nm_s_per_rad": Key(
        "N m s/rad",
        "spring damping (Kelvin-Voigt)",
        "a damping ratio up to about 2 on loads up to a few kg m^2",
        0,
        100.0,
    ),
    "springs.*.design_deflection_deg": Key(
        "deg", "design deflection (safety limit)", "paper Table 2: 10 deg", 1, 45
    ),  # fmt: skip
    "springs.*.hard_stop_deg": Key(
        "deg", "where the coils touch (>= design deflection)", "a planar spring's travel", 1, 60
    ),  # fmt: skip
    "springs.*.hard_stop_stiffness_ratio": Key("-", "stop stiffness / Ks", NUMERICAL, 1, 1000),
    "springs.*.tau0_nm": Key(
        "N m",
        "switching threshold of the hybrid controller",
        "below the servo's cap; paper 0.2 N m",
        0.01,
        50,
    ),  # fmt: skip
    "springs.*.design": Key("path", "a spring.toml from sea-arm spring design (sets Ks)"),
    "springs.*.curve_csv": Key("path", "a torque-deflection curve replacing the linear law"),
    "springs.*.guard_fraction": Key(
        "-", "deflection guard level / design deflection (0: off)", "", 0, 1
    ),  # fmt: skip
    "probe.hand_force_n": Key(
        "N", "a known force at the palm or tip, world axes", "a person's push", -200, 200, length=3
    ),  # fmt: skip
    "arm.single_joint": Key("-", "run a bench scenario on this SEA joint of the arm ('' = off)"),
    "log.rate_hz": Key(
        "Hz",
        "rate of log.npz (metrics do not depend on it)",
        "the controller rate to the physics rate",
        1,
        20_000,
    ),  # fmt: skip
    "plant.ks_scale": Key(
        "-", "hardware spring stiffness / believed", "a part 5x off is another part", 0.2, 5.0
    ),  # fmt: skip
    "plant.damping_scale": Key("-", "hardware spring damping / believed", "", 0.2, 5.0),
    "plant.servo_torque_scale": Key("-", "hardware servo cap / believed", "", 0.2, 5.0),
    "plant.mass_scale": Key("-", "hardware link masses / believed", "", 0.2, 5.0),
    "plant.published_friction": Key(
        "-", "servos with no friction of their own get their model's published friction"
    ),  # fmt: skip
    "plant.friction_scale": Key(
        "-", "hardware servo friction / configured (0: frictionless)", "", 0.0, 5.0
    ),  # fmt: skip
    "plant.backlash_deg": Key(
        "deg", "backlash added to every servo's", "the MX datasheets: 0.33 deg", 0.0, 10.0
    ),  # fmt: skip
    "plant.latency_ms": Key(
        "ms",
        "extra age of every reading when the controller gets it",
        "FTDI's default latency timer is 16 ms",
        0.0,
        200.0,
    ),  # fmt: skip
    "plant.supply_drop_v": Key(
        "V", "supply sag when a servo draws its stall current", "a weak supply: 1-2 V", 0.0, 6.0
    ),  # fmt: skip
    "bus.timed": Key("-", "readings and goals wait for the bus (false: an ideal bus)"),
    "bus.baud_rate": Key(
        "bit/s", "the bus's baud rate", "e-manual: MX 8000 bps-4.5 Mbps", 9600, 10_500_000
    ),  # fmt: skip
    "bus.return_delay_us": Key(
        "us", "Return Delay Time register x 2 us", "e-manual: 0-254 x 2 us (factory 500)", 0, 508
    ),  # fmt: skip
    "bus.latency_timer_ms": Key(
        "ms", "the USB-serial adapter's latency timer", "FTDI default 16 ms; set it to 1", 0, 255
    ),  # fmt: skip
    "plant.payload_kg": Key(
        "kg", "a point mass in the hand", "an object a social robot holds", 0, 2
    ),  # fmt: skip
    "population.tug_kind": Key(
        "-", "tugs through the hand's impedance or as a force source", choices=("hand", "force")
    ),  # fmt: skip
    # scenario parameters
    "scenario.reference_deg": Key("deg", "held arm angle", "the bench's 0-210 deg travel", 0, 210),
    "scenario.center_deg": Key("deg", "sine centre", "the bench's travel", 0, 210),
    "scenario.amplitude_deg": Key(
        "deg", "sine amplitude", "the bench's travel", 0, 105, low_open=True
    ),  # fmt: skip
    "scenario.speed_fraction": Key(
        "-", "peak reference speed / servo no-load speed", "", 0, 1, low_open=True
    ),  # fmt: skip
    "scenario.duration_s": Key("s", "run length", "a bench experiment", 0.1, 600),
    "scenario.skip_s": Key("s", "left out of the tracking metrics", SCENE, 0, 600),
    "scenario.push_start_s": Key("s", "each push's start", SCENE, 0, 600),
    "scenario.push_rise_s": Key(
        "s", "each push's rise", "a person: 50 ms to seconds", 0.01, 10
    ),  # fmt: skip
    "scenario.push_hold_s": Key("s", "each push's hold", SCENE, 0, 600),
    "scenario.push_release_s": Key("s", "each push's release", "a person", 0.01, 10),
    "scenario.push_force_n": Key("N", "each push's force at the tip", BENCH_PUSH, -50, 50),
    "scenario.timing_jitter_s": Key("s", "seeded jitter of each push's start", SCENE, 0, 5),
    "scenario.force_jitter_fraction": Key(
        "-", "seeded relative jitter of each push's force", "", 0, 0.99
    ),  # fmt: skip
    "scenario.push_kind": Key(
        "-", "push as a force source or through a hand", choices=("force", "hand")
    ),  # fmt: skip
    "scenario.push_stiffness_n_per_m": Key("N/m", "the pushing hand's stiffness", HUMAN, 100, 3000),
    "scenario.push_damping_n_s_per_m": Key("N s/m", "the pushing hand's damping", HUMAN, 1, 80),
    "scenario.compare_damping_nm_s_per_rad": Key(
        "N m s/rad", "the damping to compare against", "", 0, 1.0
    ),  # fmt: skip
    "scenario.hf_cutoff_hz": Key("Hz", "high-pass corner of the oscillation metric", "", 0.5, 50),
    "scenario.grip_stiffness_n_per_m": Key("N/m", "the person's grip stiffness", HUMAN, 100, 3000),
    "scenario.grip_damping_n_s_per_m": Key("N s/m", "the person's grip damping", HUMAN, 1, 80),
    "scenario.grasp_s": Key("s", "grip ramp", PERSON_TIME, 0.01, 2),
    "scenario.release_s": Key("s", "release ramp", PERSON_TIME, 0.01, 2),
    "scenario.target_m": Key(
        "m", "palm target, world axes", "the arm's workspace", -1.5, 2.5, length=3
    ),  # fmt: skip
    "scenario.reach_s": Key("s", "reach duration", PERSON_TIME, 0.2, 10),
    "scenario.pre_contact_s": Key("s", "hold before the grip", PERSON_TIME, 0, 10),
    "scenario.contact_s": Key("s", "contact duration", PERSON_TIME, 0.2, 20),
    "scenario.return_s": Key("s", "return duration", PERSON_TIME, 0.2, 10),
    "scenario.rest_s": Key(
        "s", "rest after the gesture; the return to it is judged here", RECOVERY_WINDOW, 0, 30
    ),  # fmt: skip
    "scenario.settle_stop_s": Key(
        "s", "end the rest once the arm has been settled this long (0: never)", SCENE, 0, 30
    ),  # fmt: skip
    "scenario.shake_frequency_hz": Key("Hz", "shake frequency", HUMAN, 0.5, 8),
    "scenario.shake_amplitude_m": Key("m", "shake amplitude", HUMAN, 0, 0.1),
    "scenario.shake_duration_s": Key("s", "shake duration", PERSON_TIME, 0, 20),
    "scenario.shake_delay_s": Key("s", "from the grip to the shake", PERSON_TIME, 0, 20),
    "scenario.tug_force_n": Key(
        "N",
        "tug force, the person's axes (x towards them, z up)",
        "a person's pull, at most 100 N",
        -100,
        100,
        length=3,
    ),  # fmt: skip
    "scenario.tug_start_s": Key("s", "tug start after the grip", PERSON_TIME, 0, 20),
    "scenario.tug_rise_s": Key("s", "tug rise", "a person", 0.01, 10),
    "scenario.tug_hold_s": Key("s", "tug hold", PERSON_TIME, 0, 20),
    "scenario.tug_release_s": Key("s", "tug release", "a person", 0.01, 10),
    "scenario.tug_kind": Key(
        "-", "tug as a force source or through the hand", choices=("force", "hand")
    ),  # fmt: skip
    "scenario.center_m": Key(
        "m", "raised palm, world axes", "the arm's workspace", -1.5, 2.5, length=3
    ),  # fmt: skip
    "scenario.side_m": Key("m", "palm excursion to each side", "a wave", 0, 0.15, low_open=True),
    "scenario.frequency_hz": Key("Hz", "wave frequency", "a wave", 0.1, 3),
    "scenario.cycles": Key("-", "wave cycles", "", 1, 100),
    "scenario.raise_s": Key("s", "raise duration", "", 0.1, 10),
    "scenario.lower_s": Key("s", "lower duration", "", 0.1, 10),
    "scenario.hold_start_s": Key(
        "s", "the person grabs the forearm, after the wave starts", SCENE, 0, 60
    ),  # fmt: skip
    "scenario.hold_duration_s": Key("s", "how long the person holds", SCENE, 0.01, 60),
    "scenario.bump_at_s": Key("s", "when the bump reaches the forearm", SCENE, 0, 60),
    "scenario.bump_speed_m_s": Key(
        "m/s", "the person's arm speed", ISO + ": hand-arm motion", 0, 3
    ),  # fmt: skip
    "scenario.bump_mass_kg": Key(
        "kg", "the person's body part", ISO + " (lower arm 2 kg)", 0.1, 40
    ),  # fmt: skip
    "scenario.bump_stiffness_n_per_m": Key(
        "N/m", "body-region contact stiffness", ISO + " (10-150 kN/m)", 1e3, 1e6
    ),  # fmt: skip
    "scenario.poses": Key("-", "random poses held", "", 1, 1000),
    "scenario.settle_s": Key("s", "settling time before measuring", "", 0, 60),
    "scenario.measure_s": Key("s", "measuring window", "", 0.01, 60),
    "scenario.joint_margin_deg": Key(
        "deg", "poses keep this far from the joint limits", "", 0, 90
    ),  # fmt: skip
    "scenario.max_gravity_deflection_fraction": Key(
        "-",
        "poses whose gravity deflection stays under this share of the design range",
        "",
        0,
        1,
        low_open=True,
    ),  # fmt: skip
    "scenario.mass_g": Key("g", "each hung mass (load test)", "paper 4.2: 50 g steps", 1, 5000),
    "scenario.max_masses": Key("-", "masses added at most", "", 1, 10_000),
    "scenario.radius_m": Key("m", "lever of the hung mass", "the rig", 0.005, 1.0),
    "scenario.move_s": Key("s", "move duration between steps", "", 0.01, 60),
    "scenario.step_s": Key("s", "time per step", "", 0.01, 60),
    "scenario.range_deg": Key("deg", "deflection range swept", "the spring's travel", 0.1, 60),
    "scenario.yield_deg": Key("deg", "deflection at which the load test stops", "", 0.01, 60),
    "scenario.fine_mass_g": Key(
        "g", "each mass of the fine load test (bench-identify)", "a few % of a cap", 1, 1000
    ),  # fmt: skip
    "scenario.fine_step_s": Key("s", "time per mass of the fine load test", "", 0.01, 60),
    "scenario.mass_rise_s": Key("s", "a mass lowered onto the string over", "a person", 0.0, 5),
    "scenario.pluck_torque_nm": Key(
        "N m",
        "push released at once for a free ring-down",
        "inside the spring's design range",
        0,
        5,
        low_open=True,
    ),  # fmt: skip
    "scenario.plucks": Key("-", "plucks (alternating in sign)", "", 1, 100),
    "scenario.pluck_hold_s": Key("s", "each pluck's hold before the release", "", 0.01, 60),
    "scenario.ring_s": Key("s", "free ring-down recorded after each release", "", 0.05, 60),
    "scenario.goal_step_deg": Key(
        "deg", "the servo's step out and back, nobody touching", "the bench's travel", -100, 100
    ),  # fmt: skip
    "scenario.goal_steps": Key("-", "out-and-back goal steps (the latency's fit)", "", 1, 100),
    "scenario.ramp_speeds_deg_s": Key(
        "deg/s",
        "goal ramp speeds of the friction fit, nobody touching",
        "below the servo's no-load speed",
        0,
        200,
        low_open=True,
    ),  # fmt: skip
    "scenario.ramp_deg": Key(
        "deg", "each friction ramp's travel", "the bench's travel", 0, 90, low_open=True
    ),  # fmt: skip
    "scenario.ramp_load_nm": Key(
        "N m",
        "the load hung one way, then the other, for the two sets of ramps (0: ramps unloaded)",
        "inside the cap",
        0,
        0.6,
    ),  # fmt: skip
    "scenario.reversal_torque_nm": Key(
        "N m",
        "amplitude of the slow push of the backlash fit",
        "inside the design range",
        0,
        1.0,
        low_open=True,
    ),  # fmt: skip
    "scenario.reversal_frequency_hz": Key(
        "Hz", "the slow push's frequency", "far below the spring mode", 0, 5, low_open=True
    ),  # fmt: skip
    "scenario.reversals": Key("-", "zero crossings of the slow push (0: none)", "", 0, 1000),
    # elbow-fold (sea_arm/scenarios/clamp.py)
    "scenario.joint": Key("-", "the SEA that closes (empty: the one nearest the hand)", ""),
    "scenario.start_deg": Key("deg", "the joint's angle before it closes", SCENE, -180, 180),
    "scenario.hold_s": Key("s", "the goal held past the contact", SCENE, 0, 60, low_open=True),
    "scenario.region": Key("-", "the body region caught in the fold", ISO,
                           choices=("skull", "face", "neck", "back", "chest", "abdomen", "pelvis",
                                    "upper_arm", "lower_arm", "hand", "thigh", "lower_leg")),
    "scenario.lever_m": Key("m", "from the joint's axis to the contact on the closing link",
                            "modelling choice: a forearm in the crook of the elbow", 0, 2,
                            low_open=True),
    "scenario.contact": Key("-", "where the body part is pressed: on the closing link at "
                            "lever_m, or by the palm (a hand pressed on a table)", "",
                            choices=("lever", "palm")),
    "scenario.closing_sign": Key("-", "the joint's closing direction (0: toward its farther limit)",
                                 "", -1, 1),
    "scenario.approach_deg": Key("deg", "closing before the body part is met", SCENE, 0, 90,
                                 low_open=True),
    "scenario.overdrive_deg": Key("deg", "the goal's travel past the contact",
                                  "a wrong command: a gesture that ends inside the person", 0, 90,
                                  low_open=True),
    "scenario.close_speed_deg_s": Key("deg/s", "the goal's mean speed while closing", SCENE, 0, 360,
                                      low_open=True),
}  # fmt: skip


def _population_keys() -> None:
    from .schema import POPULATION_DEFAULTS

    for name, (_, (lowest, highest)) in POPULATION_DEFAULTS.items():
        units = {"_n_per_m": "N/m", "_n_s_per_m": "N s/m", "_hz": "Hz", "_m": "m", "_s": "s",
                 "_n": "N", "_deg": "deg"}  # fmt: skip
        unit = next(u for suffix, u in units.items() if name.endswith(suffix))
        KEYS[f"population.{name}"] = Key(
            unit, "[low, high] of a campaign's uniform draw", HUMAN, lowest, highest, length=2
        )


_population_keys()

_JOINT = re.compile(r"^(servos|springs)\.[^.]+\.")


def describe(key: str) -> Key | None:
    """The description of a dotted key (a joint's ``servos.NAME.x`` is ``servos.*.x``)."""
    return KEYS.get(_JOINT.sub(r"\1.*.", key))


def flatten(table: dict, prefix: str = "") -> dict:
    out = {}
    for name, value in table.items():
        key = f"{prefix}{name}"
        if isinstance(value, dict):
            out.update(flatten(value, key + "."))
        else:
            out[key] = value
    return out


def check_ranges(config) -> None:
    """Refuse any value of ``config`` outside its key's range (one :class:`ConfigError`)."""
    from .build import to_dict

    for key, value in flatten(to_dict(config)).items():
        described = describe(key)
        if described is not None:
            described.check(key, value)


def table(config) -> list[dict]:
    """One row per key of ``config``: key, unit, default (this configuration's value), range,
    source and what it is."""
    from .build import to_dict

    rows = []
    for key, value in flatten(to_dict(config)).items():
        d = describe(key)
        rows.append(
            {
                "key": key,
                "unit": d.unit if d else "",
                "default": value,
                "range": d.range_text() if d else "",
                "source": d.source if d else "",
                "what": d.what if d else "",
            }
        )
    return rows
