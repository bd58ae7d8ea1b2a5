"""Gymnasium environments: the env checker, seeded determinism, vectorisation, spaces."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import sea_arm.envs  # noqa: F401  (registers the environments)

IDS = ["sea_arm/Bench-v0", "sea_arm/Handshake-v0", "sea_arm/Wave-v0"]


@pytest.mark.parametrize("env_id", IDS)
def test_check_env_passes_without_warnings(env_id):
    env = gym.make(env_id)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # any warning fails
            check_env(env.unwrapped)
    finally:
        env.close()


def _rollout(env_id, seed, steps=200):
    env = gym.make(env_id, max_residual_deg=1.0)
    observation, _ = env.reset(seed=seed)
    env.action_space.seed(seed)
    trace, rewards = [observation], []
    for _ in range(steps):
        observation, reward, terminated, truncated, info = env.step(env.action_space.sample())
        trace.append(observation)
        rewards.append(reward)
        if terminated or truncated:
            observation, _ = env.reset()
    env.close()
    return np.array(trace), np.array(rewards)


@pytest.mark.parametrize("env_id", IDS)
def test_same_seed_same_rollout(env_id):
    first, second = _rollout(env_id, 7), _rollout(env_id, 7)
    np.testing.assert_array_equal(first[0], second[0])
    np.testing.assert_array_equal(first[1], second[1])


def test_different_seed_different_person():
    a, _ = _rollout("sea_arm/Handshake-v0", 1, steps=300)
    b, _ = _rollout("sea_arm/Handshake-v0", 2, steps=300)
    assert not np.array_equal(a, b)


@pytest.mark.parametrize("env_id", IDS)
def test_observations_stay_inside_their_space(env_id):
    env = gym.make(env_id, palm_position=True)
    space = env.observation_space
    for seed in range(3):
        observation, _ = env.reset(seed=seed)
        env.action_space.seed(seed)
        assert space.contains(observation)
        for _ in range(150):
            observation, reward, terminated, truncated, info = env.step(env.action_space.sample())
            assert space.contains(observation)
            assert set(info["reward_components"]) == {"tracking", "torque", "contact", "action"}
            if terminated or truncated:
                assert info["violation"] or truncated
                break
    env.close()


def test_async_vector_env_runs():
    envs = gym.vector.AsyncVectorEnv([lambda: gym.make("sea_arm/Bench-v0") for _ in range(2)])
    try:
        observations, _ = envs.reset(seed=3)
        assert observations.shape == (2, 6) and observations.dtype == np.float32
        for _ in range(20):
            observations, rewards, terminated, truncated, _ = envs.step(envs.action_space.sample())
        assert rewards.shape == (2,)
    finally:
        envs.close()


def test_rgb_array_render_and_a_zero_action_is_safe():
    env = gym.make("sea_arm/Handshake-v0", render_mode="rgb_array")
    env.reset(seed=0)
    image = env.render()
    assert image.shape == (240, 320, 3) and image.dtype == np.uint8
    assert image.std() > 5  # the arm and torso, not a blank frame
    total = 0.0
    for _ in range(600):  # the whole gesture with a do-nothing policy: the controller is safe
        _, reward, terminated, truncated, info = env.step(np.zeros(2, np.float32))
        total += reward
        assert not terminated, info["violation"]
        if truncated:
            break
    assert truncated
    env.close()


def test_human_render_uses_the_loopback_meshcat_viewer(capsys):
    env = gym.make("sea_arm/Bench-v0", render_mode="human")
    env.reset(seed=0)
    for _ in range(3):
        env.step(np.zeros(1, np.float32))
        env.render()
    window = env.unwrapped._viewer[0]
    assert window.web_url.startswith("http://127.0.0.1:")
    process = window.process
    env.close()
    assert process.poll() is not None  # the viewer's server ends with the environment
    assert "meshcat viewer: http://127.0.0.1:" in capsys.readouterr().out
