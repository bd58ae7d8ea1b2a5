"""The arm's social scenarios: ``handshake``, ``handshake-tug``, ``wave``, ``wave-bump``,
``wave-hold``. A threshold-switching controller runs on every SEA joint; the metrics are
:mod:`sea_arm.safety`'s.

Defaults and their sources:

- handshake timing: reach 0.92 s, contact 1.96 s, return 0.75 s, main shake 1.3 s (Cabibihan et
  al., Front. Robot. AI 2022); partners synchronise near 4 Hz (Melnyk, Borysenko & Henaff, AIM
  2014); the shake amplitude (a few cm) and the target height are modelling choices;
- the hand's endpoint impedance: stiffness 200-1000 N/m, damping 5-30 N s/m (Mussa-Ivaldi et al.
  1985; Tsuji et al. 1995): defaults 400 N/m and 15 N s/m;
- the bump: a lower-arm capsule with the ISO/TS 15066 effective mass 2 kg and spring constant
  40 N/mm;
- the wave: about 1 Hz, three cycles (a modelling choice for a friendly wave);
- power and force limiting (:mod:`sea_arm.safety.pfl`, the ``pfl`` metrics): the body regions each
  scenario's person can meet are a modelling choice: a handshake meets the person's hand and
  lower arm, a wave a person standing in front of it (hand, lower and upper arm, chest). No
  scenario declares the face: ISO/TS 15066 allows no transient contact with it, so power and
  force limiting can never clear a gesture near a face (``sea-arm pfl SCENARIO --region face``
  shows the rule failing); such a gesture needs to keep clear of it."""

from __future__ import annotations

import math

import numpy as np

from ..config.schema import Config
from ..control.gestures import IK_TOLERANCE_M, GestureTrajectory, check_speeds, shared_arm_ik
from ..safety.metrics import RECOVERY_BAND_M, RELEASE_SETTLE_S, safety_metrics
from ..safety.pfl import pfl_metrics
from ..world.human import ZERO, BumpBody, HandCoupling, hand_tug, pull_profile, shake_motion
from ..world.simulation import Recorder, Simulation
from . import Scenario, ScenarioResult, register
from .social_figure import _figure
from .social_params import (
    HANDSHAKE_NOMINAL_PFL,
    HANDSHAKE_PFL,
    WAVE_BUMP_PFL,
    WAVE_HOLD_PFL,
    WAVE_PFL,
    HandshakeParams,
    HandshakeTugParams,
    WaveParams,
    pfl_spec,
)

# At gesture speed the shoulder's inertial torque reads as a push with a gravity-only estimate
# (0.60 N m in the untouched wave: 5 false switches at a 0.5 N m threshold). The estimator's
# inertial term, on angles low-pass filtered at 5 Hz, brings the untouched wave to 0.37 N m and
# the untouched handshake to 0.54 N m (at 10 Hz the differentiated encoder noise is larger than
# the effect); the shoulder's threshold is 0.7 N m (presets.py).
ARM_DEFAULTS = {"estimator": {"inertial": True, "velocity_filter_hz": 5.0}}
# The robot's rest pose, IK seeds, grasp frame, forearm grip, targets and where the person
# stands come from its description (robot.toml, sea_arm.model.description): urdf/arm.robot.toml for
# the built-in arm.

WAVE_SIDE_TOLERANCE = 0.2  # a wave's side reached within this share of side_m (see below)


def _rest(sim: Simulation) -> dict[str, float]:
    """The rest pose [rad] of every servo joint (the description's; 0 where it gives none)."""
    rest = sim.description.rest_rad
    names = sim.robot.servo_names
    out = {name: value for name, value in rest.items() if name in names}
    out.update({name: 0.0 for name in names if name not in out})
    return out


def gesture_ik(sim: Simulation):
    """The shared placo IK of ``sim``'s robot: the palm of its grasp frame, moving the
    description's gesture joints (every other servo joint at rest, joints without a servo held
    stiff)."""
    description = sim.description
    description.require_hand("a gesture")
    names = tuple(sim.robot.servo_names)
    movable = tuple(n for n in description.gesture_joints if n in names) or names
    return shared_arm_ik(sim.model, None, movable, sim.fixed_positions(), names)


