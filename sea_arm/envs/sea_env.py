"""Gymnasium environments on the sea-arm simulator, human models and controllers.

One environment step is one controller period (10 ms by default): the policy's action shifts the
references the hybrid controllers track, the controllers (and their safety limits) run below it,
and physics runs at 1 kHz. No second copy of the physics: the worlds are
:class:`sea_arm.world.simulation.Simulation`, reset in place between episodes.
"""

from __future__ import annotations

import json
import math
from abc import abstractmethod

import gymnasium as gym
import numpy as np
import pybullet as pb
from gymnasium import spaces

from ..config.build import merge
from ..config.schema import Config
from ..errors import SeaArmError
from ..robot.peaks import SATURATION_FRACTION
from ..runner.run import build_config
from ..safety.metrics import ISO_QUASI_STATIC_N
from ..scenarios.social import handshake_trajectory, person_to_world, wave_trajectory
from ..world.disturbance import Push, TipPush
from ..world.human import HandCoupling, pull_profile, shake_motion
from ..world.population import RANGES, Person
from ..world.simulation import Simulation

FEATURES = ("arm_rad", "velocity_rad_s", "spring_rad", "tau_interaction_nm", "reference_rad",
            "mode")  # fmt: skip
# observation bounds per feature (low, high); observations are clipped to them (in practice a
# no-op: the arm angles stay within the joint limits +- the spring's hard stop)
BOUNDS = {
    "arm_rad": (-2 * math.pi, 2 * math.pi),
    "velocity_rad_s": (-50.0, 50.0),
    "spring_rad": (-0.5, 0.5),
    "tau_interaction_nm": (-20.0, 20.0),
    "reference_rad": (-2 * math.pi, 2 * math.pi),
    "mode": (0.0, 1.0),
}
PALM_BOUND_M = 2.0


class ActionError(SeaArmError, ValueError):
    """An action that is not one finite number per SEA joint; names the action and what was
    expected. Raised before anything is simulated: the environment is unchanged."""


