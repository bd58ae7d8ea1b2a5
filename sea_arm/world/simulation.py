"""A PyBullet world of our own holding one SEA robot, external forces and a log.

Users with their own PyBullet loop use :class:`sea_arm.robot.SeaRobot` directly; the scenarios use
this class. It creates a private ``DIRECT`` client (nothing global), loads the robot's URDF with
``URDF_USE_INERTIA_FROM_FILE`` and steps physics at ``physics.rate_hz``.
"""

from __future__ import annotations

import copy
import math
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterable
from dataclasses import dataclass

import numpy as np
import pybullet as pb

from ..config.schema import CUSTOM_ROBOT, Config
from ..model.description import load as load_description
from ..model.dynamics import PyBulletJointMap
from ..robot.pybullet_setup import LOCK_FORCE_NM
from ..robot.sea_robot import SeaRobot

Vector = tuple[float, float, float]


def payload_link(robot: str) -> str:
    """Where ``plant.payload_kg`` sits: a point mass at this link's frame (the description's
    ``payload_link``: the arm's palm, the bench's tip, the rig's flywheel; a hand link); a
    robot attached to a user's own loop has none ("")."""
    return "" if robot == CUSTOM_ROBOT else load_description(robot).payload_link


def _cross(a: Vector, b: Vector) -> Vector:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def joint_axis_in_world(sim: Simulation, joint: str) -> tuple[int, Vector, Vector]:
    """PyBullet index, world origin [m] and world unit axis of ``joint`` (the URDF frame of its
    child link is the joint frame)."""
    cid, body = sim.client_id, sim.body_id
    index = sim.robot.joint_map.joint_index[joint]
    axis_local = pb.getJointInfo(body, index, physicsClientId=cid)[13]
    state = pb.getLinkState(body, index, computeForwardKinematics=True, physicsClientId=cid)
    rot = pb.getMatrixFromQuaternion(state[5])
    axis = tuple(sum(rot[3 * r + c] * axis_local[c] for c in range(3)) for r in range(3))
    return index, state[4], axis


class ExternalLoad(ABC):
    """Something that pushes on the robot; :meth:`apply` is called before every physics step
    (and ``record(recorder)``, if it has one, at every logged instant)."""

    @abstractmethod
    def apply(self, sim: Simulation, time_s: float) -> None:
        """Apply this step's forces (PyBullet clears them after the step)."""


@dataclass
class PointForce(ExternalLoad):
    """A force in world axes [N] at the origin of ``link``'s URDF frame, ``force_n(t)``."""

    link: str
    force_n: Callable[[float], Vector]

    def apply(self, sim: Simulation, time_s: float) -> None:
        force = self.force_n(time_s)
        if force[0] == 0.0 and force[1] == 0.0 and force[2] == 0.0:
            return
        link = sim.robot.joint_map.link_index[self.link]
        cid = sim.client_id
        position = pb.getLinkState(
            sim.body_id, link, computeForwardKinematics=True, physicsClientId=cid
        )[4]
        pb.applyExternalForce(
            sim.body_id, link, force, position, pb.WORLD_FRAME, physicsClientId=cid
        )


@dataclass
class AxisTorque(ExternalLoad):
    """A pure torque ``torque_nm(t)`` [N m] about ``joint``'s axis, on the joint's child link: a
    mass hanging from a flywheel on that joint, or the paper's 0.05 m load arm.

    Applied as a couple of two opposite forces, ``+F`` and ``-F`` at ``±radius`` from the axis.
    """

    joint: str
    torque_nm: Callable[[float], float]
    radius_m: float = 0.05

    def apply(self, sim: Simulation, time_s: float) -> None:
        torque = self.torque_nm(time_s)
        if torque == 0.0:
            return
        cid, body = sim.client_id, sim.body_id
        j, origin, axis = joint_axis_in_world(sim, self.joint)
        helper = (1.0, 0.0, 0.0) if abs(axis[0]) < 0.9 else (0.0, 1.0, 0.0)
        normal = _cross(axis, helper)
        norm = math.sqrt(sum(v * v for v in normal))
        u = (normal[0] / norm, normal[1] / norm, normal[2] / norm)
        f_dir = _cross(axis, u)
        f = tuple(torque / (2.0 * self.radius_m) * v for v in f_dir)
        for sign in (1.0, -1.0):
            point = tuple(o + sign * self.radius_m * v for o, v in zip(origin, u, strict=True))
            force = tuple(sign * v for v in f)
            pb.applyExternalForce(body, j, force, point, pb.WORLD_FRAME, physicsClientId=cid)


