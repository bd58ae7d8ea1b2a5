"""``arm-hold``: the arm holds seeded random reachable poses with nobody touching it.

Checks the gravity-honest interaction estimate: with no contact, :math:`\\hat\\tau_{int}` must stay
within one encoder count of torque on every SEA while the springs carry the arm's weight. With
``probe.hand_force_n`` a known force pushes on the palm and the estimate is compared with
:math:`J^T F`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..config.schema import Config, _check
from ..control.trajectory import WaypointTrajectory
from ..errors import SeaArmError
from ..world.simulation import PointForce, Recorder, Simulation
from . import Scenario, ScenarioResult, register

SERVO_LOAD_FRACTION = 0.7  # the paper's safety factor on the servo's maximum torque
MAX_POSE_ATTEMPTS = 20000


@dataclass(frozen=True)
class ArmHoldParams:
    poses: int = 20
    move_s: float = 1.0  # minimum-jerk move between poses [s]; longer when a servo needs it
    settle_s: float = 4.0  # hold before measuring [s]: the shoulder spring mode decays slowly
    measure_s: float = 0.5  # the settled part of each pose, where the metrics are taken [s]
    joint_margin_deg: float = 10.0  # keep sampled angles this far inside the joint limits
    # Pose filter: the springs' gravity deflection at most this fraction of the design deflection,
    # so a probe force still fits before the hard stop.
    max_gravity_deflection_fraction: float = 0.6

    def __post_init__(self):
        _check(self.poses >= 1, "poses", self.poses, "an integer >= 1")
        for name in ("move_s", "settle_s", "measure_s"):
            _check(getattr(self, name) > 0, name, getattr(self, name), "must be > 0")
        _check(
            self.measure_s <= self.settle_s + self.move_s,
            "measure_s",
            self.measure_s,
            "at most move_s + settle_s",
        )
        _check(
            0 < self.max_gravity_deflection_fraction <= 1,
            "max_gravity_deflection_fraction",
            self.max_gravity_deflection_fraction,
            "in (0, 1]",
        )
        _check(
            self.joint_margin_deg >= 0, "joint_margin_deg", self.joint_margin_deg, "must be >= 0"
        )


def sample_poses(sim: Simulation, params: ArmHoldParams, rng: np.random.Generator) -> list[dict]:
    """Reachable, holdable poses: within limits, springs under the deflection filter, servos under
    70 % of their maximum torque, the hand away from the torso and above the floor."""
    robot, model = sim.robot, sim.model
    margin = math.radians(params.joint_margin_deg)
    poses: list[dict[str, float]] = []
    for _ in range(MAX_POSE_ATTEMPTS):
        pose = {}
        for name in robot.servo_names:
            lower, upper = model.position_limits[model.servo_joints[name]]
            pose[name] = float(rng.uniform(lower + margin, upper - margin))
        positions = robot.equilibrium(pose)
        q = model.q_from_dict(positions)
        gravity = model.gravity(q)
        ok = True
        for name, spring in robot.springs.items():
            limit = params.max_gravity_deflection_fraction * spring.design_deflection_rad
            ok &= abs(positions[f"{name}_spring"]) <= limit
        for name in robot.servo_names:
            load = abs(gravity[model.v_index[model.servo_joints[name]]])
            ok &= load <= SERVO_LOAD_FRACTION * robot.servos[name].max_torque_nm
        if sim.description.has_hand:  # the hand high enough, and clear of the body
            ok &= sim.description.hand_clear(model.frame_position(q, model.hand_frame))
        if ok:
            poses.append(pose)
            if len(poses) == params.poses:
                return poses
    raise SeaArmError(f"found only {len(poses)} of {params.poses} holdable poses; relax the filter")


MIN_JERK_PEAK_RATE = 1.875  # peak speed of a minimum-jerk move / (distance / duration)
MOVE_SPEED_FRACTION = 0.5  # moves between poses use at most half of each servo's no-load speed


def move_duration(robot, start: dict, target: dict, minimum_s: float) -> float:
    """Shortest minimum-jerk duration [s] >= ``minimum_s`` within half of every servo's speed."""
    duration = minimum_s
    for name, goal in target.items():
        speed = MOVE_SPEED_FRACTION * robot.servos[name].no_load_speed_rad_s
        duration = max(duration, MIN_JERK_PEAK_RATE * abs(goal - start.get(name, goal)) / speed)
    return duration


