"""Cut a recording into what each fit reads: static holds and releases.

- a **hold** is a stretch where the hung torque and the goal stay constant for at least
  ``settle_s`` + ``MIN_WATCH_S``; after ``settle_s`` it has **held** when the servo reading moved
  less than ``HELD_DRIFT_RAD`` and **yielded** when the load carried it more than
  ``YIELD_DRIFT_RAD`` in the load's direction (anything else, a servo still settling onto a new
  goal for one: neither, and no fit uses it);
- a **release** is a hung torque of at least ``RELEASE_MIN_NM`` dropping to zero between two
  samples (a string cut, a hand letting go) after a hold that held; its ring-down lasts until
  the torque or the goal changes again, ``RING_MAX_S`` at most.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .recording import Recording

SETTLE_S = 0.2  # after a hung torque is on, the servo and the spring settle this long [s]
MIN_WATCH_S = 0.1  # a hold is read over at least this long [s]
EDGE_S = 0.02  # the servo reading at each end of the watched part: median over this [s]
HELD_DRIFT_RAD = math.radians(0.2)  # about 2 servo ticks: a held servo does not move
YIELD_DRIFT_RAD = math.radians(0.4)  # a servo creeping away under its load
RELEASE_MIN_NM = 0.05  # a release worth a ring-down (a few encoder counts on a paper spring)
RING_MAX_S = 0.6  # [s]
GOAL_TOL_RAD = 0.5 * 2.0 * math.pi / 4096  # half a servo tick: the goal did not change


@dataclass(frozen=True)
class Hold:
    """A constant-load stretch ``[start, stop)`` of samples; ``watched`` from ``watch``."""

    start: int
    watch: int  # first sample after settling
    stop: int
    torque_nm: float
    drift_rad: float  # servo reading, end of the watch minus its start
    verdict: str  # "held", "yielded" or "unclear"
    spring_mean_rad: float  # over the watched part
    servo_error_mean_rad: float  # servo reading minus goal, over the watched part


@dataclass(frozen=True)
class Release:
    """A ring-down from sample ``start`` (the first with the torque gone) to ``stop``."""

    start: int
    stop: int
    torque_before_nm: float


def _runs(values: np.ndarray, tol: np.ndarray | float) -> list[tuple[int, int]]:
    """Maximal index runs ``[a, b)`` over which ``values`` stays within ``tol`` of its start."""
    runs, start = [], 0
    for k in range(1, len(values) + 1):
        if k == len(values) or abs(values[k] - values[start]) > (
            tol if np.isscalar(tol) else tol[start]
        ):
            runs.append((start, k))
            start = k
    return runs


def torque_tolerance(torque: np.ndarray) -> float:
    """What counts as the same hung torque [N m]: 0.2 % of the largest, at least 1e-4 N m."""
    return max(1e-4, 2e-3 * float(np.max(np.abs(torque))))


def holds(rec: Recording, settle_s: float = SETTLE_S) -> list[Hold]:
    """Every constant-torque, constant-goal stretch long enough to read, judged."""
    if rec.applied_torque_nm is None:
        return []
    t, torque = rec.time_s, rec.applied_torque_nm
    tol = torque_tolerance(torque)
    edge = max(3, int(round(EDGE_S * rec.rate_hz)))
    out = []
    for a, b in _runs(torque, tol):
        for c, d in _runs(rec.goal_rad[a:b], GOAL_TOL_RAD):
            c, d = a + c, a + d
            if t[d - 1] - t[c] < settle_s + MIN_WATCH_S:
                continue
            w = int(np.searchsorted(t, t[c] + settle_s))
            if d - w < 2 * edge:
                continue
            servo = rec.servo_rad[w:d]
            drift = float(np.median(servo[-edge:]) - np.median(servo[:edge]))
            torque_c = float(np.mean(torque[c:d]))
            if abs(drift) <= HELD_DRIFT_RAD:
                verdict = "held"
            elif abs(drift) >= YIELD_DRIFT_RAD and drift * torque_c > 0 and abs(torque_c) > tol:
                verdict = "yielded"  # carried away by the load (a servo still settling onto its
                # goal, or one pushed against the load, is not a yield)
            else:
                verdict = "unclear"
            out.append(
                Hold(
                    c,
                    w,
                    d,
                    torque_c,
                    drift,
                    verdict,
                    float(np.mean(rec.spring_rad[w:d])),
                    float(np.mean(rec.servo_rad[w:d] - rec.goal_rad[w:d])),
                )
            )
    return out


def releases(rec: Recording, found_holds: list[Hold]) -> list[Release]:
    """Every sudden drop of a held torque to zero, with its ring-down span."""
    if rec.applied_torque_nm is None:
        return []
    t, torque = rec.time_s, rec.applied_torque_nm
    tol = torque_tolerance(torque)
    ends = {h.stop: h for h in found_holds if h.verdict == "held"}
    out = []
    for k in range(1, len(t)):
        before = ends.get(k)
        if before is None or abs(before.torque_nm) < RELEASE_MIN_NM or abs(torque[k]) > tol:
            continue
        stop = k + 1
        while (
            stop < len(t)
            and abs(torque[stop]) <= tol
            and t[stop] - t[k] < RING_MAX_S
            and abs(rec.goal_rad[stop] - rec.goal_rad[k]) <= GOAL_TOL_RAD
        ):
            stop += 1
        out.append(Release(k, stop, before.torque_nm))
    return out
