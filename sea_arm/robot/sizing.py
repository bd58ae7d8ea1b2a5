"""The design check: can each SEA's servo and spring hold its link anywhere in the arm's range?

For every SEA ``J`` the check samples the joint's own range on a grid and every other movable
joint uniformly within its limits (springs undeflected), refines the largest gravity load by a
local search from the worst samples (:func:`refine_worst`: the reported maximum and its pose are
the true ones, not the best sample's), and evaluates with Pinocchio, at each pose :math:`q`:

- the gravity load on the joint, :math:`|g_J(q)|` [N m], against the servo's torque cap
  :math:`T_{max}` and the spring's design torque :math:`0.7\\,T_{max}` (the paper's safety
  factor, eq. 1 and section 3.1);
- the spring's deflection at that load with its full static law
  (:meth:`~sea_arm.actuator.spring.SpringModel.deflection_for_torque`), against the design
  deflection and the hard stop;
- the static stability margin: the servo's P loop and the spring in series,
  :math:`k = (1/K_s + 1/K_{servo})^{-1}`, against gravity's own stiffness on the joint
  :math:`\\partial g_J/\\partial q_J` (negative where gravity pulls the link further away):
  the joint is statically stable while :math:`k + \\partial g_J/\\partial q_J > 0`; the margin is
  :math:`\\min_q (k + \\partial g_J/\\partial q_J) / k`;
- the load inertia :math:`M_{JJ}(q)` [kg m^2] the spring carries (for its damping,
  :func:`damping_for_ratio`).

A joint *cannot hold* (refused by ``seaify`` and ``attach`` unless forced) where the load exceeds
the servo's cap, the spring's equilibrium lies past its stop, or gravity's stiffness beats the
joint's somewhere in the range. It *warns* past the design torque, the design deflection, or
below a stability margin of :data:`STABILITY_WARNING_MARGIN`. Each verdict is one line.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..actuator.servo import DynamixelServo
from ..actuator.spring import SpringModel
from ..config.schema import ServoConfig, SpringConfig
from ..errors import SizingError, SizingWarning
from ..model.dynamics import RobotModel

SAFETY_FACTOR = 0.7  # the spring's design torque / the servo's T_max (paper eq. 1, section 3.1)
STABILITY_WARNING_MARGIN = 0.25  # warn when gravity takes more than 75 % of the joint's stiffness
OWN_RANGE_POINTS = 21  # the joint's own range, on a grid with both ends
OTHER_POSES = 64  # poses of the other joints, uniform within their limits, per grid point
# Default damping of a seaified spring: this damping ratio on the largest load inertia of the
# range (a modelling choice: the paper's TPU spring has about 0.27 on its bench; on a heavy link a
# TPU spring alone has far less, so a parallel damper or a lossier material is implied).
TARGET_DAMPING_RATIO = 0.3

OK, WARNING, REFUSED = "ok", "warning", "refused"


@dataclass(frozen=True)
class JointCheck:
    """The design check of one SEA; every number is the worst over the sampled poses."""

    name: str
    servo_model: str
    cap_nm: float  # the servo's torque cap T_max [N m]
    load_max_nm: float  # the largest gravity load on the joint [N m]
    worst_pose_deg: dict[str, float]  # the movable joints' angles of that load [deg]
    over_cap_share: float  # share of the sampled poses whose load exceeds the cap
    past_stop_share: float  # share whose spring equilibrium lies past the stop
    ks_nm_per_deg: float
    deflection_deg: float  # the spring's deflection at the largest load (full law) [deg]
    linear_deflection_deg: float  # the elastic law's alone (no stop) [deg]
    design_deflection_deg: float
    hard_stop_deg: float
    stop_torque_nm: float  # the torque the spring holds at its stop [N m]
    series_stiffness_nm_per_rad: float  # spring and servo P loop in series [N m/rad]
    gravity_stiffness_nm_per_rad: float  # the most negative dg_J/dq_J [N m/rad]
    load_inertia_kg_m2: float  # the largest M_JJ [kg m^2]
    samples: int

    @property
    def design_torque_nm(self) -> float:
        return SAFETY_FACTOR * self.cap_nm

    @property
    def stability_margin(self) -> float:
        k = self.series_stiffness_nm_per_rad
        return (k + min(self.gravity_stiffness_nm_per_rad, 0.0)) / k

    @property
    def problems(self) -> list[str]:
        """Why the joint cannot hold (empty: it can)."""
        out = []
        if self.over_cap_share > 0:
            out.append(f"the load exceeds the cap in {_share(self.over_cap_share)} of the poses")
        if self.past_stop_share > 0:
            out.append(
                f"the spring sits past its stop in {_share(self.past_stop_share)} of the poses"
            )
        if self.stability_margin <= 0:
            out.append("statically unstable: gravity's stiffness beats the joint's")
        return out

    @property
    def concerns(self) -> list[str]:
        """Design limits passed, without making holding impossible."""
        out = []
        if self.load_max_nm > self.design_torque_nm:
            out.append(f"past the design torque {SAFETY_FACTOR} x cap")
        if self.deflection_deg > self.design_deflection_deg:
            out.append("past the design deflection")
        if 0 < self.stability_margin < STABILITY_WARNING_MARGIN:
            out.append("small stability margin")
        return out

    @property
    def verdict(self) -> str:
        return REFUSED if self.problems else (WARNING if self.concerns else OK)

    def line(self) -> str:
        """The verdict in one line."""
        why = self.problems or self.concerns
        head = f"{self.name}: {self.verdict}" + (f" ({'; '.join(why)})" if why else "")
        return (
            f"{head}: gravity up to {self.load_max_nm:.3g} N m (at {self.name} = "
            f"{self.worst_pose_deg[self.name]:.0f} deg) vs the {self.servo_model}'s "
            f"{self.cap_nm:.3g} N m cap ({self.load_max_nm / self.cap_nm:.2f} x; design "
            f"{SAFETY_FACTOR} x = {self.design_torque_nm:.3g} N m); spring "
            f"{self.ks_nm_per_deg:.4g} N m/deg: {self.linear_deflection_deg:.1f} deg (design "
            f"{self.design_deflection_deg:g}, stop {self.hard_stop_deg:g} deg = "
            f"{self.stop_torque_nm:.3g} N m); stiffness margin {100 * self.stability_margin:.0f} % "
            f"(spring + servo {self.series_stiffness_nm_per_rad:.3g} vs gravity "
            f"{self.gravity_stiffness_nm_per_rad:.3g} N m/rad); load inertia <= "
            f"{self.load_inertia_kg_m2:.3g} kg m^2; {self.samples} poses"
        )


def _share(value: float) -> str:
    return f"{100 * value:.0f} %" if value >= 0.005 else "<1 %"


def damping_for_ratio(ks_nm_per_deg: float, inertia_kg_m2: float, ratio: float) -> float:
    """Viscous damping that gives a spring of ``ks_nm_per_deg`` carrying ``inertia_kg_m2`` the
    damping ratio ``ratio`` with its motor side held (:math:`c = 2\\zeta\\sqrt{K_s I}`)
    [N m s/rad]."""
    return 2.0 * ratio * math.sqrt(math.degrees(ks_nm_per_deg) * inertia_kg_m2)


def check_design(
    model: RobotModel,
    servos: dict[str, ServoConfig],
    springs: dict[str, SpringConfig],
    other_poses: int = OTHER_POSES,
    seed: int = 0,
) -> dict[str, JointCheck]:
    """The design check of every SEA of ``model`` that has a servo and a spring configuration
    (by SEA name), in URDF order."""
    rng = np.random.default_rng(seed)
    out = {}
    for sea in model.seas:
        if sea.name not in servos or sea.name not in springs:
            continue
        out[sea.name] = _check_joint(model, sea, servos[sea.name], springs[sea.name],
                                     other_poses, rng)  # fmt: skip
    return out


def _poses(model: RobotModel, sea, other_poses: int, rng: np.random.Generator) -> np.ndarray:
    """The joint's own range on a grid x the other joints at random; springs undeflected."""
    others = model.sample_configurations(other_poses, rng)
    lower, upper = model.position_limits[sea.motor]
    grid = np.linspace(lower, upper, OWN_RANGE_POINTS)
    poses = np.repeat(others, len(grid), axis=0)
    poses[:, model.v_index[sea.motor]] = np.tile(grid, other_poses)
    for other in model.seas:
        poses[:, model.v_index[other.spring]] = 0.0
    return poses


