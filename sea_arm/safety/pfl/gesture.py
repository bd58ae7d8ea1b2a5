"""Power and force limiting along a run's gesture: the permissible speed of every outer point of
the arm at every controller period, against the speed it has; the energy and pressure of the
run's contact.

At each logged instant :math:`t` and outer point :math:`p` (:mod:`.surface`), the point moves at
:math:`v = J_p(q)\\dot q` (angles from the log, rates by central differences). The contact is
taken head-on along that motion, with a person standing still: the robot's effective mass is
:math:`m_R = m_{eff}(p, v/|v|)` (:mod:`.effective_mass`; for a point at rest, the largest over
all directions), and the region's permissible speed :math:`v_{max} = F / \\sqrt{\\mu K}`
(:mod:`.body_model`). The instant and point that limit the gesture are those whose speed uses
the largest share of its permissible speed, :math:`|v| / v_{max}`; the region's minimum margin is
:math:`v_{max} - |v|` there [m/s] (negative exactly when some instant is too fast). A point
creeping along a direction of huge effective mass can have less absolute headroom, but it is not
what a faster or slower gesture runs into. Instants when the person touches the arm are left
out: their speed is the person's doing (a shake, a push), and the contact itself is judged by its
force, energy and pressure. The speed scale that makes the gesture compliant is
:math:`v_{max} / |v|` at the limiting instant: slowing the gesture in time scales every speed by
it and leaves the poses, hence :math:`v_{max}`, as they were (the springs' own oscillations do
not scale exactly: ``sea-arm pfl --run-scaled`` checks).

The face has no permissible transient speed (ISO/TS 15066 allows no transient contact with
it): its margin is :math:`-|v|` and it never passes, whatever the speed; no scale can fix it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ...errors import ModelError
from ...model.dynamics import RobotModel
from .body_model import (
    REGIONS,
    BodyRegion,
    areas_of,
    permissible_speed_m_s,
    reduced_mass_kg,
)
from .body_model import transferred_energy_j as energy_j
from .contact import (
    EDGE_RADIUS_M,
    Surface,
    force_at_pressure,
    limiting_surface,
    link_surfaces,
    pressure_check,
)
from .effective_mass import LIMITS, ContactInertia, effective_mass_along, largest_effective_mass
from .spec import PflSpec
from .surface import outer_points

MOVING_SPEED_M_S = 1e-3  # below this a point is at rest: no direction of motion [m/s]
# points whose effective mass the metrics quote (the arm's; skipped where a link is missing)
REFERENCE_POINTS = {
    "palm": ("palm", (0.0, 0.0, 0.0)),
    "forearm": ("forearm_link", (0.0, 0.0, -0.12)),
}
FACE_RULE = (
    "no transient contact allowed with the face (ISO/TS 15066 Annex A): no speed is "
    "permissible; keep the gesture clear of the face"
)


@dataclass
class GestureSpeeds:
    """Speeds and effective masses at every outer point and logged instant.

    Attributes:
        time_s: ``(n,)`` logged instants [s]; ``judged``: ``(n,)`` nobody touching.
        links: ``(P,)`` the link of each outer point; ``speed_m_s``: ``(n, P)`` their speeds.
        mass_kg: per limit, ``(n, P)`` effective masses along each point's motion [kg].
        reference: per reference point, ``{"speed_m_s": (n,), limit: (n,) [kg]}``.
        as_run: the limit of the arm as it ran (``sea``, or ``locked`` for a rigid run).
        surfaces: per link, its convex surfaces (:mod:`.contact`): what sets the pressure.
    """

    time_s: np.ndarray
    judged: np.ndarray
    links: list[str]
    speed_m_s: np.ndarray
    mass_kg: dict[str, np.ndarray]
    reference: dict[str, dict[str, np.ndarray]]
    as_run: str
    surfaces: dict[str, list[Surface]] = field(default_factory=dict)


def joint_series(log: dict, model: RobotModel) -> tuple[np.ndarray, np.ndarray]:
    """Configurations ``(n, nq)`` [rad] and rates ``(n, nv)`` [rad/s] from a run's log (true
    angles; rates by central differences in time)."""
    t = log["time_s"]
    q = np.zeros((len(t), model.model.nq))
    for sea in model.seas:
        q[:, model.v_index[sea.motor]] = log[f"{sea.name}.motor_rad"]
        q[:, model.v_index[sea.spring]] = log[f"{sea.name}.spring_rad"]
    for name in model.rigid:
        if f"{name}.motor_rad" in log:
            q[:, model.v_index[name]] = log[f"{name}.motor_rad"]
    rates = np.gradient(q, t, axis=0) if len(t) > 1 else np.zeros_like(q)
    return q, rates


def moving_links(model: RobotModel) -> set[str]:
    """The links that move (carried by a joint, not by the fixed base)."""
    return {frame.name for frame in model.model.frames if frame.parentJoint > 0}


def gesture_speeds(log: dict, inertia: ContactInertia, as_run: str = "sea",
                   edge_radius_m: float = EDGE_RADIUS_M) -> GestureSpeeds:  # fmt: skip
    """:class:`GestureSpeeds` of a run's controller-period ``log``."""
    model = inertia.robot
    groups = outer_points(model.urdf_path, moving_links(model))
    if not groups:
        raise ModelError(
            f"{model.urdf_path.name}: no moving link has a box, cylinder or sphere collision "
            "shape, so the arm has no outer points to judge"
        )
    links = [g.link for g in groups for _ in range(len(g.points_m))]
    references = {
        n: (link, np.array([point]))
        for n, (link, point) in REFERENCE_POINTS.items()
        if inertia.model.existFrame(link)
    }
    # every point (outer, then reference) in its joint's frame, grouped by joint
    located = [inertia.in_joint_frame(g.link, g.points_m) for g in groups]
    located += [inertia.in_joint_frame(link, point) for link, point in references.values()]
    joints = sorted({joint for joint, _ in located})
    order = np.concatenate([np.full(len(points), joint) for joint, points in located])
    stacked = np.concatenate([points for _, points in located])
    by_joint = [(np.flatnonzero(order == j), j, stacked[order == j]) for j in joints]
    q, rates = joint_series(log, model)
    n, count = len(q), len(links)
    mass: dict[str, np.ndarray] = {}
    reference: dict[str, dict[str, np.ndarray]] = {name: {} for name in references}
    # the model at every instant (Pinocchio, one call at a time), then the algebra at once
    jacobians = np.zeros((n, len(stacked), 3, model.model.nv))
    inverses = {
        lim: np.zeros((n, len(inertia.free[lim]), len(inertia.free[lim]))) for lim in LIMITS
    }
    for k in range(n):
        inertia.update(q[k])
        for rows, joint, points in by_joint:
            jacobians[k, rows] = inertia.joint_point_jacobians(joint, points)[1]
        for lim in LIMITS:
            inverses[lim][k] = inertia.inverse_inertia(lim)
    velocity = np.einsum("kpij,kj->kpi", jacobians, rates)
    norm = np.linalg.norm(velocity, axis=2)
    fast = norm > MOVING_SPEED_M_S
    direction = np.zeros_like(velocity)
    direction[fast] = velocity[fast] / norm[fast][:, None]
    for lim in LIMITS:
        reduced = jacobians[..., inertia.free[lim]]
        mobility = (reduced @ inverses[lim][:, None]) @ np.swapaxes(reduced, -1, -2)
        masses = effective_mass_along(mobility.reshape(-1, 3, 3), direction.reshape(-1, 3))
        masses = masses.reshape(norm.shape)
        if not fast.all():
            masses[~fast] = largest_effective_mass(mobility[~fast])
        mass[lim] = masses[:, :count]
        for j, name in enumerate(references):
            reference[name][lim] = masses[:, count + j]
    speed = norm[:, :count]
    for j, name in enumerate(references):
        reference[name]["speed_m_s"] = norm[:, count + j]
    touching = log.get("human.touching", np.zeros(n)).astype(bool)
    surfaces = link_surfaces(model.urdf_path, set(links), edge_radius_m)
    return GestureSpeeds(log["time_s"], ~touching, links, speed, mass, reference, as_run, surfaces)


