"""The bench's servo and spring encoder on a Dynamixel bus: readings in, goals out, limits checked.

:class:`BenchOnBus` is to the hardware what :class:`~sea_arm.robot.SeaRobot`'s sensors and
servo are to the simulation: per controller period one group read (the servo's Present Position,
Present Voltage and Present Temperature, and the spring encoder) gives a :class:`Reading`, and one
sync write sends the goal. :class:`Limits` checks every reading against hard limits and raises
:class:`HardwareLimitError` (the run then torques off):

- angle: the arm (motor + spring) more than ``angle_margin_deg`` outside the joint's URDF travel;
- deflection: the spring past its hard stop (``springs.J.hard_stop_deg``: coils touching);
- torque: the spring (the SEA's own torque sensor, Ks x deflection) carrying the servo's torque
  cap for longer than ``max_saturation_s`` (a servo stalled at its cap heats up; the Present Load
  register of an MX is "inferred from the drive output, not measured", e-manual);
- temperature: Present Temperature above ``max_temperature_c`` or the servo's Temperature Limit;
- voltage: Present Voltage outside the servo's datasheet supply range.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..catalogue.dynamixel import DYNAMIXEL
from ..config.schema import Config
from ..errors import ConfigError, SeaArmError
from .bus import BusError, DynamixelBus
from .control_table import ENCODER_MODEL_NUMBER, MODEL_NAMES, TABLES, ServoRegisters, signed
from .encoders import SerialLineEncoder, parse_source

JOINT = "bench"


class HardwareLimitError(SeaArmError):
    """A hard limit tripped: names the limit, the value and the bound."""


@dataclass(frozen=True)
class HardwareOptions:
    port: str
    baud: int = 1_000_000
    protocol: int = 1
    servo_id: int = 1
    encoder: str = "dynamixel:2"
    encoder_counts_per_rev: int | None = None  # None: from sensors.encoder_resolution_deg
    zero_tick: int = 1024  # the servo tick of the joint's zero (the horn's mounting)
    move_s: float = 2.0  # from where the arm is to the start pose [s]
    settle_s: float = 1.0  # at the start pose before the scenario starts [s]
    watchdog: bool = True  # the torque-off watchdog process (SIGKILL of the run)
    max_temperature_c: float = 70.0  # below the MX's 80 C Temperature Limit default
    max_saturation_s: float = 2.0
    angle_margin_deg: float = 5.0
    max_missed_reads: int = 3  # lost status packets in a row before the run stops
    # the USB adapter's latency timer the wait for a status packet allows for [ms]
    latency_timer_ms: float = 16.0  # dynamixel-sdk's assumption (FTDI's default)


@dataclass(frozen=True)
class Reading:
    motor_rad: float
    spring_rad: float
    voltage_v: float
    temperature_c: float


class BenchOnBus:
    """The bench SEA of ``config`` on the bus of ``options``; ``open`` checks IDs and models."""

    def __init__(self, config: Config, options: HardwareOptions):
        self.config, self.options = config, options
        self.servo_model = config.servos[JOINT].model
        key = (self.servo_model, options.protocol)
        self.table = TABLES[key]
        self.registers = ServoRegisters(options.protocol, options.zero_tick)
        kind, where, baud = parse_source(options.encoder)
        self.encoder_kind = kind
        self.encoder_id = int(where) if kind == "dynamixel" else None
        self.encoder_line = (where, baud) if kind == "serial" else None
        if self.encoder_id == options.servo_id:
            raise ConfigError("--encoder", options.encoder, f"an ID other than the servo's "
                              f"({options.servo_id})")  # fmt: skip
        resolution = math.radians(config.sensors.encoder_resolution_deg)
        self.counts_per_rev = options.encoder_counts_per_rev or int(round(2 * math.pi / resolution))
        self.bus = DynamixelBus(options.port, options.baud, options.protocol,
                                latency_timer_ms=options.latency_timer_ms)  # fmt: skip
        self.line: SerialLineEncoder | None = None
        position = self.table["present_position"]
        # the servo's block: Present Position .. Present Temperature (one read)
        last = self.table["present_temperature"]
        self.block = (position.address, last.address + last.size - position.address)

    def open(self) -> dict:
        """Open the bus, ping the servo and the encoder, check their models; what was found."""
        self.bus.open()
        found = {}
        model = self.bus.ping(self.options.servo_id)
        found["servo"] = {"id": self.options.servo_id, "model_number": model,
                          "model": MODEL_NAMES.get(model, "unknown")}  # fmt: skip
        if model != self.table.model_number:
            raise BusError(f"ID {self.options.servo_id} is model number {model} "
                           f"({MODEL_NAMES.get(model, 'unknown')}), not the configuration's "
                           f"{self.table.name} ({self.table.model_number}) on protocol "
                           f"{self.options.protocol}")  # fmt: skip
        if self.encoder_id is not None:
            enc = self.bus.ping(self.encoder_id)
            found["encoder"] = {"id": self.encoder_id, "model_number": enc}
            if enc != ENCODER_MODEL_NUMBER:
                raise BusError(f"ID {self.encoder_id} is model number {enc}, not sea-arm's "
                               f"spring encoder ({ENCODER_MODEL_NUMBER})")  # fmt: skip
        else:
            port, baud = self.encoder_line
            self.line = SerialLineEncoder(port, baud, self.counts_per_rev)
            found["encoder"] = {"serial": f"{port}@{baud}"}
        return found

    def close(self) -> None:
        if self.line is not None:
            self.line.close()
        self.bus.close()

    def get(self, name: str) -> int:
        reg = self.table[name]
        return self.bus.read(self.options.servo_id, reg.address, reg.size)

    def put(self, name: str, value: int) -> None:
        reg = self.table[name]
        self.bus.write(self.options.servo_id, reg.address, reg.size, value)

    def read(self) -> Reading:
        """One group read of the servo (and the encoder on the bus)."""
        address, length = self.block
        asks = [(self.options.servo_id, address, length)]
        if self.encoder_id is not None:
            if self.options.protocol == 1:
                asks.append((self.encoder_id, address, 2))
            else:
                asks.append((self.encoder_id, address, length))
        data = self.bus.read_block(asks)
        servo = data[self.options.servo_id]
        t = self.table

        def field(name: str) -> int:
            reg = t[name]
            start = reg.address - address
            return int.from_bytes(servo[start : start + reg.size], "little")

        motor = self.registers.angle_rad(field("present_position"))
        if self.encoder_id is not None:
            raw = data[self.encoder_id]
            size = 2 if self.options.protocol == 1 else 4
            counts = signed(int.from_bytes(raw[:size], "little"), size)
            spring = counts * 2.0 * math.pi / self.counts_per_rev
        else:
            spring = self.line.read_rad()
        return Reading(motor, spring, field("present_voltage") / 10.0,
                       float(field("present_temperature")))  # fmt: skip

    def write_goal(self, goal_rad: float) -> int:
        reg = self.table["goal_position"]
        ticks = self.registers.ticks(goal_rad)
        self.bus.write_goals(reg.address, reg.size, {self.options.servo_id: ticks})
        return ticks

    def configure(self) -> dict:
        """The configuration's P gain and torque cap into the servo's registers, its goal where
        it is (so enabling torque does not jump); the values written."""
        servo = self.config.servos[JOINT]
        p_reg = self.registers.p_register(servo.p_gain)
        cap_name = self.registers.cap_name()
        cap_reg = self.registers.cap_register(servo.torque_limit)
        self.put("p_gain", p_reg)
        self.put(cap_name, cap_reg)
        here = self.get("present_position")
        self.put("goal_position", here)
        return {"p_gain": p_reg, cap_name: cap_reg, "goal_position": here}


class Limits:
    """The hard limits of the bench, checked on every reading."""

    def __init__(self, config: Config, options: HardwareOptions, lower_rad: float,
                 upper_rad: float, temperature_limit_c: float):  # fmt: skip
        margin = math.radians(options.angle_margin_deg)
        self.arm_range = (lower_rad - margin, upper_rad + margin)
        spring = config.springs[JOINT]
        self.hard_stop_rad = math.radians(spring.hard_stop_deg)
        self.ks = spring.ks_nm_per_deg * 180.0 / math.pi
        self.cap_nm = config.servos[JOINT].max_torque_nm
        self.max_saturation_s = options.max_saturation_s
        self.max_temperature_c = min(options.max_temperature_c, temperature_limit_c)
        sheet = DYNAMIXEL[config.servos[JOINT].model]
        self.voltage_range = (sheet.supply_v[0] - 0.5, sheet.supply_v[-1] + 0.5)
        self.saturated_s = 0.0

    def check(self, r: Reading, time_s: float, dt_s: float) -> None:
        def trip(what: str, value: float, bound: str) -> None:
            raise HardwareLimitError(f"hardware limit at t = {time_s:.2f} s: {what} {value:.4g} "
                                     f"{bound}")  # fmt: skip

        arm = r.motor_rad + r.spring_rad
        low, high = self.arm_range
        if not low <= arm <= high:
            trip("arm angle [deg]", math.degrees(arm),
                 f"outside [{math.degrees(low):.1f}, {math.degrees(high):.1f}]")  # fmt: skip
        if abs(r.spring_rad) > self.hard_stop_rad:
            trip("spring deflection [deg]", math.degrees(r.spring_rad),
                 f"past the hard stop {math.degrees(self.hard_stop_rad):.1f}")  # fmt: skip
        if self.ks * abs(r.spring_rad) >= self.cap_nm:
            self.saturated_s += dt_s
            if self.saturated_s > self.max_saturation_s:
                trip("spring torque [N m]", self.ks * abs(r.spring_rad),
                     f">= the servo's cap {self.cap_nm:.3f} for over "
                     f"{self.max_saturation_s:g} s")  # fmt: skip
        else:
            self.saturated_s = 0.0
        if r.temperature_c > self.max_temperature_c:
            trip("servo temperature [C]", r.temperature_c, f"> {self.max_temperature_c:g}")
        low_v, high_v = self.voltage_range
        if not low_v <= r.voltage_v <= high_v:
            trip("servo voltage [V]", r.voltage_v, f"outside [{low_v:g}, {high_v:g}]")