REFINE_OTHER_POSES = 4  # per own-range grid point: the others at home, and these fixed draws
REFINE_SEED = 20260101  # the local search's own starts do not depend on the check's seed


def refine_worst(model: RobotModel, sea, v: int, poses: np.ndarray, loads: np.ndarray):
    """The pose of largest gravity load on dof ``v`` and that load [N m]: a bounded local search
    (L-BFGS-B on |g_v(q)| with Pinocchio's analytic gravity derivatives; springs held at 0,
    joints within their limits) from fixed starts: the joint's own range on the check's grid,
    the other joints at home (0, or the nearest limit) and at :data:`REFINE_OTHER_POSES` draws
    of a fixed seed. The best sample alone is a few percent low and moves with the seed; the
    refined maximum and its pose do not (where several poses share the maximum, the first start's
    is reported). A sample above the refined value (a maximum the starts missed) wins."""
    from scipy.optimize import minimize

    pin_model, data = model.model, model.data
    springs = {model.v_index[s.spring] for s in model.seas}
    free = [k for k in range(pin_model.nv) if k not in springs]
    lower, upper = pin_model.lowerPositionLimit, pin_model.upperPositionLimit
    bounds = [(max(lower[k], -np.pi) if abs(lower[k]) < 1e5 else -np.pi,
               min(upper[k], np.pi) if abs(upper[k]) < 1e5 else np.pi) for k in free]  # fmt: skip
    home = np.clip(np.zeros(pin_model.nq), lower, upper)
    home = np.where(np.abs(home) < 1e5, home, 0.0)
    others = [home] + list(model.sample_configurations(
        REFINE_OTHER_POSES, np.random.default_rng(REFINE_SEED)))  # fmt: skip
    own = model.v_index[sea.motor]
    grid = np.linspace(*model.position_limits[sea.motor], OWN_RANGE_POINTS)
    grid = np.clip(grid, -np.pi, np.pi)

    def cost(x, base):
        q = base.copy()
        q[free] = x
        g = float(pin.computeGeneralizedGravity(pin_model, data, q)[v])
        dg = pin.computeGeneralizedGravityDerivatives(pin_model, data, q)[v, free]
        sign = 1.0 if g >= 0 else -1.0
        return -sign * g, -sign * np.asarray(dg)

    candidates = []
    for other in others:
        for angle in grid:
            base = np.array(other, dtype=float)
            base[list(springs)] = 0.0
            base[own] = angle
            result = minimize(cost, base[free], args=(base,), jac=True, method="L-BFGS-B",
                              bounds=bounds)  # fmt: skip
            q = base.copy()
            q[free] = result.x
            candidates.append((float(-result.fun), q))
    best = max(value for value, _ in candidates)
    value, q = next(c for c in candidates if c[0] >= best - 1e-9 * max(1.0, best))
    sampled = int(np.argmax(loads))
    if loads[sampled] > value:
        return poses[sampled].copy(), float(loads[sampled])
    return q, value


