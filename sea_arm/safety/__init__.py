"""The safety judgement: a run's metrics, its criteria and verdict, and power and force limiting
(ISO/TS 15066) in :mod:`sea_arm.safety.pfl`."""

from .criteria import RECOVERY_LIMIT_S, TUG_CASE_MIN_N, peak_servo_load, recovery_failure, verdict
from .metrics import (
    ISO_BODY_MODEL,
    ISO_QUASI_STATIC_N,
    OVERLOAD_MIN_S,
    iso15066,
    palm_positions,
    safety_metrics,
)
from .verdict import JOINT_ROWS, Verdict, judge

__all__ = [
    "ISO_BODY_MODEL",
    "ISO_QUASI_STATIC_N",
    "JOINT_ROWS",
    "OVERLOAD_MIN_S",
    "RECOVERY_LIMIT_S",
    "TUG_CASE_MIN_N",
    "Verdict",
    "iso15066",
    "judge",
    "palm_positions",
    "peak_servo_load",
    "recovery_failure",
    "safety_metrics",
    "verdict",
]
