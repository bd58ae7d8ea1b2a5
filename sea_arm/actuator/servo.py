"""Dynamixel servo in position (joint) mode, one model for every family of the catalogue.

Per physics step, from the goal position (pulses) and the present position:

.. math::

    e &= g - p \\quad [\\text{pulses}] \\\\
    d &= \\mathrm{clip}\\big((K_p e + K_i \\textstyle\\int e\\,dt + K_d \\dot e)
         / F,\\ -1, 1\\big) \\\\
    \\tau &= \\mathrm{clip}\\big(\\tau_{stall}\\,(d - \\omega/\\omega_0),
         \\ \\pm \\tau_{cap}\\big)

with the family's register conversions (:mod:`sea_arm.catalogue`): protocol 1.0 (MX)
:math:`K_p = P/8`, :math:`K_i = I\\cdot1000/2048` [1/s], :math:`K_d = D\\cdot4/1000` [s] and the
output full scale :math:`F = 1023` (our assumption: the e-manual gives the gains, not the output
scale); protocol 2.0 (X, P) :math:`K_{PP} = P/128`, :math:`K_{PI} = I/65536`,
:math:`K_{PD} = D/16` per control cycle and :math:`F` = the PWM Limit's 100 % (885 on the X
series, 2,009 on the P series). The DC motor's torque-speed line runs through the stall torque
:math:`\\tau_{stall}` and no-load speed :math:`\\omega_0` at the supply voltage; the cap
:math:`\\tau_{cap}` is the Torque Limit register's share of the stall torque (MX: "1023 means
100 % of maximum torque") or the torque of the Current Limit register's current (X, P). When a
load exceeds the cap, the output is back-driven. The goal is clamped to the joint's angle limits
and quantised to the encoder's pulses (4,096 a turn on the MX and X series, 1,003,846 on the
P series), as the firmware does.
"""

from __future__ import annotations

import dataclasses
import math

from ..catalogue.dynamixel import DYNAMIXEL, TICKS_PER_REV
from ..config.schema import ServoConfig

TICKS_PER_RAD = TICKS_PER_REV / (2.0 * math.pi)  # the MX and X series' 4096 pulses a turn
FRICTION_SMOOTHING_RAD_S = 1e-3  # the smallest speed over which friction changes sign [rad/s]


