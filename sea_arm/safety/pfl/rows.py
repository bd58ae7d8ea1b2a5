r"""Power and force limiting for every campaign row, cheaply: the same margins as
:func:`~.gesture.pfl_metrics` for the arm as it ran, at a fraction of its cost.

What makes it cheap, with nothing approximated:

- **what does not depend on the person is built once per worker**: the outer points, their
  joints, the links' surfaces and the permissible forces they allow (:class:`RowPfl`);
- **instants when nothing can move are skipped**: a point :math:`p` moves at most
  :math:`\sum_j D_{pj}|\dot q_j|`, with :math:`D_{pj}` the length of the rigid chain from joint
  :math:`j` to :math:`p` (the triangle inequality, whatever the pose); where that bound is under
  the speed below which a point counts as still, the instant cannot limit anything;
- **the configurations every sample shares are computed once**: a campaign's samples continue
  from one snapshot of the reach (bit for bit), so the Jacobians and the inverse inertia are kept
  by the configuration's exact bytes, and the reach costs nothing after the first sample;
- **only the limit the arm ran in** (the SEA's, or the springs locked for a rigid run), where
  ``pfl`` computes all three.
"""

from __future__ import annotations

import numpy as np

from ...model.dynamics import RobotModel
from .body_model import REGIONS
from .contact import EDGE_RADIUS_M, link_surfaces
from .effective_mass import MOBILITY_FLOOR_PER_KG, ContactInertia, largest_effective_mass
from .gesture import (
    MOVING_SPEED_M_S,
    GestureSpeeds,
    _contact_link,
    contact_summary,
    joint_series,
    limiting,
    moving_links,
    permissible,
    point_forces,
)
from .spec import PflSpec
from .surface import outer_points

CACHE_LIMIT = 20000  # configurations kept (a reach is a few hundred)


def _chain_lengths(model, joint: int) -> dict[int, float]:
    """For ``joint`` and each joint above it, the length of the rigid chain from that joint's
    origin down to ``joint``'s origin (the sum of the joint placements' offsets) [m]."""
    out, length = {}, 0.0
    while joint > 0:
        out[joint] = length
        length += float(np.linalg.norm(model.jointPlacements[joint].translation))
        joint = model.parents[joint]
    return out