def _seed(sim: Simulation, seed: dict[str, float]) -> dict[str, float]:
    """The rest pose with ``seed``'s angles laid over it (an IK seed of every servo joint)."""
    out = _rest(sim)
    out.update({name: value for name, value in seed.items() if name in out})
    return out


def scenario_defaults(description, params_type) -> dict:
    """The scenario keys a robot description sets: the handshake target, the wave's raised
    palm (``{"scenario": {...}}``, empty where the description gives none)."""
    fields = {f for f in getattr(params_type, "__dataclass_fields__", {})}
    out = {}
    if "target_m" in fields and description.handshake_target_m is not None:
        out["target_m"] = list(description.handshake_target_m)
    if "center_m" in fields and description.wave_center_m is not None:
        out["center_m"] = list(description.wave_center_m)
    return {"scenario": out} if out else {}


def handshake_pose(sim: Simulation, p: HandshakeParams) -> dict[str, float]:
    """The arm angles that put the palm at the handshake target (placo IK)."""
    seed = _seed(sim, sim.description.handshake_seed_rad)
    return gesture_ik(sim).solve(p.target_m, seed, "scenario.target_m")


def handshake_trajectory(
    sim: Simulation,
    p: HandshakeParams,
    pose: dict[str, float] | None = None,
    speed_fractions: dict[str, float] | None = None,
) -> GestureTrajectory:
    """Reach, hold for the grip (``p.contact_s``), return. ``pose``: a known IK solution;
    ``speed_fractions``: the servo-speed check of a gesture with the same moves (only the hold
    differs), so that it is not repeated."""
    pose = pose if pose is not None else handshake_pose(sim, p)
    trajectory = GestureTrajectory(_rest(sim))
    trajectory.move(pose, p.reach_s, "scenario.reach_s").hold(p.pre_contact_s)
    trajectory.mark("grip")
    trajectory.hold(p.contact_s)
    trajectory.mark("release")
    trajectory.move(_rest(sim), p.return_s, "scenario.return_s").hold(p.rest_s)
    if speed_fractions is None:
        speed_fractions = check_speeds(trajectory, sim.robot.servos)
    trajectory.speed_fractions = speed_fractions
    return trajectory


def wave_trajectory(sim: Simulation, p: WaveParams) -> GestureTrajectory:
    ik = gesture_ik(sim)
    seed = _seed(sim, sim.description.wave_seed_rad)
    side = np.asarray(sim.description.wave_side_axis, dtype=float) * p.side_m
    center = ik.solve(p.center_m, seed, "scenario.center_m")
    # the sides as near as the gesture joints reach: an arm with few of them moves its palm on a
    # curved surface, off a straight swing by up to a few mm (WAVE_SIDE_TOLERANCE x side_m)
    tolerance = max(IK_TOLERANCE_M, WAVE_SIDE_TOLERANCE * p.side_m)
    side_a = ik.solve(np.add(p.center_m, side), center, "scenario.side_m", tolerance)
    side_b = ik.solve(np.add(p.center_m, -side), center, "scenario.side_m", tolerance)
    trajectory = GestureTrajectory(_rest(sim))
    trajectory.move(center, p.raise_s, "scenario.raise_s")
    trajectory.mark("wave")
    trajectory.oscillate(side_a, side_b, p.frequency_hz, p.cycles, "scenario.frequency_hz")
    trajectory.mark("wave_end")
    trajectory.move(_rest(sim), p.lower_s, "scenario.lower_s").hold(p.rest_s)
    trajectory.speed_fractions = check_speeds(trajectory, sim.robot.servos)
    return trajectory


def _run(config: Config, progress, build, person, region, grip_key=None, pfl=None):
    with Simulation(config) as sim:
        trajectory = build(sim, config.scenario)
        return simulate(sim, trajectory, person, region, grip_key, progress, pfl)


