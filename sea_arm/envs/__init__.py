"""Gymnasium environments: ``import sea_arm.envs`` registers them.

====================  ==========================================  ==============
id                    what                                        episode
====================  ==========================================  ==============
sea_arm/Handshake-v0  handshake with a randomly drawn person      the gesture
sea_arm/Wave-v0       wave, sometimes held by a person            the gesture
sea_arm/Bench-v0      the paper's bench: sine + a random push     8 s
====================  ==========================================  ==============

An installed sea-arm registers them when Gymnasium is imported (``_sea_arm_gym.py``):
``gymnasium.make("sea_arm/Handshake-v0")`` needs no ``import sea_arm``. From a source tree,
``gymnasium.make("sea_arm.envs:sea_arm/Handshake-v0")`` imports and registers in one go.
"""

from __future__ import annotations

from _sea_arm_gym import ENVS, register

# episode lengths in controller periods (10 ms): the gestures' durations, rounded up
EPISODE_STEPS = {env_id.split("/")[1].split("-")[0]: steps for env_id, (_, steps) in ENVS.items()}

register()

__all__ = ["EPISODE_STEPS"]
