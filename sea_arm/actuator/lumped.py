"""One SEA on a fixed axis as two lumped inertias: PyBullet-free physics for small loops.

The servo's rotor (its reflected inertia :math:`J_m`) and the output link (:math:`J_o` about the
joint axis) turn about the same axis, joined by the spring:

.. math::

    J_m \\ddot\\theta_m &= \\tau_{servo}(\\theta_m, \\dot\\theta_m) - \\tau_s \\\\
    J_o \\ddot\\theta_a &= \\tau_s - g(\\theta_a) + \\tau_{ext}, \\qquad
    \\tau_s = \\tau_{spring}(\\theta_a - \\theta_m, \\dot\\theta_a - \\dot\\theta_m)

with :math:`\\theta_a = \\theta_m + \\theta_s` the arm angle (paper eq. 2), the servo and spring
torques of :class:`~sea_arm.actuator.servo.DynamixelServo` and
:class:`~sea_arm.actuator.spring.SpringModel` (:math:`\\tau_s` the spring's torque on the output),
:math:`g` the output's gravity torque and :math:`\\tau_{ext}` a torque applied to the output (hung
masses, a push). Both axes being one, the kinetic energy is :math:`\\tfrac12 J_m\\dot\\theta_m^2 +
\\tfrac12 J_o\\dot\\theta_a^2`: no coupling term, so this is exact for the bench and the rig, whose
single link turns about a fixed axis. Integrated like PyBullet (torques from the state at the start
of the step, semi-implicit Euler); the motor stops dead at its joint limits as PyBullet's limit
constraint does.

Used by ``sea-arm identify`` (the model of a fitted recording) and by the emulated Dynamixel bus
(:mod:`sea_arm.hardware.emulator`), where it is the hardware.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from .servo import DynamixelServo
from .spring import SpringModel


def sinusoidal_gravity(model, spring_joint: str) -> Callable[[float], float]:
    """The gravity torque on a single link about a fixed horizontal axis as a function of its
    angle, :math:`g(\\theta) = a\\sin\\theta + b\\cos\\theta` [N m], with ``a`` and ``b`` taken
    from the Pinocchio ``model`` (a :class:`~sea_arm.model.RobotModel`) at 90 deg and 0."""
    v = model.v_index[spring_joint]
    a = float(model.gravity(model.q_from_dict({spring_joint: math.pi / 2}))[v])
    b = float(model.gravity(model.q_from_dict({}))[v])
    if a == 0.0 and b == 0.0:
        return lambda angle_rad: 0.0
    return lambda angle_rad: a * math.sin(angle_rad) + b * math.cos(angle_rad)


class LumpedSea:
    """The two-inertia SEA; state in SI: ``motor_rad``, ``motor_rad_s``, ``arm_rad``,
    ``arm_rad_s``.

    Args:
        servo: the servo (its goal is set from outside, :meth:`DynamixelServo.set_goal`).
        spring: the spring as the hardware has it.
        motor_inertia_kg_m2: the rotor's reflected inertia plus the hub's.
        output_inertia_kg_m2: the output link about the joint axis.
        gravity_nm: the output's gravity torque at an arm angle [rad -> N m] (None: none).
        motor_limits_rad: the servo joint's travel [rad].
    """

    def __init__(
        self,
        servo: DynamixelServo,
        spring: SpringModel,
        motor_inertia_kg_m2: float,
        output_inertia_kg_m2: float,
        gravity_nm: Callable[[float], float] | None = None,
        motor_limits_rad: tuple[float, float] = (-math.inf, math.inf),
    ):
        if not (motor_inertia_kg_m2 > 0.0 and output_inertia_kg_m2 > 0.0):
            raise ValueError("LumpedSea: inertias must be > 0")
        self.servo, self.spring = servo, spring
        self.motor_inertia_kg_m2 = motor_inertia_kg_m2
        self.output_inertia_kg_m2 = output_inertia_kg_m2
        self.gravity_nm = gravity_nm
        self.motor_limits_rad = motor_limits_rad
        self.motor_rad = self.motor_rad_s = self.arm_rad = self.arm_rad_s = 0.0
        self.servo_torque_nm = 0.0  # the last step's, for logs [N m]
        self.half_backlash_rad = 0.5 * servo.backlash_rad

    def reset(self, motor_rad: float, arm_rad: float) -> None:
        """At rest at these angles [rad]: the horn at ``motor_rad`` (with backlash, the rotor
        half the dead band behind it, on the spring's loaded side)."""
        half = self.half_backlash_rad
        if half and arm_rad != motor_rad:
            side = 1.0 if arm_rad > motor_rad else -1.0
            motor_rad -= side * half
        self.motor_rad, self.arm_rad = motor_rad, arm_rad
        self.motor_rad_s = self.arm_rad_s = 0.0

    def _through_gear(self, motor: float, arm: float) -> tuple[float, float]:
        """The horn's angle and the spring's deflection [rad] with the rotor at ``motor`` and
        the arm at ``arm``: a massless horn inside the gear train's dead band goes with the
        spring's end (SeaRobot's backlash model)."""
        d = arm - motor
        half = self.half_backlash_rad
        if d > half:
            return motor + half, d - half
        if d < -half:
            return motor - half, d + half
        return arm, 0.0

    @property
    def deflection_rad(self) -> float:
        """The spring's deflection, what the spring encoder reads (arm minus horn) [rad]."""
        return self._through_gear(self.motor_rad, self.arm_rad)[1]

    @property
    def horn_rad(self) -> float:
        """The horn's angle, what the servo's encoder reads [rad]."""
        return self._through_gear(self.motor_rad, self.arm_rad)[0]

    def step(self, dt_s: float, external_nm: float = 0.0) -> None:
        """Advance ``dt_s`` [s] with ``external_nm`` [N m] on the output."""
        motor, motor_rate = self.motor_rad, self.motor_rad_s
        arm, arm_rate = self.arm_rad, self.arm_rad_s
        if self.half_backlash_rad:
            horn, deflection = self._through_gear(motor, arm)
            rate = arm_rate - motor_rate
            tau_spring = self.spring.torque(deflection, rate) if deflection else 0.0
            tau_servo = self.servo.torque(horn, motor_rate)
        else:
            tau_spring = self.spring.torque(arm - motor, arm_rate - motor_rate)
            tau_servo = self.servo.torque(motor, motor_rate)
        self.servo_torque_nm = tau_servo
        tau_out = tau_spring + external_nm
        if self.gravity_nm is not None:
            tau_out -= self.gravity_nm(arm)
        motor_rate += dt_s * (tau_servo - tau_spring) / self.motor_inertia_kg_m2
        arm_rate += dt_s * tau_out / self.output_inertia_kg_m2
        motor += dt_s * motor_rate
        arm += dt_s * arm_rate
        low, high = self.motor_limits_rad
        if motor < low or motor > high:  # the limit stops the motor; the output carries on
            motor, motor_rate = (low if motor < low else high), 0.0
        self.motor_rad, self.motor_rad_s = motor, motor_rate
        self.arm_rad, self.arm_rad_s = arm, arm_rate
