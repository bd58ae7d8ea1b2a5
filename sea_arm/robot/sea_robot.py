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
from typing import Any

import numpy as np
import pybullet as pb

from ..actuator.armature import RotorArmature
from ..actuator.sensors import SERVO_RESOLUTION_RAD, AngleSensor
from ..actuator.servo import DynamixelServo, plant_servo_config
from ..actuator.spring import SpringModel, TabulatedSpringModel
from ..config.schema import Config
from ..control.hybrid import HybridCommand, HybridInputs, HybridParams, HybridState, hybrid_step
from ..errors import ConfigError, ModelError, SeaArmError
from ..model.dynamics import PyBulletJointMap, RobotModel
from .estimator import InteractionEstimator
from .feedforward import EQUILIBRIUM_ITERATIONS, FEEDFORWARD_ITERATIONS
from .pybullet_setup import LOCK_FORCE_NM, PyBulletSetup
from .sensing import JointReading, SensorSuite

# the deflection guard lets go this fraction of the design deflection below where it engaged
GUARD_HYSTERESIS = 0.15
# load-aware recovery (attach): the offset's acceleration I a stays under this share of tau0, so
# that with the spring mode's overshoot (up to 2 I a) the return from a yield reads under tau0/2
RECOVERY_INERTIAL_SHARE = 0.25


def _scaled_spring(spring: SpringModel, plant) -> SpringModel:
    """The spring as the plant has it: stiffness (and its stop) and damping scaled."""
    if plant.ks_scale == 1.0 and plant.damping_scale == 1.0:
        return spring
    scaled: dict[str, Any] = {}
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


class SeaRobot(PyBulletSetup, SensorSuite):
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
            :data:`RECOVERY_INERTIAL_SHARE` x tau0 / I (:func:`sea_arm.robot.attach.attach` does;
            our own robots keep the paper's exponential recovery).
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
            # the servo as the hardware has it (friction, backlash, sag: plant only)
            self.servos[name] = DynamixelServo(
                plant_servo_config(config.servos[name], config.plant),
                lower,
                upper,
                quantised,
                self.dt_physics,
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
        self._build_backlash()
        self._build_latency()
        self._build_readers()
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

    def reset_peaks(self) -> None:
        """Start the per-step peak tracking afresh (done by :meth:`reset`)."""
        self.peaks.reset()

    def step_peaks(self) -> dict[str, dict[str, float]]:
        """Peaks over every physics step since the last reset, by joint
        (:meth:`sea_arm.robot.peaks.StepPeaks.summary`)."""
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
        (solved cold: :class:`~sea_arm.robot.feedforward.GravityFeedforward`; rigid mode: no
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
        # a gear train with backlash: the horn where the spring's load pushes it, the rotor half
        # the dead band behind (the servo holds the horn, which its encoder reads)
        behind = {}
        for name, half in self._backlash_halves.items():
            spring = self.model.seas_by_name[name].spring
            side = 1.0 if positions[spring] > 0 else (-1.0 if positions[spring] < 0 else 0.0)
            positions[spring] += side * half
            behind[name] = side * half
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
            motor -= behind.get(name, 0.0)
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
        if self._history is not None:
            self._history.clear()
        self._pending_goals = []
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
            if self._write_delay_steps:  # the goal reaches the servo when the bus delivers it
                due = self.step_count + self._write_delay_steps
                self._pending_goals.append((due, servo, command.goal_rad))
            else:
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
        deflections = [states[k][0] for k in self._spring_ks]
        if self._backlash:
            self._backlash_torques(states, forces, deflections)
        if self._history is not None:  # the readings' past, for a bus that delivers them late
            self._history.append(
                states
                if self._states_shared
                else pb.getJointStates(
                    self.body_id, self._all_indices, physicsClientId=self.client_id
                )
            )
        peaks = self.peaks  # every step's torques and deflections: the safety peaks
        if self._friction_slots:  # a servo's load is its motor's torque against the cap
            loads = list(forces)
            fns = self._torque_fns
            for k, servo, own in self._friction_slots:
                if fns[k] is own:  # (a torque set from outside stays as it is)
                    loads[k] = servo.motor_nm
            peaks.forces.extend(loads)
        else:
            peaks.forces.extend(forces)
        peaks.deflections.extend(deflections)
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
        if self._pending_goals:
            now = self.step_count
            for due, servo, goal in self._pending_goals:
                if due <= now:
                    servo.set_goal(goal)
            self._pending_goals = [g for g in self._pending_goals if g[0] > now]
        self.apply_actuators()
        self.step_count += 1
        return tick

    def servo_torques(self) -> dict[str, float]:
        """Torques the servos applied in the last physics step [N m]."""
        torques = dict.fromkeys(self.held_joints, math.nan)  # clamped: no servo torque
        torques.update(
            {self.driven[i]: self._forces[k] for i, (k, _) in enumerate(self._servo_slots)}
        )
        return torques
