r"""``elbow-fold``: an SEA joint closes on a person's body part caught between its two links,
and holds it: the quasi-static clamping case of ISO/TS 15066 (its limits are the quasi-static
ones, half the transient).

The body part (a person's forearm by default: ``region``) rests against the link before the
joint, which the other joints hold; the closing link meets it ``lever_m`` from the joint's axis
after ``approach_deg`` of closing, and presses into it as the tissue of ISO/TS 15066's body
model does: a contact force :math:`F = \max(0, K\delta + c\dot\delta)` with
:math:`\delta = \ell\,(\theta - \theta_c)` the indentation at the lever :math:`\ell`, :math:`K`
the region's effective spring constant (Table A.3) and :math:`c = 2\zeta\sqrt{K m_H}`
(:math:`\zeta` = ``TISSUE_DAMPING_RATIO``, a modelling choice). The servo's goal goes on past the
contact by ``overdrive_deg`` (a wrong command, or a gesture that ends inside the person), is held
``hold_s``, then goes back.

What limits the force, and its closed form at rest (gravity :math:`g` at the joint, the closing
direction :math:`s = \pm 1`):

- the servo's torque cap :math:`\tau_{cap}` (the spring on its stop or not): a controller that
  never yields (``rigid``, ``sea-pid``) presses with :math:`F = (\tau_{cap} - s\,g)/\ell`;
- the hybrid controller yields once the estimated interaction torque passes its threshold
  :math:`\tau_0`: :math:`F \approx \tau_0/\ell`, as it yields and returns;
- the deflection guard and the spring's stop, as they act.

With ``contact = "palm"`` the body part is pressed by the robot's palm instead (a hand pressed
between the palm and a table, or against the person's own torso): the lever is the palm's
distance from the joint's axis where it meets the body, the pressure the hand link's surfaces'.
The reaction is a torque about the closing joint only (the joints the servos hold do not feel it;
they hold their angles).

The run's metrics give the contact force (peak, and its median over the hold's last second), the
time it is held above the region's quasi-static limit, both closed forms, and the pressure of the
closing link's sharpest surface on each of the region's areas (:mod:`sea_arm.safety.pfl.contact`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pybullet as pb

from ..config.schema import Config, _check
from ..control.trajectory import minimum_jerk
from ..errors import ConfigError
from ..safety.pfl.body_model import REGIONS, areas_of
from ..safety.pfl.contact import EDGE_RADIUS_M, link_surfaces, pressure_check
from ..safety.pfl.gesture import joint_series
from ..world.simulation import AxisTorque, Recorder, Simulation
from . import Scenario, ScenarioResult, register

TISSUE_DAMPING_RATIO = 0.3  # the tissue's contact damping, c = 2 zeta sqrt(K m_H) (modelling)
RETURN_S = 1.0
SETTLE_S = 1.0


@dataclass(frozen=True)
class ClampParams:
    joint: str = ""  # the SEA that closes ("": the one nearest the hand)
    region: str = "lower_arm"  # the person's body part caught in the fold
    lever_m: float = 0.08  # from the joint's axis to the contact on the closing link [m]
    contact: str = "lever"  # lever: on the closing link at lever_m; palm: the robot's palm
    closing_sign: int = 0  # +1 / -1: the joint's closing direction (0: toward its farther limit)
    start_deg: float = 0.0  # the joint's angle before it closes
    approach_deg: float = 10.0  # closing before the body is met
    overdrive_deg: float = 30.0  # the goal's travel past the contact
    close_speed_deg_s: float = 30.0  # the goal's mean speed while closing
    hold_s: float = 3.0  # the goal held past the contact [s]

    def __post_init__(self):
        _check(self.region in REGIONS, "region", self.region, f"one of {', '.join(REGIONS)}")
        _check(0 < self.lever_m <= 2.0, "lever_m", self.lever_m, "in (0, 2] m")
        _check(self.contact in ("lever", "palm"), "contact", self.contact, "lever or palm")
        _check(self.closing_sign in (-1, 0, 1), "closing_sign", self.closing_sign, "-1, 0 or 1")
        _check(0 < self.approach_deg <= 90, "approach_deg", self.approach_deg, "in (0, 90] deg")
        _check(0 < self.overdrive_deg <= 90, "overdrive_deg", self.overdrive_deg, "in (0, 90] deg")
        _check(0 < self.close_speed_deg_s <= 360, "close_speed_deg_s", self.close_speed_deg_s,
               "in (0, 360] deg/s")  # fmt: skip
        _check(0 < self.hold_s <= 60, "hold_s", self.hold_s, "in (0, 60] s")


class TissueContact(AxisTorque):
    """The body part's reaction on the closing link, about the SEA's axis (logs ``clamp.*``)."""

    def __init__(self, sim: Simulation, sea, sign: float, contact_rad: float, lever_m: float,
                 stiffness_n_per_m: float, damping_n_s_per_m: float):  # fmt: skip
        super().__init__(sea.spring, self._torque, 0.05)
        index = sim.robot.joint_map.joint_index
        self._joints = (index[sea.motor], index[sea.spring])
        self.sim, self.sign, self.contact_rad, self.lever_m = sim, sign, contact_rad, lever_m
        self.k, self.c = stiffness_n_per_m, damping_n_s_per_m
        self.force_n = 0.0

    def _state(self) -> tuple[float, float]:
        sim = self.sim
        states = pb.getJointStates(sim.body_id, self._joints, physicsClientId=sim.client_id)
        return states[0][0] + states[1][0], states[0][1] + states[1][1]

    def _torque(self, _time_s: float) -> float:
        angle, rate = self._state()
        depth = self.lever_m * self.sign * (angle - self.contact_rad)
        if depth <= 0.0:
            self.force_n = 0.0
            return 0.0
        self.force_n = max(0.0, self.k * depth + self.c * self.lever_m * self.sign * rate)
        return -self.sign * self.force_n * self.lever_m

    def record(self, recorder: Recorder) -> None:
        recorder.add("clamp.force_n", self.force_n)


def _subject(sim: Simulation, name: str):
    seas = sim.model.seas_by_name
    if name:
        if name not in seas:
            raise ConfigError("scenario.joint", name, f"an SEA of the robot: {', '.join(seas)}")
        return seas[name]
    return sim.model.seas[-1]  # URDF order: the last is nearest the hand


def _closing_sign(sim: Simulation, sea, p: ClampParams) -> float:
    if p.closing_sign:
        return float(p.closing_sign)
    lower, upper = sim.model.position_limits[sea.motor]
    start = math.radians(p.start_deg)
    return 1.0 if upper - start >= start - lower else -1.0


def _closing_links(sim: Simulation, sea) -> list[set[str]]:
    """Where the lever meets the closing side, nearest first: each link the SEA's spring joint
    moves directly, by its frame's distance from the joint, then the joint's whole subtree."""
    model = sim.model.model
    root = model.getJointId(sea.spring)
    moving = {j for j in range(1, model.njoints) if root in _ancestors(model, j)}
    direct = sorted((float(np.linalg.norm(f.placement.translation)), f.name)
                    for f in model.frames if f.parentJoint == root)  # fmt: skip
    return [{name} for _, name in direct] + [
        {f.name for f in model.frames if f.parentJoint in moving}
    ]


def _palm_lever(sim: Simulation, sea, pose: dict[str, float]) -> float:
    """The palm's distance from the SEA's axis at ``pose`` [m] (the lever a force pressing the
    palm on a plane has about that joint)."""
    import pinocchio as pin

    model = sim.model
    q = model.q_from_dict(sim.robot.equilibrium(pose))
    palm = model.frame_position(q, model.hand_frame)
    pin.computeJointJacobians(model.model, model.data, q)
    joint = model.model.getJointId(sea.spring)
    column = pin.getJointJacobian(model.model, model.data, joint, pin.LOCAL_WORLD_ALIGNED)
    axis = np.asarray(column)[3:, model.v_index[sea.spring]]
    axis = axis / np.linalg.norm(axis)
    arm = palm - model.data.oMi[joint].translation
    return float(np.linalg.norm(arm - (arm @ axis) * axis))


def _hand_links(sim: Simulation) -> list[str]:
    """The links from the palm's frame up its chain, nearest first (the palm's own link may
    have no shape: its first with one presses)."""
    import pinocchio as pin

    model = sim.model.model
    index = model.getFrameId(sim.model.hand_frame)
    out = []
    while 0 < index < len(model.frames):
        frame = model.frames[index]
        if frame.type == pin.FrameType.BODY:
            out.append(frame.name)
        if frame.parentFrame == index:
            break
        index = frame.parentFrame
    return out


def _ancestors(model, joint: int) -> set[int]:
    out = set()
    while joint > 0:
        out.add(joint)
        joint = model.parents[joint]
    return out


def run(config: Config, progress=None) -> ScenarioResult:
    p: ClampParams = config.scenario
    body = REGIONS[p.region]
    with Simulation(config) as sim:
        sea = _subject(sim, p.joint)
        held = [n for n in sim.robot.servo_names if n != sea.name]
        sign = _closing_sign(sim, sea, p)
        start = math.radians(p.start_deg)
        contact = start + sign * math.radians(p.approach_deg)
        goal = contact + sign * math.radians(p.overdrive_deg)
        close_s = math.radians(p.approach_deg + p.overdrive_deg) / math.radians(p.close_speed_deg_s)
        pose = {**dict.fromkeys(held, 0.0), sea.name: start}
        contact_pose = {**pose, sea.name: contact}
        lever = p.lever_m if p.contact == "lever" else _palm_lever(sim, sea, contact_pose)
        sim.reset(pose)
        damping = (
            2.0
            * TISSUE_DAMPING_RATIO
            * math.sqrt(body.spring_constant_n_per_m * body.effective_mass_kg)
        )
        tissue = TissueContact(sim, sea, sign, contact, lever, body.spring_constant_n_per_m,
                               damping)  # fmt: skip
        sim.loads.append(tissue)
        t_hold, t_back = close_s, close_s + p.hold_s

        def reference(t: float):
            if t < t_hold:
                angle = start + (goal - start) * minimum_jerk(t / close_s)[0]
            elif t < t_back:
                angle = goal
            else:
                angle = goal + (start - goal) * minimum_jerk((t - t_back) / RETURN_S)[0]
            return {**dict.fromkeys(held, 0.0), sea.name: angle}, {}

        recorder = Recorder()
        total = t_back + RETURN_S + SETTLE_S
        chunks = 20
        for k in range(chunks):
            sim.run(total / chunks, reference, recorder)
            if progress is not None:
                progress((k + 1) / chunks)
        servo = sim.robot.servos[sea.name]
        cap = servo.max_torque_nm
        tau0 = config.springs[sea.name].tau0_nm if sea.name in config.springs else math.nan
        edge = sim.description.edge_radius_m or EDGE_RADIUS_M
        hand = [{name} for name in _hand_links(sim)] if p.contact == "palm" else []
        where = hand + _closing_links(sim, sea)
        for links in where:
            surfaces = link_surfaces(sim.model.urdf_path, links, edge)
            if surfaces:
                break
        peaks = sim.robot.step_peaks()
    log = recorder.controller_arrays()
    t, force = log["time_s"], log["clamp.force_n"]
    late = (t >= t_back - 1.0) & (t < t_back)
    # gravity at the joint in the held pose (the hold's last instant), from the logged angles
    q, _ = joint_series(log, sim.model)
    gravity = float(sim.model.gravity(q[int(np.flatnonzero(t < t_back)[-1])])[
        sim.model.v_index[sea.spring]])  # fmt: skip
    limit = body.quasi_static_force_n
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    held_force = float(np.median(force[late])) if late.any() else 0.0
    peak = float(force.max()) if len(force) else 0.0
    near = [s for v in surfaces.values() for s in v]
    pressures = [pressure_check(peak, near, a, transient=False) for a in areas_of(p.region)
                 if near]  # fmt: skip
    clamp = {
        "joint": sea.name,
        "region": p.region,
        "lever_m": lever,
        "contact": p.contact,
        "closing_sign": int(sign),
        "peak_force_n": peak,
        "held_force_n": held_force,
        "hold_s": p.hold_s,
        "quasi_static_limit_n": limit,
        "time_above_limit_s": float(np.count_nonzero(force > limit) * dt),
        "closed_form_force_n": {
            "servo_cap": (cap - sign * gravity) / lever,
            "threshold": tau0 / lever if math.isfinite(tau0) else None,
        },
        "servo_cap_nm": cap,
        "gravity_nm": gravity,
        "tau0_nm": tau0,
        "pressure_by_area": pressures,
        "pass": bool(peak <= limit and all(c["pass"] for c in pressures)),
    }
    metrics = {"clamp": clamp, "controller": config.controller.mode, "joint": sea.name}
    metrics.update({key: values.get(sea.name) for key, values in peaks.items()})
    return ScenarioResult(metrics, recorder.arrays(), {"clamp": lambda: _figure(log, clamp)})


def _figure(log: dict, clamp: dict):
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 3.2))
    ax.plot(log["time_s"], log["clamp.force_n"], label="contact force")
    ax.axhline(clamp["quasi_static_limit_n"], color="tab:red", ls="--",
               label=f"quasi-static limit ({clamp['region'].replace('_', ' ')})")  # fmt: skip
    for name, value in clamp["closed_form_force_n"].items():
        if value is not None:
            ax.axhline(value, color="0.5", ls=":", lw=1)
            ax.annotate(f"closed form: {name.replace('_', ' ')}", (0, value), fontsize=7,
                        va="bottom", color="0.35")  # fmt: skip
    ax.set_xlabel("time [s]")
    ax.set_ylabel("force [N]")
    ax.set_title(f"{clamp['joint']} closing on a {clamp['region'].replace('_', ' ')} "
                 f"at {clamp['lever_m'] * 100:.0f} cm", fontsize=9)  # fmt: skip
    ax.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    return fig


register(
    Scenario(
        name="elbow-fold",
        robot="arm",
        summary="an SEA closes on a person's forearm caught between its links and holds it: "
        "the quasi-static clamping force against ISO/TS 15066",
        params_type=ClampParams,
        run=run,
        any_robot=True,
    )
)
