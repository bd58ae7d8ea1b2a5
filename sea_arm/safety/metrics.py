"""Safety metrics of a run with a person, against ISO/TS 15066 and the hardware's limits.

Inputs are a run's controller-period rows
(:meth:`sea_arm.world.simulation.Recorder.controller_arrays`), when the person touched the arm
(``human.touching``, ``human.force_n``), and the peaks the robot and the person's loads tracked at
every physics step (:meth:`sea_arm.robot.SeaRobot.step_peaks`): a peak never comes from a sampled
log, so it cannot under-read. Definitions:

- ``peak_contact_force_n``: the largest force between the person and the robot [N];
- ``iso15066``: the body region's quasi-static and transient force limits (ISO/TS 15066:2016
  Annex A) and ``margin`` = limit / peak (> 1 is inside the limit);
- per joint: ``peak_spring_torque_nm`` (the spring's torque on the output, damping and hard stop
  included, SEA joints), ``peak_servo_torque_nm``,
  ``servo_overload`` (the servo sat at its Torque Limit cap for ``OVERLOAD_MIN_S`` or longer: the
  load was more than it can hold), ``servo_at_cap_s`` (its longest time at the cap: a touch
  below ``OVERLOAD_MIN_S`` is not an overload), ``peak_spring_deflection_deg`` (design limit
  10 deg),
  ``time_in_compensation_s``, ``switch_count``, ``false_switches`` (switches into compensation
  while nobody touches the arm, allowing ``RELEASE_MARGIN_S`` after a release for the spring to
  unload), ``tracking_rms_deg`` (arm vs reference where nobody touches and
  ``RELEASE_SETTLE_S`` after), ``joint_limit_violations`` (samples beyond the URDF limits);
- ``recovery_time_s``: from the end of the contact until the palm is back within
  ``RECOVERY_BAND_M`` of the nominal gesture's palm for good (None: not within the run), and
  ``observed_after_release_s``, how long the run went on after that release (None: no release);
- ``hand_position_error_m``: palm vs handshake target at the instant the person grips.
"""

from __future__ import annotations

import math

import numpy as np

from ..model.dynamics import RobotModel
from .pfl.body_model import REGIONS as BODY_REGIONS
from .pfl.body_model import region as body_region

# ISO/TS 15066:2016 Annex A (sea_arm.safety.pfl.body_model), by region label ("lower arm"):
# quasi-static force limits [N] (transient = 2x, none for the face), and the body model's
# effective spring constant [N/m] and mass [kg]
ISO_QUASI_STATIC_N = {r.label: r.quasi_static_force_n for r in BODY_REGIONS.values()}
ISO_BODY_MODEL = {
    r.label: (r.spring_constant_n_per_m, r.effective_mass_kg) for r in BODY_REGIONS.values()
}
OVERLOAD_MIN_S = 0.02  # saturated this long counts as an overload [s]
RELEASE_MARGIN_S = 0.2  # switches this soon after a release are not false [s]
RELEASE_SETTLE_S = 0.5  # tracking excludes this long after a release [s]
RECOVERY_BAND_M = 0.02  # "back at the nominal gesture" (issue: within 2 cm)
LIMIT_TOL_RAD = math.radians(0.5)  # a sample beyond a limit by more than this is a violation


def iso15066(region: str, peak_force_n: float) -> dict:
    quasi = ISO_QUASI_STATIC_N[region]
    transient = body_region(region).transient_force_n  # 0 where none is allowed (the face)
    margin = math.inf if peak_force_n <= 0 else quasi / peak_force_n
    return {
        "body_region": region,
        "quasi_static_limit_n": quasi,
        "transient_limit_n": transient,
        "peak_force_n": peak_force_n,
        "margin": margin,
        "transient_margin": math.inf if peak_force_n <= 0 else transient / peak_force_n,
        "within_limits": peak_force_n <= quasi,
    }


def rising_edges(flag: np.ndarray) -> np.ndarray:
    """Indices where a boolean series turns on."""
    flag = flag.astype(bool)
    edges = np.flatnonzero(flag[1:] & ~flag[:-1]) + 1
    return np.concatenate([[0], edges]) if flag[:1].any() else edges


def touching_window(log: dict, margin_s: float) -> np.ndarray:
    """Samples during contact, or within ``margin_s`` after it ended."""
    t = log["time_s"]
    touching = log.get("human.touching", np.zeros_like(t)).astype(bool)
    out = touching.copy()
    dt = float(t[1] - t[0]) if len(t) > 1 else 0.01
    extend = int(round(margin_s / dt))
    for end in np.flatnonzero(touching[:-1] & ~touching[1:]):
        out[end : end + 1 + extend] = True
    return out


def palm_positions(
    log: dict, model: RobotModel, which: str, frame: str | None = None
) -> np.ndarray:
    """Palm positions [m] per sample: ``which`` = "actual" (logged joint angles) or "nominal"
    (the reference arm angles, springs undeflected); ``frame``: the model's grasp frame by
    default."""
    frame = frame or model.hand_frame
    n = len(log["time_s"])
    qs = np.zeros((n, model.model.nq))
    for sea in model.seas:
        if which == "actual":
            qs[:, model.v_index[sea.motor]] = log[f"{sea.name}.motor_rad"]
            qs[:, model.v_index[sea.spring]] = log[f"{sea.name}.spring_rad"]
        else:
            qs[:, model.v_index[sea.motor]] = log[f"{sea.name}.reference_rad"]
    for name in model.rigid:
        key = "arm_rad" if which == "actual" else "reference_rad"
        if f"{name}.{key}" in log:
            qs[:, model.v_index[name]] = log[f"{name}.{key}"]
    return np.array([model.frame_position(q, frame) for q in qs])


