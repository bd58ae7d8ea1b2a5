"""Angle sensors: quantisation to an encoder's resolution and optional seeded noise."""

from __future__ import annotations

import math

import numpy as np


def quantise(angle_rad: float, resolution_rad: float) -> float:
    """``angle_rad`` rounded to the nearest multiple of ``resolution_rad`` [rad]."""
    return round(angle_rad / resolution_rad) * resolution_rad


class AngleSensor:
    """An encoder with a resolution [rad] (``None``: continuous) and Gaussian noise [rad]."""

    def __init__(
        self, resolution_rad: float | None, noise_std_rad: float, rng: np.random.Generator
    ):
        self.resolution_rad = resolution_rad
        self.noise_std_rad = noise_std_rad
        self.rng = rng
        if noise_std_rad == 0.0:  # fast paths for the controller loop
            if resolution_rad is None:
                self.read = float
            else:
                self.read = lambda angle_rad: round(angle_rad / resolution_rad) * resolution_rad

    def read(self, angle_rad: float) -> float:
        """The reading of ``angle_rad`` [rad]."""
        if self.noise_std_rad > 0.0:
            angle_rad += float(self.rng.normal(0.0, self.noise_std_rad))
        if self.resolution_rad is not None:
            angle_rad = quantise(angle_rad, self.resolution_rad)
        return angle_rad


SERVO_RESOLUTION_RAD = 2.0 * math.pi / 4096  # MX 12-bit encoder, 0.088 deg/count