class RowPfl:
    """What a worker's campaign rows share: the arm's outer points, their joints and chain
    bounds, the links' surfaces and the permissible forces, and a cache of Jacobians and inverse
    inertias by configuration."""

    def __init__(
        self, model: RobotModel, config, as_run: str, edge_radius_m: float = EDGE_RADIUS_M
    ):
        self.inertia = inertia = ContactInertia.from_config(model, config)
        self.as_run = as_run
        groups = outer_points(model.urdf_path, moving_links(model))
        self.links = [g.link for g in groups for _ in range(len(g.points_m))]
        located = [inertia.in_joint_frame(g.link, g.points_m) for g in groups]
        joints = sorted({joint for joint, _ in located})
        order = np.concatenate([np.full(len(points), joint) for joint, points in located])
        stacked = np.concatenate([points for _, points in located])
        self.by_joint = [(np.flatnonzero(order == j), j, stacked[order == j]) for j in joints]
        pin_model = inertia.model
        bound = np.zeros((len(stacked), pin_model.nv))
        for rows, joint, points in self.by_joint:
            reach = np.linalg.norm(points, axis=1)
            for above, length in _chain_lengths(pin_model, joint).items():
                bound[rows, pin_model.joints[above].idx_v] = reach + length
        self.bound = bound  # |v_p| <= bound @ |q_dot|
        self.free = inertia.free[as_run]
        self.surfaces = link_surfaces(model.urdf_path, set(self.links), edge_radius_m)
        self._cache: dict[bytes, tuple[np.ndarray, np.ndarray]] = {}
        self._nominal: tuple | None = None

    def _at(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The outer points' Jacobians ``(P, 3, nv)`` and mobility ``(P, 3, 3)`` at ``q``."""
        key = q.tobytes()
        found = self._cache.get(key)
        if found is None:
            inertia = self.inertia
            inertia.update_limit(q, self.as_run)
            jacobians = np.zeros((len(self.bound), 3, inertia.model.nv))
            for rows, joint, points in self.by_joint:
                jacobians[rows] = inertia.joint_point_jacobians(joint, points)[1]
            reduced = jacobians[..., self.free]
            mobility = reduced @ inertia.inverse_inertia(self.as_run) @ np.swapaxes(reduced, -1, -2)
            found = (jacobians, mobility)
            if len(self._cache) < CACHE_LIMIT:
                self._cache[key] = found
        return found

    def set_nominal(self, log: dict, marks: dict[str, float]) -> None:
        """Keep the Jacobians and inverse inertias along a nominal run of the gesture (its
        ``gesture_marks_s``: ``grip``, ``release``): later runs of it are judged with those at
        the same instant before the grip (the reach every sample shares) and at the same time
        after the release (the return), their own rates giving the speeds."""
        q, _ = joint_series(log, self.inertia.robot)
        found = [self._at(row) for row in q]
        self._nominal = (
            np.asarray(log["time_s"]),
            dict(marks),
            np.stack([j for j, _ in found]),
            np.stack([m for _, m in found]),
        )

    def _nominal_index(self, t: np.ndarray, marks: dict[str, float]) -> np.ndarray:
        times, nominal_marks, _, _ = self._nominal
        shifted = np.where(
            t >= marks["release"], t - marks["release"] + nominal_marks["release"], t
        )
        dt = float(times[1] - times[0])
        return np.clip(np.rint((shifted - times[0]) / dt).astype(int), 0, len(times) - 1)

    def speeds(self, log: dict, marks: dict[str, float] | None = None) -> GestureSpeeds:
        """The run's :class:`~.gesture.GestureSpeeds` in its own limit (still instants: zero
        speed; touched instants: not judged, not computed). With ``marks`` and a nominal run
        (:meth:`set_nominal`), the configuration-dependent parts are the nominal's."""
        q, rates = joint_series(log, self.inertia.robot)
        n, count = len(q), len(self.links)
        touching = log.get("human.touching", np.zeros(n)).astype(bool)
        speed = np.zeros((n, count))
        mass = np.full((n, count), np.inf)
        may_move = (np.abs(rates) @ self.bound.T).max(axis=1) > MOVING_SPEED_M_S
        picked = np.flatnonzero(may_move & ~touching)
        if len(picked):
            if marks is not None and self._nominal is not None:
                index = self._nominal_index(np.asarray(log["time_s"])[picked], marks)
                jacobians, mobility = self._nominal[2][index], self._nominal[3][index]
            else:
                found = [self._at(q[k]) for k in picked]
                jacobians = np.stack([j for j, _ in found])
                mobility = np.stack([m for _, m in found])
            velocity = (jacobians @ rates[picked][:, None, :, None])[..., 0]
            norm = np.sqrt(np.sum(velocity * velocity, axis=2))
            fast = norm > MOVING_SPEED_M_S
            direction = np.zeros_like(velocity)
            direction[fast] = velocity[fast] / norm[fast][:, None]
            # 1 / (u^T mobility u), as effective_mass_along, in matrix products
            along = np.sum(direction * (mobility @ direction[..., None])[..., 0], axis=2)
            masses = np.full(along.shape, np.inf)
            movable = along > MOBILITY_FLOOR_PER_KG
            masses[movable] = 1.0 / along[movable]
            if not fast.all():
                masses[~fast] = largest_effective_mass(mobility[~fast])
            speed[picked], mass[picked] = norm, masses
        return GestureSpeeds(log["time_s"], ~touching, self.links, speed, {self.as_run: mass},
                             {}, self.as_run, self.surfaces)  # fmt: skip

    def table(self, log: dict, spec: PflSpec, peak_force_n: float = 0.0,
              marks: dict[str, float] | None = None) -> dict:  # fmt: skip
        """A campaign row's ``pfl``: per judged region its minimum margin [m/s], where and when,
        and its pass; the run's contact against its limits; the speed scale that would comply.
        ``marks``: the run's gesture marks, to judge it along the nominal run (:meth:`speeds`)."""
        speeds = self.speeds(log, marks)
        by_region, scales = {}, []
        for name in spec.regions:
            body = REGIONS[name]
            row = {"pass": body.transient_allowed, "min_margin_m_s": None}
            where = limiting(speeds, body, self.as_run)
            if where is not None:
                k, p = where
                allowed = float(permissible(speeds, body, self.as_run)[k, p])
                actual = float(speeds.speed_m_s[k, p])
                row = {
                    "min_margin_m_s": allowed - actual,
                    "time_s": float(speeds.time_s[k]),
                    "link": speeds.links[p],
                    "speed_m_s": actual,
                    "permissible_speed_m_s": allowed,
                    "pass": bool(body.transient_allowed and allowed >= actual),
                }
                if body.transient_allowed and actual > allowed:
                    scales.append(allowed / actual)
            by_region[name] = row
        contact = None
        if spec.contact_region and peak_force_n > 0.0:
            body = REGIONS[spec.contact_region]
            link = _contact_link(self.inertia.robot, speeds)
            surfaces = self.surfaces.get(link) or [s for v in self.surfaces.values() for s in v]
            contact = contact_summary(peak_force_n, body, spec.contact_transient, surfaces)
            # each of the region's specific areas: its pressure within its limit (compact)
            contact["pass_by_area"] = {
                c["area"]: c["pass"] for c in contact.pop("pressure_by_area")
            }
        return {
            "as_run": self.as_run,
            "regions_judged": list(spec.regions),
            "by_region": by_region,
            "speed_scale": min(scales) if scales else None,
            "contact": contact,
            "permissible_force_n": {
                name: float(point_forces(speeds, REGIONS[name]).min()) for name in spec.regions
            },
        }