class Recorder:
    """Log of a run at ``log.rate_hz``: time and, per joint, angles, torques, references and
    mode. Rows are kept as lists (one per logged instant, the columns fixed by the first row)
    and turned into arrays once, at the end."""

    def __init__(self):
        self._keys: list[str] | None = None  # the columns, known after the first row
        self._load_keys: list[str] = []
        self._values: list[float] = []  # every row's values, one row after the other
        self._count = 0  # rows
        self._row: list[float] = []
        self._plan = None  # per servo joint: what a row reads, built on the first row
        # (URDF joint, dof index) of the joints without a servo, set with the plan
        self._unmanaged: list[tuple[str, int]] = []
        self._table = None  # (rows, columns) of the last arrays()

    def add(self, key: str, value: float) -> None:
        """One more value of the current row (loads log themselves through this)."""
        self._row.append(value)
        if self._keys is None:
            self._load_keys.append(key)

    def add_all(self, keys: tuple[str, ...], values) -> None:
        """:meth:`add` of each key and value in turn."""
        self._row += values
        if self._keys is None:
            self._load_keys += keys

    def _plan_for(self, robot) -> list[tuple]:
        """Per servo joint: its name, the dof indices of its motor and spring (None: rigid),
        its plant spring and its torque slot (None: held, no servo torque)."""
        plan = []
        model = robot.model
        seas = {s.name: s for s in model.seas}
        slots = {robot.driven[i]: k for i, (k, _) in enumerate(robot._servo_slots)}
        for name in robot.servo_names:
            sea = seas.get(name) if name in robot.springs else None
            plan.append((name, model.v_index[model.servo_joints[name]],
                         model.v_index[sea.spring] if sea else None,
                         robot.plant_springs.get(name), slots.get(name)))  # fmt: skip
        return plan

    def _robot_keys(self, plan) -> list[str]:
        keys = ["time_s", "controller_tick"]
        for name, _, spring_v, _, _ in plan:
            keys += [f"{name}.{k}" for k in ("arm_rad", "motor_rad", "reference_rad",
                     "reference_modified_rad", "goal_rad", "mode", "servo_torque_nm")]  # fmt: skip
            if spring_v is not None:
                keys += [f"{name}.spring_rad", f"{name}.spring_torque_nm",
                         f"{name}.tau_interaction_nm"]  # fmt: skip
        for name, _ in self._unmanaged:  # held stiff (or the user's): the angle, as a reference
            keys += [f"{name}.arm_rad", f"{name}.motor_rad", f"{name}.reference_rad"]
        return keys

    def record(self, sim: Simulation, references: dict[str, float], tick: bool = True) -> None:
        """One row; ``tick``: a controller period started in this step (the measurements and
        commands are fresh; between periods they are the last period's)."""
        robot = sim.robot
        if self._plan is None:
            self._plan = self._plan_for(robot)
            self._unmanaged = [(n, robot.model.v_index[n]) for n in robot.unmanaged]
        states = pb.getJointStates(robot.body_id, robot._all_indices,
                                   physicsClientId=robot.client_id)  # fmt: skip
        positions = [st[0] for st in states]  # true angles, in dof order
        forces = robot._forces
        commands, readings, hold = robot.last_commands, robot.last_readings, robot.hold_angles
        nan = math.nan
        row = [sim.time_s, 1.0 if tick else 0.0]
        for name, motor, spring, plant_spring, slot in self._plan:
            command = commands.get(name)
            reference = references.get(name)
            if reference is None:
                reference = hold.get(name, 0.0)
            # the arm angle: motor + spring on an SEA (eq. 2)
            arm = positions[motor] if spring is None else positions[motor] + positions[spring]
            torque = nan if slot is None else forces[slot]
            if command is None:
                row += (arm, positions[motor], reference, nan, nan, 0.0, torque)
            else:
                row += (arm, positions[motor], reference, command.reference_modified_rad,
                        command.goal_rad, 1.0 if command.compensating else 0.0,
                        torque)  # fmt: skip
            if spring is not None:
                deflection = positions[spring]
                # the plant's elastic torque (the estimator's belief is tau_interaction_nm)
                row += (deflection, -plant_spring.torque(deflection, 0.0),
                        readings[name].tau_interaction_nm)  # fmt: skip
        for _, v in self._unmanaged:
            row += (positions[v], positions[v], positions[v])
        self._row = row
        for load in sim.loads:
            record = getattr(load, "record", None)
            if record is not None:
                record(self)
        if self._keys is None:
            self._keys = self._robot_keys(self._plan) + self._load_keys
        if len(row) != len(self._keys):
            raise RuntimeError(f"log row of {len(row)} values for {len(self._keys)} columns")
        self._values += row
        self._count += 1

    def arrays(self) -> dict[str, np.ndarray]:
        """Every row, at ``log.rate_hz``."""
        if self._keys is None:
            return {}
        if self._table is None or self._table[0] != self._count:
            table = np.array(self._values, dtype=float).reshape(self._count, len(self._keys))
            self._table = (self._count, {key: table[:, k].copy()
                                         for k, key in enumerate(self._keys)})  # fmt: skip
        return dict(self._table[1])

    def controller_arrays(self) -> dict[str, np.ndarray]:
        """The rows of the controller periods only: what metrics are computed from, so that
        they do not depend on ``log.rate_hz``."""
        full = self.arrays()
        if "controller_tick" not in full:
            return full
        rows = full["controller_tick"] > 0.5
        return {k: v[rows] for k, v in full.items()}


