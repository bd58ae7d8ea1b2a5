"""Torsional TPU spring: linear stiffness, viscous damping and a hard stop.

.. math::

    \\tau_s = -K_s\\,\\theta_s - c_s\\,\\dot\\theta_s
              - K_{stop}\\,\\mathrm{sign}(\\theta_s)\\,\\max(0, |\\theta_s| - \\theta_{stop})

:math:`\\tau_s` [N m] is the torque the spring applies to its output about the joint axis,
:math:`\\theta_s` [rad] the deflection (arm angle minus motor angle, paper eq. 2). PyBullet has no
joint stiffness, so this torque is applied on the ``_spring`` joint before every physics step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .config import SpringConfig


@dataclass(frozen=True)
class SpringModel:
    """SI parameters of one spring."""

    stiffness_nm_per_rad: float
    damping_nm_s_per_rad: float
    hard_stop_rad: float
    stop_stiffness_nm_per_rad: float
    design_deflection_rad: float

    @classmethod
    def from_config(cls, cfg: SpringConfig) -> SpringModel:
        ks = cfg.ks_nm_per_deg * 180.0 / math.pi
        return cls(
            stiffness_nm_per_rad=ks,
            damping_nm_s_per_rad=cfg.damping_nm_s_per_rad,
            hard_stop_rad=math.radians(cfg.hard_stop_deg),
            stop_stiffness_nm_per_rad=ks * cfg.hard_stop_stiffness_ratio,
            design_deflection_rad=math.radians(cfg.design_deflection_deg),
        )

    def torque(self, deflection: float, deflection_rate: float) -> float:
        """Spring torque on the output [N m] at ``deflection`` [rad] and its rate [rad/s]."""
        tau = -self.stiffness_nm_per_rad * deflection - self.damping_nm_s_per_rad * deflection_rate
        excess = abs(deflection) - self.hard_stop_rad
        if excess > 0.0:
            tau -= math.copysign(self.stop_stiffness_nm_per_rad * excess, deflection)
        return tau
