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

import math
from dataclasses import dataclass

import numpy as np
import pybullet as pb

from .config import Config
from .controller import HybridCommand, HybridInputs, HybridParams, HybridState, hybrid_step
from .errors import ConfigError, ModelError
from .estimator import InteractionEstimator
from .model import PyBulletJointMap, RobotModel
from .sensors import SERVO_RESOLUTION_RAD, AngleSensor
from .servo import DynamixelServo
from .spring import SpringModel

LOCK_FORCE_NM = 1.0e3  # maximum torque of the constraint that locks a spring in rigid mode [N m]
EQUILIBRIUM_ITERATIONS = 30  # fixed-point iterations for the gravity deflection of the springs


@dataclass
class JointReading:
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
        held_joints: servo joints that ignore the references and hold their reset angle
            (single-joint mode); their controllers never switch.
    """

    def __init__(
        self,
        client_id: int,
        body_id: int,
        model: RobotModel,
        config: Config,
        rng: np.random.Generator | None = None,
        held_joints: tuple[str, ...] = (),
    ):
        self.client_id, self.body_id, self.model, self.config = client_id, body_id, model, config
        self.rng = rng if rng is not None else np.random.default_rng(config.seed)
        self.dt_physics = 1.0 / config.physics.rate_hz
        self.control_period_steps = max(1, round(config.physics.rate_hz / config.controller.rate_hz))
        self.dt_control = self.control_period_steps * self.dt_physics
        self.mode = config.controller.mode
        self.held_joints = tuple(held_joints)
        for name in self.held_joints:
            if name not in model.servo_joints:
                raise ConfigError("held_joints", name, f"one of {', '.join(model.servo_joints)}")

        self.joint_map = PyBulletJointMap(pb, body_id, client_id)
        missing = set(model.dof_names) - set(self.joint_map.movable)
        if missing:
            raise ModelError(f"PyBullet body lacks joints {sorted(missing)} of {model.urdf_path.name}")
        self.sea_names = [sea.name for sea in model.seas]
        self.servo_names = list(model.servo_joints)
        for name in self.servo_names:
            if name not in config.servos:
                raise ConfigError(f"servos.{name}", None, "a [servos.NAME] table for every servo joint")
        for name in self.sea_names:
            if name not in config.springs:
                raise ConfigError(f"springs.{name}", None, "a [springs.NAME] table for every SEA")

        self.springs = {s.name: SpringModel.from_config(config.springs[s.name]) for s in model.seas}
        quantised = config.sensors.servo_quantisation and not config.sensors.ideal
        self.servos: dict[str, DynamixelServo] = {}
        for name, joint in model.servo_joints.items():
            lower, upper = model.position_limits[joint]
            self.servos[name] = DynamixelServo(config.servos[name], lower, upper, quantised)

        ideal = config.sensors.ideal
        noise = 0.0 if ideal else math.radians(config.sensors.noise_std_deg)
        servo_res = None if (ideal or not config.sensors.servo_quantisation) else SERVO_RESOLUTION_RAD
        spring_res = None if ideal else math.radians(config.sensors.encoder_resolution_deg)
        self.servo_sensor = AngleSensor(servo_res, noise, self.rng)
        self.spring_sensor = AngleSensor(spring_res, noise, self.rng)
        self.estimator = InteractionEstimator(model, self.springs, config.estimator, self.dt_control)

        self._build_slots()
        self._build_controllers()
        self._configure_pybullet()
        self.step_count = 0
        self.last_commands: dict[str, HybridCommand] = {}
        self.last_readings: dict[str, JointReading] = {}
        self.last_tau_interaction: dict[str, float] = {}

    # --- set-up --------------------------------------------------------------------------------

    def _build_slots(self) -> None:
        """Index lists for the per-step loop: PyBullet joint index per torque-controlled dof."""
        model = self.model
        self.locked_springs = self.mode == "rigid"
        torque_joints = [s.motor for s in model.seas] + list(model.rigid)
        if not self.locked_springs:
            torque_joints += [s.spring for s in model.seas]
        self._torque_names = torque_joints
        self._torque_indices = self.joint_map.indices(torque_joints)
        self._forces = [0.0] * len(torque_joints)
        slot = {name: k for k, name in enumerate(torque_joints)}
        self._servo_slots = [(slot[model.servo_joints[n]], self.servos[n]) for n in self.servo_names]
        self._spring_slots = (
            []
            if self.locked_springs
            else [(slot[s.spring], self.springs[s.name]) for s in model.seas]
        )
        self._all_indices = self.joint_map.indices(model.dof_names)
        self._q_slot = [model.v_index[name] for name in model.dof_names]

    def _build_controllers(self) -> None:
        cfg = self.config.controller
        self.controller_params: dict[str, HybridParams] = {}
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
                spring_stiffness_nm_per_rad=self.springs[name].stiffness_nm_per_rad if is_sea else None,
                mode=mode,
                kp=cfg.kp,
                ki_per_s=cfg.ki_per_s,
                kd_s=cfg.kd_s,
                integral_limit_rad=math.radians(cfg.integral_limit_deg),
                compensation_gain=cfg.compensation_gain_rad_per_s_per_nm,
                max_rate_rad_s=cfg.max_speed_fraction * servo.no_load_speed_rad_s,
                recovery_time_constant_s=cfg.recovery_time_constant_s,
                hysteresis_nm=cfg.hysteresis_nm,
                min_dwell_s=cfg.min_dwell_s,
            )
        self.controller_states = {name: HybridState() for name in self.servo_names}

    def _configure_pybullet(self) -> None:
        cid, body = self.client_id, self.body_id
        for j in range(-1, pb.getNumJoints(body, physicsClientId=cid)):
            pb.changeDynamics(body, j, linearDamping=0.0, angularDamping=0.0, jointDamping=0.0,
                              physicsClientId=cid)  # fmt: skip
        # Disable PyBullet's default velocity motors: torque control only.
        pb.setJointMotorControlArray(body, self._all_indices, pb.VELOCITY_CONTROL,
                                     forces=[0.0] * len(self._all_indices), physicsClientId=cid)  # fmt: skip
        if self.locked_springs:
            springs = self.joint_map.indices([s.spring for s in self.model.seas])
            pb.setJointMotorControlArray(
                body, springs, pb.POSITION_CONTROL, targetPositions=[0.0] * len(springs),
                forces=[LOCK_FORCE_NM] * len(springs), physicsClientId=cid,
            )  # fmt: skip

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
        """URDF joint angles [rad] at which the springs hold gravity with the arm at ``arm_angles``.

        Solves :math:`K_s\\theta_s = -g_s(q)` by fixed-point iteration (rigid mode: no deflection).
        """
        positions = {name: 0.0 for name in self.model.dof_names}
        for name in self.model.rigid:
            positions[name] = arm_angles.get(name, 0.0)
        for sea in self.model.seas:
            positions[sea.motor] = arm_angles.get(sea.name, 0.0)
        if self.locked_springs:
            return positions
        for _ in range(EQUILIBRIUM_ITERATIONS):
            gravity = self.model.gravity(self.model.q_from_dict(positions))
            for sea in self.model.seas:
                deflection = -gravity[self.model.v_index[sea.spring]] / self.springs[sea.name].stiffness_nm_per_rad
                positions[sea.spring] = deflection
                positions[sea.motor] = arm_angles.get(sea.name, 0.0) - deflection
        return positions

    def feedforward(self, arm_angles: dict[str, float]) -> tuple[dict[str, float], dict[str, float]]:
        """Goal minus arm angle that holds ``arm_angles`` against gravity, per servo [rad], and the
        static equilibrium joint angles. Includes the spring's and the servo's gravity sag."""
        positions = self.equilibrium(arm_angles)
        gravity = self.model.gravity(self.model.q_from_dict(positions))
        out = {}
        for name in self.servo_names:
            joint = self.model.servo_joints[name]
            sag = self.servos[name].static_error_rad(gravity[self.model.v_index[joint]])
            out[name] = positions[joint] - arm_angles.get(name, 0.0) + sag
        return out, positions

    def reset(self, arm_angles: dict[str, float]) -> None:
        """Put the arm at rest at ``arm_angles`` {servo name: rad}, springs at their gravity
        deflection, servos at the static error that holds the load; reset every controller."""
        ff, positions = self.feedforward(arm_angles)
        gravity = self.model.gravity(self.model.q_from_dict(positions))
        cid, body = self.client_id, self.body_id
        for name, value in positions.items():
            pb.resetJointState(body, self.joint_map.joint_index[name], value, 0.0, physicsClientId=cid)
        for name in self.servo_names:
            joint = self.model.servo_joints[name]
            servo = self.servos[name]
            goal = servo.set_goal(arm_angles.get(name, 0.0) + ff[name])
            servo.integral = 0.0
            servo.last_error = 0.0
            # the motor sits where the P loop balances its load
            motor = goal - servo.static_error_rad(gravity[self.model.v_index[joint]])
            pb.resetJointState(body, self.joint_map.joint_index[joint], motor, 0.0, physicsClientId=cid)
        self.controller_states = {name: HybridState() for name in self.servo_names}
        self.hold_angles = dict(arm_angles)
        self.last_commands = {}
        self.step_count = 0
        self.estimator.reset()
        self.measure()

    # --- the loop ----------------------------------------------------------------------------------

    def measure(self) -> dict[str, JointReading]:
        """Read the sensors and estimate the interaction torques (a controller-period operation)."""
        states = pb.getJointStates(self.body_id, self._all_indices, physicsClientId=self.client_id)
        measured = {}
        for name, st in zip(self.model.dof_names, states, strict=True):
            sensor = self.spring_sensor if name.endswith("_spring") else self.servo_sensor
            measured[name] = sensor.read(st[0])
        q = np.zeros(self.model.model.nq)
        for name, value in measured.items():
            q[self.model.v_index[name]] = value
        tau = self.estimator.estimate(q)
        readings = {}
        for sea in self.model.seas:
            readings[sea.name] = JointReading(measured[sea.motor], measured[sea.spring], tau[sea.name])
        for name in self.model.rigid:
            readings[name] = JointReading(measured[name], 0.0, 0.0)
        self.last_readings, self.last_tau_interaction = readings, tau
        return readings

    def control(self, references: dict[str, float], velocities: dict[str, float] | None = None) -> None:
        """One controller period: sensors, estimator, hybrid controllers, servo goals.

        Args:
            references: arm-angle reference per servo joint [rad]; missing joints hold their reset
                angle, and held joints (single-joint mode) always do.
            velocities: reference velocities [rad/s] for the servo-lag feedforward.
        """
        cfg = self.config.controller
        refs = {n: references.get(n, self.hold_angles.get(n, 0.0)) for n in self.servo_names}
        vels = {n: (velocities or {}).get(n, 0.0) for n in self.servo_names}
        for name in self.held_joints:
            refs[name], vels[name] = self.hold_angles.get(name, 0.0), 0.0
        readings = self.measure()
        ff = self.feedforward(refs)[0] if cfg.gravity_feedforward else dict.fromkeys(refs, 0.0)
        for name in self.servo_names:
            servo = self.servos[name]
            lead = vels[name] * servo.time_constant_s if cfg.velocity_feedforward else 0.0
            reading = readings[name]
            inputs = HybridInputs(
                reference_rad=refs[name],
                reference_velocity_rad_s=vels[name],
                arm_angle_rad=reading.motor_rad + reading.spring_rad,
                tau_interaction_nm=reading.tau_interaction_nm,
                feedforward_rad=ff[name] + lead,
            )
            command, self.controller_states[name] = hybrid_step(
                self.controller_params[name], self.controller_states[name], inputs, self.dt_control
            )
            servo.set_goal(command.goal_rad)
            self.last_commands[name] = command

    def apply_actuators(self) -> None:
        """Spring and servo torques for the next physics step (PyBullet clears them after it)."""
        states = pb.getJointStates(self.body_id, self._torque_indices, physicsClientId=self.client_id)
        forces = self._forces
        dt = self.dt_physics
        for k, spring in self._spring_slots:
            st = states[k]
            forces[k] = spring.torque(st[0], st[1])
        for k, servo in self._servo_slots:
            st = states[k]
            forces[k] = servo.torque(st[0], st[1], dt)
        pb.setJointMotorControlArray(self.body_id, self._torque_indices, pb.TORQUE_CONTROL,
                                     forces=forces, physicsClientId=self.client_id)  # fmt: skip

    def step(self, references: dict[str, float] | None = None,
             velocities: dict[str, float] | None = None) -> bool:  # fmt: skip
        """Call before each ``stepSimulation``: runs the controllers when a controller period
        starts (returns True then) and applies the actuator torques."""
        tick = self.step_count % self.control_period_steps == 0
        if tick:
            self.control(references or {}, velocities)
        self.apply_actuators()
        self.step_count += 1
        return tick

    def servo_torques(self) -> dict[str, float]:
        """Torques the servos applied in the last physics step [N m]."""
        return {self.servo_names[i]: self._forces[k] for i, (k, _) in enumerate(self._servo_slots)}
