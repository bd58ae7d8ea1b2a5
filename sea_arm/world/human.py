"""Human-like disturbances: a person's hand coupled to the robot, and a person's arm bumping it.

- :class:`HandCoupling` (*grasp*, *shake*, *tug*, *hold*): the person's hand follows its own
  trajectory and is coupled to a point of the robot by a spring-damper (the human hand's endpoint
  impedance), faded in and out by grasp and release ramps, plus an optional pull profile:

  .. math:: F = w(t)\\,[K (p_h - p) + D (\\dot p_h - \\dot p)] + w(t)\\,F_{tug}(t)

  with :math:`w` the grasp weight (0 to 1), :math:`p_h` the person's hand, :math:`p` the robot's
  point. The person grips where the robot's point is when the grasp starts.
- :class:`BumpBody` (*bump*): a capsule with the ISO/TS 15066 effective mass of a body region
  moves into the robot; the contact force is read from PyBullet's contact points.

Both log what they do (``human.*`` columns) for the safety metrics.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import pybullet as pb

from .simulation import ExternalLoad, Simulation

Vector = tuple[float, float, float]
ZERO = (0.0, 0.0, 0.0)


def ramp_weight(time_s: float, start_s: float, end_s: float, grasp_s: float, release_s: float):
    """Grasp weight: 0 before ``start_s``, rising linearly over ``grasp_s``, 1, falling over
    ``release_s`` to 0 at ``end_s``."""
    if time_s <= start_s or time_s >= end_s:
        return 0.0
    return min(1.0, (time_s - start_s) / grasp_s, (end_s - time_s) / release_s)


def point_state(sim: Simulation, link: str, offset_m: Vector) -> tuple[Vector, Vector]:
    """World position [m] and velocity [m/s] of a point fixed in ``link``'s URDF frame."""
    state = pb.getLinkState(
        sim.body_id,
        sim.robot.joint_map.link_index[link],
        computeLinkVelocity=True,
        computeForwardKinematics=True,
        physicsClientId=sim.client_id,
    )
    frame = state[4]
    if offset_m[0] == 0.0 and offset_m[1] == 0.0 and offset_m[2] == 0.0:
        point = frame  # the frame's origin (every handshake grips there)
    else:
        rot = pb.getMatrixFromQuaternion(state[5])
        point = tuple(frame[r] + sum(rot[3 * r + c] * offset_m[c] for c in range(3))
                      for r in range(3))  # fmt: skip
    (cx, cy, cz), (vx, vy, vz), (wx, wy, wz) = state[0], state[6], state[7]
    lx, ly, lz = point[0] - cx, point[1] - cy, point[2] - cz  # v = v_com + omega x lever
    return point, (vx + (wy * lz - wz * ly), vy + (wz * lx - wx * lz), vz + (wx * ly - wy * lx))


