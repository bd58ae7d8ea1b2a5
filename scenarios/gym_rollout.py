"""A scripted policy on the Gymnasium environments: prints the episode return and its safety
components.

    python scenarios/gym_rollout.py                      # Handshake-v0, zero residuals
    python scenarios/gym_rollout.py --env Bench-v0 --random --seed 3
"""

import argparse

import gymnasium as gym
import numpy as np

import sea_arm.envs  # noqa: F401  (registers sea_arm/Handshake-v0, Wave-v0, Bench-v0)

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument(
    "--env", default="Handshake-v0", choices=["Handshake-v0", "Wave-v0", "Bench-v0"]
)
parser.add_argument("--random", action="store_true", help="random residuals instead of zero")
parser.add_argument("--seed", type=int, default=0)
args = parser.parse_args()

env = gym.make(f"sea_arm/{args.env}", max_residual_deg=2.0)
observation, _ = env.reset(seed=args.seed)
env.action_space.seed(args.seed)
totals, episode_return, peak_force, steps = {}, 0.0, 0.0, 0
while True:
    if args.random:
        action = env.action_space.sample()
    else:
        action = np.zeros(env.action_space.shape, np.float32)
    observation, reward, terminated, truncated, info = env.step(action)
    episode_return += reward
    steps += 1
    peak_force = max(peak_force, info["contact_force_n"])
    for key, value in info["reward_components"].items():
        totals[key] = totals.get(key, 0.0) + value
    if terminated or truncated:
        break
env.close()
print(f"{args.env}, seed {args.seed}: {steps} steps, return {episode_return:.2f}")
print(
    "  summed reward components (before weights): "
    + ", ".join(f"{k} {v:.3f}" for k, v in totals.items())
)
print(
    f"  peak contact force {peak_force:.1f} N; "
    + (f"terminated: {info['violation']}" if terminated else "no safety violation")
)
