"""SEA behaviour attached to a body in a PyBullet client: springs, servos, sensors, estimator and
per-joint controllers.

:class:`SeaRobot` owns no simulator. It works on ``(client_id, body_id)`` that the caller loaded,
so it runs inside anyone's PyBullet loop::

    robot = SeaRobot(client_id, body_id, RobotModel(urdf), config)
    robot.reset({"elbow": 0.5})
    while True:
        robot.step(t, references)          # sensors, controllers (at their own rate), actuators
        pybullet.stepSimulation(physicsClientId=client_id)
        t += robot.dt_physics

Every call names its client; two robots in one client, or in two clients, do not interact.
"""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import numpy as np
import pybullet as pb

from .armature import RotorArmature
from .config import Config
from .controller import HybridCommand, HybridInputs, HybridParams, HybridState, hybrid_step
from .errors import ConfigError, ModelError, SeaArmError
from .estimator import InteractionEstimator
from .feedforward import EQUILIBRIUM_ITERATIONS, FEEDFORWARD_ITERATIONS, GravityFeedforward
from .model import PyBulletJointMap, RobotModel
from .peaks import StepPeaks
from .presets import DYNAMIXEL
from .sensors import SERVO_RESOLUTION_RAD, AngleSensor, quantise
from .servo import DynamixelServo
from .spring import SpringModel, TabulatedSpringModel

SPRING_LIMIT_OPEN_RAD = math.pi / 2  # the springs' PyBullet limits, far past any hard stop
# the deflection guard lets go this fraction of the design deflection below where it engaged
GUARD_HYSTERESIS = 0.15
LOCK_FORCE_NM = 1.0e3  # maximum torque of the constraint that locks a spring in rigid mode [N m]
# load-aware recovery (attach): the offset's acceleration I a stays under this share of tau0, so
# that with the spring mode's overshoot (up to 2 I a) the return from a yield reads under tau0/2
RECOVERY_INERTIAL_SHARE = 0.25


def _scaled_spring(spring: SpringModel, plant) -> SpringModel:
    """The spring as the plant has it: stiffness (and its stop) and damping scaled."""
    if plant.ks_scale == 1.0 and plant.damping_scale == 1.0:
        return spring
    scaled = {}
    if isinstance(spring, TabulatedSpringModel):
        scaled = {
            "torque_table_nm": tuple(v * plant.ks_scale for v in spring.torque_table_nm),
            "slopes": tuple(v * plant.ks_scale for v in spring.slopes),
        }
    return dataclasses.replace(
        spring,
        **scaled,
        stiffness_nm_per_rad=spring.stiffness_nm_per_rad * plant.ks_scale,
        stop_stiffness_nm_per_rad=spring.stop_stiffness_nm_per_rad * plant.ks_scale,
        damping_nm_s_per_rad=spring.damping_nm_s_per_rad * plant.damping_scale,
    )


class JointReading(NamedTuple):
    """One controller period's measurements of one servo joint [rad, N m]."""

    motor_rad: float
    spring_rad: float  # 0 on a rigid joint
    tau_interaction_nm: float  # 0 on a rigid joint


