"""The SEA robot's sensors: the servo encoders (one per resolution), the spring encoder, their
readings in one noise draw, and the torque estimate from them (a controller-period operation)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
import pybullet as pb

from ..actuator.sensors import AngleSensor, quantise
from ..actuator.servo import DynamixelServo

if TYPE_CHECKING:
    from ..model.dynamics import RobotModel
    from .estimator import InteractionEstimator


class JointReading(NamedTuple):
    """One controller period's measurements of one servo joint [rad, N m]."""

    motor_rad: float
    spring_rad: float  # 0 on a rigid joint
    tau_interaction_nm: float  # 0 on a rigid joint


class SensorSuite:
    """What :class:`~sea_arm.robot.sea_robot.SeaRobot` reads: its sensors and its measurement."""

    # set by SeaRobot.__init__ and PyBulletSetup._build_slots
    client_id: int
    body_id: int
    model: RobotModel
    rng: np.random.Generator
    servo_names: list[str]
    servos: dict[str, DynamixelServo]
    unmanaged: list[str]
    servo_sensor: AngleSensor
    spring_sensor: AngleSensor
    _servo_sensors: dict[float, AngleSensor]
    estimator: InteractionEstimator
    _all_indices: list[int]
    _states_shared: bool
    _fresh_states: Any
    _sea_v: list[tuple[str, int, int]]
    _rigid_v: list[tuple[str, int]]
    _last_values: list[float]
    last_readings: dict[str, JointReading]
    _history: Any
    _backlash_v: list[tuple[int, int, float]]
    last_tau_interaction: dict[str, float]

    def _build_readers(self) -> None:
        """Which sensor reads each dof, in Pinocchio's order: the spring encoder, a servo's
        encoder (by its resolution), or the true angle (a joint of the user's)."""
        model = self.model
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
        noisy = [(k, sensor) for k, sensor in enumerate(self._read_sensors)
                 if sensor is not None and sensor.noise_std_rad > 0.0]  # fmt: skip
        if not noisy:
            return [read(st[0]) for read, st in zip(self._read_fns, states, strict=False)]
        rngs = {id(sensor.rng) for _, sensor in noisy}
        if len(rngs) > 1:  # sensors with generators of their own: one draw each
            return [read(st[0]) for read, st in zip(self._read_fns, states, strict=False)]
        stds = [sensor.noise_std_rad for _, sensor in noisy]
        draws = noisy[0][1].rng.normal(0.0, stds).tolist()
        angles = [st[0] for st in states]
        for (k, _), draw in zip(noisy, draws, strict=True):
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

    def measure(self) -> dict[str, JointReading]:
        """Read the sensors and estimate the interaction torques (a controller-period operation)."""
        states = pb.getJointStates(self.body_id, self._all_indices, physicsClientId=self.client_id)
        self._fresh_states = states if self._states_shared else None
        history = self._history
        if history:  # the bus delivers readings _read_delay_steps old
            states = history[0]  # the oldest: _read_delay_steps ago once the bus is running
        if self._backlash_v:  # the servo's encoder reads the horn, the spring's its deflection
            states = [tuple(st) for st in states]
            for v_motor, v_spring, half in self._backlash_v:
                d = states[v_spring][0]
                clip = half if d > half else (-half if d < -half else d)
                states[v_motor] = (states[v_motor][0] + clip, states[v_motor][1])
                states[v_spring] = (d - clip, states[v_spring][1])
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
