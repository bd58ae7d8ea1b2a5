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

from ..errors import ConfigError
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


PUSH_KINDS = ("force", "hand")


@dataclass
class TipPush(ExternalLoad):
    """Pushes at ``link``'s origin, perpendicular to the lever from ``joint``'s axis.

    ``kind="force"``: each push is a force source of its profile, whatever the arm does (it
    cannot be yielded away from). ``kind="hand"``: a person's hand touches the tip where it is when
    the push starts and moves along the arc by ``profile / stiffness``, pushing through its
    impedance, :math:`F = k(s_{hand} - s) - d \\dot s` (``s`` the tip's arc position), and only
    pushing (a hand does not pull): on an arm that does not give it reaches the profile, on one
    that yields it falls.
    """

    link: str
    joint: str
    pushes: list[Push]
    kind: str = "force"
    stiffness_n_per_m: float = 400.0  # the hand's endpoint stiffness (REFERENCE: 200-1000 N/m)
    damping_n_s_per_m: float = 15.0  # and damping (5-30 N s/m)
    arm_joint: str = ""  # the SEA whose arm angle the hand follows ("kind=hand")
    last_force_n: float = 0.0  # the force applied in the last step [N], signed
    peak_force_n: float = 0.0  # its largest magnitude over every step [N]
    # the last step's force vector and point of application, world [N, m] (for replays)
    last_force: tuple[float, float, float] = (0.0, 0.0, 0.0)
    last_point: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self):
        if self.kind not in PUSH_KINDS:
            raise ConfigError("scenario.push_kind", self.kind, "force or hand")
        self._contact: dict[int, float] = {}  # push index -> arm angle at its start [rad]

    def force_now(self, time_s: float) -> float:
        """The push profile at ``time_s`` [N] (the force source, or the hand's rigid-arm force)."""
        return sum(p.magnitude(time_s) for p in self.pushes)

    def _hand_force(self, sim: Simulation, time_s: float, lever_m: float) -> float:
        robot = sim.robot
        sea = robot.model.servo_joints[self.arm_joint]  # the SEA's motor joint
        indices = robot.joint_map.indices([sea, f"{self.arm_joint}_spring"])
        states = pb.getJointStates(sim.body_id, indices, physicsClientId=sim.client_id)
        angle = states[0][0] + states[1][0]
        rate = states[0][1] + states[1][1]
        total = 0.0
        for k, push in enumerate(self.pushes):
            if not push.start_s < time_s < push.end_s:
                self._contact.pop(k, None)
                continue
            start = self._contact.setdefault(k, angle)
            hand = push.magnitude(time_s) / self.stiffness_n_per_m
            force = self.stiffness_n_per_m * (hand - lever_m * (angle - start))
            force -= self.damping_n_s_per_m * lever_m * rate
            total += max(force, 0.0) if push.force_n > 0 else min(force, 0.0)
        return total

    def apply(self, sim: Simulation, time_s: float) -> None:
        if self.kind == "force":
            magnitude = self.force_now(time_s)
            self.last_force_n = magnitude
            self.peak_force_n = max(self.peak_force_n, abs(magnitude))
            if magnitude == 0.0:
                self.last_force = (0.0, 0.0, 0.0)
                return
        elif not any(p.start_s < time_s < p.end_s for p in self.pushes):
            self._contact.clear()
            self.last_force_n = 0.0
            self.last_force = (0.0, 0.0, 0.0)
            return
        cid, body = sim.client_id, sim.body_id
        _, origin, axis = joint_axis_in_world(sim, self.joint)
        link = sim.robot.joint_map.link_index[self.link]
        tip = pb.getLinkState(body, link, computeForwardKinematics=True, physicsClientId=cid)[4]
        lever = tuple(t - o for t, o in zip(tip, origin, strict=True))
        tangent = _cross(axis, lever)
        norm = math.sqrt(sum(v * v for v in tangent))
        if self.kind == "hand":
            magnitude = self._hand_force(sim, time_s, norm)
            self.last_force_n = magnitude
            self.peak_force_n = max(self.peak_force_n, abs(magnitude))
        force = tuple(magnitude * v / norm for v in tangent)
        self.last_force, self.last_point = force, tuple(tip)
        pb.applyExternalForce(body, link, force, tip, pb.WORLD_FRAME, physicsClientId=cid)

    def record(self, recorder) -> None:
        recorder.add("push_applied_force_n", self.last_force_n)
        # the push drawn in replays as the social scenarios' person is: the force at the tip
        touching = any(self.last_force)
        for axis, f, x in zip("xyz", self.last_force, self.last_point, strict=True):
            recorder.add(f"human.force_{axis}", f)
            recorder.add(f"human.point_{axis}", x)
            recorder.add(f"human.body_{axis}", x if touching else 5.0)  # parked when not pushing
        recorder.add("human.touching", float(touching))
