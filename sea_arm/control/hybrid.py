"""The paper's hybrid position controller with torque-threshold switching (section 3.5, eq. 3).

A pure step function on measurements, ``hybrid_step(params, state, inputs, dt) -> (command,
state)``, testable without PyBullet. One instance per servo joint; on an SEA joint:

- **nominal** (:math:`|\\hat\\tau_{int}| \\le \\tau_0`): a PID on the estimated arm angle
  (motor + spring, eq. 2) produces the servo's goal position. The PID's error is taken on the arm
  angle *without* the person's passive deflection :math:`\\hat\\tau_{int}/K_s`, so below the
  threshold the arm yields only by the spring's own compliance and the reference is untouched;
  the PID removes what the feedforward (gravity sag of spring and servo, servo lag) leaves.
- **torque compensation** (:math:`|\\hat\\tau_{int}| > \\tau_0`): the reference offset moves in
  the direction of the spring's deflection at :math:`k_c(|\\hat\\tau_{int}| - \\tau_0)`, bounded by
  the servo's speed, which carries the motor with the push and unloads the spring toward
  :math:`\\tau_0`. The PID integral is frozen.
- **recovery**: once back in range the offset decays as :math:`e^{-t/T_r}`, bounded by the same
  speed: the modified reference converges gradually to the original. With
  ``recovery_acceleration_rad_s2`` finite (ours: :func:`sea_arm.robot.attach.attach` sets it from
  the link's inertia) the offset's rate also changes by at most that acceleration and never exceeds
  the speed from which it can stop at zero, :math:`\\sqrt{2 a |\\text{offset}|}`: a heavy link
  returning from a yield then pulls its spring by no more than :math:`I a`, which a
  gravity-only estimate would read as a push.
- the modified reference is kept inside the joint's limits (the bench's upper limit is 210 deg).
- **deflection guard** (ours, not the paper's): the threshold bounds the *estimate* of the
  person's torque, not the spring's total deflection (gravity + person + dynamics). Whenever the
  measured deflection passes ``guard_deflection_rad`` (85 % of the design deflection by
  default), the controller compensates too, at full speed in the direction of the deflection, so
  the spring stays inside its design range: the goal leads the measured motor angle by the
  error at which the servo reaches its torque cap (``guard_lead_rad``), so the servo yields with
  all its torque rather than lagging a ramp by its P-loop time constant (68 ms for an MX-28 at
  P = 32), and the modified reference follows the motor, so the servo holds where it got to when
  the guard lets go (at ``guard_release_rad``, a hysteresis below the guard level). A deflection
  that grows faster than ``guard_rate_rad_s`` and will be past the design deflection
  ``guard_design_rad`` within ``guard_prediction_s`` (measured + rate x time) engages the guard
  at once: a servo turns round in a few tens of ms, and a hard tug with a fast shake (tugs of
  10-12 N, 5 Hz) otherwise carried the elbow past its design deflection before the guard
  engaged at the measured value. Slow growth (a sine, gravity) and growth that stays inside the
  design deflection are judged as measured.

Modes: ``sea-hybrid`` (all of the above), ``sea-pid`` (the same PID, never switching) and
``rigid`` (spring locked, PID on the servo-measured angle, no switching).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from ..errors import SeaArmError


class ControlInputError(SeaArmError):
    """A controller input is not a finite number."""


@dataclass(frozen=True)
class HybridParams:
    """One joint's controller parameters (SI; see :class:`sea_arm.config.ControllerConfig`)."""

    tau0_nm: float  # switching threshold [N m]
    lower_rad: float  # joint limits the modified reference respects [rad]
    upper_rad: float
    spring_stiffness_nm_per_rad: float | None  # None on a rigid joint
    mode: str = "sea-hybrid"
    kp: float = 0.1  # [-]
    ki_per_s: float = 0.5  # [1/s]
    kd_s: float = 0.0  # [s]
    integral_limit_rad: float = math.radians(10.0)
    compensation_gain: float = 5.0  # [rad/s per N m]
    max_rate_rad_s: float = 4.6  # bound on the offset's rate [rad/s]
    recovery_time_constant_s: float = 0.5
    # bound on the offset's acceleration while recovering [rad/s^2]; inf: the paper's exponential
    # (its speed jumps when the controller switches back)
    recovery_acceleration_rad_s2: float = math.inf
    hysteresis_nm: float = 0.0
    min_dwell_s: float = 0.0
    # deflection guard (not in the paper): yield whenever the measured spring deflection exceeds
    # this, whatever the estimate says [rad]; inf: off
    guard_deflection_rad: float = math.inf
    # while guarding, the goal leads the measured motor angle by this much in the direction of the
    # deflection (the error at which the servo's P loop reaches its torque cap at rest: it yields
    # with all the torque it has instead of lagging a rate-limited ramp by its P-loop time
    # constant), and the modified reference follows the motor
    # so the servo holds where it got to when the guard lets go [rad]; 0: ramp at max_rate_rad_s
    guard_lead_rad: float = 0.0
    # the guard lets go once the deflection is back under this [rad] (hysteresis; default: the
    # guard level itself)
    guard_release_rad: float | None = None
    # a deflection that grows at least guard_rate_rad_s fast and will be past guard_design_rad
    # this much later (measured + rate x guard_prediction_s) engages the guard at once, before
    # the servo, which needs a few tens of ms to turn round, lets it pass [s]; 0: off
    guard_prediction_s: float = 0.0
    guard_rate_rad_s: float = math.inf
    guard_design_rad: float = math.inf  # the design deflection the look-ahead keeps it under

    def __post_init__(self):
        if not (self.tau0_nm > 0.0 and math.isfinite(self.tau0_nm)):
            raise ControlInputError(f"tau0_nm={self.tau0_nm!r}: must be a finite number > 0")
        if not self.lower_rad < self.upper_rad:
            raise ControlInputError(f"limits [{self.lower_rad}, {self.upper_rad}]: lower < upper")