class SeaRobot:
    """Springs, Dynamixel servos, sensors, the interaction estimator and hybrid controllers of one
    PyBullet body whose URDF follows the SEA naming contract (:mod:`sea_arm.model`).

    Args:
        client_id: PyBullet physics client.
        body_id: the body, loaded with ``URDF_USE_INERTIA_FROM_FILE`` and a fixed base.
        model: Pinocchio model of the same URDF.
        config: servo, spring, sensor, estimator, controller and physics parameters.
        rng: random generator for sensor noise (seeded by the caller).
        held_joints: servo joints clamped at their reset angle by a stiff joint constraint, as a
            test fixture would (single-joint mode); their servos and controllers are idle.
        armature: the flywheels of an earlier ``SeaRobot`` on the same body, to reuse (a
            reconfigured world); by default new ones are created.
        load_aware: bound each SEA's recovery acceleration by its link's inertia,
            :data:`RECOVERY_INERTIAL_SHARE` x tau0 / I (:func:`sea_arm.attach.attach` does; our
            own robots keep the paper's exponential recovery).
    """

    def __init__(
        self,
        client_id: int,
        body_id: int,
        model: RobotModel,
        config: Config,
        rng: np.random.Generator | None = None,
        held_joints: tuple[str, ...] = (),
        armature: RotorArmature | None = None,
        load_aware: bool = False,
    ):
        self.client_id, self.body_id, self.model, self.config = client_id, body_id, model, config
        self.rng = rng if rng is not None else np.random.default_rng(config.seed)
        self.dt_physics = 1.0 / config.physics.rate_hz
        self.control_period_steps = max(
            1, round(config.physics.rate_hz / config.controller.rate_hz)
        )
        self.dt_control = self.control_period_steps * self.dt_physics
        self.mode = config.controller.mode
        self.load_aware = load_aware
        self.held_joints = tuple(held_joints)
        for name in self.held_joints:
            if name not in model.servo_joints:
                raise ConfigError("held_joints", name, f"one of {', '.join(model.servo_joints)}")

        self.joint_map = PyBulletJointMap(pb, body_id, client_id)
        missing = set(model.dof_names) - set(self.joint_map.movable)
        if missing:
            raise ModelError(
                f"PyBullet body lacks joints {sorted(missing)} of {model.urdf_path.name}"
            )
        self.sea_names = [sea.name for sea in model.seas]
        # servo joints without a [servos.NAME] table are the user's: read, never driven
        self.servo_names = [n for n in model.servo_joints if n in config.servos]
        self._servo_set = set(self.servo_names)
        self.unmanaged = [
            model.servo_joints[n] for n in model.servo_joints if n not in config.servos
        ]
        for name in self.sea_names:
            if name not in config.springs:
                raise ConfigError(f"springs.{name}", None, "a [springs.NAME] table for every SEA")
            if name not in config.servos:
                raise ConfigError(f"servos.{name}", None, "a [servos.NAME] table for every SEA")
        for table, names in (("servos", config.servos), ("springs", config.springs)):
            for name in names:
                if name not in model.servo_joints or (
                    table == "springs" and name not in self.sea_names
                ):
                    raise ConfigError(
                        f"{table}.{name}",
                        name,
                        f"a joint of {model.urdf_path.name}: {', '.join(model.servo_joints)}",
                    )

        # belief: what the estimator and controllers use; plant: what the simulated hardware does
        self.springs = {s.name: SpringModel.from_config(config.springs[s.name]) for s in model.seas}
        self.plant_springs = {
            name: _scaled_spring(spring, config.plant) for name, spring in self.springs.items()
        }
        quantised = config.sensors.servo_quantisation and not config.sensors.ideal
        self.servos: dict[str, DynamixelServo] = {}
        for name in self.servo_names:
            joint = model.servo_joints[name]
            lower, upper = model.position_limits[joint]
            self.servos[name] = DynamixelServo(
                config.servos[name], lower, upper, quantised, self.dt_physics
            )
            # the plant's torque cap (the servo model is the hardware; the controller reads only
            # its gains and speeds)
            self.servos[name].max_torque_nm *= config.plant.servo_torque_scale

        ideal = config.sensors.ideal
        noise = 0.0 if ideal else math.radians(config.sensors.noise_std_deg)
        spring_res = None if ideal else math.radians(config.sensors.encoder_resolution_deg)
        # one servo encoder per resolution (4096 pulses a turn on the MX and X series, 1,003,846
        # on the P series); they share the generator, so the draws keep the dof order
        self.servo_sensor = AngleSensor(
            SERVO_RESOLUTION_RAD if quantised else None, noise, self.rng
        )
        self._servo_sensors = {SERVO_RESOLUTION_RAD: self.servo_sensor}
        for servo in self.servos.values():
            if quantised and servo.resolution_rad not in self._servo_sensors:
                self._servo_sensors[servo.resolution_rad] = AngleSensor(
                    servo.resolution_rad, noise, self.rng
                )
        self.spring_sensor = AngleSensor(spring_res, noise, self.rng)
        # each dof's reading step, for the estimator's choice of its velocity filter
        servo_of = {model.servo_joints[n]: self.servos[n] for n in self.servo_names}
        spring_dofs = {s.spring for s in model.seas}
        steps = [
            (spring_res or 0.0)
            if n in spring_dofs
            else (servo_of[n].resolution_rad if quantised and n in servo_of else 0.0)
            for n in model.dof_names
        ]
        tau0 = {s.name: config.springs[s.name].tau0_nm for s in model.seas}
        self.estimator = InteractionEstimator(
            model, self.springs, config.estimator, self.dt_control, quiet=(steps, tau0)
        )

        self._build_slots()
        self._held_slots = [self.servo_names.index(n) for n in self.held_joints]
        self._driven_slots = [(k, n) for k, n in enumerate(self.servo_names) if n in self.driven]
        self._build_controllers()
        self._configure_pybullet()
        self._configure_armature(armature)
        self.step_count = 0
        self.is_reset = False  # step() needs a reset() first
        # attach(): the client's time step and gravity as read then, checked at every step
        self._physics_watch: tuple[float, tuple[float, float, float]] | None = None
        self.last_commands: dict[str, HybridCommand] = {}
        self.last_readings: dict[str, JointReading] = {}
        self.last_tau_interaction: dict[str, float] = {}

    # --- set-up --------------------------------------------------------------------------------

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
        self._spring_slots = [
            (slot[s.spring], self.plant_springs[s.name]) for s in model.seas if s.spring in slot
        ]
        torque_fns = [None] * len(torque_joints)
        for k, actuator in self._spring_slots + self._servo_slots:
            torque_fns[k] = actuator.torque
        self._torque_fns = torque_fns  # (position, velocity) -> torque, in _torque_indices order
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
        springs = {s.spring for s in model.seas}
        unmanaged = set(self.unmanaged)
        servo_of = {model.servo_joints[n]: self.servos[n] for n in self.servo_names}
        self._readers = [  # per dof, in Pinocchio order: which sensor reads it
            "spring" if n in springs else ("true" if n in unmanaged else "servo")
            for n in model.dof_names
        ]
        self._read_fns = [self._reader(kind, servo_of.get(n)) for kind, n in
                          zip(self._readers, model.dof_names, strict=True)]  # fmt: skip
        # the same readings in one noise draw: each dof's sensor (None: the true angle)
        self._read_sensors = [self._sensor(kind, servo_of.get(n)) for kind, n in
                              zip(self._readers, model.dof_names, strict=True)]  # fmt: skip
        self._unmanaged_v = [model.v_index[n] for n in self.unmanaged]
        self._last_values = [0.0] * len(model.dof_names)
        self._sea_v = [
            (s.name, model.v_index[s.motor], model.v_index[s.spring]) for s in model.seas
        ]
        self._rigid_v = [(n, model.v_index[n]) for n in model.rigid if n in self.servos]
        inverses = {  # a locked spring does not deflect (None)
            name: None if name in self.locked_seas else spring.deflection_for_torque
            for name, spring in self.springs.items()
        }
        stiffness = {n: servo.stiffness_nm_per_rad for n, servo in self.servos.items()}
        self.gravity_feedforward = GravityFeedforward(
            model, self.servo_names, stiffness, inverses, self._unmanaged_v
        )

    def _reader(self, kind: str, servo: DynamixelServo | None):
        """The function reading one dof's angle [rad] (its sensor's ``read``)."""
        if kind == "spring":
            return self.spring_sensor.read
        if kind == "true":
            return float
        sensors = self._servo_sensors
        if servo is not None and self.servo_sensor.resolution_rad is not None:
            return sensors[servo.resolution_rad].read
        return self.servo_sensor.read

    def _sensor(self, kind: str, servo: DynamixelServo | None) -> AngleSensor | None:
        """The sensor reading one dof (None: the true angle, a joint of the user's)."""
        if kind == "true":
            return None
        if kind == "spring":
            return self.spring_sensor
        if servo is not None and self.servo_sensor.resolution_rad is not None:
            return self._servo_sensors[servo.resolution_rad]
        return self.servo_sensor

    def _read_all(self, states) -> list[float]:
        """Every dof's reading from its joint state: :meth:`AngleSensor.read` of each sensor in
        dof order, with the noise of all of them drawn in one call (the same numbers, in the
        same order, as one draw per reading)."""
        noisy = [k for k, sensor in enumerate(self._read_sensors)
                 if sensor is not None and sensor.noise_std_rad > 0.0]  # fmt: skip
        if not noisy:
            return [read(st[0]) for read, st in zip(self._read_fns, states, strict=False)]
        rngs = {id(self._read_sensors[k].rng) for k in noisy}
        if len(rngs) > 1:  # sensors with generators of their own: one draw each
            return [read(st[0]) for read, st in zip(self._read_fns, states, strict=False)]
        stds = [self._read_sensors[k].noise_std_rad for k in noisy]
        draws = self._read_sensors[noisy[0]].rng.normal(0.0, stds).tolist()
        angles = [st[0] for st in states]
        for k, draw in zip(noisy, draws, strict=True):
            angles[k] += draw
        values = []
        for sensor, angle in zip(self._read_sensors, angles, strict=False):
            if sensor is not None and sensor.resolution_rad is not None:
                angle = quantise(angle, sensor.resolution_rad)
            values.append(angle)
        return values

    def sensors(self) -> list[AngleSensor]:
        """Every angle sensor: the servo encoders (one per resolution) and the spring encoder."""
        return [*self._servo_sensors.values(), self.spring_sensor]

    def set_sensor_rng(self, rng: np.random.Generator) -> None:
        """Draw every sensor's noise from ``rng`` from now on."""
        self.rng = rng
        for sensor in self.sensors():
            sensor.rng = rng

    def reset_peaks(self) -> None:
        """Start the per-step peak tracking afresh (done by :meth:`reset`)."""
        self.peaks.reset()

    def step_peaks(self) -> dict[str, dict[str, float]]:
        """Peaks over every physics step since the last reset, by joint
        (:meth:`sea_arm.peaks.StepPeaks.summary`)."""
        return self.peaks.summary()

    def _build_controllers(self) -> None:
        cfg = self.config.controller
        self.controller_params: dict[str, HybridParams] = {}
        recovery = dict.fromkeys(self.servo_names, math.inf)
        if self.load_aware and self.springs:
            inertias = self.model.largest_inertias()
            for name in self.springs:
                v = self.model.v_index[self.model.seas_by_name[name].spring]
                inertia = float(inertias[v, v])
                tau0 = self.config.springs[name].tau0_nm
                recovery[name] = RECOVERY_INERTIAL_SHARE * tau0 / max(inertia, 1e-9)
        for name in self.servo_names:
            joint = self.model.servo_joints[name]
            lower, upper = self.model.position_limits[joint]
            is_sea = name in self.springs
            servo = self.servos[name]
            mode = self.mode if is_sea else "rigid"
            if name in self.held_joints:
                mode = "sea-pid" if (is_sea and self.mode != "rigid") else "rigid"
            self.controller_params[name] = HybridParams(
                tau0_nm=self.config.springs[name].tau0_nm if is_sea else 1.0,
                lower_rad=lower,
                upper_rad=upper,
                spring_stiffness_nm_per_rad=self.springs[name].stiffness_nm_per_rad
                if is_sea
                else None,
                mode=mode,
                kp=cfg.kp,
                ki_per_s=cfg.ki_per_s,
                kd_s=cfg.kd_s,
                integral_limit_rad=math.radians(cfg.integral_limit_deg),
                compensation_gain=cfg.compensation_gain_rad_per_s_per_nm,
                max_rate_rad_s=cfg.max_speed_fraction * servo.no_load_speed_rad_s,
                recovery_time_constant_s=cfg.recovery_time_constant_s,
                recovery_acceleration_rad_s2=recovery[name],
                hysteresis_nm=cfg.hysteresis_nm,
                min_dwell_s=cfg.min_dwell_s,
                guard_deflection_rad=(
                    self.config.springs[name].guard_fraction
                    * self.springs[name].design_deflection_rad
                    if is_sea and self.config.springs[name].guard_fraction > 0
                    else math.inf
                ),
                guard_lead_rad=servo.cap_error_rad,
                # a guard at the design deflection itself (a spring its link's weight holds near
                # it, the arm's shoulder) has no room to look ahead: a sine's growth trips it
                guard_prediction_s=(
                    cfg.guard_prediction_s
                    if is_sea and self.config.springs[name].guard_fraction < 1.0
                    else 0.0
                ),
                guard_rate_rad_s=math.radians(cfg.guard_min_rate_deg_per_s),
                guard_design_rad=(self.springs[name].design_deflection_rad if is_sea else math.inf),
                guard_release_rad=(
                    max(self.config.springs[name].guard_fraction - GUARD_HYSTERESIS, 0.0)
                    * self.springs[name].design_deflection_rad
                    if is_sea
                    else None
                ),
            )
        self.controller_states = {name: HybridState() for name in self.servo_names}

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

    # --- state -----------------------------------------------------------------------------------

    def joint_positions(self) -> dict[str, float]:
        """True angles of every movable joint [rad], by URDF joint name."""
        states = pb.getJointStates(self.body_id, self._all_indices, physicsClientId=self.client_id)
        return {name: st[0] for name, st in zip(self.model.dof_names, states, strict=True)}

    def joint_velocities(self) -> dict[str, float]:
        states = pb.getJointStates(self.body_id, self._all_indices, physicsClientId=self.client_id)
        return {name: st[1] for name, st in zip(self.model.dof_names, states, strict=True)}

    def q_true(self) -> np.ndarray:
        return self.model.q_from_dict(self.joint_positions())

    def arm_angles(self, positions: dict[str, float] | None = None) -> dict[str, float]:
        """Arm angle of every servo joint [rad]: motor + spring on an SEA (eq. 2)."""
        positions = positions if positions is not None else self.joint_positions()
        out = {s.name: positions[s.motor] + positions[s.spring] for s in self.model.seas}
        out.update({name: positions[name] for name in self.model.rigid})
        return out

    def equilibrium(self, arm_angles: dict[str, float]) -> dict[str, float]:
        """URDF joint angles [rad] at which the springs hold gravity with the arm at ``arm_angles``
        (solved cold: :class:`~sea_arm.feedforward.GravityFeedforward`; rigid mode: no
        deflection)."""
        self.gravity_feedforward.cold_start()
        return self.feedforward(arm_angles, EQUILIBRIUM_ITERATIONS)[1]

    def feedforward(
        self, arm_angles: dict[str, float], iterations: int = EQUILIBRIUM_ITERATIONS
    ) -> tuple[dict[str, float], dict[str, float]]:
        """Goal minus arm angle that holds ``arm_angles`` against gravity, per servo [rad], and the
        static equilibrium joint angles. Includes the spring's and the servo's gravity sag."""
        refs = [arm_angles.get(name, 0.0) for name in self.servo_names]
        ff = self.gravity_feedforward.goals(refs, iterations, self._last_values)
        positions = dict(zip(self.model.dof_names, self.gravity_feedforward.q, strict=True))
        return dict(zip(self.servo_names, ff, strict=True)), positions

    def reset(self, arm_angles: dict[str, float]) -> None:
        """Put the arm at rest at ``arm_angles`` {servo name: rad}, springs at their gravity
        deflection, servos at the static error that holds the load; reset every controller."""
        self._check_angles("arm_angles", arm_angles, limits=True)
        if self.unmanaged:
            self.measure()  # the user's joints enter the gravity model where they are now
        self.gravity_feedforward.cold_start()  # resets are repeatable
        ff, positions = self.feedforward(arm_angles)
        gravity = self.model.gravity(self.model.q_from_dict(positions))
        self._refuse_past_stop(arm_angles, positions, gravity)
        cid, body = self.client_id, self.body_id
        for name, value in positions.items():
            pb.resetJointState(
                body, self.joint_map.joint_index[name], value, 0.0, physicsClientId=cid
            )
        for name in self.servo_names:
            joint = self.model.servo_joints[name]
            servo = self.servos[name]
            goal = servo.set_goal(arm_angles.get(name, 0.0) + ff[name])
            servo.integral = 0.0
            servo.last_error = 0.0
            # the motor sits where the P loop balances its load
            motor = goal - servo.static_error_rad(gravity[self.model.v_index[joint]])
            pb.resetJointState(
                body, self.joint_map.joint_index[joint], motor, 0.0, physicsClientId=cid
            )
        self.armature.sync()
        clamped = [
            name
            for name in self.model.dof_names
            if name in self.clamped or (name.endswith("_spring") and name[:-7] in self.held_joints)
        ]
        if clamped:
            pb.setJointMotorControlArray(
                body,
                self.joint_map.indices(clamped),
                pb.POSITION_CONTROL,
                targetPositions=[self.joint_positions()[n] for n in clamped],
                forces=[LOCK_FORCE_NM] * len(clamped),
                physicsClientId=cid,
            )
        self.controller_states = {name: HybridState() for name in self.servo_names}
        self.reset_peaks()
        self.hold_angles = dict(arm_angles)
        self.last_commands = {}
        self.step_count = 0
        self.is_reset = True
        self.estimator.reset()
        self.measure()

    def _refuse_past_stop(
        self, arm_angles: dict[str, float], positions: dict[str, float], gravity: np.ndarray
    ) -> None:
        """A one-line error where a spring's equilibrium at ``arm_angles`` lies past its stop:
        the spring would sit on its coils, no SEA any more."""
        for sea in self.model.seas:
            if sea.name in self.locked_seas:
                continue
            spring = self.springs[sea.name]
            deflection = positions[sea.spring]
            if abs(deflection) <= spring.hard_stop_rad + 1e-12:
                continue
            load = -float(gravity[self.model.v_index[sea.spring]])
            linear = load / spring.stiffness_nm_per_rad
            raise ConfigError(
                f"arm_angles[{sea.name!r}]",
                arm_angles.get(sea.name, 0.0),
                f"an arm angle the spring can hold: gravity loads it with {abs(load):.3g} N m "
                f"there, past its {math.degrees(spring.hard_stop_rad):.3g} deg stop "
                f"({spring.stop_torque_nm:.3g} N m; the elastic law alone would need "
                f"{math.degrees(linear):.1f} deg): a stiffer spring, a stronger servo or "
                "another pose (sea-arm check)",
            )

    # --- the loop --------------------------------------------------------------------------------

    def measure(self) -> dict[str, JointReading]:
        """Read the sensors and estimate the interaction torques (a controller-period operation)."""
        states = pb.getJointStates(self.body_id, self._all_indices, physicsClientId=self.client_id)
        self._fresh_states = states if self._states_shared else None
        # dof_names is Pinocchio's order, so the readings are the configuration vector itself
        values = self._read_all(states)
        self._last_values = values
        tau = self.estimator.estimate(values)
        readings = {}
        for sea, motor_v, spring_v in self._sea_v:
            readings[sea] = JointReading(values[motor_v], values[spring_v], tau[sea])
        for name, v in self._rigid_v:
            readings[name] = JointReading(values[v], 0.0, 0.0)
        self.last_readings, self.last_tau_interaction = readings, tau
        return readings

    def control(
        self, references: dict[str, float], velocities: dict[str, float] | None = None
    ) -> None:
        """One controller period: sensors, estimator, hybrid controllers, servo goals.

        Args:
            references: arm-angle reference per servo joint [rad]; missing joints hold their reset
                angle, and held joints (single-joint mode) always do.
            velocities: reference velocities [rad/s] for the servo-lag feedforward.
        """
        cfg = self.config.controller
        hold = self.hold_angles
        velocities = velocities or {}
        refs = [references.get(n, hold.get(n, 0.0)) for n in self.servo_names]
        vels = [velocities.get(n, 0.0) for n in self.servo_names]
        for k in self._held_slots:
            refs[k], vels[k] = hold.get(self.servo_names[k], 0.0), 0.0
        readings = self.measure()
        if cfg.gravity_feedforward:
            # at the modified reference the controller holds (offsets of the last period)
            states = self.controller_states
            held = [r + states[n].offset_rad for r, n in zip(refs, self.servo_names, strict=True)]
            ff = self.gravity_feedforward.goals(held, FEEDFORWARD_ITERATIONS, self._last_values)
        else:
            ff = [0.0] * len(refs)
        lead_on = cfg.velocity_feedforward
        dt = self.dt_control
        for k, name in self._driven_slots:
            servo = self.servos[name]
            reading = readings[name]
            inputs = HybridInputs(
                refs[k],
                vels[k],
                reading.motor_rad + reading.spring_rad,
                reading.tau_interaction_nm,
                ff[k] + (vels[k] * servo.time_constant_s if lead_on else 0.0),
                reading.spring_rad,
            )
            command, self.controller_states[name] = hybrid_step(
                self.controller_params[name], self.controller_states[name], inputs, dt
            )
            servo.set_goal(command.goal_rad)
            self.last_commands[name] = command

    def apply_actuators(self) -> None:
        """Spring and servo torques for the next physics step (PyBullet clears them after it)."""
        states = self._fresh_states  # the controller's reading of this same instant, if any
        if states is None:
            states = pb.getJointStates(
                self.body_id, self._torque_indices, physicsClientId=self.client_id
            )
        self._fresh_states = None
        self._forces = forces = [
            torque(st[0], st[1]) for torque, st in zip(self._torque_fns, states, strict=False)
        ]
        peaks = self.peaks  # every step's torques and deflections: the safety peaks
        peaks.forces.extend(forces)
        peaks.deflections.extend([states[k][0] for k in self._spring_ks])
        if len(peaks.forces) >= peaks.fold_at:
            peaks.fold()
        pb.setJointMotorControlArray(
            self.body_id,
            self._torque_indices,
            pb.TORQUE_CONTROL,
            forces=forces,
            physicsClientId=self.client_id,
        )

    def _check_angles(self, key: str, angles: dict[str, float], limits: bool) -> None:
        """Names that are servo joints, finite angles (and, with ``limits``, inside the URDF's
        limits) [rad], or a one-line error."""
        for name, value in angles.items():
            if name not in self._servo_set:
                names = ", ".join(self.servo_names)
                raise ConfigError(f"{key}[{name!r}]", value, f"a servo joint: one of {names}")
            if not (isinstance(value, (int, float)) and math.isfinite(value)):
                raise ConfigError(f"{key}[{name!r}]", value, "a finite angle [rad]")
            if limits:
                lower, upper = self.model.position_limits[self.model.servo_joints[name]]
                if not lower - 1e-9 <= value <= upper + 1e-9:
                    raise ConfigError(f"{key}[{name!r}]", value,
                                      f"an angle within the joint's limits [{lower:.4g}, "
                                      f"{upper:.4g}] rad")  # fmt: skip

    def step(
        self, references: dict[str, float] | None = None, velocities: dict[str, float] | None = None
    ) -> bool:
        """Call before each ``stepSimulation``: runs the controllers when a controller period
        starts (returns True then) and applies the actuator torques."""
        if not self.is_reset:
            raise SeaArmError(
                "SeaRobot.step() before reset(): call robot.reset({joint: angle}) once first "
                "(it puts the arm at rest and starts the controllers)"
            )
        if self._physics_watch is not None:
            self._check_physics()
        tick = self.step_count % self.control_period_steps == 0
        if tick:
            if references and not self._servo_set.issuperset(references):
                self._check_angles("references", references, limits=False)
            self.control(references or {}, velocities)
        self.apply_actuators()
        self.step_count += 1
        return tick

    def watch_physics(self) -> None:
        """Check at every :meth:`step` that the client's time step and gravity are still those
        this robot was built for (:func:`sea_arm.attach.attach` turns it on; about 2.6 us a
        step): the servo model, the controller periods and the gravity model depend on them."""
        gravity = self.model.model.gravity.linear
        self._physics_watch = (self.dt_physics, (gravity[0], gravity[1], gravity[2]))

    def _check_physics(self) -> None:
        params = pb.getPhysicsEngineParameters(physicsClientId=self.client_id)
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

    def servo_torques(self) -> dict[str, float]:
        """Torques the servos applied in the last physics step [N m]."""
        torques = dict.fromkeys(self.held_joints, math.nan)  # clamped: no servo torque
        torques.update(
            {self.driven[i]: self._forces[k] for i, (k, _) in enumerate(self._servo_slots)}
        )
        return torques