@dataclass
class HandCoupling(ExternalLoad):
    """A person holding a point of the robot through their hand's impedance.

    Args:
        link, offset_m: the robot point held: ``offset_m`` in ``link``'s URDF frame.
        start_s, end_s: grasp begins and the release ends [s].
        grasp_s, release_s: ramp durations [s].
        stiffness_n_per_m, damping_n_s_per_m: the hand's endpoint impedance.
        motion_m: the person's hand displacement from the grasp point, ``t -> (offset, velocity)``
            in world axes [m, m/s] (a shake, or zero to hold still).
        tug_n: an extra pull, ``t -> force`` in world axes [N].
    """

    link: str
    offset_m: Vector
    start_s: float
    end_s: float
    grasp_s: float
    release_s: float
    stiffness_n_per_m: float
    damping_n_s_per_m: float
    motion_m: Callable[[float], tuple[Vector, Vector]] = lambda t: (ZERO, ZERO)
    tug_n: Callable[[float], Vector] = lambda t: ZERO
    grasp_point: Vector | None = None
    last_force: Vector = ZERO
    last_weight: float = 0.0
    last_point: Vector = ZERO  # where the force acts on the robot [m]
    last_hand: Vector = ZERO  # the person's hand [m]
    peak_force_n: float = 0.0  # the largest force on the robot over every physics step [N]

    def force(self, time_s: float, point: Vector, velocity: Vector) -> Vector:
        """The force on the robot [N] with its point at ``point`` moving at ``velocity``."""
        weight = ramp_weight(time_s, self.start_s, self.end_s, self.grasp_s, self.release_s)
        self.last_weight = weight
        if weight == 0.0:
            return ZERO
        if self.grasp_point is None:
            self.grasp_point = point
        (ox, oy, oz), (rx, ry, rz) = self.motion_m(time_s)
        gx, gy, gz = self.grasp_point
        self.last_point = point
        self.last_hand = (gx + ox, gy + oy, gz + oz)
        fx, fy, fz = self.tug_n(time_s)
        k, d = self.stiffness_n_per_m, self.damping_n_s_per_m
        return (
            weight * (k * (gx + ox - point[0]) + d * (rx - velocity[0]) + fx),
            weight * (k * (gy + oy - point[1]) + d * (ry - velocity[1]) + fy),
            weight * (k * (gz + oz - point[2]) + d * (rz - velocity[2]) + fz),
        )

    def apply(self, sim: Simulation, time_s: float) -> None:
        if not self.start_s <= time_s <= self.end_s:
            self.last_force, self.last_weight = ZERO, 0.0
            return
        point, velocity = point_state(sim, self.link, self.offset_m)
        force = self.force(time_s, point, velocity)
        self.last_force = force
        magnitude = math.sqrt(force[0] * force[0] + force[1] * force[1] + force[2] * force[2])
        if magnitude > self.peak_force_n:
            self.peak_force_n = magnitude
        if force != ZERO:
            index = sim.robot.joint_map.link_index[self.link]
            pb.applyExternalForce(
                sim.body_id, index, force, point, pb.WORLD_FRAME, physicsClientId=sim.client_id
            )

    def record(self, recorder) -> None:
        recorder.add("human.force_n", math.sqrt(sum(f * f for f in self.last_force)))
        recorder.add("human.touching", float(self.last_weight > 0.0))
        _record_vectors(recorder, self.last_force, self.last_point, self.last_hand)


VECTOR_KEYS = tuple(f"human.{name}_{axis}" for name in ("force", "point", "body") for axis in "xyz")


def _record_vectors(recorder, force: Vector, point: Vector, body: Vector) -> None:
    """Force on the robot [N], its point of application and the person's hand or body [m]."""
    recorder.add_all(VECTOR_KEYS, (*force, *point, *body))


def shake_motion(start_s: float, duration_s: float, frequency_hz: float, amplitude_m: float):
    """The person's vertical shake: a sine with a one-period minimum-jerk envelope at each end."""
    from ..control.trajectory import minimum_jerk

    omega = 2.0 * math.pi * frequency_hz
    period = 1.0 / frequency_hz

    def motion(time_s: float) -> tuple[Vector, Vector]:
        t = time_s - start_s
        if t <= 0.0 or t >= duration_s:
            return ZERO, ZERO
        rise, rise_rate = minimum_jerk(t / period)
        fall, fall_rate = minimum_jerk((duration_s - t) / period)
        envelope = rise * fall
        envelope_rate = (rise_rate * fall - rise * fall_rate) / period
        z = amplitude_m * envelope * math.sin(omega * t)
        vz = amplitude_m * (
            envelope_rate * math.sin(omega * t) + envelope * omega * math.cos(omega * t)
        )
        return (0.0, 0.0, z), (0.0, 0.0, vz)

    return motion


def pull_profile(start_s: float, rise_s: float, hold_s: float, release_s: float, force: Vector):
    """A trapezoidal pull [N]: rise, hold, release."""
    fx, fy, fz = force

    def tug(time_s: float) -> Vector:
        t = time_s - start_s
        if t <= 0.0 or t >= rise_s + hold_s + release_s:
            return ZERO
        scale = min(1.0, t / rise_s, (rise_s + hold_s + release_s - t) / release_s)
        return (scale * fx, scale * fy, scale * fz)

    return tug


HAND_TUG_RATE_STEP_S = 1e-4  # central difference of the tug profile's rate [s]


def hand_tug(motion, tug_n, stiffness_n_per_m: float):
    """The person's hand motion with a tug made by the hand: the hand moves by
    ``tug_n(t) / stiffness`` on top of ``motion``, so the pull reaches ``tug_n`` on an arm that
    does not give, and less on one that yields."""
    h = HAND_TUG_RATE_STEP_S

    k = stiffness_n_per_m

    def moving(time_s: float) -> tuple[Vector, Vector]:
        (ox, oy, oz), (rx, ry, rz) = motion(time_s)
        px, py, pz = tug_n(time_s)
        (ax, ay, az), (bx, by, bz) = tug_n(time_s + h), tug_n(time_s - h)
        s = 2.0 * h * k
        return (
            (ox + px / k, oy + py / k, oz + pz / k),
            (rx + (ax - bx) / s, ry + (ay - by) / s, rz + (az - bz) / s),
        )

    return moving


