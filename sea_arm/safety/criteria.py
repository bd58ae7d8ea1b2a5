"""The safety criteria every person's handshake must meet with the hybrid controller: no servo
overload, no spring past its design deflection, contact within ISO/TS 15066, a return to the
gesture, no false switch, no NaN."""

from __future__ import annotations

# The safety criteria every person's handshake must meet with the hybrid controller
RECOVERY_LIMIT_S = 3.0  # back within 2 cm of the nominal gesture this soon after the release [s]
TUG_CASE_MIN_N = 2.0  # a person who pulls at least this hard is a "tug case" [N]


def verdict(metrics: dict) -> list[str]:
    """The criteria a run fails (empty: safe)."""
    failures = []
    if any(metrics["servo_overload"].values()):
        failures.append("servo overload")
    for name, peak in metrics["peak_spring_deflection_deg"].items():
        if peak > metrics["design_deflection_deg"][name]:
            failures.append(f"{name} spring beyond its design deflection ({peak:.1f} deg)")
    if not metrics["iso15066"]["within_limits"]:
        failures.append("contact force over the ISO/TS 15066 limit")
    recovery = recovery_failure(metrics)
    if recovery:
        failures.append(recovery)
    if sum(metrics["false_switches"].values()):
        failures.append(f"false switches {metrics['false_switches']}")
    if metrics["any_nan"]:
        failures.append("NaN in the log")
    return failures


def recovery_failure(metrics: dict) -> str | None:
    """Why the run fails the return-to-the-gesture criterion (None: it passes). A run that ends
    before :data:`RECOVERY_LIMIT_S` after the release with the palm still off the gesture says
    how long it looked, not that the arm never came back."""
    recovery = metrics["recovery_time_s"]
    if recovery is not None and recovery <= RECOVERY_LIMIT_S:
        return None
    observed = metrics.get("observed_after_release_s")
    if recovery is None and observed is not None and observed < RECOVERY_LIMIT_S:
        return (
            f"no return to the gesture in the {observed:.2f} s the run went on after the "
            f"release (the limit is {RECOVERY_LIMIT_S:g} s: a longer scenario.rest_s decides)"
        )
    return f"no return to the gesture within {RECOVERY_LIMIT_S:g} s ({recovery})"


def peak_servo_load(metrics: dict) -> float:
    """The largest peak servo torque as a fraction of that servo's maximum torque [-]."""
    return max(
        metrics["peak_servo_torque_nm"][n] / metrics["servo_max_torque_nm"][n]
        for n in metrics["peak_servo_torque_nm"]
    )
