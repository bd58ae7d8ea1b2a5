"""The robot as data and as a rigid-body model: its description (``robot.toml``), its URDF, its
Pinocchio model and the checks of both."""

from .description import BUILT_IN, ROBOTS, URDF_DIR, RobotDescription
from .dynamics import PyBulletJointMap, RobotModel

__all__ = ["BUILT_IN", "PyBulletJointMap", "ROBOTS", "RobotDescription", "RobotModel", "URDF_DIR"]