def _check_joint(model, sea, servo_cfg, spring_cfg, other_poses, rng) -> JointCheck:
    spring = SpringModel.from_config(spring_cfg)
    lower, upper = model.position_limits[sea.motor]
    servo = DynamixelServo(servo_cfg, lower, upper, quantised=False, dt_s=1e-3)
    cap = servo.max_torque_nm
    v = model.v_index[sea.spring]
    poses = _poses(model, sea, other_poses, rng)
    pin_model, data = model.model, model.data
    loads, stiffness, inertia = [], [], []
    for q in poses:
        loads.append(float(pin.computeGeneralizedGravity(pin_model, data, q)[v]))
        stiffness.append(float(pin.computeGeneralizedGravityDerivatives(pin_model, data, q)[v, v]))
        inertia.append(float(pin.crba(pin_model, data, q)[v, v]))
    loads = np.abs(np.array(loads))
    worst_pose, load_max = refine_worst(model, sea, v, poses, loads)
    series = 1.0 / (1.0 / spring.stiffness_nm_per_rad + 1.0 / servo.stiffness_nm_per_rad)
    motors = {s.motor: s.name for s in model.seas}  # the pose by arm angle: SEA names
    springs = {s.spring for s in model.seas}
    return JointCheck(
        name=sea.name,
        servo_model=servo_cfg.model,
        cap_nm=cap,
        load_max_nm=load_max,
        worst_pose_deg={
            motors.get(n, n): math.degrees(worst_pose[model.v_index[n]])
            for n in model.dof_names
            if n not in springs
        },
        over_cap_share=float(np.mean(loads > cap)),
        past_stop_share=float(np.mean(loads > spring.stop_torque_nm)),
        ks_nm_per_deg=spring_cfg.ks_nm_per_deg,
        deflection_deg=math.degrees(spring.deflection_for_torque(load_max)),
        linear_deflection_deg=math.degrees(load_max / spring.stiffness_nm_per_rad),
        design_deflection_deg=spring_cfg.design_deflection_deg,
        hard_stop_deg=spring_cfg.hard_stop_deg,
        stop_torque_nm=spring.stop_torque_nm,
        series_stiffness_nm_per_rad=series,
        gravity_stiffness_nm_per_rad=float(min(stiffness)),
        load_inertia_kg_m2=float(max(inertia)),
        samples=len(poses),
    )


def enforce(checks: dict[str, JointCheck], force: bool, how_to_force: str) -> None:
    """Warn (:class:`~sea_arm.errors.SizingWarning`, one line a joint) on every joint that is not
    plainly ok; raise :class:`~sea_arm.errors.SizingError` when a joint cannot hold, unless
    ``force`` (then it is a warning too). ``how_to_force``: e.g. ``"--force"``."""
    refused = [c for c in checks.values() if c.verdict == REFUSED]
    if refused and not force:
        lines = " | ".join(c.line() for c in refused)
        raise SizingError(
            f"{len(refused)} SEA joint(s) cannot hold their link in the arm's range "
            f"({how_to_force} to go on anyway): {lines}"
        )
    for check in checks.values():
        if check.verdict != OK:
            warnings.warn(check.line(), SizingWarning, stacklevel=3)