def run(config: Config, progress=None) -> ScenarioResult:
    params: ArmHoldParams = config.scenario
    rng = np.random.default_rng(config.seed)
    force = tuple(config.probe.hand_force_n)
    probing = any(v != 0.0 for v in force)
    with Simulation(config) as sim:
        robot, model = sim.robot, sim.model
        hand_frame = model.hand_frame
        poses = sample_poses(sim, params, rng)
        start = {name: 0.0 for name in robot.servo_names}
        start.update(poses[0])
        sim.reset(start)
        if probing:
            sim.loads.append(PointForce(hand_frame, lambda t: force))
        moves, previous = [], start
        for pose in poses:
            moves.append(
                (
                    pose,
                    move_duration(robot, previous, pose, params.move_s),
                    params.settle_s + params.measure_s,
                )
            )
            previous = pose
        trajectory = WaypointTrajectory(start, moves)
        windows = [
            (
                seg.start_s + seg.duration_s + params.settle_s,
                seg.start_s + seg.duration_s + params.settle_s + params.measure_s,
            )
            for seg in trajectory.segments
        ]
        seas = list(robot.springs)
        peak_tau = dict.fromkeys(seas, 0.0)
        peak_spring = dict.fromkeys(seas, 0.0)
        peak_error = dict.fromkeys(seas, 0.0)
        peak_expected = dict.fromkeys(seas, 0.0)
        per_pose = [{"tau_interaction_nm": dict.fromkeys(seas, 0.0)} for _ in poses]

        def on_tick(s: Simulation) -> None:
            t = s.time_s - s.dt  # the instant the controller measured
            for k, (begin, end) in enumerate(windows):  # noqa: B007 (k is used after the loop)
                if begin <= t < end:
                    break
            else:
                return
            positions = robot.joint_positions()
            expected = None
            if probing:
                jac = model.frame_jacobian_translation(model.q_from_dict(positions), hand_frame)
                expected = jac.T @ np.asarray(force)
            for name in seas:
                tau = robot.last_tau_interaction[name]
                spring = -robot.springs[name].torque(positions[f"{name}_spring"], 0.0)
                peak_tau[name] = max(peak_tau[name], abs(tau))
                peak_spring[name] = max(peak_spring[name], abs(spring))
                pose_peak = per_pose[k]["tau_interaction_nm"]
                pose_peak[name] = max(pose_peak[name], abs(tau))
                if expected is not None:
                    v = model.v_index[f"{name}_spring"]
                    peak_error[name] = max(peak_error[name], abs(tau - expected[v]))
                    peak_expected[name] = max(peak_expected[name], abs(expected[v]))

        recorder = Recorder()
        total = trajectory.duration_s
        chunk = total / max(1, len(poses))
        done = 0.0
        while done < total - 1e-9:
            span = min(chunk, total - done)
            sim.run(span, trajectory, recorder, on_tick)
            done += span
            if progress is not None:
                progress(done / total)
    metrics = {
        "poses": [{k: round(math.degrees(v), 3) for k, v in p.items()} for p in poses],
        "pose_units": "deg (arm angle per servo joint)",
        "max_abs_tau_interaction_nm": peak_tau,
        "max_abs_spring_torque_nm": peak_spring,
        "encoder_count_torque_nm": {
            n: robot.springs[n].stiffness_nm_per_rad
            * math.radians(config.sensors.encoder_resolution_deg)
            for n in seas
        },
    }
    if probing:
        metrics["hand_force_n"] = list(force)
        metrics["max_abs_tau_interaction_error_nm"] = peak_error
        metrics["max_abs_jt_f_nm"] = peak_expected
    return ScenarioResult(metrics, recorder.arrays())


register(
    Scenario(
        name="arm-hold",
        robot="arm",
        summary="hold 20 seeded random poses untouched; checks the gravity-honest torque estimate",
        params_type=ArmHoldParams,
        run=run,
        defaults={"controller": {"mode": "sea-pid"}},
    )
)
