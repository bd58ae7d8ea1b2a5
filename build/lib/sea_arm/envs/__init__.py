"""Gymnasium environments: ``import sea_arm.envs`` registers them.

====================  ==========================================  ==============
id                    what                                        episode
====================  ==========================================  ==============
sea_arm/Handshake-v0  handshake with a randomly drawn person      the gesture
sea_arm/Wave-v0       wave, sometimes held by a person            the gesture
sea_arm/Bench-v0      the paper's bench: sine + a random push     8 s
====================  ==========================================  ==============

``gymnasium.make("sea_arm.envs:sea_arm/Handshake-v0")`` imports and registers in one go.
"""

from __future__ import annotations

import gymnasium as gym

# episode lengths in controller periods (10 ms): the gestures' durations, rounded up
EPISODE_STEPS = {"Handshake": 600, "Wave": 550, "Bench": 800}

for _name, _class in (("Handshake", "HandshakeEnv"), ("Wave", "WaveEnv"), ("Bench", "BenchEnv")):
    _id = f"sea_arm/{_name}-v0"
    if _id not in gym.registry:
        gym.register(
            id=_id,
            entry_point=f"sea_arm.envs.sea_env:{_class}",
            max_episode_steps=EPISODE_STEPS[_name],
        )

__all__ = ["EPISODE_STEPS"]