class DynamixelServo:
    """One servo's internal position loop and motor; state: the PID integral and last error."""

    __slots__ = (
        "model",
        "stall_torque_nm",
        "cap_error_rad",
        "no_load_speed_rad_s",
        "max_torque_nm",
        "kp",
        "ki",
        "kd",
        "lower_rad",
        "upper_rad",
        "quantised",
        "goal_ticks",
        "integral",
        "last_error",
        "stiffness_nm_per_rad",
        "time_constant_s",
        "dt_s",
        "ticks_per_rad",
        "resolution_rad",
        "full_scale",
        "friction",
        "coulomb_nm",
        "viscous_nm_s",
        "stribeck_nm",
        "stribeck_rad_s",
        "smoothing_rad_s",
        "load_friction",
        "backlash_rad",
        "supply_v",
        "torque_per_amp",
        "winding_ohm",
        "supply_ohm",
        "thermal_k_per_w",
        "thermal_capacity_j_per_k",
        "ambient_c",
        "temperature_c",
        "temperature_limit_c",
        "shutdown",
        "extras",
        "motor_nm",
    )

    def __init__(
        self, cfg: ServoConfig, lower_rad: float, upper_rad: float, quantised: bool, dt_s: float
    ):
        """``dt_s``: period of the internal loop, the physics step [s]."""
        sheet = DYNAMIXEL[cfg.model]
        table = sheet.table
        self.model = cfg.model
        self.dt_s = dt_s
        supply_v, torque_limit, p_gain = cfg.supply_v, cfg.torque_limit, cfg.p_gain
        # ServoConfig fills the three from the model's datasheet when they are left out
        assert supply_v is not None and torque_limit is not None and p_gain is not None
        self.stall_torque_nm, self.no_load_speed_rad_s = sheet.at_supply(supply_v)
        self.max_torque_nm = sheet.torque_cap_nm(supply_v, torque_limit)
        self.kp = p_gain * table.p_per_register
        self.ki = cfg.i_gain * table.i_per_register
        self.kd = cfg.d_gain * table.d_per_register
        self.full_scale = float(table.output_full_scale)
        self.ticks_per_rad = sheet.pulses_per_rad
        self.resolution_rad = 2.0 * math.pi / sheet.pulses_per_rev  # one encoder pulse [rad]
        self.lower_rad, self.upper_rad = lower_rad, upper_rad
        self.quantised = quantised
        self.goal_ticks = 0.0
        self.integral = 0.0
        self.last_error = 0.0
        duty_per_rad = self.kp * self.ticks_per_rad / self.full_scale
        # small-error holding stiffness of the P loop [N m/rad]
        self.stiffness_nm_per_rad = self.stall_torque_nm * duty_per_rad
        # first-order time constant of the unloaded P loop, 1 / (omega_0 K_p') [s]
        self.time_constant_s = 1.0 / (self.no_load_speed_rad_s * duty_per_rad)
        self.coulomb_nm = cfg.coulomb_friction_nm
        self.viscous_nm_s = cfg.viscous_friction_nm_s_per_rad
        self.stribeck_nm = cfg.stribeck_friction_nm
        self.load_friction = cfg.load_friction_ratio
        self.stribeck_rad_s = cfg.stribeck_velocity_rad_s
        self.friction = bool(
            self.coulomb_nm or self.viscous_nm_s or self.stribeck_nm or self.load_friction
        )
        # the gear train's dead band between rotor and horn [rad]: acted out by the joint's
        # model (SeaRobot, LumpedSea), which knows the horn; the loop reads the horn
        self.backlash_rad = math.radians(cfg.backlash_deg)
        # the supply's internal resistance, the winding's and the first-order winding temperature
        self.supply_v = supply_v
        self.winding_ohm = sheet.winding_resistance_ohm(supply_v)
        self.torque_per_amp = self.stall_torque_nm * self.winding_ohm / supply_v  # k_t [N m/A]
        self.supply_ohm = cfg.supply_resistance_ohm
        self.thermal_k_per_w = cfg.winding_thermal_resistance_k_per_w
        self.thermal_capacity_j_per_k = (
            cfg.winding_thermal_time_constant_s / self.thermal_k_per_w
            if self.thermal_k_per_w > 0
            else 0.0
        )
        self.ambient_c = self.temperature_c = cfg.ambient_temperature_c
        assert cfg.temperature_limit_c is not None  # ServoConfig fills it from the datasheet
        self.temperature_limit_c: float = cfg.temperature_limit_c
        self.shutdown = False  # the overheat shutdown: torque off until the model is rebuilt
        if self.supply_ohm > 0 and not math.isfinite(self.winding_ohm):
            raise ValueError(f"{cfg.model}: no stall current to size the supply's sag from")
        self.extras = bool(self.supply_ohm > 0 or self.thermal_k_per_w > 0)
        self.motor_nm = 0.0
        # the sign of the speed, smoothed over this speed: tanh(w / w_s) makes the breakaway
        # torque a slope (T_c + T_s) / w_s at rest, kept under J / dt so the explicit step stays
        # stable on the rotor's reflected inertia J (the stick phase becomes a slow creep)
        self.smoothing_rad_s = max(
            FRICTION_SMOOTHING_RAD_S,
            (self.coulomb_nm + self.stribeck_nm + self.load_friction * self.max_torque_nm)
            * dt_s
            / max(sheet.armature_kg_m2, 1e-9),
        )
        # the position error at which the P loop reaches the torque cap at rest [rad]
        self.cap_error_rad = (
            self.max_torque_nm / self.stiffness_nm_per_rad if duty_per_rad > 0 else 0.0
        )

    def to_ticks(self, angle_rad: float) -> float:
        ticks = angle_rad * self.ticks_per_rad
        return float(round(ticks)) if self.quantised else ticks

    def set_goal(self, angle_rad: float) -> float:
        """Write the Goal Position register; returns the goal actually held [rad]."""
        angle_rad = min(max(angle_rad, self.lower_rad), self.upper_rad)
        self.goal_ticks = self.to_ticks(angle_rad)
        return self.goal_ticks / self.ticks_per_rad

    def goal_rad(self) -> float:
        """The Goal Position register's angle [rad]."""
        return self.goal_ticks / self.ticks_per_rad

    def reset(self, goal_rad: float) -> None:
        self.set_goal(goal_rad)
        self.integral = 0.0
        self.last_error = 0.0

    def horn_rad(self, motor_rad: float, deflection_rad: float) -> float:
        """The horn's angle [rad] with the rotor side of the gear train at ``motor_rad`` and the
        spring deflected by ``deflection_rad`` from it (arm minus rotor): inside the dead band
        the (massless) horn goes where the spring leaves it, with the arm."""
        half = 0.5 * self.backlash_rad
        return motor_rad + (half if deflection_rad > half else
                            (-half if deflection_rad < -half else deflection_rad))  # fmt: skip

    def torque(self, position_rad: float, velocity_rad_s: float) -> float:
        """Output torque [N m] over the next ``dt_s`` at the present position [rad] and speed
        [rad/s]."""
        ticks = position_rad * self.ticks_per_rad
        error = self.goal_ticks - (round(ticks) if self.quantised else ticks)
        pid = self.kp * error
        if self.ki:
            self.integral += error * self.dt_s
            pid += self.ki * self.integral
        if self.kd:
            pid += self.kd * (error - self.last_error) / self.dt_s
        self.last_error = error
        duty = pid / self.full_scale
        duty = 1.0 if duty > 1.0 else (-1.0 if duty < -1.0 else duty)
        tau = self.stall_torque_nm * (duty - velocity_rad_s / self.no_load_speed_rad_s)
        cap = self.max_torque_nm
        if self.extras:
            tau, cap = self._sag_and_heat(tau, cap, duty)
        tau = cap if tau > cap else (-cap if tau < -cap else tau)
        if self.friction:
            self.motor_nm = tau  # the motor's, against its cap (the gear train's friction apart)
            if self.stribeck_nm or self.load_friction:
                tau -= self.friction_nm(velocity_rad_s, tau)
            else:  # Coulomb and viscous: friction_nm's law, inline (the per-step cost)
                tau -= (self.coulomb_nm * math.tanh(velocity_rad_s / self.smoothing_rad_s)
                        + self.viscous_nm_s * velocity_rad_s)  # fmt: skip
        return tau

    def _sag_and_heat(self, tau: float, cap: float, duty: float) -> tuple[float, float]:
        """The torque-speed line and the cap with the supply sagging under the current, and the
        winding's temperature over the step (its shutdown takes the torque off).

        With the supply's resistance :math:`R_s` in front of the PWM bridge and the winding's
        :math:`R_m`, the bus sags to :math:`V_b = V - R_s d I`, the motor current being
        :math:`I = (d V_b - k_e \\omega)/R_m`: the line scales by :math:`1/(1 + (R_s/R_m) d^2)`
        and the cap (a share of the stall torque at the bus voltage) by :math:`V_b/V`."""
        if self.shutdown:
            return 0.0, 0.0
        if self.supply_ohm > 0.0:
            tau /= 1.0 + self.supply_ohm / self.winding_ohm * duty * duty
            current = abs(tau) / self.torque_per_amp
            cap *= max(0.0, 1.0 - self.supply_ohm * abs(duty) * current / self.supply_v)
        if self.thermal_k_per_w > 0.0:
            current = min(abs(tau), cap) / self.torque_per_amp
            heat_w = current * current * self.winding_ohm
            loss_w = (self.temperature_c - self.ambient_c) / self.thermal_k_per_w
            self.temperature_c += self.dt_s * (heat_w - loss_w) / self.thermal_capacity_j_per_k
            if self.temperature_c >= self.temperature_limit_c:
                self.shutdown = True  # the firmware's overheating alarm: Torque Enable off
        return tau, cap

    def friction_nm(self, velocity_rad_s: float, drive_nm: float = 0.0) -> float:
        """The gear train's friction torque at the output [N m], opposing ``velocity_rad_s``:
        (T_c + mu |tau| + T_s exp(-(w / w_s)^2)) tanh(w / w_e) + b w (Coulomb T_c, the
        load-dependent share mu of the motor's torque ``drive_nm``, Stribeck excess T_s over
        w_s, viscous b; w_e the smoothing speed)."""
        w = velocity_rad_s
        level = self.coulomb_nm
        if self.load_friction:
            level += self.load_friction * abs(drive_nm)
        if self.stribeck_nm:
            level += self.stribeck_nm * math.exp(-((w / self.stribeck_rad_s) ** 2))
        return level * math.tanh(w / self.smoothing_rad_s) + self.viscous_nm_s * w

    def static_error_rad(self, load_torque_nm: float) -> float:
        """Position error at which the P loop holds ``load_torque_nm`` [rad] (unsaturated)."""
        return load_torque_nm / self.stiffness_nm_per_rad