class HybridState(NamedTuple):
    """The controller's memory between periods [rad, rad s, s]."""

    offset_rad: float = 0.0  # modified reference minus reference
    integral_rad_s: float = 0.0
    last_error_rad: float = 0.0
    compensating: bool = False
    time_in_mode_s: float = 0.0
    guarding: bool = False  # the deflection guard is on
    offset_rate_rad_s: float = 0.0  # the offset's rate in the last period [rad/s]
    last_deflection_rad: float = math.nan  # the last period's measured deflection (nan: none)


class HybridInputs(NamedTuple):
    """One period's measurements and reference [rad, rad/s, N m]."""

    reference_rad: float  # original arm-angle reference
    reference_velocity_rad_s: float
    arm_angle_rad: float  # measured motor + spring angle (servo angle on a rigid joint)
    tau_interaction_nm: float  # estimate; 0 on a rigid joint
    feedforward_rad: float = 0.0  # goal minus arm reference that holds the reference unloaded
    spring_deflection_rad: float = 0.0  # measured spring deflection (0 on a rigid joint)


class HybridCommand(NamedTuple):
    """The servo goal [rad], the modified reference [rad] and the mode."""

    goal_rad: float  # servo goal position
    reference_modified_rad: float
    compensating: bool


def _clip(value: float, low: float, high: float) -> float:
    return low if value < low else (high if value > high else value)