def pressure_force_n(surfaces: list[Surface], body: BodyRegion) -> tuple[float, str]:
    """The transient force [N] at which the sharpest of ``surfaces`` reaches the transient
    pressure limit of one of ``body``'s areas (the lowest over its areas; inf without surfaces),
    and that surface and area in words."""
    best, where = np.inf, ""
    if not body.transient_allowed:
        return 0.0, ""
    for area in areas_of(body.name):
        if not surfaces:
            break
        surface = limiting_surface(surfaces, area)
        force = force_at_pressure(area.pressure_limit(transient=True), surface, area)
        if force < best:
            best, where = force, f"{surface.describe()} on the {area.label}"
    return float(best), where


def point_forces(speeds: GestureSpeeds, body: BodyRegion) -> np.ndarray:
    """The permissible transient force ``(P,)`` [N] at each outer point: the region's force
    limit, or less where its link's surface reaches a pressure limit first."""
    by_link = {link: pressure_force_n(speeds.surfaces.get(link, []), body)[0]
               for link in set(speeds.links)}  # fmt: skip
    forces = np.array([by_link[link] for link in speeds.links])
    return np.minimum(forces, body.transient_force_n)


def permissible(speeds: GestureSpeeds, body: BodyRegion, limit: str) -> np.ndarray:
    """Permissible speeds ``(n, P)`` [m/s] of ``body`` at every point and instant, in ``limit``."""
    return np.broadcast_to(
        permissible_speed_m_s(body, speeds.mass_kg[limit], point_forces(speeds, body)[None, :]),
        speeds.speed_m_s.shape,
    )


