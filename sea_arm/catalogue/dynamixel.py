"""The servo catalogue: Dynamixel datasheets, one entry a model, grouped in control-table families.

Every number is a datasheet value of the ROBOTIS e-manual (``docs/en/dxl/<family>/<model>.md`` of
the e-manual's public sources; the page is named beside each entry) unless it says *modelling
choice*. A family (:class:`ControlTable`) holds what the firmware does with its registers: the
position-PID gain conversions, the full scale of the PID's output (duty) and what the torque-cap
register means; a model (:class:`DynamixelDatasheet`) holds its motor: gear ratio, torque-speed
line per supply voltage, current-torque relation, encoder resolution, mass and reflected rotor
inertia. :class:`sea_arm.actuator.servo.DynamixelServo` is one model for all of them.

Three families:

- **MX, protocol 1.0** (MX-28/64/106): :math:`K_p = P/8`, :math:`K_i = I\\cdot1000/2048`,
  :math:`K_d = D\\cdot4/1000` (e-manual, mx-28.md "PID Gain"), registers 0-254; the Torque
  Limit register (0-1023) scales the stall torque ("1023 means 100 % of maximum torque"); the
  PID output's full scale 1023 is our assumption (the e-manual gives the gains, not the scale).
- **X, protocol 2.0** (XM430-W350, XM540-W270, XH540-V270): :math:`K_{PP} = P/128`,
  :math:`K_{PI} = I/65536`, :math:`K_{PD} = D/16` (e-manual, control_table_position_pid_gain.md),
  registers 0-16,383; the PID computes a PWM, limited by PWM Limit 885 = 100 % (0.113 %/unit);
  Current Limit (2.69 mA/unit) caps the current in current-based position mode (operating mode
  5), hence the torque at :math:`k_t I`.
- **P, protocol 2.0** (PH54-100-S500-R, PH54-200-S500-R): the same register layout with gains
  0-32,767, PWM Limit 2,009 = 100 % (0.0498 %/unit) and Current Limit in 1 mA. The e-manual
  publishes no conversion of the P series' gain registers (control_table_528_position_gain.md
  names them only): we use the X series' protocol-2.0 conversion, a *modelling choice*.

The integral and derivative conversions of protocol 2.0 are per internal control cycle; the cycle
is not published, and we take 1 ms (*modelling choice*; every default I and D gain is 0).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

RPM = 2.0 * math.pi / 60.0  # [rad/s per rpm]
# Calibration: the paper's load test (section 3.1) found T_max = 0.64 / 0.7 = 0.914 N m, well below
# the MX-28's 2.5 N m stall torque at 12 V. We reproduce it with the Torque Limit register:
# 374 / 1023 * 2.5 N m = 0.914 N m. The same register value is the default of every MX servo.
PAPER_TORQUE_LIMIT_REGISTER = 374
PROTOCOL2_CYCLE_S = 1.0e-3  # internal position-loop period of protocol 2.0: modelling choice


@dataclass(frozen=True)
class ControlTable:
    """What one family's firmware does with its registers.

    The position PID's output, in register units, is ``kp e + ki int(e dt) + kd de/dt`` with the
    error ``e`` in encoder pulses; divided by ``output_full_scale`` it is the duty in [-1, 1].
    """

    name: str
    protocol: str
    p_per_register: float  # internal Kp per P Gain unit [output units / pulse]
    i_per_register: float  # internal Ki per I Gain unit [output units / (pulse s)]
    d_per_register: float  # internal Kd per D Gain unit [output units s / pulse]
    gain_register_max: int  # P, I, D Gain registers 0..this
    output_full_scale: int  # PID output that means 100 % duty
    limit_register: str  # the register capping the torque: "Torque Limit" or "Current Limit"


MX_PROTOCOL1 = ControlTable(
    name="MX",
    protocol="1.0",
    p_per_register=1.0 / 8.0,  # e-manual mx-28.md: Kp = P Gain / 8
    i_per_register=1000.0 / 2048.0,  # Ki = I Gain x 1000 / 2048
    d_per_register=4.0 / 1000.0,  # Kd = D Gain x 4 / 1000
    gain_register_max=254,  # e-manual: 0 ~ 254
    output_full_scale=1023,  # our assumption (the Torque Limit's full scale)
    limit_register="Torque Limit",
)
X_PROTOCOL2 = ControlTable(
    name="X",
    protocol="2.0",
    p_per_register=1.0 / 128.0,  # control_table_position_pid_gain.md: KPP = KPP(TBL) / 128
    i_per_register=1.0 / 65536.0 / PROTOCOL2_CYCLE_S,  # KPI = KPI(TBL) / 65,536 per cycle
    d_per_register=PROTOCOL2_CYCLE_S / 16.0,  # KPD = KPD(TBL) / 16 per cycle
    gain_register_max=16383,  # xm430-w350.md: 0 ~ 16,383
    output_full_scale=885,  # PWM Limit(36) 885 = 100 % (0.113 % per unit)
    limit_register="Current Limit",
)
P_PROTOCOL2 = ControlTable(
    name="P",
    protocol="2.0",
    p_per_register=X_PROTOCOL2.p_per_register,  # not published: the X conversion (modelling)
    i_per_register=X_PROTOCOL2.i_per_register,
    d_per_register=X_PROTOCOL2.d_per_register,
    gain_register_max=32767,  # ph54-200-s500-r.md: 0 ~ 32,767
    output_full_scale=2009,  # PWM Limit(36) 2,009 = 100 % (0.0498 % per unit)
    limit_register="Current Limit",
)


@dataclass(frozen=True)
class DynamixelDatasheet:
    """One Dynamixel model.

    The torque-speed line at each datasheet supply runs through the stall torque and the no-load
    speed. ``limit_a_per_unit`` is ``None`` on the MX series (the Torque Limit register scales the
    stall torque); on the X and P series the Current Limit register caps the current at
    ``register x limit_a_per_unit`` [A], the torque at :math:`k_t (I - I_0)` with
    :math:`k_t` = ``torque_constant_nm_per_a`` (or stall torque / stall current at the supply)
    and :math:`I_0` the no-load current, never above the stall torque.
    """

    name: str
    table: ControlTable
    gear_ratio: float
    supply_v: tuple[float, ...]  # [V] datasheet operating points
    stall_torque_nm: tuple[float, ...]  # [N m] at each supply_v (the line's, see the P series)
    no_load_speed_rad_s: tuple[float, ...]  # [rad/s] at each supply_v
    mass_kg: float
    armature_kg_m2: float  # reflected rotor inertia N^2 J_rotor [kg m^2]; sources below
    pulses_per_rev: int = 4096  # position encoder [pulse/rev]
    nominal_supply_v: float = 12.0  # [V] the datasheet's recommended supply (the default)
    limit_register_max: int = 1023  # the torque-cap register's maximum
    default_limit: int = 1023  # its default value in sea-arm (see each entry)
    default_p_gain: int = 32  # the Position P Gain register's factory default
    stall_current_a: tuple[float, ...] = ()  # [A] at each supply_v (X series)
    torque_constant_nm_per_a: float | None = None  # [N m/A] at the output, when published
    no_load_current_a: float = 0.0  # [A] (P series; 0 where the datasheet gives none)
    limit_a_per_unit: float | None = None  # [A] per Current Limit unit; None: Torque Limit
    continuous_torque_nm: float | None = None  # [N m] the datasheet's continuous rating
    # gear-train friction at the output, the servo model's default (SERVO_FRICTION below)
    coulomb_friction_nm: float = 0.0
    viscous_friction_nm_s_per_rad: float = 0.0
    friction_source: str = "none known"
    backlash_deg: float | None = None  # the datasheet's (MX: 20 arcmin); None where none given
    temperature_limit_c: float = 80.0  # the Temperature Limit register's default (e-manual)

    def at_supply(self, supply_v: float) -> tuple[float, float]:
        """Stall torque [N m] and no-load speed [rad/s] at ``supply_v`` [V], linear in between."""
        stall, speed, _ = self._interpolate(supply_v)
        return stall, speed

    def _interpolate(self, supply_v: float) -> tuple[float, float, float]:
        volts = self.supply_v
        if not volts[0] <= supply_v <= volts[-1]:
            raise ValueError(
                f"supply {supply_v} V outside the datasheet's {volts[0]}-{volts[-1]} V"
            )
        currents = self.stall_current_a or (0.0,) * len(volts)
        for k in range(len(volts) - 1):
            if supply_v <= volts[k + 1]:
                w = (supply_v - volts[k]) / (volts[k + 1] - volts[k])
                return tuple(  # type: ignore[return-value]
                    row[k] + w * (row[k + 1] - row[k])
                    for row in (self.stall_torque_nm, self.no_load_speed_rad_s, currents)
                )
        return self.stall_torque_nm[-1], self.no_load_speed_rad_s[-1], currents[-1]

    def winding_resistance_ohm(self, supply_v: float) -> float:
        """The motor's terminal resistance as the datasheet's stall point gives it, supply over
        stall current [ohm] (the driver's resistance included). The P series publish no stall
        current: the line's stall torque over the torque constant, plus the no-load current."""
        stall, _, current = self._interpolate(supply_v)
        if current <= 0.0 and self.torque_constant_nm_per_a:
            current = stall / self.torque_constant_nm_per_a + self.no_load_current_a
        return supply_v / current if current > 0 else math.inf

    def torque_constant(self, supply_v: float) -> float:
        """Output torque per motor current [N m/A] at ``supply_v`` [V]."""
        if self.torque_constant_nm_per_a is not None:
            return self.torque_constant_nm_per_a
        stall, _, current = self._interpolate(supply_v)
        return stall / current

    def torque_cap_nm(self, supply_v: float, limit: int) -> float:
        """The output torque the torque-cap register ``limit`` allows at ``supply_v`` [V] [N m]."""
        stall, _ = self.at_supply(supply_v)
        if self.limit_a_per_unit is None:  # MX: Torque Limit, a share of the stall torque
            return stall * limit / self.table.output_full_scale
        current = max(limit * self.limit_a_per_unit - self.no_load_current_a, 0.0)
        return min(stall, self.torque_constant(supply_v) * current)

    @property
    def pulses_per_rad(self) -> float:
        return self.pulses_per_rev / (2.0 * math.pi)

    @property
    def family(self) -> str:
        return f"{self.table.name} (protocol {self.table.protocol})"


def _line_stall_nm(no_load_rpm: float, continuous_rpm: float, continuous_nm: float) -> float:
    """Stall torque of the straight torque-speed line through the no-load speed and the
    continuous operating point [N m] (the P series publish no stall torque)."""
    return continuous_nm * no_load_rpm / (no_load_rpm - continuous_rpm)


# Reflected rotor inertias. MX-64 and MX-106: identified (Rhoban/bam, params/mx64, params/mx106).
# MX-28: modelling choice (urdf/README.md). No identified value exists for the X and P series:
# N^2 J_rotor with J_rotor taken from the MX model of the same motor class, a modelling choice.
# XM430-W350 (11.6 mN m motor stall torque) as the MX-28 (13.0 mN m): 0.004 / 193^2 = 1.07e-7
# kg m^2; XM540-W270 / XH540-V270 (39 / 34 mN m) as the MX-106 (37 mN m): 0.0266 / 225^2 =
# 5.25e-7 kg m^2. The P series' 100 / 200 W BLDC rotors: 1e-6 / 2e-6 kg m^2, the order of
# magnitude of Maxon's 4-pole BLDC motors of that power (modelling choice; the e-manual's
# "Moment of Inertia" sheet is a download we could not read).
_MX28_ROTOR_KG_M2 = 0.004 / 193.0**2

# Gear-train friction at the output: Coulomb [N m] and viscous [N m s/rad] (the servo model's
# DynamixelServo.friction_nm; the torque-speed line's own back-EMF slope is apart). MX-64 and
# MX-106: identified by Rhoban/bam on a pendulum bench, its model "m1" (Coulomb + viscous;
# params/mx64/m1.json friction_base 0.0904, friction_viscous 0.0117; params/mx106/m1.json
# 0.1035, 0.0352). Every other model: a modelling choice, the MX-64's values in proportion to
# the stall torque at the recommended supply (the same gear-train efficiency): no identified
# value exists for them.
_BAM_M1 = {"MX-64": (0.0904, 0.0117), "MX-106": (0.1035, 0.0352)}
_BAM_SOURCE = "Rhoban/bam params/{}/m1.json (identified, pendulum bench)"
_STALL_AT_NOMINAL_NM = {
    "MX-28": 2.5, "MX-64": 6.0, "MX-106": 8.4, "XM430-W350": 4.1, "XM540-W270": 10.6,
    "XH540-V270": 9.2, "PH54-100-S500-R": _line_stall_nm(33.3, 29.2, 25.3),
    "PH54-200-S500-R": _line_stall_nm(33.1, 29.0, 44.7),
}  # fmt: skip


def _friction(name: str) -> dict:
    """The catalogue entry's friction defaults and their source."""
    if name in _BAM_M1:
        coulomb, viscous = _BAM_M1[name]
        source = _BAM_SOURCE.format(name.lower().replace("-", ""))
    else:
        share = _STALL_AT_NOMINAL_NM[name] / _STALL_AT_NOMINAL_NM["MX-64"]
        coulomb, viscous = (round(v * share, 5) for v in _BAM_M1["MX-64"])
        source = (f"modelling choice: the MX-64's identified friction x {share:.3g} (stall torque "
                  "ratio)")  # fmt: skip
    return {"coulomb_friction_nm": coulomb, "viscous_friction_nm_s_per_rad": viscous,
            "friction_source": source}  # fmt: skip


_MX106_ROTOR_KG_M2 = 0.0266 / 225.0**2

DYNAMIXEL: dict[str, DynamixelDatasheet] = {
    # --- MX, protocol 1.0 (e-manual docs/en/dxl/mx/mx-28.md, mx-64.md, mx-106.md) -------------
    "MX-28": DynamixelDatasheet(
        "MX-28", MX_PROTOCOL1, 193.0, (11.1, 12.0, 14.8), (2.3, 2.5, 3.1),
        (50 * RPM, 55 * RPM, 67 * RPM), 0.077, 0.004, default_limit=PAPER_TORQUE_LIMIT_REGISTER,
        stall_current_a=(1.3, 1.4, 1.7), backlash_deg=20 / 60, **_friction("MX-28"),
    ),
    "MX-64": DynamixelDatasheet(
        "MX-64", MX_PROTOCOL1, 200.0, (11.1, 12.0, 14.8), (5.5, 6.0, 7.3),
        (58 * RPM, 63 * RPM, 78 * RPM), 0.135, 0.012, default_limit=PAPER_TORQUE_LIMIT_REGISTER,
        stall_current_a=(3.9, 4.1, 5.2), backlash_deg=20 / 60, **_friction("MX-64"),
    ),
    "MX-106": DynamixelDatasheet(
        "MX-106", MX_PROTOCOL1, 225.0, (11.1, 12.0, 14.8), (8.0, 8.4, 10.0),
        (41 * RPM, 45 * RPM, 55 * RPM), 0.153, 0.0266, default_limit=PAPER_TORQUE_LIMIT_REGISTER,
        stall_current_a=(4.8, 5.2, 6.3), backlash_deg=20 / 60, **_friction("MX-106"),
    ),
    # --- X, protocol 2.0 ------------------------------------------------------------------------
    # xm430-w350.md: 353.5:1; stall 3.8 / 4.1 / 4.8 N m at 11.1 / 12 / 14.8 V (2.1 / 2.3 / 2.7 A);
    # no-load 43 / 46 / 57 rpm; 82 g; 12-bit encoder; Current Limit 0 ~ 1,193 (default 1,193);
    # Position P Gain default 800
    "XM430-W350": DynamixelDatasheet(
        "XM430-W350", X_PROTOCOL2, 353.5, (11.1, 12.0, 14.8), (3.8, 4.1, 4.8),
        (43 * RPM, 46 * RPM, 57 * RPM), 0.082, _MX28_ROTOR_KG_M2 * 353.5**2,
        limit_register_max=1193, default_limit=1193, default_p_gain=800,
        stall_current_a=(2.1, 2.3, 2.7), limit_a_per_unit=2.69e-3,
        **_friction("XM430-W350"),
    ),
    # xm540-w270.md: 272.5:1; stall 10.0 / 10.6 / 12.9 N m at 11.1 / 12 / 14.8 V (4.2 / 4.4 /
    # 5.5 A, 2.381 / 2.409 / 2.345 N m/A); no-load 28 / 30 / 37 rpm; 165 g; Current Limit
    # 0 ~ 2,047 (default 2,047); Position P Gain default 800
    "XM540-W270": DynamixelDatasheet(
        "XM540-W270", X_PROTOCOL2, 272.5, (11.1, 12.0, 14.8), (10.0, 10.6, 12.9),
        (28 * RPM, 30 * RPM, 37 * RPM), 0.165, _MX106_ROTOR_KG_M2 * 272.5**2,
        limit_register_max=2047, default_limit=2047, default_p_gain=800,
        stall_current_a=(4.2, 4.4, 5.5), limit_a_per_unit=2.69e-3,
        **_friction("XM540-W270"),
    ),
    # xh540-v270.md: 272.5:1; stall 9.2 N m at 24 V (2.4 A, 3.833 N m/A); no-load 34 rpm; 24 V
    # only; 165 g; Current Limit 0 ~ 2,047 (default 2,047); Position P Gain default 800
    "XH540-V270": DynamixelDatasheet(
        "XH540-V270", X_PROTOCOL2, 272.5, (24.0,), (9.2,), (34 * RPM,), 0.165,
        _MX106_ROTOR_KG_M2 * 272.5**2, nominal_supply_v=24.0,
        limit_register_max=2047, default_limit=2047, default_p_gain=800,
        stall_current_a=(2.4,), torque_constant_nm_per_a=3.833, limit_a_per_unit=2.69e-3,
        **_friction("XH540-V270"),
    ),
    # --- P, protocol 2.0 ------------------------------------------------------------------------
    # ph54-100-s500-r.md: 501.923:1; 1,003,846 pulse/rev; 24 V; no-load 33.3 rpm at 1.13 A;
    # continuous 25.3 N m at 29.2 rpm and 5.5 A; 740 g; Current Limit 0 ~ 15,900 mA; Position P
    # Gain default 502. Default limit: the continuous current 5,500 mA (the cap = the continuous
    # torque; a modelling choice: the factory default 15,900 mA allows 85 N m for short times).
    "PH54-100-S500-R": DynamixelDatasheet(
        "PH54-100-S500-R", P_PROTOCOL2, 501.923, (24.0,), (_line_stall_nm(33.3, 29.2, 25.3),),
        (33.3 * RPM,), 0.740, 1.0e-6 * 501.923**2, pulses_per_rev=1_003_846,
        nominal_supply_v=24.0, limit_register_max=15_900, default_limit=5_500,
        default_p_gain=502, torque_constant_nm_per_a=25.3 / (5.5 - 1.13),
        no_load_current_a=1.13, limit_a_per_unit=1.0e-3, continuous_torque_nm=25.3,
        **_friction("PH54-100-S500-R"),
    ),
    # ph54-200-s500-r.md: 501.923:1; 1,003,846 pulse/rev; 24 V; no-load 33.1 rpm at 1.65 A;
    # continuous 44.7 N m at 29.0 rpm and 9.3 A; 855 g; Current Limit 0 ~ 22,740 mA; Position P
    # Gain default 314. Default limit: the continuous current 9,300 mA (as above).
    "PH54-200-S500-R": DynamixelDatasheet(
        "PH54-200-S500-R", P_PROTOCOL2, 501.923, (24.0,), (_line_stall_nm(33.1, 29.0, 44.7),),
        (33.1 * RPM,), 0.855, 2.0e-6 * 501.923**2, pulses_per_rev=1_003_846,
        nominal_supply_v=24.0, limit_register_max=22_740, default_limit=9_300,
        default_p_gain=314, torque_constant_nm_per_a=44.7 / (9.3 - 1.65),
        no_load_current_a=1.65, limit_a_per_unit=1.0e-3, continuous_torque_nm=44.7,
        **_friction("PH54-200-S500-R"),
    ),
}  # fmt: skip

# The MX series' protocol-1.0 conventions, as the rest of sea-arm names them
TICKS_PER_REV = 4096  # MX 12-bit contactless absolute encoder (e-manual): 0.088 deg/count
REGISTER_FULL_SCALE = MX_PROTOCOL1.output_full_scale
