"""The world the robot acts in: the PyBullet simulation, the person (hand, shake, tugs, bumps),
pushes, and the population people are drawn from."""

from .population import RANGES, Person, draw_people
from .simulation import Recorder, Simulation

__all__ = ["Person", "RANGES", "Recorder", "Simulation", "draw_people"]
