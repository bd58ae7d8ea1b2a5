"""Torsional TPU spring: linear stiffness, viscous damping and a hard stop.

.. math::

    \\tau_s = -K_s\\,\\theta_s - c_s\\,\\dot\\theta_s
              - K_{stop}\\,\\mathrm{sign}(\\theta_s)\\,\\max(0, |\\theta_s| - \\theta_{stop})

:meth:`SpringModel.deflection_for_torque` inverts the static law, the stop included: the
equilibrium :func:`sea_arm.robot.SeaRobot.reset` solves.

A tabulated torque-deflection curve (``springs.NAME.curve_csv``) replaces
:math:`K_s\\theta_s` by its piecewise-linear interpolation (:class:`TabulatedSpringModel`), linear
extrapolation past the table's ends; damping and the hard stop stay. :math:`\\tau_s` [N m] is the
torque the spring applies to its output about the joint axis,
:math:`\\theta_s` [rad] the deflection (arm angle minus motor angle, paper eq. 2). PyBullet has no
joint stiffness, so this torque is applied on the ``_spring`` joint before every physics step.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

from ..config.schema import SpringConfig


@dataclass(frozen=True)
class SpringModel:
    """SI parameters of one spring."""

    stiffness_nm_per_rad: float
    damping_nm_s_per_rad: float
    hard_stop_rad: float
    stop_stiffness_nm_per_rad: float
    design_deflection_rad: float
    inertia_kg_m2: float = 0.0  # the designed spring's own inertia (springs.NAME.design), recorded

    @classmethod
    def from_config(cls, cfg: SpringConfig) -> SpringModel:
        """The linear model, or :class:`TabulatedSpringModel` when ``cfg.curve_csv`` is set."""
        ks = cfg.ks_nm_per_deg * 180.0 / math.pi
        common = dict(
            stiffness_nm_per_rad=ks,
            damping_nm_s_per_rad=cfg.damping_nm_s_per_rad,
            hard_stop_rad=math.radians(cfg.hard_stop_deg),
            stop_stiffness_nm_per_rad=ks * cfg.hard_stop_stiffness_ratio,
            design_deflection_rad=math.radians(cfg.design_deflection_deg),
        )
        if cfg.design:
            from ..design.files import read_design

            common["inertia_kg_m2"] = read_design(cfg.design)["result"]["inertia_kg_m2"]
        if not cfg.curve_csv:
            return cls(**common)
        from ..design.files import read_curve_csv

        x, y = read_curve_csv(cfg.curve_csv)
        slopes = tuple((y[k + 1] - y[k]) / (x[k + 1] - x[k]) for k in range(len(x) - 1))
        return TabulatedSpringModel(
            **common, deflection_table_rad=tuple(x), torque_table_nm=tuple(y), slopes=slopes
        )

    def torque(self, deflection: float, deflection_rate: float) -> float:
        """Spring torque on the output [N m] at ``deflection`` [rad] and its rate [rad/s]."""
        tau = -self.stiffness_nm_per_rad * deflection - self.damping_nm_s_per_rad * deflection_rate
        excess = abs(deflection) - self.hard_stop_rad
        if excess > 0.0:
            tau -= math.copysign(self.stop_stiffness_nm_per_rad * excess, deflection)
        return tau

    def elastic_torque(self, deflection: float) -> float:
        """The elastic law without the stop, :math:`K_s\\theta_s` [N m] at ``deflection`` [rad]."""
        return self.stiffness_nm_per_rad * deflection

    @property
    def stop_torque_nm(self) -> float:
        """The largest torque the spring holds before its coils touch [N m] (the smaller of the
        two sides)."""
        return min(
            self.elastic_torque(self.hard_stop_rad), -self.elastic_torque(-self.hard_stop_rad)
        )

    def deflection_for_torque(self, torque_nm: float) -> float:
        """The deflection [rad] at which the full static law (elastic law and hard stop) holds
        ``torque_nm`` [N m]: the inverse of ``-torque(deflection, 0)``. Past the stop the
        stop's stiffness adds to the spring's, as in :meth:`torque`."""
        stop = self.hard_stop_rad
        side = 1.0 if torque_nm >= 0.0 else -1.0
        at_stop = side * self.elastic_torque(side * stop)
        if abs(torque_nm) <= at_stop:
            return self._elastic_inverse(torque_nm)
        # past the stop: the elastic law's slope at the stop plus the stop's stiffness
        slope = self.local_stiffness(side * stop) + self.stop_stiffness_nm_per_rad
        return side * (stop + (abs(torque_nm) - at_stop) / slope)

    def local_stiffness(self, deflection: float) -> float:
        """Slope of the elastic law at ``deflection`` [N m/rad]."""
        return self.stiffness_nm_per_rad

    def _elastic_inverse(self, torque_nm: float) -> float:
        return torque_nm / self.stiffness_nm_per_rad


@dataclass(frozen=True)
class TabulatedSpringModel(SpringModel):
    """A spring whose elastic torque is a tabulated curve (sorted deflections [rad], torques
    [N m]); ``stiffness_nm_per_rad`` is the curve's least-squares slope, for the controller."""

    deflection_table_rad: tuple[float, ...] = ()
    torque_table_nm: tuple[float, ...] = ()
    slopes: tuple[float, ...] = ()  # [N m/rad] of each table segment

    def elastic_torque(self, deflection: float) -> float:
        """Interpolated spring torque [N m] at ``deflection`` [rad], extrapolated linearly."""
        x = self.deflection_table_rad
        k = min(max(bisect.bisect_right(x, deflection) - 1, 0), len(x) - 2)
        return self.torque_table_nm[k] + self.slopes[k] * (deflection - x[k])

    def torque(self, deflection: float, deflection_rate: float) -> float:
        """Spring torque on the output [N m] at ``deflection`` [rad] and its rate [rad/s]."""
        tau = -self.elastic_torque(deflection) - self.damping_nm_s_per_rad * deflection_rate
        excess = abs(deflection) - self.hard_stop_rad
        if excess > 0.0:
            tau -= math.copysign(self.stop_stiffness_nm_per_rad * excess, deflection)
        return tau

    def local_stiffness(self, deflection: float) -> float:
        """Slope of the tabulated curve at ``deflection`` [N m/rad]."""
        x = self.deflection_table_rad
        return self.slopes[min(max(bisect.bisect_right(x, deflection) - 1, 0), len(x) - 2)]

    def deflection_for_torque(self, torque_nm: float) -> float:
        """The deflection [rad] at which the curve and the hard stop hold ``torque_nm`` [N m],
        by bisection (the curve is monotonic; past the stop both act, as in :meth:`torque`)."""
        reach = self.hard_stop_rad + abs(torque_nm) / self.stop_stiffness_nm_per_rad
        low, high = -reach - self.hard_stop_rad, reach + self.hard_stop_rad
        for _ in range(60):  # 2^-60 of the bracket
            mid = 0.5 * (low + high)
            if -self.torque(mid, 0.0) < torque_nm:
                low = mid
            else:
                high = mid
        return 0.5 * (low + high)
