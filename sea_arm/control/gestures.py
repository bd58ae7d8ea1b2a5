"""Social gestures from placo inverse kinematics: ``handshake`` and ``wave``.

The IK runs on the arm URDF with a fixed base, joint limits on and the spring joints masked, so
its solution is in *arm* angles (motor + spring, eq. 2): the controllers' gravity feedforward makes
the hand, not just the motors, reach the target (sag-aware). Key poses come from IK; in between,
the references are minimum-jerk blends (smooth to the third derivative) or a sine with a
minimum-jerk envelope, and are checked against each servo's speed.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError
from ..model.dynamics import RobotModel
from .trajectory import minimum_jerk

IK_ITERATIONS = 300
IK_TOLERANCE_M = 1e-3  # a soft position task never reports failure: we check the residual
POSTURE_WEIGHT = 1e-4  # regularisation towards a natural posture (soft, small)
SPEED_FRACTION_LIMIT = 0.8  # gestures use at most 80 % of a servo's no-load speed
SPEED_CHECK_DT_S = 0.002  # time grid of the speed check [s]

Reference = Callable[[float], tuple[dict[str, float], dict[str, float]]]


class ArmIK:
    """placo position IK of the palm, in arm angles by servo name.

    ``frame``: the grasp frame (default: the model's ``hand_frame``); where the URDF has no such
    frame, the task is on ``model.hand_link`` and its target follows the palm point
    (``model.palm_m``) as the link turns. ``movable``: the servo joints the IK may move (default:
    every servo joint); the other servo joints stay at their posture. ``fixed``: {URDF joint: rad}
    of joints held elsewhere (no servo: held stiff), set there and never moved.

    Prefer :func:`shared_arm_ik`: placo never frees a ``RobotWrapper`` (about 160 KB each), so
    one solver per world leaks.
    """

    def __init__(
        self,
        model: RobotModel,
        frame: str | None = None,
        movable: tuple[str, ...] | None = None,
        fixed: dict[str, float] | None = None,
        names: tuple[str, ...] | None = None,
    ):
        import placo

        self.model = model
        self._lock = threading.Lock()  # one solve at a time: shared solvers serve every thread
        frame = frame or model.hand_frame
        self.frame = frame
        self.robot = placo.RobotWrapper(str(model.urdf_path), placo.Flags.ignore_collisions)
        frames = set(self.robot.frame_names())
        if frame in frames:
            self.link, self.point = frame, None
        else:  # a palm point on the hand link (a frame the URDF does not have)
            self.link, self.point = model.hand_link, np.asarray(model.palm_m, dtype=float)
            if self.link not in frames:
                raise ConfigError("hand.link", self.link, f"a link of {model.urdf_path.name}")
        # the servo joints a solve reports (default: every servo joint of the model)
        self.names = tuple(names) if names is not None else tuple(model.servo_joints)
        self.fixed = dict(fixed or {})
        movable = set(self.names if movable is None else movable)
        self.solver = placo.KinematicsSolver(self.robot)
        self.solver.mask_fbase(True)
        for sea in model.seas:
            self.solver.mask_dof(sea.spring)
        for name, joint in model.servo_joints.items():
            if name not in movable or name not in self.names:
                self.solver.mask_dof(joint)
        self.solver.enable_joint_limits(True)
        self.task = self.solver.add_position_task(self.link, np.zeros(3))
        self.task.configure(self.link, "soft", 1.0)
        self.posture = self.solver.add_joints_task()
        self.posture.configure("posture", "soft", POSTURE_WEIGHT)

    def solve(
        self,
        target_m,
        posture: dict[str, float],
        key: str = "scenario.target_m",
        tolerance_m: float = IK_TOLERANCE_M,
    ) -> dict[str, float]:
        """Arm angles [rad] by servo name that put the palm at ``target_m`` (world) [m], from
        ``posture`` (arm angles [rad] of every servo joint: the seed and the posture task's
        target, so that a solve does not depend on the ones before it).

        Raises:
            ConfigError: the target is not reachable within ``tolerance_m``.
        """
        missing = sorted(set(self.names) - set(posture))
        if missing:
            raise ValueError(f"IK posture without {missing}: it must give every servo joint")
        with self._lock:
            return self._solve(target_m, posture, key, tolerance_m)

    def _palm(self) -> np.ndarray:
        transform = self.robot.get_T_world_frame(self.link)
        if self.point is None:
            return transform[:3, 3]
        return transform[:3, 3] + transform[:3, :3] @ self.point

    def _solve(self, target_m, posture: dict[str, float], key: str,
               tolerance_m: float) -> dict[str, float]:  # fmt: skip
        joint_of = self.model.servo_joints
        for name in self.names:
            self.robot.set_joint(joint_of[name], posture[name])
        for sea in self.model.seas:
            self.robot.set_joint(sea.spring, 0.0)
        for joint, value in self.fixed.items():
            self.robot.set_joint(joint, value)
        self.posture.set_joints({joint_of[n]: posture[n] for n in self.names})
        target = np.asarray(target_m, dtype=float)
        self.task.target_world = target
        for _ in range(IK_ITERATIONS):
            self.robot.update_kinematics()
            if self.point is not None:  # the link's target that puts the palm point there
                rotation = self.robot.get_T_world_frame(self.link)[:3, :3]
                self.task.target_world = target - rotation @ self.point
            self.solver.solve(True)
        self.robot.update_kinematics()
        reached = self._palm()
        residual = float(np.linalg.norm(reached - target))
        if residual > tolerance_m:
            raise ConfigError(
                key,
                [round(float(v), 4) for v in target_m],
                f"a palm position the arm can reach (IK misses it by {residual * 100:.1f} cm)",
            )
        return {name: float(self.robot.get_joint(joint_of[name])) for name in self.names}


_SHARED_IK: dict[tuple, ArmIK] = {}  # by URDF file (path, mtime, size), frame and joints
_SHARED_IK_LOCK = threading.Lock()


def shared_arm_ik(
    model: RobotModel,
    frame: str | None = None,
    movable: tuple[str, ...] | None = None,
    fixed: dict[str, float] | None = None,
    names: tuple[str, ...] | None = None,
) -> ArmIK:
    """The process's one :class:`ArmIK` of ``model``'s URDF file and these arguments.

    placo 0.10.2 never frees a ``RobotWrapper`` (about 160 KB of native memory each): a solver
    per world made every environment or run leak that much. A solve sets every servo joint from
    its posture and every spring to zero, so its result does not depend on earlier solves.
    """
    path = model.urdf_path.resolve()
    stat = path.stat()
    frame = frame or model.hand_frame
    joints = (
        None if movable is None else tuple(movable),
        tuple(sorted((fixed or {}).items())),
        None if names is None else tuple(names),
    )
    key = (str(path), stat.st_mtime_ns, stat.st_size, frame, model.hand_link,
           tuple(model.palm_m), joints)  # fmt: skip
    with _SHARED_IK_LOCK:
        ik = _SHARED_IK.get(key)
        if ik is None:
            ik = _SHARED_IK[key] = ArmIK(model, frame, movable, fixed, names)
        return ik


@dataclass(frozen=True)
class Segment:
    start_s: float
    duration_s: float
    kind: str  # "move" (minimum jerk between poses) or "oscillate" (sine between two poses)
    start: dict[str, float]
    target: dict[str, float]
    frequency_hz: float = 0.0  # oscillate only
    key: str = ""  # the configuration key that sets this segment's speed (for errors)
    value: float = 0.0  # its value


class GestureTrajectory:
    """A sequence of minimum-jerk moves, holds and oscillations in arm angles [rad]."""

    def __init__(self, start: dict[str, float]):
        self.segments: list[Segment] = []
        self.current = dict(start)
        self.start = dict(start)
        self.duration_s = 0.0
        self.marks: dict[str, float] = {}  # named instants [s]

    def mark(self, name: str) -> None:
        self.marks[name] = self.duration_s

    def move(self, target: dict[str, float], duration_s: float, key: str = "") -> GestureTrajectory:
        self.segments.append(
            Segment(self.duration_s, duration_s, "move", self.current, target, 0.0, key, duration_s)
        )
        self.duration_s += duration_s
        self.current = dict(target)
        return self

    def hold(self, duration_s: float) -> GestureTrajectory:
        return self.move(self.current, duration_s)

    def oscillate(
        self,
        side_a: dict[str, float],
        side_b: dict[str, float],
        frequency_hz: float,
        cycles: int,
        key: str = "",
    ) -> GestureTrajectory:
        """Sine between two poses around the current one (their midpoint), with a minimum-jerk
        envelope over the first and the last cycle; ends where it started."""
        duration = cycles / frequency_hz
        half = {n: 0.5 * (side_b[n] - side_a[n]) for n in side_a}
        self.segments.append(
            Segment(
                self.duration_s,
                duration,
                "oscillate",
                self.current,
                half,
                frequency_hz,
                key,
                frequency_hz,
            )  # fmt: skip
        )
        self.duration_s += duration
        return self

    def __call__(self, time_s: float) -> tuple[dict[str, float], dict[str, float]]:
        segment = self.segments[0]
        for seg in self.segments:
            if time_s >= seg.start_s:
                segment = seg
        t = time_s - segment.start_s
        if segment.kind == "move":
            blend, rate = minimum_jerk(t / segment.duration_s)
            refs, vels = {}, {}
            for name, goal in segment.target.items():
                begin = segment.start[name]
                refs[name] = begin + blend * (goal - begin)
                vels[name] = rate * (goal - begin) / segment.duration_s
            return refs, vels
        period = 1.0 / segment.frequency_hz
        t = min(max(t, 0.0), segment.duration_s)
        rise, rise_rate = minimum_jerk(t / period)
        fall, fall_rate = minimum_jerk((segment.duration_s - t) / period)
        envelope, envelope_rate = rise * fall, (rise_rate * fall - rise * fall_rate) / period
        omega = 2.0 * math.pi * segment.frequency_hz
        sine, cosine = math.sin(omega * t), math.cos(omega * t)
        refs, vels = {}, {}
        for name, center in segment.start.items():
            half = segment.target.get(name, 0.0)
            refs[name] = center + half * envelope * sine
            vels[name] = half * (envelope_rate * sine + envelope * omega * cosine)
        return refs, vels

    def peak_speeds(self, segment: Segment | None = None) -> dict[str, float]:
        """Largest reference speed of each joint over ``segment`` (or the whole gesture)
        [rad/s]."""
        begin, end = (0.0, self.duration_s) if segment is None else (
            segment.start_s, segment.start_s + segment.duration_s)  # fmt: skip
        peaks = dict.fromkeys(self.start, 0.0)
        for t in np.arange(begin, end, SPEED_CHECK_DT_S):
            for name, rate in self(float(t))[1].items():
                peaks[name] = max(peaks[name], abs(rate))
        return peaks


def check_speeds(trajectory: GestureTrajectory, servos) -> dict[str, float]:
    """Refuse a gesture segment faster than the servos allow, naming the key that sets its
    speed; returns the peak speed fraction of each joint over the gesture."""
    fractions = dict.fromkeys(trajectory.start, 0.0)
    for segment in trajectory.segments:
        for name, peak in trajectory.peak_speeds(segment).items():
            fraction = peak / servos[name].no_load_speed_rad_s
            fractions[name] = max(fractions[name], fraction)
            if fraction > SPEED_FRACTION_LIMIT:
                raise ConfigError(
                    segment.key or "gesture",
                    segment.value,
                    f"too fast: {name} would need {fraction:.0%} of its servo's no-load speed "
                    f"({math.degrees(servos[name].no_load_speed_rad_s):.0f} deg/s), at most "
                    f"{SPEED_FRACTION_LIMIT:.0%}",
                )
    return fractions
