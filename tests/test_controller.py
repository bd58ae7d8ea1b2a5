"""The hybrid controller as a pure step function, without PyBullet."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sea_arm.control.hybrid import (
    ControlInputError,
    HybridInputs,
    HybridParams,
    HybridState,
    hybrid_step,
)

DT = 0.01  # [s]
KS = 3.78  # [N m/rad]
LOWER, UPPER = math.radians(-30), math.radians(210)


def params(**changes) -> HybridParams:
    base = dict(tau0_nm=0.2, lower_rad=LOWER, upper_rad=UPPER, spring_stiffness_nm_per_rad=KS)
    base.update(changes)
    return HybridParams(**base)


def step(p, s, tau, reference=1.0, arm=1.0):
    return hybrid_step(p, s, HybridInputs(reference, 0.0, arm, tau, 0.0), DT)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_switches_exactly_above_tau0(sign):
    p = params()
    command, _ = step(p, HybridState(), sign * 0.2)
    assert not command.compensating  # |tau| = tau0: nominal (eq. 3: tau <= tau0)
    command, _ = step(p, HybridState(), sign * math.nextafter(0.2, 1.0))
    assert command.compensating


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_reference_shifts_in_the_direction_of_the_push(sign):
    p = params()
    state = HybridState()
    for _ in range(10):
        command, state = step(p, state, sign * 0.5)
    assert sign * (command.reference_modified_rad - 1.0) > 0
    # bounded by the servo's speed
    assert abs(command.reference_modified_rad - 1.0) <= p.max_rate_rad_s * 10 * DT + 1e-12


def test_sea_pid_and_rigid_never_switch():
    for mode in ("sea-pid", "rigid"):
        command, _ = step(params(mode=mode), HybridState(), 5.0)
        assert not command.compensating


def test_returns_to_the_original_reference():
    p = params()
    state = HybridState()
    for _ in range(30):
        _, state = step(p, state, 0.6)
    assert state.offset_rad > 0.05
    for _ in range(500):  # 5 s = 10 recovery time constants
        command, state = step(p, state, 0.0)
    assert abs(command.reference_modified_rad - 1.0) < 1e-3
    # gradual: no step larger than the speed bound
    state2 = state._replace(offset_rad=0.5)
    command, _ = step(p, state2, 0.0)
    assert 0.5 - (command.reference_modified_rad - 1.0) <= p.max_rate_rad_s * DT + 1e-12


def test_hysteresis_and_dwell():
    p = params(hysteresis_nm=0.05, min_dwell_s=0.05)
    state = HybridState(time_in_mode_s=1.0)
    command, state = step(p, state, 0.3)
    assert command.compensating
    command, state = step(p, state, 0.18)  # inside the band, and within the dwell
    assert command.compensating
    for _ in range(10):
        command, state = step(p, state, 0.18)
    assert command.compensating  # still above tau0 - hysteresis
    command, state = step(p, state, 0.14)
    assert not command.compensating


def test_passive_deflection_is_not_fought_below_threshold():
    """Below tau0 the PID sees the arm minus tau/Ks: a push moves the arm only by the spring."""
    p = params()
    tau = 0.15
    command, _ = step(p, HybridState(), tau, reference=1.0, arm=1.0 + tau / KS)
    assert command.goal_rad == pytest.approx(1.0)
    assert command.reference_modified_rad == 1.0


finite = st.floats(min_value=-50, max_value=50, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(finite, finite, finite, finite), min_size=1, max_size=80))
def test_modified_reference_never_leaves_the_limits(sequence):
    p = params()
    state = HybridState()
    for reference, velocity, arm, tau in sequence:
        command, state = hybrid_step(p, state, HybridInputs(reference, velocity, arm, tau, 0.0), DT)
        assert LOWER <= command.reference_modified_rad <= UPPER
        assert math.isfinite(command.goal_rad) and math.isfinite(state.integral_rad_s)


@pytest.mark.parametrize("field", HybridInputs._fields)
def test_nan_input_is_refused(field):
    values = dict(
        reference_rad=1.0,
        reference_velocity_rad_s=0.0,
        arm_angle_rad=1.0,
        tau_interaction_nm=0.0,
        feedforward_rad=0.0,
    )
    values[field] = math.nan
    with pytest.raises(ControlInputError, match=field):
        hybrid_step(params(), HybridState(), HybridInputs(**values), DT)


@pytest.mark.parametrize("tau0", [0.0, -0.1, math.nan])
def test_bad_threshold_is_refused(tau0):
    with pytest.raises(ControlInputError, match="tau0_nm"):
        params(tau0_nm=tau0)


def test_the_deflection_guard_yields_before_the_design_deflection():
    """Nobody pushing (estimate 0) but the spring 9.5 deg deflected past a 9 deg guard: the
    reference moves with the deflection, at full speed; inside the guard nothing happens."""
    guarded = HybridParams(tau0_nm=0.2, lower_rad=-3.0, upper_rad=3.0,
                           spring_stiffness_nm_per_rad=3.78,
                           guard_deflection_rad=math.radians(9.0))  # fmt: skip
    inputs = HybridInputs(0.0, 0.0, 0.0, 0.0, 0.0, math.radians(9.5))
    command, state = hybrid_step(guarded, HybridState(), inputs, DT)
    assert command.compensating and state.offset_rad == pytest.approx(guarded.max_rate_rad_s * DT)
    inside = inputs._replace(spring_deflection_rad=math.radians(8.5))
    command, state = hybrid_step(guarded, HybridState(), inside, DT)
    assert not command.compensating and state.offset_rad == 0.0
    negative = inputs._replace(spring_deflection_rad=-math.radians(9.5))
    assert hybrid_step(guarded, HybridState(), negative, DT)[1].offset_rad < 0.0


def test_the_guard_drives_the_servo_from_its_measured_angle_and_lets_go_with_hysteresis():
    """With a lead, the guard's goal is the measured motor angle plus the lead in the direction
    of the deflection (the servo yields with its full torque), the modified reference follows the
    motor, and the guard stays on until the deflection is back under the release level."""
    guarded = HybridParams(tau0_nm=0.2, lower_rad=-3.0, upper_rad=3.0,
                           spring_stiffness_nm_per_rad=3.78,
                           guard_deflection_rad=math.radians(9.0),
                           guard_lead_rad=math.radians(8.0),
                           guard_release_rad=math.radians(7.0))  # fmt: skip
    deflection, motor = -math.radians(9.5), 0.5
    inputs = HybridInputs(0.6, 0.0, motor + deflection, 0.0, 0.1, deflection)
    command, state = hybrid_step(guarded, HybridState(), inputs, DT)
    assert state.guarding and command.compensating
    assert command.goal_rad == pytest.approx(motor - math.radians(8.0))
    assert command.reference_modified_rad == pytest.approx(motor - 0.1)
    between = inputs._replace(spring_deflection_rad=-math.radians(8.0))
    command, held = hybrid_step(guarded, state, between, DT)
    assert held.guarding  # 8 deg: under the guard level, above the release
    assert not hybrid_step(guarded, HybridState(), between, DT)[1].guarding  # not yet engaged
    released = inputs._replace(spring_deflection_rad=-math.radians(6.5))
    command, state = hybrid_step(guarded, held, released, DT)
    assert not state.guarding
    # once released, the lead is gone: the goal is the modified reference, the feedforward and
    # the PID's small correction
    assert abs(command.goal_rad - (command.reference_modified_rad + 0.1)) < math.radians(1.0)