class SeaArmEnv(gym.Env):
    """Base class: a scenario's robot, gesture and person as a Gymnasium environment.

    **Observation** (``float32``), for each servo joint in :attr:`joint_names` order, six values:

    ============================  =======  ===========================================
    feature                       unit     bounds
    ============================  =======  ===========================================
    arm angle (motor + spring)    rad      [-2 pi, 2 pi]
    arm angular velocity          rad/s    [-50, 50]
    spring deflection (0: rigid)  rad      [-0.5, 0.5]
    interaction-torque estimate   N m      [-20, 20]
    reference (original)          rad      [-2 pi, 2 pi]
    controller mode               -        0 nominal, 1 torque compensation
    ============================  =======  ===========================================

    then, with ``palm_position=True``, the palm (or bench tip) position in world axes [m],
    bounds [-2, 2].

    **Action** (``float32``, [-1, 1] per SEA joint): a residual offset of that joint's arm-angle
    reference, ``action x max_residual_deg``. The hybrid controller below still switches on its
    threshold and keeps the modified reference inside the joint limits. Finite values outside
    [-1, 1] are clipped to it. An action of another shape, or with a NaN or an infinity, raises
    :class:`ActionError` (a ``ValueError``) naming it and what is expected, before anything is
    simulated: the step does not happen, the episode can go on, and ``reset()`` works as ever.

    **Reward** = ``-(w_tracking r_t + w_torque r_q + w_contact r_c + w_action r_a)`` with
    ``r_t`` the sum of squared tracking errors [rad^2], ``r_q`` the sum of squared servo torques
    as fractions of their maximum, ``r_c`` the squared contact force as a fraction of the
    ISO/TS 15066 limit of the region touched, ``r_a`` the squared action; each term is in
    ``info["reward_components"]``. **Terminated** on a safety violation: a servo saturated at its
    Torque Limit for ``overload_steps`` periods, a spring beyond its design deflection, or NaN
    (``info["violation"]`` says which); the penalty ``w_violation`` is added then. Physics that
    diverges to NaN ends the step there (the models below cannot run on NaN); its non-finite
    reward terms count 0, so observation and reward stay finite; a step taken after it terminates
    again, and ``reset()`` recovers. **Truncated**
    by the ``TimeLimit`` wrapper of the registration (the gesture's length). All randomness (the
    person) comes from ``self.np_random``: ``reset(seed=...)`` fixes the episode.

    **Rendering**: ``render_mode="rgb_array"`` (PyBullet's TinyRenderer, 320 x 240, no display)
    or ``"human"`` (a live meshcat viewer on 127.0.0.1, closed with the environment).
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 25}
    scenario = ""  # the sea-arm scenario whose configuration and gesture this env uses
    region = "hand"
    tip = ""  # the frame of the palm feature ("": the robot description's grasp frame)

    def __init__(
        self,
        render_mode: str | None = None,
        palm_position: bool = False,
        max_residual_deg: float = 5.0,
        w_tracking: float = 10.0,
        w_torque: float = 0.1,
        w_contact: float = 1.0,
        w_action: float = 0.01,
        w_violation: float = 10.0,
        overload_steps: int = 2,
        config_sets: tuple[str, ...] = (),
        robot: str | None = None,
    ):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode={render_mode!r}: one of {self.metadata['render_modes']}")
        self.render_mode = render_mode
        self.palm_position = palm_position
        self.max_residual_rad = math.radians(max_residual_deg)
        self.weights = {"tracking": w_tracking, "torque": w_torque, "contact": w_contact,
                        "action": w_action}  # fmt: skip
        self.w_violation = w_violation
        self.overload_steps = overload_steps
        sets = ([f"robot={json.dumps(str(robot))}"] if robot else []) + list(config_sets)
        self.base_config: Config = build_config(self.scenario, sets=sets)
        self.sim = Simulation(self.base_config)
        self.tip = self.tip or self.sim.model.hand_frame
        self.robot = self.sim.robot
        self.joint_names = list(self.robot.servo_names)
        self.sea_names = [n for n in self.joint_names if n in self.robot.springs]
        self.gesture = self.make_gesture()
        low = np.array([BOUNDS[f][0] for _ in self.joint_names for f in FEATURES], np.float32)
        high = np.array([BOUNDS[f][1] for _ in self.joint_names for f in FEATURES], np.float32)
        if palm_position:
            low = np.concatenate([low, np.full(3, -PALM_BOUND_M, np.float32)])
            high = np.concatenate([high, np.full(3, PALM_BOUND_M, np.float32)])
        self.observation_space = spaces.Box(low, high, dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (len(self.sea_names),), dtype=np.float32)
        self._person = None
        self._viewer = None  # (LiveWindow, RunScene) of render_mode="human"

    # --- to specialise ---------------------------------------------------------------------

    @abstractmethod
    def make_gesture(self):
        """The reference: ``t -> (arm angles, velocities)`` by servo name."""

    @abstractmethod
    def make_person(self, rng: np.random.Generator):
        """The episode's person (an ExternalLoad or None), drawn from ``rng``."""

    # --- Gymnasium API ---------------------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if not self._state_is_finite():  # diverged physics (NaN bases too): the world as loaded
            self.sim.reconfigure(self.base_config)  # and a new robot: no controller state kept
            self.robot = self.sim.robot
        # sensor noise from the episode's generator too: reset(seed=...) fixes everything
        sensor_rng = np.random.default_rng(int(self.np_random.integers(2**63)))
        self.robot.set_sensor_rng(sensor_rng)  # every encoder, whatever its resolution
        self.sim.loads.clear()
        self.sim.reset(self.gesture(0.0)[0])
        self._person = self.make_person(self.np_random)
        if self._person is not None:
            self.sim.loads.append(self._person)
        self._saturated = dict.fromkeys(self.joint_names, 0)
        return self._observation(), {}

    def step(self, action):
        action = np.clip(self._checked_action(action), -1.0, 1.0)
        period = self.robot.control_period_steps
        refs, vels = self.gesture(self.sim.time_s)
        refs = dict(refs)
        for name, value in zip(self.sea_names, action, strict=True):
            refs[name] += float(value) * self.max_residual_rad
        peak_torque = dict.fromkeys(self.joint_names, 0.0)
        peak_force = 0.0
        for _ in range(period):
            try:
                self.sim.step(refs, vels)
            except (ValueError, SeaArmError):  # e.g. an encoder cannot count a NaN angle
                if self._state_is_finite():
                    raise
                break  # the physics diverged: terminated ("NaN") below
            torques = self.robot.servo_torques()
            for name in self.joint_names:
                peak_torque[name] = max(peak_torque[name], abs(torques[name]))
            peak_force = max(peak_force, self._contact_force())
        observation = self._observation()
        components, violation = self._reward_terms(refs, peak_torque, peak_force, action)
        if violation == "NaN":  # the penalty says it; a NaN reward would poison the learner
            components = {k: v if math.isfinite(v) else 0.0 for k, v in components.items()}
        reward = -sum(self.weights[k] * v for k, v in components.items())
        terminated = violation is not None
        if terminated:
            reward -= self.w_violation
        info = {"reward_components": components, "violation": violation,
                "contact_force_n": peak_force}  # fmt: skip
        return observation, float(reward), terminated, False, info

    def render(self):
        if self.render_mode == "rgb_array":
            return _tiny_render(self.sim)
        if self.render_mode == "human":
            from ..viz.live import LiveWindow
            from ..viz.scene import RecordingWindow, RunScene

            if self._viewer is None:
                window = LiveWindow()
                print(f"meshcat viewer: {window.web_url}")
                scene = RunScene(self.robot.model, None, RecordingWindow(live=window))
                scene.build()
                self._viewer = (window, scene)
            modes = {n: c.compensating for n, c in self.robot.last_commands.items()}
            self._viewer[1].show(self.robot.q_true(), modes)
        return None

    def close(self):
        if self._viewer is not None:
            self._viewer[0].close()
            self._viewer = None
        if self.sim is not None:
            self.sim.close()
            self.sim = None

    # --- internals -------------------------------------------------------------------------

    def _checked_action(self, action) -> np.ndarray:
        """``action`` as float64, or :class:`ActionError` if it is not one finite number per SEA
        joint (checked before it can reach the controllers' state)."""
        expected = f"one finite number in [-1, 1] per SEA joint {self.sea_names}"
        try:
            values = np.asarray(action, dtype=np.float64)
        except (TypeError, ValueError):
            raise ActionError(f"action={action!r}: not numbers; expected {expected}") from None
        if values.shape != self.action_space.shape:
            raise ActionError(
                f"action of shape {values.shape}: expected shape {self.action_space.shape}, "
                f"{expected}"
            )
        named = zip(self.sea_names, values.tolist(), strict=True)
        bad = [f"{name}={value}" for name, value in named if not math.isfinite(value)]
        if bad:
            raise ActionError(f"action {', '.join(bad)}: not finite; expected {expected}")
        return values

    def _state_is_finite(self) -> bool:
        """Whether the robot's base pose and every joint angle and speed are numbers."""
        robot = self.robot
        position, orientation = pb.getBasePositionAndOrientation(
            robot.body_id, physicsClientId=self.sim.client_id
        )
        values = [*position, *orientation, *robot.joint_positions().values(),
                  *robot.joint_velocities().values()]  # fmt: skip
        return all(math.isfinite(v) for v in values)

    def _contact_force(self) -> float:
        person = self._person
        if person is None:
            return 0.0
        if isinstance(person, HandCoupling):
            return math.sqrt(sum(f * f for f in person.last_force))
        if isinstance(person, TipPush):
            return abs(person.force_now(self.sim.time_s))
        return 0.0

    def _observation(self) -> np.ndarray:
        robot = self.robot
        positions = robot.joint_positions()
        velocities = robot.joint_velocities()
        arm = robot.arm_angles(positions)
        refs = self.gesture(self.sim.time_s)[0]
        values = []
        for name in self.joint_names:
            joint = robot.model.servo_joints[name]
            is_sea = name in robot.springs
            spring = f"{name}_spring"
            command = robot.last_commands.get(name)
            values += [
                arm[name],
                velocities[joint] + (velocities[spring] if is_sea else 0.0),
                positions[spring] if is_sea else 0.0,
                robot.last_tau_interaction.get(name, 0.0),
                refs.get(name, 0.0),
                float(command.compensating) if command is not None else 0.0,
            ]
        if self.palm_position:
            values += list(robot.model.frame_position(robot.q_true(), self.tip))
        observation = np.nan_to_num(np.asarray(values, dtype=np.float32), nan=0.0)
        return observation.clip(self.observation_space.low, self.observation_space.high)

    def _reward_terms(self, refs, peak_torque, peak_force, action):
        robot = self.robot
        arm = robot.arm_angles()
        tracking = sum((arm[n] - refs[n]) ** 2 for n in self.joint_names)
        torque = sum(
            (peak_torque[n] / robot.servos[n].max_torque_nm) ** 2 for n in self.joint_names
        )
        contact = (peak_force / ISO_QUASI_STATIC_N[self.region]) ** 2
        components = {"tracking": tracking, "torque": torque, "contact": contact,
                      "action": float(np.sum(action**2))}  # fmt: skip
        violation = None
        for name in self.joint_names:
            saturated = peak_torque[name] >= SATURATION_FRACTION * robot.servos[name].max_torque_nm
            self._saturated[name] = self._saturated[name] + 1 if saturated else 0
            if self._saturated[name] >= self.overload_steps:
                violation = f"servo overload: {name}"
        positions = robot.joint_positions()
        for name, spring in robot.springs.items():
            if abs(positions[f"{name}_spring"]) > spring.design_deflection_rad:
                violation = f"spring beyond its design deflection: {name}"
        if not all(math.isfinite(v) for v in positions.values()):
            violation = "NaN"
        return components, violation