def simulate(sim: Simulation, trajectory, person, region, grip_key=None, progress=None, pfl=None):
    """Run ``trajectory`` with ``person`` in ``sim`` (reset first: a world can be reused) and
    return the result with :mod:`sea_arm.safety`'s metrics, and with ``pfl`` (a
    :class:`~sea_arm.safety.pfl.PflSpec`) the power-and-force-limiting table and figure."""
    recorder = start(sim, trajectory, person)
    total = gesture_steps(sim, trajectory)
    stop = settle_stop(sim, trajectory)
    chunks = 20
    for k in range(chunks):
        steps = total * (k + 1) // chunks - total * k // chunks
        if sim.run_steps(steps, trajectory, recorder, stop) < steps:
            break
        if progress is not None:
            progress((k + 1) / chunks)
    if progress is not None:
        progress(1.0)
    return finish(sim, trajectory, recorder, region, grip_key, pfl)


# SettleStop: what "settled" means (each for scenario.settle_stop_s on end)
SETTLE_TAU_FRACTION = 0.5  # every SEA's interaction estimate within this x its threshold
SETTLE_OFFSET_RAD = math.radians(0.1)  # every controller's modified reference this close


class SettleStop:
    """``on_tick`` for :meth:`Simulation.run_steps` that ends a run once nothing more can happen
    in it: the gesture in its final hold, the person gone (their release plus the tracking
    settle margin), and for ``hold_s`` on end no controller compensating or guarding, every
    modified reference within :data:`SETTLE_OFFSET_RAD` of the reference, every SEA's
    interaction estimate within :data:`SETTLE_TAU_FRACTION` of its threshold and the palm
    within the recovery band of the nominal gesture. With the reference still and nobody
    touching, the arm only rings down on its springs from there (no input feeds it): no later
    peak, switch or exit from the band, but for a holding servo's encoder flipping a count (a
    rigid servo's peak torque can then be one or two counts of its P loop higher in a whole
    run). The metrics of the shortened run are otherwise those of the whole run: validated
    against whole runs in tests/test_fidelity.py."""

    def __init__(self, sim: Simulation, trajectory, hold_s: float):
        last = trajectory.segments[-1]
        ends = [getattr(load, "end_s", math.inf) for load in sim.loads]
        self.from_s = max([last.start_s, *(e + RELEASE_SETTLE_S for e in ends)])
        self.hold_periods = max(1, round(hold_s / sim.robot.dt_control))
        self.quiet = 0

    def __call__(self, sim: Simulation) -> bool:
        robot = sim.robot
        if sim.time_s < self.from_s or not self._settled(sim, robot):
            self.quiet = 0
            return False
        self.quiet += 1
        return self.quiet >= self.hold_periods

    def _settled(self, sim: Simulation, robot) -> bool:
        for state in robot.controller_states.values():
            if state.compensating or state.guarding or abs(state.offset_rad) > SETTLE_OFFSET_RAD:
                return False
        for name, tau in robot.last_tau_interaction.items():
            if abs(tau) > SETTLE_TAU_FRACTION * robot.controller_params[name].tau0_nm:
                return False
        model = robot.model
        actual = model.q_from_dict(robot.joint_positions())
        references = sim._references[0]
        held = sim.held_stiff
        nominal = np.zeros(model.model.nq)
        for sea in model.seas:
            nominal[model.v_index[sea.motor]] = references.get(sea.name, 0.0)
        for name in model.rigid:
            nominal[model.v_index[name]] = references.get(name, held.get(name, 0.0))
        frame = model.hand_frame
        gap = model.frame_position(actual, frame) - model.frame_position(nominal, frame)
        return float(np.linalg.norm(gap)) <= RECOVERY_BAND_M


def settle_stop(sim: Simulation, trajectory) -> SettleStop | None:
    """The run's :class:`SettleStop` (``scenario.settle_stop_s``), or None."""
    hold = getattr(sim.config.scenario, "settle_stop_s", 0.0)
    return SettleStop(sim, trajectory, hold) if hold > 0 else None


