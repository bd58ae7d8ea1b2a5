"""Interaction-torque estimate: what a person applies about each SEA joint.

Sign convention (used everywhere in sea-arm): :math:`\\tau_{int} > 0` is a torque the person
applies in the joint's positive direction. From the joint's equation of motion
:math:`M\\ddot q + C\\dot q + g(q) = \\tau_{spring} + \\tau_{int}`, at the spring coordinate:

.. math::

    \\hat\\tau_{int} = g_s(\\hat q) - \\tau_{spring}(\\hat\\theta_s)
        \\;(+\\;[M(\\hat q)\\hat{\\ddot q} + C(\\hat q,\\hat{\\dot q})\\hat{\\dot q}]_s
        \\text{ with the inertial term})

where :math:`\\hat q` is the measured configuration (servo present positions and spring encoder
readings of all joints), :math:`g` Pinocchio's generalised gravity and
:math:`\\tau_{spring} = -K_s\\theta_s` (with the hard stop) the spring torque on the output.
The inertial term uses first-order low-pass filtered finite-difference velocities and
accelerations.

**A quiet inertial term.** Differentiating quantised angles twice turns one encoder count into an
acceleration spike; on a heavy link it reads as a push (the Panda's wrist, 0.74 kg m^2 on a 0.3 deg
encoder, entered compensation 95 times in 5 s untouched). With the angles' quantisation errors
bounded by half a count :math:`\\Delta_j/2`, the term's error on SEA :math:`s` is bounded by

.. math::

    n_s(f_c) = \\lVert h_a \\rVert_1 \\sum_j \\max_q |M_{sj}(q)|\\,\\frac{\\Delta_j}{2}
             + c_s \\lVert h_v \\rVert_1 \\frac{\\Delta_s}{2}

where :math:`h_a, h_v` are the impulse responses of the filter chain (cut-off :math:`f_c`) from an
angle to its filtered acceleration and velocity, :math:`M` the mass matrix over sampled poses and
:math:`c_s` the spring's damping. Given the resolutions and thresholds (``quiet=``), the estimator
lowers the cut-off until :math:`n_s \\le` :data:`QUIET_SHARE` :math:`\\tau_{0,s}` for every SEA;
an SEA that would need a cut-off below :data:`MIN_INERTIAL_FILTER_HZ` gets the gravity-only
estimate instead (the term would lag any motion it could see). The choice is in
:attr:`InteractionEstimator.velocity_filter_hz` and :attr:`InteractionEstimator.inertial_seas`.
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from ..actuator.spring import SpringModel
from ..config.schema import EstimatorConfig
from ..errors import EstimatorWarning
from ..model.dynamics import RobotModel

# The inertial term's quantisation error bound stays under this share of each SEA's threshold: a
# quarter of tau0 is left for the gravity model's own error at rest (about one spring-encoder
# count, 0.1 tau0 on the presets) and for motion the filter lags.
QUIET_SHARE = 0.75
MIN_INERTIAL_FILTER_HZ = 2.0  # below this the term lags every gesture (0.5-2 Hz): dropped
QUIET_POSES = 32  # sampled poses for the mass matrix's largest entries


class InteractionEstimator:
    """Estimates :math:`\\tau_{int}` [N m] for every SEA of ``model`` from measured angles."""

    def __init__(
        self,
        model: RobotModel,
        springs: dict[str, SpringModel],
        cfg: EstimatorConfig,
        dt_s: float,
        quiet: tuple[list[float], dict[str, float]] | None = None,
    ):
        """``quiet``: the quantisation step of each dof's reading [rad] (0: exact) and each
        SEA's threshold tau0 [N m], to choose the velocity filter (module docstring)."""
        self.model = model
        self.cfg = cfg
        self.dt_s = dt_s
        self.springs = springs
        self.spring_v = {sea.name: model.v_index[sea.spring] for sea in model.seas}
        self.velocity_filter_hz = cfg.velocity_filter_hz  # [Hz] the cut-off in use
        self.inertial_seas = set(self.spring_v) if cfg.inertial else set()
        if cfg.inertial and quiet is not None:
            self._choose_filter(*quiet)
        self.alpha = _alpha(self.velocity_filter_hz, dt_s)
        self.reset()

    def _choose_filter(self, resolutions_rad: list[float], tau0_nm: dict[str, float]) -> None:
        """The largest cut-off up to the configured one whose quantisation error bound stays
        under :data:`QUIET_SHARE` x tau0 on every SEA that keeps the inertial term."""
        rows = self.model.largest_inertias(QUIET_POSES)
        half = 0.5 * np.asarray(resolutions_rad)
        chosen, dropped = self.cfg.velocity_filter_hz, []
        for name, v in self.spring_v.items():
            inertial = float(rows[v] @ half)
            damping = self.springs[name].damping_nm_s_per_rad * half[v]
            limit = QUIET_SHARE * tau0_nm[name]

            def noise(fc: float, inertial=inertial, damping=damping) -> float:
                h_v, h_a = _filter_gains(fc, self.dt_s)
                return h_a * inertial + h_v * damping

            if noise(self.cfg.velocity_filter_hz) <= limit:
                continue
            if self.cfg.velocity_filter_hz <= MIN_INERTIAL_FILTER_HZ or (
                noise(MIN_INERTIAL_FILTER_HZ) > limit
            ):
                dropped.append(name)
                self.inertial_seas.discard(name)
                continue
            low, high = MIN_INERTIAL_FILTER_HZ, self.cfg.velocity_filter_hz
            for _ in range(30):
                mid = 0.5 * (low + high)
                low, high = (mid, high) if noise(mid) <= limit else (low, mid)
            chosen = min(chosen, low)
        if dropped:
            warnings.warn(
                f"estimator: no inertial term on {', '.join(dropped)}: encoder quantisation on "
                f"its load inertia would reach {QUIET_SHARE} tau0 with any velocity filter above "
                f"{MIN_INERTIAL_FILTER_HZ:g} Hz (gravity-only estimate there)",
                EstimatorWarning,
                stacklevel=3,
            )
        if chosen < self.cfg.velocity_filter_hz:
            warnings.warn(
                f"estimator: velocity filter {chosen:.3g} Hz, not "
                f"{self.cfg.velocity_filter_hz:g} Hz: quantisation noise of the inertial term "
                f"within {QUIET_SHARE} tau0 on {', '.join(sorted(self.inertial_seas))}",
                EstimatorWarning,
                stacklevel=3,
            )
        self.velocity_filter_hz = chosen

    def reset(self, q: np.ndarray | None = None) -> None:
        nv = self.model.model.nv
        self.last_q = None if q is None else [float(x) for x in q]
        # the filtered velocity [rad/s] and acceleration [rad/s^2] of every dof (lists: a
        # controller period filters six numbers, where numpy's per-call cost dominates)
        self.velocity = [0.0] * nv
        self.acceleration = [0.0] * nv

    def estimate(self, q_measured) -> dict[str, float]:
        """``{SEA name: tau_int [N m]}`` at the measured configuration ``q_measured`` [rad] (a
        sequence in Pinocchio's dof order)."""
        q = q_measured.tolist() if isinstance(q_measured, np.ndarray) else list(q_measured)
        cfg = self.cfg
        statics = None
        if cfg.inertial:
            last = self.last_q
            if last is not None:
                dt, alpha = self.dt_s, self.alpha
                vel, acc = self.velocity, self.acceleration
                for i, (x, x0, v0, a0) in enumerate(zip(q, last, vel, acc, strict=True)):
                    v = v0 + alpha * ((x - x0) / dt - v0)
                    acc[i] = a0 + alpha * ((v - v0) / dt - a0)
                    vel[i] = v
            self.last_q = q
            q_array = np.array(q)
            loads = self.model.rnea(
                q_array, np.array(self.velocity), np.array(self.acceleration)
            ).tolist()
            if len(self.inertial_seas) < len(self.spring_v):
                statics = self.model.gravity(q_array).tolist()  # for SEAs without the term
        elif cfg.gravity:
            loads = self.model.gravity(np.array(q)).tolist()
        else:
            loads = None
        out = {}
        for name, v in self.spring_v.items():
            spring = self.springs[name]
            tau = -spring.torque(q[v], 0.0)
            if statics is not None and name not in self.inertial_seas:
                out[name] = tau + statics[v]
                continue
            if cfg.inertial:  # tau_spring = -Ks theta - c theta_dot: its damping part
                tau += spring.damping_nm_s_per_rad * self.velocity[v]
            if loads is not None:
                tau += loads[v]
            out[name] = tau
        return out


def _alpha(cutoff_hz: float, dt_s: float) -> float:
    """Gain of the first-order low-pass at ``cutoff_hz`` [Hz], sampled every ``dt_s`` [s]."""
    return 1.0 - math.exp(-2.0 * math.pi * cutoff_hz * dt_s)


def _filter_gains(cutoff_hz: float, dt_s: float, samples: int = 0) -> tuple[float, float]:
    """The l1 norms of the estimator's impulse responses from an angle [rad] to its filtered
    velocity [rad/s] and acceleration [rad/s^2] (the same recursion as
    :meth:`InteractionEstimator.estimate`)."""
    alpha = _alpha(cutoff_hz, dt_s)
    samples = samples or int(40.0 / max(alpha, 1e-6)) + 3
    velocity = acceleration = last = 0.0
    h_v = h_a = 0.0
    for k in range(samples):
        q = 1.0 if k == 1 else 0.0
        new_v = velocity + alpha * ((q - last) / dt_s - velocity)
        acceleration += alpha * ((new_v - velocity) / dt_s - acceleration)
        velocity, last = new_v, q
        h_v += abs(velocity)
        h_a += abs(acceleration)
    return h_v, h_a
