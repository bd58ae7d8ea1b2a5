"""The SEA robot's PyBullet side: the per-step index lists of the joints it drives, PyBullet's
default damping and motors off, the springs' limits opened, the rotors' armature, and the watch
on the client's time step and gravity."""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from typing import TYPE_CHECKING, cast

import pybullet as pb

from ..actuator.armature import RotorArmature
from ..catalogue.dynamixel import DYNAMIXEL
from ..errors import SeaArmError
from .feedforward import GravityFeedforward
from .peaks import StepPeaks

if TYPE_CHECKING:
    from ..actuator.servo import DynamixelServo
    from ..actuator.spring import SpringModel
    from ..config.schema import Config
    from ..model.dynamics import PyBulletJointMap, RobotModel

SPRING_LIMIT_OPEN_RAD = math.pi / 2  # the springs' PyBullet limits, far past any hard stop
LOCK_FORCE_NM = 1.0e3  # maximum torque of the constraint that locks a spring in rigid mode [N m]


def _no_torque(position: float, velocity: float) -> float:
    return 0.0


def _dead_band(torque: Callable[[float, float], float], half: float):
    """A spring's torque through a gear train's dead band of half-width ``half`` [rad]."""

    def through(deflection: float, rate: float) -> float:
        if deflection > half:
            return torque(deflection - half, rate)
        if deflection < -half:
            return torque(deflection + half, rate)
        return 0.0

    return through


