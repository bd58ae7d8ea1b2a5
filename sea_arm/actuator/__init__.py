"""One SEA's parts: the torsional spring, the Dynamixel servo, the rotor's armature, the
encoders, and their lumped 1-DOF model."""

from .armature import RotorArmature
from .servo import DynamixelServo
from .spring import SpringModel, TabulatedSpringModel

__all__ = ["DynamixelServo", "RotorArmature", "SpringModel", "TabulatedSpringModel"]