@dataclass(frozen=True)
class WorldSnapshot:
    """A world's whole state at one instant (:meth:`Simulation.save`): PyBullet's bodies, and a
    deep copy of the robot's controllers, servos, filters, sensor noise generator and peaks, of
    the loads and of the log."""

    pybullet_state: int
    state: dict
    shared: dict  # id -> object: what the copies share with the world (Simulation._shared)


class Simulation:
    """One robot in a private PyBullet client. Use as a context manager, or call :meth:`close`."""

    def __init__(self, config: Config, held_joints: Iterable[str] = ()):
        preset = load_description(config.robot)
        self.description = preset
        self.config = config
        self.client_id = pb.connect(pb.DIRECT)
        cid = self.client_id
        pb.setGravity(0.0, 0.0, -config.physics.gravity_m_per_s2, physicsClientId=cid)
        pb.setTimeStep(1.0 / config.physics.rate_hz, physicsClientId=cid)
        self.body_id = pb.loadURDF(
            str(preset.urdf),
            useFixedBase=True,
            flags=pb.URDF_USE_INERTIA_FROM_FILE,
            physicsClientId=cid,
        )
        self.model = preset.model()
        links = range(-1, pb.getNumJoints(self.body_id, physicsClientId=cid))
        self._link_dynamics = {  # the URDF's masses and inertias, before any plant factor
            j: pb.getDynamicsInfo(self.body_id, j, physicsClientId=cid)[:3:2] for j in links
        }
        self._apply_plant(config)
        self.robot = SeaRobot(
            cid,
            self.body_id,
            self.model,
            config,
            np.random.default_rng(config.seed),
            tuple(held_joints),
        )
        self.loads: list[ExternalLoad] = []
        self.time_s = 0.0
        self._references: tuple[dict, dict] = ({}, {})  # the last controller period's
        self._hold_stiff()
        self._loaded_state = pb.saveState(physicsClientId=cid)

    def reconfigure(self, config: Config) -> None:
        """Use ``config`` (same robot) from now on: a new :class:`SeaRobot` on the same body,
        and the world's state restored to just after loading. Much cheaper than a new world."""
        if config.robot != self.config.robot:
            raise ValueError(f"reconfigure: robot {config.robot} is not {self.config.robot}")
        pb.restoreState(self._loaded_state, physicsClientId=self.client_id)
        pb.setGravity(0.0, 0.0, -config.physics.gravity_m_per_s2, physicsClientId=self.client_id)
        pb.setTimeStep(1.0 / config.physics.rate_hz, physicsClientId=self.client_id)
        self.config = config
        self.robot.armature.restore_links()  # the hubs' own inertia, before the plant's factors
        self._apply_plant(config)
        self.robot = SeaRobot(
            self.client_id,
            self.body_id,
            self.model,
            config,
            np.random.default_rng(config.seed),
            self.robot.held_joints,
            armature=self.robot.armature,
        )
        self.loads = []
        self.time_s = 0.0
        self._references = ({}, {})
        self._hold_stiff()

    def _hold_stiff(self) -> None:
        """The joints without a servo (the user's own, :attr:`SeaRobot.unmanaged`) are held
        stiff at the description's rest pose by a position lock: ``held_stiff`` {URDF joint:
        rad}."""
        rest = self.description.rest_positions(self.model.servo_joints)
        self.held_stiff = {name: rest.get(name, 0.0) for name in self.robot.unmanaged}

    def _lock_stiff(self) -> None:
        if not self.held_stiff:
            return
        cid, body = self.client_id, self.body_id
        indices = self.robot.joint_map.indices(list(self.held_stiff))
        for j, value in zip(indices, self.held_stiff.values(), strict=True):
            pb.resetJointState(body, j, value, 0.0, physicsClientId=cid)
        pb.setJointMotorControlArray(
            body,
            indices,
            pb.POSITION_CONTROL,
            targetPositions=list(self.held_stiff.values()),
            forces=[LOCK_FORCE_NM] * len(indices),
            physicsClientId=cid,
        )

    def fixed_positions(self) -> dict[str, float]:
        """{URDF joint: rad} of the joints held stiff (to complete a configuration vector)."""
        return dict(self.held_stiff)

    def _apply_plant(self, config: Config) -> None:
        """Link masses and inertias x ``plant.mass_scale``, and the payload, in PyBullet only:
        Pinocchio (the estimator's and the feedforward's belief) keeps the URDF's."""
        plant, cid = config.plant, self.client_id
        payload_link = None
        if plant.payload_kg > 0.0:
            payload_link = PyBulletJointMap(pb, self.body_id, cid).link_index[
                self.description.payload_link
            ]
        for link, (mass, inertia) in self._link_dynamics.items():
            if link == -1:
                continue  # the fixed base: its mass does nothing
            scaled = mass * plant.mass_scale + (plant.payload_kg if link == payload_link else 0.0)
            pb.changeDynamics(
                self.body_id,
                link,
                mass=scaled,
                localInertiaDiagonal=[v * plant.mass_scale for v in inertia],
                physicsClientId=cid,
            )

    def __enter__(self) -> Simulation:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        if self.client_id is not None and pb.isConnected(self.client_id):
            pb.disconnect(self.client_id)
        self.client_id = None

    @property
    def log_period_steps(self) -> int:
        """Physics steps between two log rows (``log.rate_hz``)."""
        return max(1, round(self.config.physics.rate_hz / self.config.log.rate_hz))

    @property
    def dt(self) -> float:
        return self.robot.dt_physics

    def reset(self, arm_angles: dict[str, float]) -> None:
        self._lock_stiff()
        self.robot.reset(arm_angles)
        self.time_s = 0.0
        self._references = ({}, {})

    def _shared(self) -> dict[int, object]:
        """What a snapshot shares rather than copies: the models, the configuration and the
        PyBullet handles (none of them changes while the world steps)."""
        robot = self.robot
        shared = (robot.model, robot.config, robot.joint_map, robot.armature, self.model,
                  self.config, robot.estimator.model)  # fmt: skip
        return {id(obj): obj for obj in shared}

    def save(self, recorder: Recorder | None = None) -> WorldSnapshot:
        """This instant's state, to :meth:`restore` any number of times: a campaign runs the
        part of a gesture every sample shares once (at the same physics step count, so that a
        restored world continues exactly as an unbroken run)."""
        self.robot.peaks.fold()  # a short state to copy
        state = {"robot": self.robot.__dict__, "loads": self.loads, "time_s": self.time_s,
                 "references": self._references, "recorder": recorder}  # fmt: skip
        shared = self._shared()
        return WorldSnapshot(
            pb.saveState(physicsClientId=self.client_id),
            copy.deepcopy(state, dict(shared)),
            shared,
        )

    def forget(self, snapshot: WorldSnapshot) -> None:
        """Free PyBullet's copy of a snapshot that will not be restored again."""
        pb.removeState(snapshot.pybullet_state, physicsClientId=self.client_id)

    def restore(self, snapshot: WorldSnapshot) -> Recorder | None:
        """Put the world back as it was at :meth:`save` (the robot built then, its loads and
        time); returns a copy of the log saved with it."""
        pb.restoreState(snapshot.pybullet_state, physicsClientId=self.client_id)
        state = copy.deepcopy(snapshot.state, dict(snapshot.shared))
        self.robot.__dict__.clear()
        self.robot.__dict__.update(state["robot"])
        self.loads = state["loads"]
        self.time_s = state["time_s"]
        self._references = state["references"]
        return state["recorder"]

    def step(
        self,
        references: dict[str, float],
        velocities: dict[str, float] | None = None,
        recorder: Recorder | None = None,
    ) -> bool:
        """One physics step; returns True when a controller period started in it (and then logs
        the state, measurements and commands of that instant to ``recorder``)."""
        log_now = self.robot.step_count % self.log_period_steps == 0
        tick = self.robot.step(references, velocities)
        if log_now and recorder is not None:
            recorder.record(self, references, tick)
        for load in self.loads:
            load.apply(self, self.time_s)
        pb.stepSimulation(physicsClientId=self.client_id)
        self.time_s += self.robot.dt_physics
        return tick

    def run(
        self,
        duration_s: float,
        reference: Callable[[float], tuple[dict[str, float], dict[str, float]]] | None = None,
        recorder: Recorder | None = None,
        on_tick: Callable[[Simulation], None] | None = None,
    ) -> None:
        """Step for ``duration_s`` [s]; ``reference(t)`` gives (angles, velocities) per servo.

        The reference is evaluated once per controller period; ``recorder`` logs then too.
        """
        self.run_steps(round(duration_s / self.robot.dt_physics), reference, recorder, on_tick)

    def run_steps(
        self,
        steps: int,
        reference: Callable[[float], tuple[dict[str, float], dict[str, float]]] | None = None,
        recorder: Recorder | None = None,
        on_tick: Callable[[Simulation], bool | None] | None = None,
    ) -> int:
        """:meth:`run` for ``steps`` physics steps; stops early after a controller period in
        which ``on_tick`` returned True. Returns the steps taken."""
        # mid-period: the references of the period's start
        refs, vels = self._references if reference is not None else ({}, {})
        robot = self.robot
        robot_step, physics_step, cid = robot.step, pb.stepSimulation, self.client_id
        period, log_period, dt = robot.control_period_steps, self.log_period_steps, robot.dt_physics
        for k in range(steps):  # step() inlined: this loop is every scenario's cost
            count = robot.step_count
            if reference is not None and count % period == 0:
                refs, vels = self._references = reference(self.time_s)
            tick = robot_step(refs, vels)
            if recorder is not None and count % log_period == 0:
                recorder.record(self, refs, tick)
            for load in self.loads:
                load.apply(self, self.time_s)
            physics_step(physicsClientId=cid)
            self.time_s += dt
            if tick and on_tick is not None and on_tick(self):
                return k + 1
        return steps