def speed_use(speeds: GestureSpeeds, allowed: np.ndarray) -> np.ndarray:
    """Share of the permissible speed each judged, moving point uses, ``(n, P)`` (0 elsewhere;
    ``inf`` for a moving point where no speed is allowed)."""
    moving = speeds.judged[:, None] & (speeds.speed_m_s > MOVING_SPEED_M_S)
    with np.errstate(divide="ignore"):
        use = np.where(
            allowed > 0.0, speeds.speed_m_s / np.where(allowed > 0, allowed, 1.0), np.inf
        )
    return np.where(moving, use, 0.0)


def limiting(speeds: GestureSpeeds, body: BodyRegion, limit: str) -> tuple[int, int] | None:
    """The (instant, point) that uses the largest share of its permissible speed (the fastest
    point where none is allowed), or None when no judged point moves."""
    use = speed_use(speeds, permissible(speeds, body, limit))
    if not use.any():
        return None
    if np.isinf(use).any():
        use = np.where(np.isinf(use), speeds.speed_m_s, 0.0)
    k, p = np.unravel_index(int(np.argmax(use)), use.shape)
    return int(k), int(p)


def region_summary(speeds: GestureSpeeds, body: BodyRegion) -> dict:
    """The region's result for the arm as it ran: at the limiting instant (the largest share
    of the permissible speed used), its time, link, speed, permissible speed and margin
    :math:`v_{max} - |v|`; the effective mass and permissible speed of every limit there; each
    limit's largest share of its permissible speed over the gesture (``speed_use_by_limit``:
    1 / it is how much faster the gesture could run); the speed scale that would comply (None:
    no slowing needed, or no speed helps: the face)."""
    forces = point_forces(speeds, body)
    weakest = int(np.argmin(forces)) if len(forces) else 0
    out = {
        "transient_contact_allowed": body.transient_allowed,
        "permissible_force_n": float(forces[weakest]) if len(forces) else body.transient_force_n,
        "pressure_limited_by": pressure_force_n(
            speeds.surfaces.get(speeds.links[weakest], []), body
        )[1]
        if len(forces) and forces[weakest] < body.transient_force_n
        else None,
    }
    if not body.transient_allowed:
        out["rule"] = FACE_RULE
    where = limiting(speeds, body, speeds.as_run)
    if where is None:  # nothing moved while nobody touched the arm
        out.update({"min_margin_m_s": None, "pass": body.transient_allowed, "speed_scale": None})
        return out
    k, p = where
    allowed = permissible(speeds, body, speeds.as_run)
    speed = float(speeds.speed_m_s[k, p])
    by_limit = {}  # each limit's largest share of its permissible speed over the gesture
    for lim in LIMITS:
        use = speed_use(speeds, permissible(speeds, body, lim))
        by_limit[lim] = float(use.max())
    out.update(
        {
            "min_margin_m_s": float(allowed[k, p]) - speed,
            "speed_use": speed / float(allowed[k, p]) if allowed[k, p] > 0 else None,
            "time_s": float(speeds.time_s[k]),
            "link": speeds.links[p],
            "speed_m_s": speed,
            "permissible_speed_m_s": float(allowed[k, p]),
            "effective_mass_kg": {lim: float(speeds.mass_kg[lim][k, p]) for lim in LIMITS},
            "permissible_speed_by_limit_m_s": {
                lim: float(permissible_speed_m_s(body, speeds.mass_kg[lim][k, p], forces[p]))
                for lim in LIMITS
            },
            "speed_use_by_limit": by_limit,
        }
    )
    if not body.transient_allowed:
        out.update({"pass": False, "speed_scale": None})
        return out
    out["pass"] = bool(out["min_margin_m_s"] >= 0.0)
    scale = float(allowed[k, p]) / speed
    out["speed_scale"] = scale if scale < 1.0 else None
    return out


