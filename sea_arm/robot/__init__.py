"""The SEA robot: springs and servos on a PyBullet body, its sensors, its torque estimate and
gravity feed-forward, and the tools that make a URDF an SEA robot (seaify, attach, sizing)."""

from .attach import attach
from .estimator import InteractionEstimator
from .sea_robot import SeaRobot
from .seaify import seaify

__all__ = ["InteractionEstimator", "SeaRobot", "attach", "seaify"]
