"""sea-arm's PyBullet dynamics against MuJoCo (``sea-arm validate``).

Every PyBullet figure is *measured* from the simulation sea-arm runs (its springs, servos and
armature flywheels stepping at 1 kHz), never read back from the URDF:

- ``gravity``: generalised gravity of the bench and the arm at seeded poses (PyBullet inverse
  dynamics vs MuJoCo ``qfrc_bias``);
- ``mass matrix``: the arm's joint-space inertia from impulse responses (one step of a unit torque
  on each joint, at rest, gravity off: :math:`\\Delta\\dot q = \\Delta t\\,M^{-1}e_j`) vs MuJoCo's
  :math:`M(q)` with ``dof_armature``; error of an entry relative to
  :math:`\\sqrt{M_{ii}M_{jj}}`;
- ``bench oscillation``: the bench's spring mode released from a 3 deg deflection, motor locked
  and servo holding, natural frequency and damping ratio from the free response (a linear
  prediction fit: the poles of an autoregression of the sampled response);
- ``bench pulse``: a 0.25 N m x 40 ms torque pulse on the arm, servo holding, spring deflection
  RMS difference over 1 s;
- ``shoulder/elbow spring``: each arm spring's free oscillation with every other joint held, at
  three poses.

MuJoCo integrates with RK4 at 0.1 ms; PyBullet with its semi-implicit Euler at the run's rate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pybullet as pb

from ..catalogue.dynamixel import DYNAMIXEL
from ..config.build import default_config, merge
from ..model.description import load as load_description
from ..world.simulation import AxisTorque, Simulation
from .mujoco_model import REFERENCE_TIMESTEP_S, MujocoArm

GRAVITY_BOUND_NM = 1e-9
MASS_MATRIX_BOUND = 0.01  # relative to sqrt(M_ii M_jj)
BENCH_MODE_BOUND = 0.01  # relative error of f_n and zeta
PULSE_BOUND_DEG = 0.05  # RMS difference of the spring deflection
ARM_MODE_BOUND = 0.02  # relative error of f_n and zeta
SPRING_RANGE_RAD = 0.15  # spring deflections drawn in the gravity and mass-matrix poses
LOCKED_INERTIA_KG_M2 = 1.0e6  # a joint "held" by an enormous armature (MuJoCo, locked motor)
RELEASE_DEFLECTION_RAD = math.radians(3.0)  # bench release
ARM_RELEASE_RAD = math.radians(2.0)  # arm spring release
PULSE_NM, PULSE_START_S, PULSE_S = 0.25, 0.05, 0.040
ARM_POSES_DEG = {  # zero pose, the handshake pose, reaching forward
    "zero": {},
    "handshake": {"shoulder_pitch": 23.0, "shoulder_roll": 5.7, "elbow": 68.8},
    "reach": {"shoulder_pitch": 90.0, "elbow": 45.0},
}
HOLD_FORCE_NM = 1.0e3
IMPULSE_SPEED_RAD_S = 10.0  # the largest one-step speed of the mass-matrix impulses
# PyBullet's semi-implicit Euler raises a 10.9 Hz mode's frequency by 0.94 % at 1 kHz and 0.45 %
# at 2 kHz (its analysis, confirmed here): the model checks run at 2 kHz so that the integrator's
# own error stays well inside the 1 % bounds; `--rate-hz 1000` shows the production rate.
VALIDATION_RATE_HZ = 2000.0  # PyBullet position lock of the held joints


@dataclass(frozen=True)
class Check:
    """One comparison: ``value`` against ``bound`` (in ``unit``)."""

    name: str
    value: float
    bound: float
    unit: str

    @property
    def passed(self) -> bool:
        return bool(self.value <= self.bound)

    def as_dict(self) -> dict:
        return {
            "name": self.name,
            "value": self.value,
            "bound": self.bound,
            "unit": self.unit,
            "pass": self.passed,
        }


# --- helpers ---------------------------------------------------------------------------------


def modal_fit(series: np.ndarray, dt_s: float, order: int) -> tuple[float, float]:
    """Natural frequency [Hz] and damping ratio of the least-damped oscillatory mode of a free
    response sampled every ``dt_s``: least-squares autoregression of ``order`` (plus a constant
    for the equilibrium), its roots mapped to continuous poles :math:`s = \\ln z / \\Delta t`."""
    x = np.asarray(series, dtype=float)
    rows = [x[order - k - 1 : len(x) - k - 1] for k in range(order)]
    A = np.column_stack([*rows, np.ones(len(x) - order)])
    coef, *_ = np.linalg.lstsq(A, x[order:], rcond=None)
    roots = np.roots(np.concatenate([[1.0], -coef[:order]]))
    poles = np.log(roots.astype(complex)) / dt_s
    oscillatory = [s for s in poles if s.imag > 1e-6]
    if not oscillatory:
        return math.nan, math.nan
    s = min(oscillatory, key=lambda p: -p.real / abs(p))
    return abs(s) / (2.0 * math.pi), -s.real / abs(s)


def _ideal_config(robot: str, rate_hz: float):
    """Defaults with ideal sensors (no quantisation: the servo's P loop is linear) and ideal
    servos (no gear-train friction: MuJoCo holds the servo as its linear P loop; the friction
    law has closed-form checks of its own, tests/test_servo_friction.py) at ``rate_hz``."""
    return merge(
        default_config(robot),
        {"sensors": {"ideal": True}, "physics": {"rate_hz": rate_hz},
         "plant": {"published_friction": False}},
    )  # fmt: skip


def _random_pose(model, rng: np.random.Generator) -> dict[str, float]:
    pose = {}
    for name in model.dof_names:
        if name.endswith("_spring"):
            pose[name] = float(rng.uniform(-SPRING_RANGE_RAD, SPRING_RANGE_RAD))
        else:
            lower, upper = model.position_limits[name]
            pose[name] = float(rng.uniform(lower, upper))
    return pose


def _zero_pose(model) -> dict[str, float]:
    """Every joint at 0, but one whose limit is at 0 (or past it) a twentieth of its range
    inside: a joint on its limit cannot answer an impulse both ways."""
    pose = {}
    for name in model.dof_names:
        lower, upper = model.position_limits[name]
        margin = 0.05 * (upper - lower)
        pose[name] = 0.0 if lower < 0.0 < upper else float(np.clip(0.0, lower + margin,
                                                                   upper - margin))  # fmt: skip
    return pose


def _set_positions(sim: Simulation, positions: dict[str, float]) -> None:
    robot = sim.robot
    for name, value in positions.items():
        pb.resetJointState(
            sim.body_id,
            robot.joint_map.joint_index[name],
            value,
            0.0,
            physicsClientId=sim.client_id,
        )
    robot.armature.sync()


def _reference(robot: str, sim: Simulation) -> MujocoArm:
    """MuJoCo's model of ``robot`` with each servo's armature and each spring's stiffness."""
    ref = MujocoArm(load_description(robot).urdf, sim.config.physics.gravity_m_per_s2)
    model = sim.model
    for name in sim.robot.servo_names:
        model_name = sim.config.servos[name].model
        ref.set_armature(model.servo_joints[name], DYNAMIXEL[model_name].armature_kg_m2)
    for sea in model.seas:
        spring = sim.robot.springs[sea.name]
        ref.set_spring(sea.spring, spring.stiffness_nm_per_rad, spring.damping_nm_s_per_rad)
    return ref


def _hold_servo(ref: MujocoArm, sim: Simulation, name: str) -> None:
    """The servo's unsaturated P loop as a linear spring-damper on its joint, about its goal:
    :math:`\\tau = k(g - q) - (\\tau_{stall}/\\omega_0)\\dot q`."""
    servo = sim.robot.servos[name]
    goal = servo.goal_ticks * 2.0 * math.pi / 4096.0
    ref.set_spring(
        sim.model.servo_joints[name],
        servo.stiffness_nm_per_rad,
        servo.stall_torque_nm / servo.no_load_speed_rad_s,
        goal,
    )


# --- checks ----------------------------------------------------------------------------------


def _free_held(sim: Simulation) -> None:
    """Release the joints the world holds stiff (a robot description's joints without a servo):
    the engines are compared on the free chain."""
    if sim.held_stiff:
        indices = sim.robot.joint_map.indices(list(sim.held_stiff))
        pb.setJointMotorControlArray(sim.body_id, indices, pb.VELOCITY_CONTROL,
                                     forces=[0.0] * len(indices),
                                     physicsClientId=sim.client_id)  # fmt: skip


def gravity_checks(seed: int, poses: int, rate_hz: float, robots=("bench", "arm")) -> list[Check]:
    checks = []
    for robot in robots:
        with Simulation(_ideal_config(robot, rate_hz)) as sim:
            _free_held(sim)
            ref = _reference(robot, sim)
            rng = np.random.default_rng([seed, 1])
            movable = sim.robot.joint_map.movable
            names = sim.model.dof_names
            worst = 0.0
            for _ in range(poses):
                pose = _random_pose(sim.model, rng)
                tau = pb.calculateInverseDynamics(
                    sim.body_id,
                    [pose[n] for n in movable],
                    [0.0] * len(movable),
                    [0.0] * len(movable),
                    physicsClientId=sim.client_id,
                )
                ours = dict(zip(movable, tau, strict=True))
                ref.set_state(pose)
                theirs = ref.gravity(names)
                worst = max(
                    worst, max(abs(ours[n] - t) for n, t in zip(names, theirs, strict=True))
                )
            name = load_description(robot).name
            checks.append(
                Check(f"{name} gravity torques, {poses} poses", worst, GRAVITY_BOUND_NM, "N m")
            )
    return checks


def measured_mass_matrix(sim: Simulation, positions: dict[str, float]) -> np.ndarray:
    """Joint-space inertia of the simulated arm at ``positions`` [kg m^2], Pinocchio order,
    measured from one-step impulse responses (gravity must be off)."""
    names = sim.model.dof_names
    indices = sim.robot.joint_map.indices(names)
    cid, body, dt = sim.client_id, sim.body_id, sim.dt
    inverse = np.zeros((len(names), len(names)))
    # 1 N m, or less on a light joint: its one-step speed stays under IMPULSE_SPEED_RAD_S, far
    # below PyBullet's joint speed clamp (100 rad/s)
    diagonal = np.diag(sim.model.mass_matrix(sim.model.q_from_dict(positions)))
    for j in range(len(names)):
        _set_positions(sim, positions)
        forces = [0.0] * len(names)
        forces[j] = min(1.0, IMPULSE_SPEED_RAD_S * float(diagonal[j]) / dt)
        pb.setJointMotorControlArray(
            body, indices, pb.TORQUE_CONTROL, forces=forces, physicsClientId=cid
        )
        pb.stepSimulation(physicsClientId=cid)
        states = pb.getJointStates(body, indices, physicsClientId=cid)
        inverse[:, j] = [state[1] / dt / forces[j] for state in states]
    return np.linalg.inv(inverse)


def mass_matrix_check(
    seed: int, poses: int, rate_hz: float, robot: str = "arm"
) -> tuple[Check, float]:
    with Simulation(_ideal_config(robot, rate_hz)) as sim:
        _free_held(sim)
        ref = _reference(robot, sim)
        pb.setGravity(0.0, 0.0, 0.0, physicsClientId=sim.client_id)
        rng = np.random.default_rng([seed, 2])
        names = sim.model.dof_names
        worst = 0.0
        samples = [_zero_pose(sim.model)] + [_random_pose(sim.model, rng) for _ in range(poses)]
        for pose in samples:
            ours = measured_mass_matrix(sim, pose)
            ref.set_state(pose)
            theirs = ref.mass_matrix(names)
            scale = np.sqrt(np.outer(np.diag(theirs), np.diag(theirs)))
            worst = max(worst, float((np.abs(ours - theirs) / scale).max()))
    label = load_description(robot).name
    check = Check(
        f"{label} mass matrix, {len(samples)} poses, max relative error",
        worst,
        MASS_MATRIX_BOUND,
        "-",
    )
    return check, worst


def _bench_response(
    locked: bool, release_rad: float, pulse_nm: float, duration_s: float, rate_hz: float
):
    """Spring deflections [rad] of the bench in sea-arm's simulation and in MuJoCo, sampled at
    the physics rate, and the sample period [s]."""
    with Simulation(_ideal_config("bench", rate_hz)) as sim:
        robot = sim.robot
        sim.reset({"bench": 0.0})  # hanging: no gravity load, no deflection
        ref = _reference("bench", sim)
        _hold_servo(ref, sim, "bench")
        if locked:
            robot.armature.set_inertias([LOCKED_INERTIA_KG_M2])
            ref.set_armature("bench_motor", LOCKED_INERTIA_KG_M2)
        _set_positions(sim, {"bench_spring": release_rad})
        pulse = AxisTorque(
            "bench_spring",
            lambda t: pulse_nm if PULSE_START_S <= t < PULSE_START_S + PULSE_S - 1e-9 else 0.0,
        )
        steps = round(duration_s / sim.dt)
        spring_index = robot.joint_map.joint_index["bench_spring"]
        ours = np.zeros(steps)
        for k in range(steps):
            ours[k] = pb.getJointState(sim.body_id, spring_index, physicsClientId=sim.client_id)[0]
            robot.apply_actuators()
            pulse.apply(sim, sim.time_s)
            pb.stepSimulation(physicsClientId=sim.client_id)
            sim.time_s += sim.dt
        dt = sim.dt
    ref.set_state({"bench_spring": release_rad})
    substeps = round(dt / REFERENCE_TIMESTEP_S)
    arm_body = ref.body("bench_arm")
    axis = np.array(ref.data.xaxis[ref.model.dof_jntid[ref.dof("bench_spring")]])
    theirs = np.zeros(steps)
    spring_q = ref.qpos_index("bench_spring")
    for k in range(steps):
        theirs[k] = ref.data.qpos[spring_q]
        for i in range(substeps):
            t = (k * substeps + i) * REFERENCE_TIMESTEP_S
            on = PULSE_START_S <= t + 1e-12 < PULSE_START_S + PULSE_S
            ref.data.xfrc_applied[arm_body, 3:6] = (pulse_nm if on else 0.0) * axis
            ref.step()
    return ours, theirs, dt


def bench_checks(rate_hz: float) -> list[Check]:
    checks = []
    for locked, label, order in ((True, "motor locked", 2), (False, "servo holding", 4)):
        ours, theirs, dt = _bench_response(locked, RELEASE_DEFLECTION_RAD, 0.0, 1.0, rate_hz)
        f_ours, z_ours = modal_fit(ours, dt, order)
        f_ref, z_ref = modal_fit(theirs, dt, order)
        checks.append(
            Check(
                f"bench spring mode, {label}: f_n {f_ours:.3f} vs {f_ref:.3f} Hz",
                abs(f_ours / f_ref - 1.0),
                BENCH_MODE_BOUND,
                "-",
            )
        )
        checks.append(
            Check(
                f"bench spring mode, {label}: zeta {z_ours:.3f} vs {z_ref:.3f}",
                abs(z_ours / z_ref - 1.0),
                BENCH_MODE_BOUND,
                "-",
            )
        )
    ours, theirs, _ = _bench_response(False, 0.0, PULSE_NM, 1.0, rate_hz)
    rms = math.degrees(float(np.sqrt(np.mean((ours - theirs) ** 2))))
    peak = math.degrees(float(np.abs(theirs).max()))
    checks.append(
        Check(
            f"bench {PULSE_NM} N m x {PULSE_S * 1e3:.0f} ms pulse, deflection RMS "
            f"difference (peak {peak:.2f} deg)",
            rms,
            PULSE_BOUND_DEG,
            "deg",
        )
    )
    return checks


def _arm_spring_response(
    pose_deg: dict[str, float], duration_s: float, rate_hz: float, robot: str = "arm"
):
    """Both springs' free oscillation at a pose, every servo joint held by an enormous
    armature in both engines (a lock that is exact in each: a PyBullet position lock is a
    solver constraint that yields by tenths of a degree on this chain). Each spring is released
    2 deg from its gravity equilibrium; returns the sum of the spring deflections [rad] (both
    modes show in it) in sea-arm's simulation and in MuJoCo, and the sample period [s]."""
    description = robot
    with Simulation(_ideal_config(description, rate_hz)) as sim:
        robot, model = sim.robot, sim.model
        sim.reset({n: math.radians(v) for n, v in pose_deg.items()})
        robot.armature.set_inertias([LOCKED_INERTIA_KG_M2] * len(robot.servo_names))
        start = robot.joint_positions()
        for sea in model.seas:
            start[sea.spring] += ARM_RELEASE_RAD
        _set_positions(sim, start)
        ref = _reference(description, sim)
        springs = [
            (robot.joint_map.joint_index[s.spring], robot.springs[s.name]) for s in model.seas
        ]
        indices = [index for index, _ in springs]
        steps = round(duration_s / sim.dt)
        ours = np.zeros(steps)
        cid, body = sim.client_id, sim.body_id
        for k in range(steps):
            states = pb.getJointStates(body, indices, physicsClientId=cid)
            ours[k] = sum(st[0] for st in states)
            forces = [
                spring.torque(st[0], st[1]) for (_, spring), st in zip(springs, states, strict=True)
            ]
            pb.setJointMotorControlArray(
                body, indices, pb.TORQUE_CONTROL, forces=forces, physicsClientId=cid
            )
            pb.stepSimulation(physicsClientId=cid)
        dt = sim.dt
        # the servo joints locked by armature; the joints held stiff (no servo) locked in MuJoCo too
        held = [model.servo_joints[n] for n in robot.servo_names] + list(sim.held_stiff)
        spring_names = [s.spring for s in model.seas]
    for name in held:
        ref.set_armature(name, LOCKED_INERTIA_KG_M2)
    ref.set_state(start)
    substeps = round(dt / REFERENCE_TIMESTEP_S)
    theirs = np.zeros(steps)
    q_indices = [ref.qpos_index(n) for n in spring_names]
    for k in range(steps):
        theirs[k] = sum(ref.data.qpos[i] for i in q_indices)
        for _ in range(substeps):
            ref.step()
    return ours, theirs, dt


def modal_fit_all(series: np.ndarray, dt_s: float, order: int) -> list[tuple[float, float]]:
    """Every oscillatory mode (f_n [Hz], zeta) of a free response, by frequency."""
    x = np.asarray(series, dtype=float)
    rows = [x[order - k - 1 : len(x) - k - 1] for k in range(order)]
    A = np.column_stack([*rows, np.ones(len(x) - order)])
    coef, *_ = np.linalg.lstsq(A, x[order:], rcond=None)
    poles = np.log(np.roots(np.concatenate([[1.0], -coef[:order]])).astype(complex)) / dt_s
    modes = [(abs(p) / (2 * math.pi), -p.real / abs(p)) for p in poles if p.imag > 1e-6]
    return sorted(modes)


def _description_poses(robot: str) -> dict[str, dict[str, float]]:
    """A description's rest and handshake poses [deg] by servo name (the SEAs' seeds)."""
    description = load_description(robot)
    rest = {n: math.degrees(v) for n, v in description.rest_rad.items()}
    seed = {n: math.degrees(v) for n, v in description.handshake_seed_rad.items()}
    return {"rest": rest, "handshake": {**rest, **seed}}


def arm_spring_checks(rate_hz: float, robot: str = "arm") -> list[Check]:
    """Every spring mode of ``robot`` (the arm's: the shoulder's, lower, and the elbow's) at
    three poses (a robot description's: its rest and handshake poses), every servo held."""
    checks = []
    poses = ARM_POSES_DEG if robot == "arm" else _description_poses(robot)
    with Simulation(_ideal_config(robot, rate_hz)) as sim:
        seas = [s.name for s in sim.model.seas]
        servos = set(sim.robot.servo_names)
    for label, pose in poses.items():
        pose = {n: v for n, v in pose.items() if n in servos}
        ours, theirs, dt = _arm_spring_response(pose, 2.0, rate_hz, robot)
        order = 2 * len(seas)
        mine, ref = modal_fit_all(ours, dt, order), modal_fit_all(theirs, dt, order)
        if len(mine) != len(seas) or len(ref) != len(seas):
            checks.append(
                Check(
                    f"arm spring modes at the {label} pose: {len(mine)} vs "
                    f"{len(ref)} oscillatory modes found",
                    math.inf,
                    0.0,
                    "-",
                )
            )
            continue
        # the modes by frequency; the arm's: the shoulder's, then the elbow's
        for sea, (f_o, z_o), (f_r, z_r) in zip(seas, mine, ref, strict=True):
            checks.append(
                Check(
                    f"{sea} spring mode at the {label} pose: f_n {f_o:.3f} vs {f_r:.3f} Hz",
                    abs(f_o / f_r - 1.0),
                    ARM_MODE_BOUND,
                    "-",
                )
            )
            checks.append(
                Check(
                    f"{sea} spring mode at the {label} pose: zeta {z_o:.3f} vs {z_r:.3f}",
                    abs(z_o / z_r - 1.0),
                    ARM_MODE_BOUND,
                    "-",
                )
            )
    return checks


def run_validation(
    seed: int = 0, poses: int = 20, rate_hz: float = VALIDATION_RATE_HZ, robot: str = ""
) -> dict:
    """Every check; ``{"checks": [...], "mass_matrix_max_rel_error": ..., "passed": ...}``.
    ``robot``: a robot description to check instead of the built-in bench and arm (its gravity,
    mass matrix and spring modes)."""
    if robot and robot != "arm":
        checks = gravity_checks(seed, poses, rate_hz, (robot,))
        mass, worst = mass_matrix_check(seed, poses, rate_hz, robot)
        checks.append(mass)
        checks += arm_spring_checks(rate_hz, robot)
    else:
        checks = gravity_checks(seed, poses, rate_hz)
        mass, worst = mass_matrix_check(seed, poses, rate_hz)
        checks.append(mass)
        checks += bench_checks(rate_hz)
        checks += arm_spring_checks(rate_hz)
    return {
        "checks": [c.as_dict() for c in checks],
        "mass_matrix_max_rel_error": worst,
        "passed": all(c.passed for c in checks),
        "seed": seed,
        "poses": poses,
        "physics_rate_hz": rate_hz,
        "robot": robot or "arm and bench",
    }