def contact_summary(peak_force_n: float, body: BodyRegion, transient: bool,
                    surfaces: list[Surface]) -> dict:  # fmt: skip
    """The run's contact against the region's limits: force, energy :math:`F^2/2K` and the peak
    pressure on each of the region's areas from the sharpest of the touching link's
    ``surfaces`` (:mod:`.contact`); the highest share of its limit is the contact's."""
    force_limit = body.force_limit_n(transient)
    energy, energy_limit = energy_j(peak_force_n, body), energy_j(force_limit, body)
    by_area = [pressure_check(peak_force_n, surfaces, a, transient)
               for a in areas_of(body.name) if surfaces]  # fmt: skip
    worst = max(by_area, key=lambda c: c["pressure_n_per_cm2"] / max(
        c["pressure_limit_n_per_cm2"], 1e-12)) if by_area else None  # fmt: skip
    return {
        "region": body.name,
        "kind": "transient" if transient else "quasi-static",
        "peak_force_n": peak_force_n,
        "force_limit_n": force_limit,
        "energy_j": energy,
        "energy_limit_j": energy_limit,
        "pressure_n_per_cm2": worst["pressure_n_per_cm2"] if worst else None,
        "pressure_limit_n_per_cm2": worst["pressure_limit_n_per_cm2"] if worst else None,
        "pressure_area": worst["area"] if worst else None,
        "surface": worst["surface"] if worst else None,
        "contact_area_cm2": worst["contact_area_cm2"] if worst else None,
        "pressure_by_area": by_area,
        "pass": bool(
            peak_force_n <= force_limit
            and energy <= energy_limit
            and all(c["pass"] for c in by_area)
        ),
    }


def impact_pressures(speeds: GestureSpeeds, body: BodyRegion) -> list[dict]:
    """Each of ``body``'s areas hit by the arm as it ran: at every judged, moving instant and
    point the force of a head-on impact, :math:`F = |v|\\sqrt{\\mu K}`; its largest per link,
    pressed by that link's sharpest surface, against the area's transient pressure limit; the
    worst link's (an empty list where the region allows no transient contact)."""
    if not body.transient_allowed or not speeds.links:
        return []
    mass = speeds.mass_kg[speeds.as_run]
    with np.errstate(divide="ignore"):
        inverse = np.where(np.isinf(mass), 0.0, 1.0 / mass)
    mu = 1.0 / (1.0 / body.effective_mass_kg + inverse)
    moving = speeds.judged[:, None] & (speeds.speed_m_s > MOVING_SPEED_M_S)
    force = np.where(moving, speeds.speed_m_s * np.sqrt(mu * body.spring_constant_n_per_m), 0.0)
    links = np.array(speeds.links)
    peak = {link: float(force[:, links == link].max()) for link in set(speeds.links)}
    out = []
    for area in areas_of(body.name):
        checks = [pressure_check(f, speeds.surfaces[link], area, True) | {"link": link}
                  for link, f in peak.items() if speeds.surfaces.get(link)]  # fmt: skip
        if checks:
            out.append(max(checks, key=lambda c: c["pressure_n_per_cm2"]))
    return out


def _nearest_link(inertia: ContactInertia, point: np.ndarray) -> str:
    """The link whose outer points' bounding box (in its own frame) is nearest ``point``."""
    best, nearest = np.inf, ""
    for group in outer_points(inertia.robot.urdf_path, moving_links(inertia.robot)):
        placement = inertia.data.oMf[inertia.frame_id(group.link)]
        local = placement.rotation.T @ (point - placement.translation)
        low, high = group.points_m.min(axis=0), group.points_m.max(axis=0)
        distance = float(np.linalg.norm(np.maximum(0.0, np.maximum(low - local, local - high))))
        if distance < best:
            best, nearest = distance, group.link
    return nearest


