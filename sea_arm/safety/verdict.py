"""A run's safety verdict, per joint, from its ``metrics.json`` and ``config.toml``.

Criteria (each run is judged on those its metrics have):

- **servo**: no servo sat at its Torque Limit cap for ``OVERLOAD_MIN_S`` or longer (the load was
  more than it can hold); the peak servo torque is also given as a fraction of the cap;
- **spring**: no spring past its design deflection (paper Table 2: 10°);
- **contact**: the peak contact force inside the body region's ISO/TS 15066 limits;
- **gesture** (handshakes): back on the gesture within ``RECOVERY_LIMIT_S`` after the release, and
  no switch into compensation while nobody touches the arm;
- **numerics**: no NaN in the log;
- **pfl** (social scenarios, :mod:`sea_arm.safety.pfl`): for every body region the scenario can
meet,
  no outer point of the arm faster than the ISO/TS 15066 permissible transient speed at its
  effective mass (a region where no transient contact is allowed, the face, always fails), and
  the run's contact within its region's force, energy and pressure limits;
- **clamp** (``elbow-fold``): the force of an SEA closing on a body part, and the pressure of
  its sharpest surface on each of the part's areas, inside ISO/TS 15066's quasi-static limits.

Bench metrics are scalars of one joint; arm metrics are tables by joint: both become
``{joint: {metric: value}}``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from ..config.schema import servo_max_torque_nm
from .criteria import recovery_failure
from .metrics import OVERLOAD_MIN_S

JOINT_ROWS = (  # (metric key, label with unit)
    ("servo_load", "peak servo torque / cap [-]"),
    ("peak_servo_torque_nm", "peak servo torque [N m]"),
    ("servo_max_torque_nm", "servo cap (Torque Limit) [N m]"),
    ("servo_at_cap_s", f"time at the cap [s] (a touch; an overload from {OVERLOAD_MIN_S:g} s)"),
    ("servo_overload", f"servo overload (at the cap >= {OVERLOAD_MIN_S * 1000:g} ms)"),
    ("peak_spring_deflection_deg", "peak spring deflection [deg]"),
    ("design_deflection_deg", "design deflection [deg]"),
    ("deflection_fraction", "peak deflection / design [-]"),
    ("peak_spring_torque_nm", "peak spring torque [N m]"),
    ("tau0_nm", "threshold tau0 [N m]"),
    ("switch_count", "switches into compensation"),
    ("false_switches", "false switches (nobody touching)"),
    ("time_in_compensation_s", "time in compensation [s]"),
    ("tracking_rms_deg", "tracking RMS, untouched [deg]"),
)


@dataclass
class Verdict:
    safe: bool
    failures: list[str]  # one sentence per failed criterion
    joints: dict[str, dict] = field(default_factory=dict)  # {joint: {metric: value}}
    checked: list[str] = field(default_factory=list)  # the criteria this run was judged on


def _servo_cap(config: dict, joint: str) -> float | None:
    servo = config.get("servos", {}).get(joint)
    if not servo:
        return None
    scale = config.get("plant", {}).get("servo_torque_scale", 1.0)
    return scale * servo_max_torque_nm(servo["model"], servo["supply_v"], servo["torque_limit"])


def per_joint(metrics: dict, config: dict) -> dict[str, dict]:
    """``{joint: {metric: value}}`` with the servo load and deflection fraction added."""
    joints: dict[str, dict] = {}
    if isinstance(metrics.get("peak_servo_torque_nm"), dict):
        for key, _ in JOINT_ROWS:
            table = metrics.get(key)
            if isinstance(table, dict):
                for joint, value in table.items():
                    joints.setdefault(joint, {})[key] = value
    elif "peak_servo_torque_nm" in metrics or isinstance(
        metrics.get("peak_spring_deflection_deg"), (int, float)
    ):  # a bench run: one joint, scalar metrics (on hardware: no torque, the deflection)
        joint = metrics.get("joint") or next(iter(config.get("servos", {"bench": 0})))
        row = {key: metrics[key] for key, _ in JOINT_ROWS if key in metrics}
        if "longest_saturation_s" in metrics:
            row["servo_overload"] = metrics["longest_saturation_s"] >= OVERLOAD_MIN_S
        spring = config.get("springs", {}).get(joint, {})
        if "design_deflection_deg" in spring:
            row["design_deflection_deg"] = spring["design_deflection_deg"]
        joints[joint] = row
    for joint, row in joints.items():
        cap = row.get("servo_max_torque_nm") or _servo_cap(config, joint)
        if cap:
            row["servo_max_torque_nm"] = cap
        torque = row.get("peak_servo_torque_nm")
        if cap and isinstance(torque, (int, float)) and math.isfinite(torque):
            row["servo_load"] = torque / cap
        spring = config.get("springs", {}).get(joint)
        if spring:
            row.setdefault("design_deflection_deg", spring.get("design_deflection_deg"))
            row["tau0_nm"] = spring.get("tau0_nm")
        peak, design = row.get("peak_spring_deflection_deg"), row.get("design_deflection_deg")
        if isinstance(peak, (int, float)) and design:
            row["deflection_fraction"] = peak / design
    return joints


def judge(metrics: dict, config: dict) -> Verdict:
    """The verdict of one run (``config``: its ``config.toml`` as a dict)."""
    joints = per_joint(metrics, config)
    failures, checked = [], []
    if joints:
        checked += ["servo", "spring"]
    for joint, row in joints.items():
        if row.get("servo_overload"):
            failures.append(f"{joint} servo overload (load {row.get('servo_load', math.nan):.2f} "
                            "of its cap)")  # fmt: skip
        fraction = row.get("deflection_fraction")
        if fraction is not None and fraction > 1.0:
            failures.append(
                f"{joint} spring past its design deflection "
                f"({row['peak_spring_deflection_deg']:.1f} > {row['design_deflection_deg']:g} deg)"
            )
        if row.get("false_switches"):
            failures.append(f"{joint}: {row['false_switches']} false switches")
    iso = metrics.get("iso15066")
    if isinstance(iso, dict):
        checked.append("contact")
        if not iso.get("within_limits", True):
            failures.append(
                f"contact force {iso.get('peak_force_n', math.nan):.0f} N over the ISO/TS 15066 "
                f"{iso.get('body_region', '')} limit"
            )
    touched = (metrics.get("peak_contact_force_n") or 0.0) > 0.0
    if "recovery_time_s" in metrics and "gesture_marks_s" in metrics and touched:
        # (a gesture nobody touched has nothing to recover from)
        checked.append("gesture")
        recovery = recovery_failure(metrics)
        if recovery:
            failures.append(recovery)
    if "any_nan" in metrics:
        checked.append("numerics")
        if metrics["any_nan"]:
            failures.append("NaN in the log")
    pfl = metrics.get("pfl")
    if isinstance(pfl, dict):
        checked.append("pfl")
        failures += pfl_failures(pfl)
    clamp = metrics.get("clamp")
    if isinstance(clamp, dict):
        checked.append("clamp")
        failures += clamp_failures(clamp)
    return Verdict(not failures, failures, joints, checked)


def pfl_failures(pfl: dict) -> list[str]:
    """One sentence per failed power-and-force-limiting criterion of a ``pfl`` table."""
    failures = []
    for name in pfl.get("regions_judged", []):
        row = pfl.get("by_region", {}).get(name, {})
        if row.get("pass", False):
            continue
        label = name.replace("_", " ")
        if not row.get("transient_contact_allowed", True):
            failures.append(f"{label}: no transient contact allowed (ISO/TS 15066), and the "
                            "gesture can meet it")  # fmt: skip
            continue
        margin = row.get("min_margin_m_s")
        text = f"{label}: faster than the ISO/TS 15066 permissible speed"
        if margin is not None:
            text += (f" by {-margin:.2f} m/s at {row.get('time_s', math.nan):.2f} s "
                     f"({row.get('link', '?')})")  # fmt: skip
        if row.get("speed_scale"):
            text += f"; {row['speed_scale']:.2f}x the gesture's speed would comply"
        failures.append(text)
    contact = pfl.get("contact")
    if isinstance(contact, dict) and not contact.get("pass", True):
        failures.append(
            f"{contact.get('region', '').replace('_', ' ')} contact over its ISO/TS 15066 "
            f"{contact.get('kind', '')} limits (force {contact.get('peak_force_n', math.nan):.0f}"
            f" N, energy {contact.get('energy_j', math.nan):.3g} J, pressure "
            f"{contact.get('pressure_n_per_cm2', math.nan):.0f} N/cm2)"
        )
    return failures


def clamp_failures(clamp: dict) -> list[str]:
    """The clamping case against ISO/TS 15066's quasi-static limits (force, pressure per area)."""
    region = clamp.get("region", "").replace("_", " ")
    failures = []
    if clamp.get("peak_force_n", 0.0) > clamp.get("quasi_static_limit_n", math.inf):
        failures.append(
            f"clamping a {region}: {clamp['peak_force_n']:.0f} N over its quasi-static limit "
            f"{clamp['quasi_static_limit_n']:.0f} N ({clamp.get('time_above_limit_s', 0.0):.2f} s "
            "above it)"
        )
    for check in clamp.get("pressure_by_area", []):
        if not check.get("pass", True):
            failures.append(
                f"clamping the {check['area'].replace('_', ' ')}: "
                f"{check['pressure_n_per_cm2']:.0f} N/cm2 from the {check['surface']} over its "
                f"quasi-static limit {check['pressure_limit_n_per_cm2']:.0f}"
            )
    return failures
