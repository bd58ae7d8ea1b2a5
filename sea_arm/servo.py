"""Dynamixel MX servo in position (joint) mode.

Per physics step, from the goal position (ticks) and the present position:

.. math::

    e &= g - p \\quad [\\text{ticks}] \\\\
    d &= \\mathrm{clip}\\big((K_p e + K_i \\textstyle\\int e\\,dt + K_d \\dot e)
         / 1023,\\ -1, 1\\big) \\\\
    \\tau &= \\mathrm{clip}\\big(\\tau_{stall}\\,(d - \\omega/\\omega_0),
         \\ \\pm \\tau_{stall} L/1023\\big)

with the protocol 1.0 gains :math:`K_p = P/8`, :math:`K_i = I\\cdot1000/2048` [1/s],
:math:`K_d = D\\cdot4/1000` [s] (ROBOTIS e-manual), the duty :math:`d` normalised by the register
full scale 1023 (our assumption: the e-manual gives the gains, not the output scale), the DC
motor's torque-speed line through the stall torque :math:`\\tau_{stall}` and no-load speed
:math:`\\omega_0` at the supply voltage, and the Torque Limit register :math:`L` capping the
output torque (the e-manual: "1023 means 100 % of maximum torque"). When a load exceeds the cap,
the output is back-driven. The goal is clamped to the joint's angle limits and quantised to 4096
ticks per revolution, as the firmware does.
"""

from __future__ import annotations

import math

from .config import ServoConfig
from .presets import DYNAMIXEL, REGISTER_FULL_SCALE, TICKS_PER_REV

TICKS_PER_RAD = TICKS_PER_REV / (2.0 * math.pi)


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
    )

    def __init__(
        self, cfg: ServoConfig, lower_rad: float, upper_rad: float, quantised: bool, dt_s: float
    ):
        """``dt_s``: period of the internal loop, the physics step [s]."""
        self.model = cfg.model
        self.dt_s = dt_s
        self.stall_torque_nm, self.no_load_speed_rad_s = DYNAMIXEL[cfg.model].at_supply(
            cfg.supply_v
        )
        self.max_torque_nm = self.stall_torque_nm * cfg.torque_limit / REGISTER_FULL_SCALE
        self.kp = cfg.p_gain / 8.0
        self.ki = cfg.i_gain * 1000.0 / 2048.0
        self.kd = cfg.d_gain * 4.0 / 1000.0
        self.lower_rad, self.upper_rad = lower_rad, upper_rad
        self.quantised = quantised
        self.goal_ticks = 0.0
        self.integral = 0.0
        self.last_error = 0.0
        duty_per_rad = self.kp * TICKS_PER_RAD / REGISTER_FULL_SCALE
        # small-error holding stiffness of the P loop [N m/rad]
        self.stiffness_nm_per_rad = self.stall_torque_nm * duty_per_rad
        # first-order time constant of the unloaded P loop, 1 / (omega_0 K_p') [s]
        self.time_constant_s = 1.0 / (self.no_load_speed_rad_s * duty_per_rad)
        # the position error at which the P loop reaches the Torque Limit cap at rest [rad]
        self.cap_error_rad = (
            self.max_torque_nm / self.stiffness_nm_per_rad if duty_per_rad > 0 else 0.0
        )

    def to_ticks(self, angle_rad: float) -> float:
        ticks = angle_rad * TICKS_PER_RAD
        return float(round(ticks)) if self.quantised else ticks

    def set_goal(self, angle_rad: float) -> float:
        """Write the Goal Position register; returns the goal actually held [rad]."""
        angle_rad = min(max(angle_rad, self.lower_rad), self.upper_rad)
        self.goal_ticks = self.to_ticks(angle_rad)
        return self.goal_ticks / TICKS_PER_RAD

    def reset(self, goal_rad: float) -> None:
        self.set_goal(goal_rad)
        self.integral = 0.0
        self.last_error = 0.0

    def torque(self, position_rad: float, velocity_rad_s: float) -> float:
        """Output torque [N m] over the next ``dt_s`` at the present position [rad] and speed
        [rad/s]."""
        ticks = position_rad * TICKS_PER_RAD
        error = self.goal_ticks - (round(ticks) if self.quantised else ticks)
        pid = self.kp * error
        if self.ki:
            self.integral += error * self.dt_s
            pid += self.ki * self.integral
        if self.kd:
            pid += self.kd * (error - self.last_error) / self.dt_s
        self.last_error = error
        duty = pid / REGISTER_FULL_SCALE
        duty = 1.0 if duty > 1.0 else (-1.0 if duty < -1.0 else duty)
        tau = self.stall_torque_nm * (duty - velocity_rad_s / self.no_load_speed_rad_s)
        cap = self.max_torque_nm
        return cap if tau > cap else (-cap if tau < -cap else tau)

    def static_error_rad(self, load_torque_nm: float) -> float:
        """Position error at which the P loop holds ``load_torque_nm`` [rad] (unsaturated)."""
        return load_torque_nm / self.stiffness_nm_per_rad