class PyBulletSetup:
    """How :class:`~sea_arm.robot.sea_robot.SeaRobot` configures and drives its PyBullet body."""

    # set by SeaRobot.__init__
    client_id: int
    body_id: int
    config: Config
    model: RobotModel
    mode: str
    held_joints: tuple[str, ...]
    joint_map: PyBulletJointMap
    servo_names: list[str]
    servos: dict[str, DynamixelServo]
    springs: dict[str, SpringModel]
    plant_springs: dict[str, SpringModel]
    unmanaged: list[str]
    dt_physics: float
    _physics_watch: tuple[float, tuple[float, float, float]] | None

    def _build_slots(self) -> None:
        """Index lists for the per-step loop: PyBullet joint index per torque-controlled dof."""
        model = self.model
        # springs locked by a stiff joint constraint: all in rigid mode, held SEAs in single-joint
        # mode (a test fixture clamps the rest of the arm, as on the paper's 1-DOF bench)
        self.locked_seas = {
            s.name for s in model.seas if self.mode == "rigid" or s.name in self.held_joints
        }
        locked = {s.spring for s in model.seas if s.name in self.locked_seas}
        self.clamped = {model.servo_joints[n] for n in self.held_joints}  # held servo joints
        self.driven = [n for n in self.servo_names if n not in self.held_joints]
        skip = locked | self.clamped | set(self.unmanaged)
        torque_joints = [n for n in model.dof_names if n not in skip]
        self.torque_joints = torque_joints  # the joints given a torque each step, in order
        self._torque_indices = self.joint_map.indices(torque_joints)
        self._forces = [0.0] * len(torque_joints)
        slot = {name: k for k, name in enumerate(torque_joints)}
        self._servo_slots = [(slot[model.servo_joints[n]], self.servos[n]) for n in self.driven]
        self._friction_slots: list = []  # (slot, servo, its own torque function): after the fns
        self._spring_slots = [
            (slot[s.spring], self.plant_springs[s.name]) for s in model.seas if s.spring in slot
        ]
        torque_fns: list[Callable[[float, float], float] | None] = [None] * len(torque_joints)
        for k, actuator in self._spring_slots + self._servo_slots:
            torque_fns[k] = actuator.torque
        self._torque_fns = cast(
            list[Callable[[float, float], float]], torque_fns
        )  # (position, velocity) -> torque, in _torque_indices order
        self._friction_slots = [(k, servo, torque_fns[k]) for k, servo in self._servo_slots
                                if servo.friction]  # fmt: skip
        # per-step peak tracking (safety peaks never come from a sampled log)
        self._spring_ks = [k for k, _ in self._spring_slots]
        self.peaks = StepPeaks(
            len(torque_joints),
            [(s.name, slot[s.spring]) for s in model.seas if s.spring in slot],
            [(n, slot[model.servo_joints[n]], self.servos[n].max_torque_nm) for n in self.driven],
            self.dt_physics,
        )
        self._all_indices = self.joint_map.indices(model.dof_names)
        self._states_shared = self._all_indices == self._torque_indices
        self._fresh_states = None
        assert [model.v_index[n] for n in model.dof_names] == list(range(len(model.dof_names)))
        self._unmanaged_v = [model.v_index[n] for n in self.unmanaged]
        self._last_values = [0.0] * len(model.dof_names)
        self._sea_v = [
            (s.name, model.v_index[s.motor], model.v_index[s.spring]) for s in model.seas
        ]
        self._rigid_v = [(n, model.v_index[n]) for n in model.rigid if n in self.servos]
        inverses: dict[str, Callable[[float], float] | None] = {  # a locked spring: None
            name: None if name in self.locked_seas else spring.deflection_for_torque
            for name, spring in self.springs.items()
        }
        stiffness = {n: servo.stiffness_nm_per_rad for n, servo in self.servos.items()}
        self.gravity_feedforward = GravityFeedforward(
            model, self.servo_names, stiffness, inverses, self._unmanaged_v
        )

    def _build_backlash(self) -> None:
        r"""The gear trains with backlash (driven SEAs whose servo has some): their spring acts
        through the dead band, their servo's loop reads the horn. The horn is massless: inside
        the band it goes with the spring's end, so the spring's torque is that of its
        deflection past half the band, :math:`\tau_s(\mathrm{dz}(\delta, b/2))`, and the horn
        sits at :math:`\theta_m + \mathrm{clip}(\delta, \pm b/2)` (rotor angle
        :math:`\theta_m`, joint deflection :math:`\delta`). A locked spring (rigid mode) or a
        rigid joint has none modelled."""
        model = self.model
        slot = {name: k for k, name in enumerate(self.torque_joints)}
        self._backlash: list[tuple[int, int, int, DynamixelServo, float]] = []
        self._backlash_halves: dict[str, float] = {}
        self._backlash_v: list[tuple[int, int, float]] = []
        for sea in model.seas:
            servo = self.servos.get(sea.name)
            if (servo is None or servo.backlash_rad <= 0.0 or sea.name not in self.driven
                    or sea.spring not in slot):  # fmt: skip
                continue
            half = 0.5 * servo.backlash_rad
            k_motor, k_spring = slot[sea.motor], slot[sea.spring]
            self._torque_fns[k_spring] = _dead_band(self.plant_springs[sea.name].torque, half)
            self._torque_fns[k_motor] = _no_torque  # computed with the horn's angle, after
            self._friction_slots = [(k, servo, _no_torque if k == k_motor else fn)
                                    for k, servo, fn in self._friction_slots]  # fmt: skip
            index = self._spring_ks.index(k_spring)
            self._backlash.append((k_motor, k_spring, index, servo, half))
            self._backlash_halves[sea.name] = half
            self._backlash_v.append((model.v_index[sea.motor], model.v_index[sea.spring], half))

    def _backlash_torques(self, states, forces: list[float], deflections: list[float]) -> None:
        """The servo torques of the gear trains with backlash, from the horn's angle (what the
        encoder reads) and the rotor's speed; the springs' deflections past the dead band."""
        for k_motor, k_spring, index, servo, half in self._backlash:
            motor, rate = states[k_motor][0], states[k_motor][1]
            d = states[k_spring][0]
            horn = motor + (half if d > half else (-half if d < -half else d))
            forces[k_motor] = servo.torque(horn, rate)
            deflections[index] = d - half if d > half else (d + half if d < -half else 0.0)

    def _build_latency(self) -> None:
        """Readings ``bus`` + ``plant.latency_ms`` old and goals ``bus`` late, in physics steps
        (catalogue/bus_timing.py); none on an ideal bus."""
        config = self.config
        age_s, write_s = config.plant.latency_ms * 1e-3, 0.0
        if config.bus.timed:
            timing = config.bus.timing(
                {n: config.servos[n] for n in self.servo_names}, len(self.springs)
            )
            age_s += timing.age_s
            write_s = timing.write_s
        self._read_delay_steps = round(age_s / self.dt_physics)
        self._write_delay_steps = round(write_s / self.dt_physics)
        self._history: deque | None = (
            deque(maxlen=self._read_delay_steps) if self._read_delay_steps else None
        )
        self._pending_goals: list[tuple[int, DynamixelServo, float]] = []

    def _configure_pybullet(self) -> None:
        cid, body = self.client_id, self.body_id
        managed = [
            j
            for n, j in zip(self.model.dof_names, self._all_indices, strict=True)
            if n not in self.unmanaged
        ]
        # PyBullet's default link damping (0.04) off: on the whole body when it is all ours,
        # on the links of the joints we drive when the user drives some of them
        links = (
            range(-1, pb.getNumJoints(body, physicsClientId=cid)) if not self.unmanaged else managed
        )
        for j in links:
            pb.changeDynamics(
                body,
                j,
                linearDamping=0.0,
                angularDamping=0.0,
                jointDamping=0.0,
                physicsClientId=cid,
            )
        # Disable PyBullet's default velocity motors: torque control only.
        pb.setJointMotorControlArray(
            body, managed, pb.VELOCITY_CONTROL, forces=[0.0] * len(managed), physicsClientId=cid
        )
        # PyBullet enforces a URDF joint limit as a rigid constraint: open the springs' limits
        # so that the spring model's own hard stop (SpringModel) is the one that acts
        for sea in self.model.seas:
            pb.changeDynamics(
                body,
                self.joint_map.joint_index[sea.spring],
                jointLowerLimit=-SPRING_LIMIT_OPEN_RAD,
                jointUpperLimit=SPRING_LIMIT_OPEN_RAD,
                physicsClientId=cid,
            )
        if self.locked_seas:
            springs = self.joint_map.indices(
                [s.spring for s in self.model.seas if s.name in self.locked_seas]
            )
            pb.setJointMotorControlArray(
                body,
                springs,
                pb.POSITION_CONTROL,
                targetPositions=[0.0] * len(springs),
                forces=[LOCK_FORCE_NM] * len(springs),
                physicsClientId=cid,
            )

    def _configure_armature(self, armature: RotorArmature | None) -> None:
        """Each driven servo's reflected rotor inertia on its own joint only (armature): in
        PyBullet by a geared flywheel, or on its child link for a joint next to the fixed base
        (exact there, :meth:`RotorArmature.is_root`), in the Pinocchio model as
        ``model.armature``. Held joints are clamped. Where position locks are in use (a locked
        spring in rigid mode, the clamped arm of single-joint mode), the servo's hub carries it
        instead: PyBullet's solver cannot hold those locks next to a flywheel geared to a nearly
        massless hub (see :meth:`RotorArmature.set_link_armature`)."""
        model = self.model
        inertia = {n: DYNAMIXEL[self.config.servos[n].model].armature_kg_m2 for n in self.servos}
        # single-joint mode: every other joint is clamped, so a hub's inertia upstream is moot
        if self.held_joints:
            locked = list(self.servo_names)
        else:
            locked = [n for n in self.driven if n in self.locked_seas]
        geared = [n for n in self.driven if n not in locked]
        indices = self.joint_map.indices([model.servo_joints[n] for n in geared])
        inertias = [inertia[n] for n in geared]
        if armature is not None and armature.joint_indices == indices:
            armature.set_inertias(inertias)
        else:
            saved = {}
            if armature is not None:
                armature.remove()
                saved = armature._link_inertias
            armature = RotorArmature(self.client_id, self.body_id, indices, inertias, saved)
        hubs = {self.joint_map.joint_index[model.servo_joints[n]]: n for n in locked}
        armature.restore_links(keep=set(armature.hub_joints))
        for link, name in hubs.items():
            armature.set_link_armature(link, inertia[name])
        self.armature = armature
        model.set_armature({model.servo_joints[n]: inertia[n] for n in self.servo_names})

    def watch_physics(self) -> None:
        """Check at every :meth:`step` that the client's time step and gravity are still those
        this robot was built for (:func:`sea_arm.robot.attach.attach` turns it on; about 2.6 us a
        step): the servo model, the controller periods and the gravity model depend on them."""
        gravity = self.model.model.gravity.linear
        self._physics_watch = (self.dt_physics, (gravity[0], gravity[1], gravity[2]))

    def _check_physics(self) -> None:
        params = pb.getPhysicsEngineParameters(physicsClientId=self.client_id)
        assert self._physics_watch is not None  # watch_physics() turned the check on
        dt, gravity = self._physics_watch
        step = params["fixedTimeStep"]
        if abs(step - dt) > 1e-12 * dt:
            raise SeaArmError(
                f"the client's time step changed after attach: {step:g} s, the robot was "
                f"attached at {dt:g} s (its servo model and controller periods depend on it): "
                "call pybullet.setTimeStep before attach(), or attach again"
            )
        now = tuple(params[f"gravityAcceleration{axis}"] for axis in "XYZ")
        if any(abs(a - b) > 1e-9 for a, b in zip(now, gravity, strict=True)):
            raise SeaArmError(
                f"the client's gravity changed after attach: {list(now)} m/s^2, the robot was "
                f"attached with {list(gravity)} m/s^2 (its gravity model uses it): call "
                "pybullet.setGravity before attach(), or attach again"
            )