def gesture_steps(sim: Simulation, trajectory) -> int:
    """Physics steps of a whole run of ``trajectory``."""
    return round(trajectory.duration_s / sim.dt)


def start(sim: Simulation, trajectory, person) -> Recorder:
    """Reset ``sim`` to the gesture's first pose with ``person`` as its load; a fresh log."""
    sim.loads.clear()
    sim.reset(trajectory(0.0)[0])
    load = person(sim, sim.config.scenario, trajectory)
    if load is not None:
        sim.loads.append(load)
    return Recorder()


def finish(sim: Simulation, trajectory, recorder, region, grip_key=None, pfl=None):
    """The :class:`ScenarioResult` of a run that has been stepped (:func:`simulate`)."""
    config = sim.config
    p = config.scenario
    log = recorder.controller_arrays()
    full_log = recorder.arrays()
    grip = trajectory.marks.get(grip_key) if grip_key else None
    target = getattr(p, "target_m", None)
    metrics = safety_metrics(log, sim.robot, region, grip, target, loads=sim.loads)
    metrics["gesture_marks_s"] = trajectory.marks
    metrics["gesture_duration_s"] = trajectory.duration_s
    metrics["simulated_s"] = sim.time_s  # less than the gesture after a SettleStop
    metrics["peak_speed_fraction"] = trajectory.speed_fractions
    robot = sim.robot
    figures = {"safety": lambda: _figure(log, robot, metrics, config)}
    if pfl is not None:
        pfl = pfl_spec(pfl, sim.description)
        table, speeds = pfl_metrics(log, sim.model, config, pfl, metrics["peak_contact_force_n"])
        metrics["pfl"] = table

        def pfl_png():
            from ..safety.pfl.figure import pfl_figure

            return pfl_figure(speeds, summary=table["by_region"])

        figures["pfl"] = pfl_png

        def body_map_png():
            from ..safety.pfl.body_map import body_map_figure

            return body_map_figure(table["by_region"], set(table["regions_judged"]))

        figures["body_map"] = body_map_png
    return ScenarioResult(metrics, full_log, figures)


def _hand_person(sim, p: HandshakeParams, trajectory):
    grip = trajectory.marks["grip"]
    shake = shake_motion(
        grip + p.shake_delay_s, p.shake_duration_s, p.shake_frequency_hz, p.shake_amplitude_m
    )
    tug = pull_profile(
        grip + p.tug_start_s, p.tug_rise_s, p.tug_hold_s, p.tug_release_s,
        person_to_world(sim.description, p.tug_force_n),
    )  # fmt: skip
    if p.tug_kind == "hand":
        shake, tug = hand_tug(shake, tug, p.grip_stiffness_n_per_m), (lambda t: ZERO)
    description = sim.description
    return HandCoupling(
        description.hand_link,
        description.palm_m,
        grip,
        grip + p.contact_s,
        p.grasp_s,
        p.release_s,
        p.grip_stiffness_n_per_m,
        p.grip_damping_n_s_per_m,
        shake,
        tug,
    )


def person_frame(description) -> np.ndarray:
    """The person's axes in the world (columns): x towards the person (against the direction
    they face), z up, y = z x x. The built-in arm's person faces -x: the world's own axes."""
    towards = -np.asarray(description.person_facing, dtype=float)
    towards[2] = 0.0
    towards /= np.linalg.norm(towards)
    up = np.array([0.0, 0.0, 1.0])
    return np.column_stack([towards, np.cross(up, towards), up])


def person_to_world(description, vector) -> tuple[float, float, float]:
    """``vector`` given in the person's axes (:func:`person_frame`: a tug's ``tug_force_n``) in
    world axes."""
    axes = person_frame(description)
    if np.array_equal(axes, np.eye(3)):
        return tuple(float(v) for v in vector)
    return tuple(float(v) for v in axes @ np.asarray(vector, dtype=float))


def _nobody(sim, p, trajectory):
    return None


