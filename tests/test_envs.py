"""Gymnasium environments: the env checker, seeded determinism, vectorisation, spaces."""

from __future__ import annotations

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import sea_arm.envs  # noqa: F401  (registers the environments)
from sea_arm.envs.sea_env import ActionError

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


# --- bad actions, recovery, memory ------------------------------------------------------------


def _first_step(env_id, seed, action):
    env = gym.make(env_id)
    try:
        reset_observation, _ = env.reset(seed=seed)
        return reset_observation, env.step(action)
    finally:
        env.close()


@pytest.mark.parametrize("env_id", IDS)
def test_a_non_finite_action_is_refused_and_reset_recovers(env_id):
    env = gym.make(env_id)
    try:
        env.reset(seed=4)
        env.action_space.seed(4)
        for _ in range(30):
            env.step(env.action_space.sample())
        size = env.action_space.shape[0]
        for bad in (np.nan, np.inf, -np.inf):
            action = np.zeros(size, np.float32)
            action[-1] = bad
            with pytest.raises(ActionError, match=rf"action {env.unwrapped.sea_names[-1]}=") as err:
                env.step(action)
            assert isinstance(err.value, ValueError) and "not finite" in str(err.value)
        action = np.full(size, 0.4, np.float32)
        observation, _ = env.reset(seed=11)
        after = env.step(action)
    finally:
        env.close()
    fresh_observation, fresh = _first_step(env_id, 11, action)
    assert np.isfinite(after[0]).all() and np.isfinite(after[1])
    np.testing.assert_array_equal(observation, fresh_observation)
    np.testing.assert_array_equal(after[0], fresh[0])
    assert after[1:4] == fresh[1:4]


def test_a_wrong_shaped_action_gets_a_clear_error_and_changes_nothing():
    env = gym.make("sea_arm/Handshake-v0")  # two SEA joints
    try:
        env.reset(seed=2)
        for bad in (np.zeros(3), np.zeros(1), 0.5, np.zeros((1, 2)), [[0.1], [0.2]]):
            with pytest.raises(ActionError, match=r"action of shape .*: expected shape \(2,\)"):
                env.step(bad)
        with pytest.raises(ActionError, match="not numbers"):
            env.step(["a", "b"])
        refused_then = env.step(np.full(2, 0.3, np.float32))
    finally:
        env.close()
    _, fresh = _first_step("sea_arm/Handshake-v0", 2, np.full(2, 0.3, np.float32))
    np.testing.assert_array_equal(refused_then[0], fresh[0])  # the refused steps did nothing


@pytest.mark.parametrize("env_id", IDS)
def test_nan_physics_terminates_with_finite_numbers_and_reset_recovers(env_id):
    """Physics that goes NaN in the middle of a step (forced here: PyBullet then spreads it to
    the fixed bases) terminates that step with a finite observation and reward, and every
    further step too; the next reset is as good as a fresh environment's."""
    import pybullet as pb

    env = gym.make(env_id)
    size = env.action_space.shape[0]
    try:
        env.reset(seed=5)
        for _ in range(20):
            env.step(np.zeros(size, np.float32))
        sim = env.unwrapped.sim
        spring = f"{env.unwrapped.sea_names[0]}_spring"
        index = env.unwrapped.robot.joint_map.joint_index[spring]
        real_step, calls = sim.step, []

        def step_then_diverge(*args, **kwargs):
            calls.append(1)
            if len(calls) == 3:  # mid-period
                pb.resetJointState(sim.robot.body_id, index, math.nan, 0.0,
                                   physicsClientId=sim.client_id)  # fmt: skip
            return real_step(*args, **kwargs)

        sim.step = step_then_diverge
        for _ in range(3):  # the step it happens in, then steps on a NaN world
            observation, reward, terminated, _, info = env.step(np.zeros(size, np.float32))
            assert terminated and info["violation"] == "NaN"
            assert np.isfinite(observation).all() and math.isfinite(reward), reward
        del sim.step
        observation, _ = env.reset(seed=8)
        after = env.step(np.full(size, -0.2, np.float32))
    finally:
        env.close()
    fresh_observation, fresh = _first_step(env_id, 8, np.full(size, -0.2, np.float32))
    np.testing.assert_array_equal(observation, fresh_observation)
    np.testing.assert_array_equal(after[0], fresh[0])


LEAK_ENVS = 200
LEAK_BOUND_KB_PER_ENV = 16.0  # resident memory an env may leave behind [KiB] (was ~135 KiB)


def _resident_kb() -> float:
    import ctypes
    import gc

    import psutil

    gc.collect()
    try:  # hand freed heap back to the system: what stays is what is still held
        ctypes.CDLL("libc.so.6").malloc_trim(0)
    except (OSError, AttributeError):
        pass
    return psutil.Process().memory_info().rss / 1024


def test_creating_and_closing_envs_does_not_leak():
    def make_and_close(k):
        env = gym.make(IDS[k % len(IDS)])
        env.reset(seed=k)
        env.close()

    for k in range(2 * len(IDS)):  # module caches, shared IK solvers, registrations
        make_and_close(k)
    before_kb = _resident_kb()
    for k in range(LEAK_ENVS):
        make_and_close(k)
    growth_kb = _resident_kb() - before_kb
    assert growth_kb < LEAK_ENVS * LEAK_BOUND_KB_PER_ENV, f"{growth_kb / LEAK_ENVS:.1f} KiB/env"