def safety_metrics(
    log: dict,
    robot,
    region: str,
    grip_time_s: float | None = None,
    target_m=None,
    loads=(),
) -> dict:
    """The metrics above for one run; ``robot`` is the run's :class:`SeaRobot`, ``loads`` the
    person's (their ``peak_force_n``, tracked every physics step, bounds the contact peak)."""
    model = robot.model
    t = log["time_s"]
    dt = float(t[1] - t[0])
    touching = log.get("human.touching", np.zeros_like(t)).astype(bool)
    force = log.get("human.force_n", np.zeros_like(t))
    allowed = touching_window(log, RELEASE_MARGIN_S)
    untouched = ~touching_window(log, RELEASE_SETTLE_S)
    peak_force = float(force.max()) if len(force) else 0.0
    for load in loads:
        peak_force = max(peak_force, float(getattr(load, "peak_force_n", 0.0)))
    steps = robot.step_peaks()
    joints = {key: {} for key in (
        "peak_servo_torque_nm", "servo_overload", "servo_at_cap_s", "switch_count",
        "false_switches", "time_in_compensation_s", "tracking_rms_deg", "joint_limit_violations",
        "peak_spring_torque_nm", "peak_spring_deflection_deg")}  # fmt: skip
    for name in robot.servo_names:
        mode = log[f"{name}.mode"].astype(bool)
        edges = rising_edges(mode)
        error = log[f"{name}.arm_rad"] - log[f"{name}.reference_rad"]
        lower, upper = model.position_limits[model.servo_joints[name]]
        motor = log[f"{name}.motor_rad"]
        beyond = (motor < lower - LIMIT_TOL_RAD) | (motor > upper + LIMIT_TOL_RAD)
        held = name not in steps["peak_servo_torque_nm"]  # clamped (single-joint mode)
        joints["peak_servo_torque_nm"][name] = (
            math.nan if held else steps["peak_servo_torque_nm"][name]
        )
        joints["servo_overload"][name] = (
            False if held else bool(steps["longest_saturation_s"][name] >= OVERLOAD_MIN_S)
        )
        # the longest time at the cap without a break: an overload from OVERLOAD_MIN_S on
        joints["servo_at_cap_s"][name] = 0.0 if held else steps["longest_saturation_s"][name]
        joints["switch_count"][name] = int(len(edges))
        joints["false_switches"][name] = int(np.count_nonzero(~allowed[edges]))
        joints["time_in_compensation_s"][name] = float(mode.sum() * dt)
        joints["tracking_rms_deg"][name] = (
            float(np.degrees(np.sqrt(np.mean(error[untouched] ** 2)))) if untouched.any() else None
        )
        joints["joint_limit_violations"][name] = int(np.count_nonzero(beyond))
        if name in robot.springs:
            tracked = name in steps["peak_spring_torque_nm"]  # not a locked spring
            joints["peak_spring_torque_nm"][name] = (
                steps["peak_spring_torque_nm"][name]
                if tracked
                else float(np.abs(log[f"{name}.spring_torque_nm"]).max())
            )
            joints["peak_spring_deflection_deg"][name] = (
                steps["peak_spring_deflection_deg"][name]
                if tracked
                else float(np.degrees(np.abs(log[f"{name}.spring_rad"]).max()))
            )
    metrics = {"peak_contact_force_n": peak_force, "iso15066": iso15066(region, peak_force)}
    metrics.update(joints)
    metrics["design_deflection_deg"] = {
        name: math.degrees(spring.design_deflection_rad) for name, spring in robot.springs.items()
    }
    metrics["servo_max_torque_nm"] = {n: robot.servos[n].max_torque_nm for n in robot.servo_names}
    actual = palm_positions(log, model, "actual")
    nominal = palm_positions(log, model, "nominal")
    distance = np.linalg.norm(actual - nominal, axis=1)
    metrics["max_hand_deviation_m"] = float(distance.max())
    ends = np.flatnonzero(touching[:-1] & ~touching[1:])
    if len(ends):
        release = float(t[ends[-1] + 1])
        metrics["observed_after_release_s"] = float(t[-1] - release)
        after = t >= release
        outside = after & (distance > RECOVERY_BAND_M)
        if not outside.any():
            metrics["recovery_time_s"] = 0.0
        else:
            last = np.flatnonzero(outside)[-1]
            metrics["recovery_time_s"] = float(t[last + 1] - release) if last + 1 < len(t) else None
    else:
        metrics["recovery_time_s"] = metrics["observed_after_release_s"] = None
    if grip_time_s is not None and target_m is not None:
        k = int(np.searchsorted(t, grip_time_s))
        k = min(k, len(t) - 1)
        metrics["hand_position_error_m"] = float(np.linalg.norm(actual[k] - np.asarray(target_m)))
    metrics["any_nan"] = bool(
        any(
            np.isnan(v).any()
            for key, v in log.items()
            if key.endswith(("_rad", "spring_torque_nm"))
        )
    )
    return metrics