@dataclass
class BumpBody(ExternalLoad):
    """A capsule (a person's forearm) with mass ``mass_kg`` launched at ``velocity_m_s`` from
    ``start_m`` at ``launch_s``; gravity on it is cancelled (the person carries their arm). Its
    contact stiffness is the ISO/TS 15066 effective spring constant of the body region."""

    mass_kg: float
    radius_m: float
    length_m: float
    start_m: Vector
    velocity_m_s: Vector
    launch_s: float
    contact_stiffness_n_per_m: float
    contact_damping_n_s_per_m: float
    body_id: int | None = None
    launched: bool = False
    last_force_n: float = 0.0
    window_peak_n: float = 0.0
    peak_force_n: float = 0.0  # the largest contact force over every physics step [N]
    position: Vector = (5.0, 5.0, 5.0)
    peak_force: Vector = ZERO
    peak_point: Vector = ZERO
    parked_m: Vector = field(default=(5.0, 5.0, 5.0))

    def create(self, sim: Simulation) -> None:
        cid = sim.client_id
        shape = pb.createCollisionShape(
            pb.GEOM_CAPSULE, radius=self.radius_m, height=self.length_m, physicsClientId=cid
        )
        visual = pb.createVisualShape(
            pb.GEOM_CAPSULE,
            radius=self.radius_m,
            length=self.length_m,
            rgbaColor=(0.9, 0.7, 0.6, 1.0),
            physicsClientId=cid,
        )
        # lying horizontally along y, across the arm's path
        orientation = pb.getQuaternionFromEuler((math.pi / 2, 0.0, 0.0))
        self.body_id = pb.createMultiBody(
            self.mass_kg, shape, visual, self.parked_m, orientation, physicsClientId=cid
        )
        pb.changeDynamics(
            self.body_id,
            -1,
            linearDamping=0.0,
            angularDamping=0.0,
            contactStiffness=self.contact_stiffness_n_per_m,
            contactDamping=self.contact_damping_n_s_per_m,
            physicsClientId=cid,
        )
        self.orientation = orientation

    def apply(self, sim: Simulation, time_s: float) -> None:
        cid = sim.client_id
        if self.body_id is None:
            self.create(sim)
        if not self.launched:
            if time_s < self.launch_s:
                pb.resetBasePositionAndOrientation(
                    self.body_id, self.parked_m, self.orientation, physicsClientId=cid
                )
                pb.resetBaseVelocity(self.body_id, ZERO, ZERO, physicsClientId=cid)
                return
            pb.resetBasePositionAndOrientation(
                self.body_id, self.start_m, self.orientation, physicsClientId=cid
            )
            pb.resetBaseVelocity(self.body_id, self.velocity_m_s, ZERO, physicsClientId=cid)
            self.launched = True
        g = sim.config.physics.gravity_m_per_s2
        position = pb.getBasePositionAndOrientation(self.body_id, physicsClientId=cid)[0]
        pb.applyExternalForce(
            self.body_id,
            -1,
            (0.0, 0.0, self.mass_kg * g),
            position,
            pb.WORLD_FRAME,
            physicsClientId=cid,
        )
        contacts = pb.getContactPoints(bodyA=self.body_id, bodyB=sim.body_id, physicsClientId=cid)
        self.last_force_n = sum(c[9] for c in contacts)
        self.peak_force_n = max(self.peak_force_n, self.last_force_n)
        self.position = position
        if self.last_force_n > self.window_peak_n:
            self.window_peak_n = self.last_force_n
            # the force on the robot: along the contact normal (from B to A), reversed
            normal = contacts[0][7]
            self.peak_force = tuple(-self.last_force_n * n for n in normal)
            self.peak_point = contacts[0][6]

    def record(self, recorder) -> None:
        """Logs the largest contact force since the last record (contacts last a few ms)."""
        recorder.add("human.force_n", self.window_peak_n)
        recorder.add("human.touching", float(self.window_peak_n > 0.0))
        touching = self.window_peak_n > 0.0
        _record_vectors(
            recorder,
            self.peak_force if touching else ZERO,
            self.peak_point if touching else ZERO,
            self.position,
        )
        self.window_peak_n = 0.0
