"""Dynamixel control tables: the registers sea-arm reads and writes, by model and protocol.

Addresses, sizes and initial values from the ROBOTIS e-manual: MX-28/64/106 with protocol 1.0
firmware (docs/en/dxl/mx/mx-28.md: Torque Enable 24, D/I/P Gain 26/27/28, Goal Position 30,
Torque Limit 34, Present Position 36, Present Speed 38, Present Load 40, Present Voltage 42,
Present Temperature 43), and the protocol 2.0 table of MX (2.0) and X-series firmware
(docs/en/dxl/x/xm430-w350.md and mx-28-2.md: Temperature Limit 31, Max/Min Voltage Limit 32/34,
PWM Limit 36, Torque Enable 64, LED 65, Position D/I/P Gain 80/82/84, Bus Watchdog 98, Goal
Position 116, Present Velocity 128, Present Position 132, Present Input Voltage 144, Present
Temperature 146).

Conversions (``ServoRegisters``), with what is ours rather than the e-manual's:

- positions: 4096 ticks per revolution (both protocols); the joint's zero is at ``zero_tick``
  (the horn's mounting: 1024 puts the bench's -30..210 deg travel inside the 0..4095 range);
- protocol 1.0 gains as in :mod:`sea_arm.actuator.servo` (Kp = P/8 per tick over 1023); protocol
2.0's
  KPP = P/128 is mapped to the same duty per tick, so register P2 = 16 x P1 (our assumption: the
  e-manual gives each gain's scale, not that the two firmwares' outputs agree);
- the torque cap: protocol 1.0's Torque Limit (0..1023 of the stall torque); protocol 2.0's
  PWM Limit (0..885 of full duty) in position mode, taken as the same share of the stall torque.

The spring encoder as "a second Dynamixel-style device" (``ENCODER``): sea-arm's own device
(model number 0x5EA1), for a microcontroller reading the spring's encoder and answering on the
bus; it reports the spring's deflection in its Present Position register, at the servo's address
and size (so one bulk or sync read gets both), as a signed count from its zero at
``counts_per_rev`` counts per revolution; on protocol 2.0 it also has its board's supply voltage
and temperature at the servo's addresses, so one Sync Read of the servo's block covers it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Register:
    address: int
    size: int
    initial: int = 0
    writable: bool = True


@dataclass(frozen=True)
class ControlTable:
    name: str
    protocol: int
    model_number: int
    registers: dict[str, Register]

    def __getitem__(self, name: str) -> Register:
        return self.registers[name]

    @property
    def memory_size(self) -> int:
        return max(r.address + r.size for r in self.registers.values())


def _table(entries) -> dict[str, Register]:
    return {name: Register(*rest) for name, *rest in entries}


_MX_1 = (
    ("model_number", 0, 2, 0, False), ("firmware", 2, 1, 41, False), ("id", 3, 1, 1),
    ("baud_rate", 4, 1, 34), ("return_delay", 5, 1, 250), ("cw_angle_limit", 6, 2, 0),
    ("ccw_angle_limit", 8, 2, 4095), ("temperature_limit", 11, 1, 80),
    ("min_voltage_limit", 12, 1, 60), ("max_voltage_limit", 13, 1, 160),
    ("max_torque", 14, 2, 1023), ("status_return_level", 16, 1, 2), ("alarm_led", 17, 1, 36),
    ("shutdown", 18, 1, 36), ("torque_enable", 24, 1, 0), ("led", 25, 1, 0),
    ("d_gain", 26, 1, 0), ("i_gain", 27, 1, 0), ("p_gain", 28, 1, 32),
    ("goal_position", 30, 2, 0), ("moving_speed", 32, 2, 0), ("torque_limit", 34, 2, 1023),
    ("present_position", 36, 2, 0, False), ("present_speed", 38, 2, 0, False),
    ("present_load", 40, 2, 0, False), ("present_voltage", 42, 1, 120, False),
    ("present_temperature", 43, 1, 35, False), ("moving", 46, 1, 0, False),
)  # fmt: skip
_MX_2 = (
    ("model_number", 0, 2, 0, False), ("firmware", 6, 1, 41, False), ("id", 7, 1, 1),
    ("baud_rate", 8, 1, 1), ("return_delay", 9, 1, 250), ("operating_mode", 11, 1, 3),
    ("temperature_limit", 31, 1, 80), ("max_voltage_limit", 32, 2, 160),
    ("min_voltage_limit", 34, 2, 95), ("pwm_limit", 36, 2, 885),
    ("max_position_limit", 48, 4, 4095), ("min_position_limit", 52, 4, 0),
    ("torque_enable", 64, 1, 0), ("led", 65, 1, 0),
    ("status_return_level", 68, 1, 2), ("d_gain", 80, 2, 0), ("i_gain", 82, 2, 0),
    ("p_gain", 84, 2, 850), ("bus_watchdog", 98, 1, 0), ("goal_position", 116, 4, 0),
    ("moving", 122, 1, 0, False), ("present_velocity", 128, 4, 0, False),
    ("present_position", 132, 4, 0, False), ("present_voltage", 144, 2, 120, False),
    ("present_temperature", 146, 1, 35, False),
)  # fmt: skip
_ENCODER_1 = (("model_number", 0, 2, 0, False), ("firmware", 2, 1, 1, False), ("id", 3, 1, 2),
              ("present_position", 36, 2, 0, False))  # fmt: skip
_ENCODER_2 = (("model_number", 0, 2, 0, False), ("firmware", 6, 1, 1, False), ("id", 7, 1, 2),
              ("present_position", 132, 4, 0, False), ("present_voltage", 144, 2, 50, False),
              ("present_temperature", 146, 1, 30, False))  # fmt: skip

# (model, protocol) -> table; model numbers from the e-manual
TABLES = {
    ("MX-28", 1): ControlTable("MX-28", 1, 29, _table(_MX_1)),
    ("MX-64", 1): ControlTable("MX-64", 1, 310, _table(_MX_1)),
    ("MX-106", 1): ControlTable("MX-106", 1, 320, _table(_MX_1)),
    ("MX-28", 2): ControlTable("MX-28(2.0)", 2, 30, _table(_MX_2)),
    ("MX-64", 2): ControlTable("MX-64(2.0)", 2, 311, _table(_MX_2)),
    ("MX-106", 2): ControlTable("MX-106(2.0)", 2, 321, _table(_MX_2)),
}
ENCODER_MODEL_NUMBER = 0x5EA1
ENCODER = {
    1: ControlTable("sea-arm spring encoder", 1, ENCODER_MODEL_NUMBER, _table(_ENCODER_1)),
    2: ControlTable("sea-arm spring encoder", 2, ENCODER_MODEL_NUMBER, _table(_ENCODER_2)),
}
MODEL_NAMES = {t.model_number: t.name for t in TABLES.values()} | {
    ENCODER_MODEL_NUMBER: "sea-arm spring encoder"
}
TICKS_PER_REV = 4096
DEFAULT_ZERO_TICK = 1024
PWM_FULL_SCALE_2 = 885  # protocol 2.0 PWM Limit register full scale (e-manual)
P_GAIN_2_PER_1 = 128 / 8  # protocol 2.0 P register per protocol 1.0 P register (same duty per tick)


def signed(value: int, size: int) -> int:
    """A register's unsigned ``size``-byte value as two's complement."""
    bits = 8 * size
    return value - (1 << bits) if value >= 1 << (bits - 1) else value


@dataclass(frozen=True)
class ServoRegisters:
    """Unit conversions of one servo's registers."""

    protocol: int
    zero_tick: int = DEFAULT_ZERO_TICK

    def ticks(self, angle_rad: float) -> int:
        """Goal Position register of a joint angle [rad]."""
        return int(round(self.zero_tick + angle_rad * TICKS_PER_REV / (2.0 * math.pi)))

    def angle_rad(self, ticks: int) -> float:
        """Joint angle [rad] of a Present Position register value."""
        if self.protocol == 2:
            ticks = signed(ticks, 4)
        return (ticks - self.zero_tick) * 2.0 * math.pi / TICKS_PER_REV

    def p_register(self, p_gain_1: int) -> int:
        """The P Gain register for a protocol 1.0 P gain (the configuration's unit)."""
        return p_gain_1 if self.protocol == 1 else int(round(p_gain_1 * P_GAIN_2_PER_1))

    def cap_register(self, torque_limit_1: int) -> int:
        """Torque Limit (1.0) or PWM Limit (2.0) for the configuration's Torque Limit."""
        if self.protocol == 1:
            return torque_limit_1
        return int(round(torque_limit_1 * PWM_FULL_SCALE_2 / 1023))

    def cap_name(self) -> str:
        return "torque_limit" if self.protocol == 1 else "pwm_limit"

    def voltage_v(self, raw: int) -> float:
        return raw / 10.0  # 0.1 V units, both protocols