def _tiny_render(sim: Simulation, width: int = 320, height: int = 240) -> np.ndarray:
    """An RGB image from PyBullet's TinyRenderer (no display needed)."""
    cid = sim.client_id
    target, distance = sim.description.view
    view = pb.computeViewMatrixFromYawPitchRoll(target, distance, 60.0, -15.0, 0.0, 2,
                                                physicsClientId=cid)  # fmt: skip
    projection = pb.computeProjectionMatrixFOV(50.0, width / height, 0.05, 5.0, physicsClientId=cid)
    image = pb.getCameraImage(width, height, view, projection, renderer=pb.ER_TINY_RENDERER,
                              physicsClientId=cid)[2]  # fmt: skip
    return np.reshape(np.asarray(image, dtype=np.uint8), (height, width, 4))[:, :, :3]


def _uniform(rng, key):
    low, high = RANGES[key]
    return float(rng.uniform(low, high))


class HandshakeEnv(SeaArmEnv):
    """The ``handshake`` scenario: reach, a person (drawn from ``sea_arm.world.population``'s ranges
    with ``self.np_random``) grips, shakes and maybe tugs, release, return."""

    scenario = "handshake"

    def make_gesture(self):
        return handshake_trajectory(self.sim, self.base_config.scenario)

    def make_person(self, rng):
        draws = {key: _uniform(rng, key) for key in RANGES}
        p = merge(self.base_config, {"scenario": Person(0, draws).scenario_overrides()}).scenario
        grip = self.gesture.marks["grip"]
        shake = shake_motion(grip + p.shake_delay_s, p.shake_duration_s, p.shake_frequency_hz,
                             p.shake_amplitude_m)  # fmt: skip
        tug = pull_profile(grip + p.tug_start_s, p.tug_rise_s, p.tug_hold_s, p.tug_release_s,
                           person_to_world(self.sim.description, p.tug_force_n))  # fmt: skip
        description = self.sim.description
        return HandCoupling(description.hand_link, description.palm_m, grip, grip + p.contact_s,
                            p.grasp_s,
                            p.release_s, p.grip_stiffness_n_per_m, p.grip_damping_n_s_per_m,
                            shake, tug)  # fmt: skip


