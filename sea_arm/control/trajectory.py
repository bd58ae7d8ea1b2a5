"""Smooth references: minimum-jerk segments between joint-space waypoints."""

from __future__ import annotations

from dataclasses import dataclass


def minimum_jerk(s: float) -> tuple[float, float]:
    """Minimum-jerk blend ``10 s^3 - 15 s^4 + 6 s^5`` and its derivative at ``s`` in [0, 1]."""
    if s <= 0.0:
        return 0.0, 0.0
    if s >= 1.0:
        return 1.0, 0.0
    s2 = s * s
    return s2 * s * (10.0 - 15.0 * s + 6.0 * s2), 30.0 * s2 * (1.0 - s) ** 2


@dataclass(frozen=True)
class Segment:
    start_s: float  # [s]
    duration_s: float  # [s]; the target is held after it
    start: dict[str, float]  # joint angles [rad]
    target: dict[str, float]


class WaypointTrajectory:
    """Piecewise minimum-jerk reference through joint-space waypoints, each followed by a hold."""

    def __init__(self, start: dict[str, float], moves: list[tuple[dict[str, float], float, float]]):
        """``moves``: (target angles [rad], move duration [s], hold duration [s]) in order."""
        self.segments: list[Segment] = []
        t, current = 0.0, dict(start)
        for target, move_s, hold_s in moves:
            self.segments.append(Segment(t, move_s, current, dict(target)))
            t += move_s + hold_s
            current = dict(target)
        self.duration_s = t
        self.start = dict(start)

    def __call__(self, time_s: float) -> tuple[dict[str, float], dict[str, float]]:
        segment = None
        for seg in self.segments:
            if time_s >= seg.start_s:
                segment = seg
        if segment is None:
            return dict(self.start), dict.fromkeys(self.start, 0.0)
        s = (time_s - segment.start_s) / segment.duration_s
        blend, rate = minimum_jerk(s)
        refs, vels = {}, {}
        for name, goal in segment.target.items():
            begin = segment.start.get(name, goal)
            refs[name] = begin + blend * (goal - begin)
            vels[name] = rate * (goal - begin) / segment.duration_s
        return refs, vels
