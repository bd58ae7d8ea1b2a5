"""Parametrised pushes at a link: rise, hold, release; magnitude, direction, timing; seeded jitter.

A push is a force at the origin of a link's frame (the bench's tip), perpendicular to the arm in
the plane of its joint: positive pushes the joint in its positive direction. Its magnitude rises
linearly over ``rise_s``, holds for ``hold_s`` and falls back to zero over ``release_s``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pybullet as pb

from .errors import ConfigError
from .simulation import ExternalLoad, Simulation, _cross, joint_axis_in_world


@dataclass(frozen=True)
class Push:
    start_s: float  # [s]
    rise_s: float  # [s]
    hold_s: float  # [s]
    release_s: float  # [s]
    force_n: float  # signed magnitude [N]; the sign is the direction

    @property
    def end_s(self) -> float:
        return self.start_s + self.rise_s + self.hold_s + self.release_s

    def magnitude(self, time_s: float) -> float:
        t = time_s - self.start_s
        if t <= 0.0 or time_s >= self.end_s:
            return 0.0
        if t < self.rise_s:
            return self.force_n * t / self.rise_s
        t -= self.rise_s
        if t < self.hold_s:
            return self.force_n
        t -= self.hold_s
        return self.force_n * (1.0 - t / self.release_s)


def pushes_from_lists(
    key: str,
    start_s,
    rise_s,
    hold_s,
    release_s,
    force_n,
    rng: np.random.Generator | None = None,
    timing_jitter_s: float = 0.0,
    force_jitter_fraction: float = 0.0,
) -> list[Push]:
    """Pushes from the parallel lists of a scenario's configuration, with seeded jitter."""
    lengths = {len(start_s), len(rise_s), len(hold_s), len(release_s), len(force_n)}
    if len(lengths) != 1:
        raise ConfigError(f"{key}.push_*", [len(v) for v in (start_s, rise_s, hold_s,
                          release_s, force_n)], "lists of equal length")  # fmt: skip
    pushes = []
    for k, values in enumerate(zip(start_s, rise_s, hold_s, release_s, force_n, strict=True)):
        start, rise, hold, release, force = values
        for name, value in (("rise_s", rise), ("release_s", release)):
            if not value > 0:
                raise ConfigError(f"{key}.push_{name}[{k}]", value, "must be > 0")
        if hold < 0:
            raise ConfigError(f"{key}.push_hold_s[{k}]", hold, "must be >= 0")
        if rng is not None:
            start += float(rng.uniform(-timing_jitter_s, timing_jitter_s))
            force *= 1.0 + float(rng.uniform(-force_jitter_fraction, force_jitter_fraction))
        pushes.append(Push(max(0.0, start), rise, hold, release, force))
    return pushes


@dataclass
class TipPush(ExternalLoad):
    """Pushes at ``link``'s origin, perpendicular to the lever from ``joint``'s axis."""

    link: str
    joint: str
    pushes: list[Push]

    def force_now(self, time_s: float) -> float:
        return sum(p.magnitude(time_s) for p in self.pushes)

    def apply(self, sim: Simulation, time_s: float) -> None:
        magnitude = self.force_now(time_s)
        if magnitude == 0.0:
            return
        cid, body = sim.client_id, sim.body_id
        _, origin, axis = joint_axis_in_world(sim, self.joint)
        link = sim.robot.joint_map.link_index[self.link]
        tip = pb.getLinkState(body, link, computeForwardKinematics=True, physicsClientId=cid)[4]
        lever = tuple(t - o for t, o in zip(tip, origin, strict=True))
        tangent = _cross(axis, lever)
        norm = math.sqrt(sum(v * v for v in tangent))
        force = tuple(magnitude * v / norm for v in tangent)
        pb.applyExternalForce(body, link, force, tip, pb.WORLD_FRAME, physicsClientId=cid)