def _hold_person(sim, p: WaveParams, trajectory):
    start = trajectory.marks["wave"] + p.hold_start_s
    description = sim.description
    return HandCoupling(
        description.forearm_link,
        description.forearm_grip_m,
        start,
        start + p.hold_duration_s,
        p.grasp_s,
        p.release_s,
        p.grip_stiffness_n_per_m,
        p.grip_damping_n_s_per_m,
    )


def _bump_person(sim, p: WaveParams, trajectory):
    """Aim a lower-arm capsule at where the nominal forearm will be at ``bump_at_s``, moving
    against the wave's direction there."""
    model, description = sim.model, sim.description
    hit_s = trajectory.marks["wave"] + p.bump_at_s
    refs, vels = trajectory(hit_s)
    positions = {model.servo_joints[n]: v for n, v in refs.items()}
    positions.update(sim.fixed_positions())
    q = model.q_from_dict(positions)
    link = description.forearm_link
    jac = model.frame_jacobian_translation(q, link)
    target = model.point_position(q, link, description.forearm_grip_m)  # the grip point
    qd = model.q_from_dict({model.servo_joints[n]: v for n, v in vels.items()})
    arm_velocity = jac @ qd
    speed = float(np.linalg.norm(arm_velocity))
    # head-on against the forearm's motion; from the person's side if it is (nearly) still
    facing = np.asarray(description.person_facing, dtype=float)
    direction = -arm_velocity / speed if speed > 0.05 else facing / np.linalg.norm(facing)
    approach_s = 0.3
    start = target - direction * (p.bump_speed_m_s * approach_s + 0.06)
    k = p.bump_stiffness_n_per_m
    damping = 2.0 * 0.3 * math.sqrt(k * p.bump_mass_kg)  # a soft-tissue contact, damping ratio 0.3
    return BumpBody(
        p.bump_mass_kg,
        0.04,
        0.20,
        tuple(start),
        tuple(direction * p.bump_speed_m_s),
        hit_s - approach_s,
        k,
        damping,
    )


def run_handshake(config, progress=None):
    return _run(config, progress, handshake_trajectory, _hand_person, "hand", "grip",
                HANDSHAKE_PFL)  # fmt: skip


def run_wave(config, progress=None):
    return _run(config, progress, wave_trajectory, _nobody, "lower arm", pfl=WAVE_PFL)


def run_wave_hold(config, progress=None):
    return _run(config, progress, wave_trajectory, _hold_person, "lower arm", pfl=WAVE_HOLD_PFL)


def run_wave_bump(config, progress=None):
    return _run(config, progress, wave_trajectory, _bump_person, "lower arm", pfl=WAVE_BUMP_PFL)


def run_handshake_untouched(config, progress=None):
    return _run(config, progress, handshake_trajectory, _nobody, "hand", "grip",
                HANDSHAKE_NOMINAL_PFL)  # fmt: skip


for name, summary, params, runner, spec in (
    (
        "handshake",
        "reach, a person grips and shakes (4 Hz, 2 cm), return",
        HandshakeParams,
        run_handshake,
        HANDSHAKE_PFL,
    ),
    (
        "handshake-tug",
        "the handshake with a 5.8 N pull during the grip",
        HandshakeTugParams,
        run_handshake,
        HANDSHAKE_PFL,
    ),
    (
        "handshake-nominal",
        "the handshake gesture with nobody touching (false switches)",
        HandshakeParams,
        run_handshake_untouched,
        HANDSHAKE_NOMINAL_PFL,
    ),
    (
        "wave",
        "raise the hand and wave (1 Hz, 3 cycles), nobody touching",
        WaveParams,
        run_wave,
        WAVE_PFL,
    ),
    (
        "wave-hold",
        "a person grabs the waving forearm for 1 s, then lets go",
        WaveParams,
        run_wave_hold,
        WAVE_HOLD_PFL,
    ),
    (
        "wave-bump",
        "a person's forearm (2 kg, 0.5 m/s) knocks into the waving forearm",
        WaveParams,
        run_wave_bump,
        WAVE_BUMP_PFL,
    ),
):
    register(Scenario(name, "arm", summary, params, runner, defaults=ARM_DEFAULTS, pfl=spec,
                      any_robot=True))  # fmt: skip