def plant_servo_config(cfg: ServoConfig, plant) -> ServoConfig:
    """The servo as the hardware has it: ``cfg`` with the ``plant`` table's servo factors
    (:class:`~sea_arm.config.schema.PlantConfig`): the published friction where asked for and
    none is set, friction scaled, backlash added, the supply
    sagging ``supply_drop_v`` more at the stall current (its resistance, drop / stall current).
    The torque cap's ``servo_torque_scale`` is applied to the built servo (SeaRobot)."""
    changes: dict = {}
    own = (cfg.coulomb_friction_nm or cfg.viscous_friction_nm_s_per_rad or
           cfg.stribeck_friction_nm or cfg.load_friction_ratio)  # fmt: skip
    if plant.published_friction and not own:
        sheet = DYNAMIXEL[cfg.model]
        cfg = dataclasses.replace(
            cfg,
            coulomb_friction_nm=sheet.coulomb_friction_nm,
            viscous_friction_nm_s_per_rad=sheet.viscous_friction_nm_s_per_rad,
        )
    if plant.friction_scale != 1.0:
        scale = plant.friction_scale
        changes.update(
            coulomb_friction_nm=cfg.coulomb_friction_nm * scale,
            viscous_friction_nm_s_per_rad=cfg.viscous_friction_nm_s_per_rad * scale,
            stribeck_friction_nm=cfg.stribeck_friction_nm * scale,
            load_friction_ratio=min(cfg.load_friction_ratio * scale, 0.99),
        )
    if plant.backlash_deg:
        changes["backlash_deg"] = cfg.backlash_deg + plant.backlash_deg
    if plant.supply_drop_v:
        sheet = DYNAMIXEL[cfg.model]
        assert cfg.supply_v is not None  # ServoConfig fills it from the datasheet
        stall_current_a = cfg.supply_v / sheet.winding_resistance_ohm(cfg.supply_v)
        changes["supply_resistance_ohm"] = (
            cfg.supply_resistance_ohm + plant.supply_drop_v / stall_current_a
        )
    return dataclasses.replace(cfg, **changes) if changes else cfg