def hybrid_step(
    p: HybridParams, s: HybridState, u: HybridInputs, dt: float
) -> tuple[HybridCommand, HybridState]:
    """One controller period of length ``dt`` [s]."""
    if not math.isfinite(u[0] + u[1] + u[2] + u[3] + u[4] + u[5]):  # NaN, inf propagate
        for name, value in zip(HybridInputs._fields, u, strict=True):
            if not math.isfinite(value):
                raise ControlInputError(f"{name}={value!r}: controller inputs must be finite")
    tau = u.tau_interaction_nm
    compensating = s.compensating
    deflection = u.spring_deflection_rad
    release = p.guard_deflection_rad if p.guard_release_rad is None else p.guard_release_rad
    ahead = False  # the deflection grows fast enough to pass the design deflection soon
    if p.guard_prediction_s > 0.0 and s.last_deflection_rad == s.last_deflection_rad:
        growth = (deflection - s.last_deflection_rad) / dt
        if abs(growth) >= p.guard_rate_rad_s and growth * deflection > 0.0:  # growing fast
            ahead = abs(deflection + growth * p.guard_prediction_s) > p.guard_design_rad
    guarding = p.mode == "sea-hybrid" and (
        ahead or abs(deflection) > (release if s.guarding else p.guard_deflection_rad)
    )
    if p.mode == "sea-hybrid" and s.time_in_mode_s >= p.min_dwell_s:
        if not compensating and (abs(tau) > p.tau0_nm or guarding):
            compensating = True
        elif compensating and abs(tau) <= p.tau0_nm - p.hysteresis_nm and not guarding:
            compensating = False
    elif p.mode != "sea-hybrid":
        compensating = False
    time_in_mode = 0.0 if compensating != s.compensating else s.time_in_mode_s + dt

    offset = s.offset_rad
    if compensating:
        excess = tau - math.copysign(p.tau0_nm, tau) if abs(tau) > p.tau0_nm else 0.0
        speed = _clip(p.compensation_gain * excess, -p.max_rate_rad_s, p.max_rate_rad_s)
        if guarding:  # yield at full speed in the direction of the deflection
            speed = math.copysign(p.max_rate_rad_s, deflection)
        offset += speed * dt
    elif offset != 0.0 and p.recovery_acceleration_rad_s2 == math.inf:
        step = offset * (1.0 - math.exp(-dt / p.recovery_time_constant_s))
        bound = p.max_rate_rad_s * dt
        offset -= _clip(step, -bound, bound)
    elif offset != 0.0:
        offset = _smooth_recovery(p, s, offset, dt)
    reference_modified = _clip(u.reference_rad + offset, p.lower_rad, p.upper_rad)
    offset = reference_modified - u.reference_rad
    rate = (offset - s.offset_rad) / dt

    integral, last_error = s.integral_rad_s, s.last_error_rad
    if guarding and p.guard_lead_rad > 0.0:
        motor = u.arm_angle_rad - deflection
        reference_modified = _clip(
            motor - u.feedforward_rad - p.ki_per_s * integral, p.lower_rad, p.upper_rad
        )
        offset = reference_modified - u.reference_rad
        goal = motor + math.copysign(p.guard_lead_rad, deflection)
        command = HybridCommand(goal, reference_modified, compensating)
        rate = (offset - s.offset_rad) / dt
        state = HybridState(offset, integral, last_error, compensating, time_in_mode, True, rate,
                            deflection)  # fmt: skip
        return command, state
    if compensating:
        correction = p.ki_per_s * integral  # frozen
    else:
        arm = u.arm_angle_rad
        if p.mode != "rigid" and p.spring_stiffness_nm_per_rad:
            arm -= tau / p.spring_stiffness_nm_per_rad  # the person's passive deflection
        error = reference_modified - arm
        if p.ki_per_s > 0.0:
            bound = p.integral_limit_rad / p.ki_per_s
            integral = _clip(integral + error * dt, -bound, bound)
        derivative = (error - last_error) / dt
        correction = p.kp * error + p.ki_per_s * integral + p.kd_s * derivative
        last_error = error
    goal = reference_modified + u.feedforward_rad + correction
    command = HybridCommand(goal, reference_modified, compensating)
    state = HybridState(offset, integral, last_error, compensating, time_in_mode, guarding, rate,
                        deflection)  # fmt: skip
    return command, state


def _smooth_recovery(p: HybridParams, s: HybridState, offset: float, dt: float) -> float:
    """The offset after one period of an acceleration-limited return to zero [rad]: towards the
    exponential's rate, never faster than the rate that can stop at zero."""
    accel = p.recovery_acceleration_rad_s2
    target = min(abs(offset) / p.recovery_time_constant_s, p.max_rate_rad_s,
                 math.sqrt(2.0 * accel * abs(offset)))  # fmt: skip
    target = -math.copysign(target, offset)
    # from rest when the controller switches back: the yield stops where the person let go
    last = 0.0 if s.compensating or s.guarding else s.offset_rate_rad_s
    rate = last + _clip(target - last, -accel * dt, accel * dt)
    moved = offset + rate * dt
    return 0.0 if moved * offset < 0.0 else moved
