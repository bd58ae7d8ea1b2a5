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
"""

from __future__ import annotations

import math

import numpy as np

from .config import EstimatorConfig
from .model import RobotModel
from .spring import SpringModel


class InteractionEstimator:
    """Estimates :math:`\\tau_{int}` [N m] for every SEA of ``model`` from measured angles."""

    def __init__(
        self,
        model: RobotModel,
        springs: dict[str, SpringModel],
        cfg: EstimatorConfig,
        dt_s: float,
    ):
        self.model = model
        self.cfg = cfg
        self.dt_s = dt_s
        self.springs = springs
        self.spring_v = {sea.name: model.v_index[sea.spring] for sea in model.seas}
        self.alpha = 1.0 - math.exp(-2.0 * math.pi * cfg.velocity_filter_hz * dt_s)
        self.reset()

    def reset(self, q: np.ndarray | None = None) -> None:
        nv = self.model.model.nv
        self.last_q = None if q is None else q.copy()
        self.velocity = np.zeros(nv)
        self.acceleration = np.zeros(nv)

    def estimate(self, q_measured: np.ndarray) -> dict[str, float]:
        """``{SEA name: tau_int [N m]}`` at the measured configuration ``q_measured`` [rad]."""
        if self.cfg.inertial:
            if self.last_q is not None:
                raw_v = (q_measured - self.last_q) / self.dt_s
                new_v = self.velocity + self.alpha * (raw_v - self.velocity)
                raw_a = (new_v - self.velocity) / self.dt_s
                self.acceleration += self.alpha * (raw_a - self.acceleration)
                self.velocity = new_v
            self.last_q = q_measured.copy()
            load = self.model.rnea(q_measured, self.velocity, self.acceleration)
        elif self.cfg.gravity:
            load = self.model.gravity(q_measured)
        else:
            load = None
        deflections = q_measured.tolist()
        loads = load.tolist() if load is not None else None
        out = {}
        for name, v in self.spring_v.items():
            spring = self.springs[name]
            tau = -spring.torque(deflections[v], 0.0)
            if self.cfg.inertial:  # tau_spring = -Ks theta - c theta_dot: its damping part
                tau += spring.damping_nm_s_per_rad * float(self.velocity[v])
            if loads is not None:
                tau += loads[v]
            out[name] = tau
        return out