def impact_summary(log: dict, inertia: ContactInertia, body: BodyRegion) -> dict | None:
    r"""The first impact of a body moving into the arm (logged ``human.body_*``,
    ``human.point_*``, ``human.force_*``), against the ISO/TS 15066 two-body model: the closing
    speed along the contact force just before the touch, the arm's effective mass there along
    that force in every limit, the peak force the undamped model predicts,
    :math:`F = v\sqrt{\mu K}`, and the permissible closing speed. None without such a log."""
    keys = [f"human.{kind}_{axis}" for kind in ("body", "point", "force") for axis in "xyz"]
    force = log.get("human.force_n")
    if force is None or not all(k in log for k in keys) or not (force > 0).any():
        return None
    first = int(np.flatnonzero(force > 0)[0])
    if first < 2:
        return None
    after = force[first:]
    ends = np.flatnonzero(after <= 0.0)
    peak = first + int(np.argmax(after[: ends[0]] if len(ends) else after))  # in this touch
    vector = lambda kind, k: np.array([log[f"human.{kind}_{a}"][k] for a in "xyz"])  # noqa: E731
    t = log["time_s"]
    body_velocity = (vector("body", first - 1) - vector("body", first - 2)) / (
        t[first - 1] - t[first - 2]
    )
    direction = vector("force", peak) / np.linalg.norm(vector("force", peak))
    q, rates = joint_series(log, inertia.robot)
    inertia.update(q[first])
    point = vector("point", peak)
    link = _nearest_link(inertia, point)
    placement = inertia.data.oMf[inertia.frame_id(link)]
    local = placement.rotation.T @ (point - placement.translation)
    inertia.update(q[first - 1])
    _, jacobians = inertia.point_jacobians(link, local)
    closing = float((body_velocity - jacobians[0] @ rates[first - 1]) @ direction)
    masses = {
        lim: float(effective_mass_along(inertia.mobility(jacobians, lim), direction[None])[0])
        for lim in LIMITS
    }
    k = body.spring_constant_n_per_m
    return {
        "time_s": float(t[first]),
        "link": link,
        "closing_speed_m_s": closing,
        "effective_mass_kg": masses,
        "permissible_speed_m_s": {lim: permissible_speed_m_s(body, m) for lim, m in masses.items()},
        "predicted_peak_force_n": {
            lim: abs(closing) * float(np.sqrt(reduced_mass_kg(body.effective_mass_kg, m) * k))
            for lim, m in masses.items()
        },
        "simulated_peak_force_n": float(force[peak]),
    }


def _contact_link(model: RobotModel, speeds: GestureSpeeds) -> str:
    """The link a grip or a hold touches: the hand's link (the palm's reference point)."""
    hand = REFERENCE_POINTS["palm"][0]
    return hand if hand in speeds.surfaces else (speeds.links[-1] if speeds.links else "")


def reference_summary(speeds: GestureSpeeds) -> dict:
    """Median and largest effective mass [kg] along the motion of each reference point while it
    moves (judged instants), per limit."""
    out = {}
    for name, series in speeds.reference.items():
        moving = speeds.judged & (series["speed_m_s"] > MOVING_SPEED_M_S)
        if not moving.any():
            continue
        out[name] = {
            lim: {
                "median": float(np.median(series[lim][moving])),
                "max": float(np.max(series[lim][moving])),
            }
            for lim in LIMITS
        }
    return out


def pfl_metrics(
    log: dict, model: RobotModel, config, spec: PflSpec, peak_force_n: float = 0.0
) -> tuple[dict, GestureSpeeds]:
    """The compact ``pfl`` table of a run's metrics and the series behind it."""
    inertia = ContactInertia.from_config(model, config)
    as_run = "locked" if config.controller.mode == "rigid" else "sea"
    speeds = gesture_speeds(log, inertia, as_run, spec.edge_radius_m)
    by_region = {name: region_summary(speeds, body) for name, body in REGIONS.items()}
    scales = [by_region[r]["speed_scale"] for r in spec.regions if by_region[r]["speed_scale"]]
    metrics = {
        "as_run": as_run,
        "regions_judged": list(spec.regions),
        "surfaces": {
            link: [x.describe() for x in found] for link, found in speeds.surfaces.items()
        },
        "by_region": by_region,
        "impact_pressure": {r: impact_pressures(speeds, REGIONS[r]) for r in spec.regions},
        "speed_scale": min(scales) if scales else None,
        "effective_mass_kg": reference_summary(speeds),
        "contact": None,
    }
    if spec.contact_region and peak_force_n > 0.0:
        body = REGIONS[spec.contact_region]
        impact = impact_summary(log, inertia, body) if spec.contact_transient else None
        link = impact["link"] if impact else _contact_link(model, speeds)
        surfaces = speeds.surfaces.get(link) or [x for v in speeds.surfaces.values() for x in v]
        contact = contact_summary(peak_force_n, body, spec.contact_transient, surfaces)
        contact["link"] = link
        if spec.contact_transient:
            contact["impact"] = impact
        metrics["contact"] = contact
    return metrics, speeds