class WaveEnv(SeaArmEnv):
    """The ``wave`` scenario; with probability 1/2 a person grabs the forearm for 0.5-1.5 s at a
    random moment of the wave."""

    scenario = "wave"
    region = "lower arm"

    def make_gesture(self):
        return wave_trajectory(self.sim, self.base_config.scenario)

    def make_person(self, rng):
        p = self.base_config.scenario
        if rng.uniform() < 0.5:
            return None
        start = self.gesture.marks["wave"] + float(rng.uniform(0.0, 1.5))
        duration = float(rng.uniform(0.5, 1.5))
        stiffness = _uniform(rng, "grip_stiffness_n_per_m")
        damping = _uniform(rng, "grip_damping_n_s_per_m")
        description = self.sim.description
        return HandCoupling(description.forearm_link, description.forearm_grip_m, start,
                            start + duration, p.grasp_s, p.release_s, stiffness,
                            damping)  # fmt: skip


class BenchEnv(SeaArmEnv):
    """The paper's bench (``bench-sine-disturbed``): sine tracking at the servo's top speed and
    one push at the tip of random time (1-5 s), direction and force (0.5-4 N)."""

    scenario = "bench-sine-disturbed"
    region = "hand"
    tip = "bench_tip"

    def make_gesture(self):
        from ..scenarios.bench import _sine

        p = self.base_config.scenario
        reference, _ = _sine(p, self.robot.servos["bench"].no_load_speed_rad_s, "bench")
        return reference

    def make_person(self, rng):
        force = float(rng.uniform(0.5, 4.0)) * (1.0 if rng.uniform() < 0.5 else -1.0)
        push = Push(float(rng.uniform(1.0, 5.0)), 0.15, float(rng.uniform(0.3, 1.0)), 0.15, force)
        return TipPush("bench_tip", "bench_spring", [push])
