"""One episode of a random policy and one of the NMPC expert on sailnav/Yacht-v0.

Run from the repository root (``python3 dev.py sailnav`` environment, or any environment
with sailnav and its ``[gym]`` extra installed)::

    python examples/gym_random_and_expert.py [SCENARIO] [--seed N]

Prints each policy's return, how the episode ended and the final distance to the goal.
"""

import argparse

import gymnasium as gym

import sailnav.env  # noqa: F401  (registers sailnav/Yacht-v0)
from sailnav.env import NMPCExpert


def episode(env, policy, seed):
    """Return, end status, time and final distance of one episode of ``policy``."""
    obs, info = env.reset(seed=seed)
    total, done = 0.0, False
    while not done:
        obs, reward, terminated, truncated, info = env.step(policy(obs, info))
        total += reward
        done = terminated or truncated
    return total, info["status"], info["t"], info["distance"]


def main():
    """Parse the arguments, run both policies and print their returns."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", nargs="?", default="tacking_deterministic")
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    env = gym.make("sailnav/Yacht-v0", scenario=args.scenario)
    env.action_space.seed(args.seed)
    expert = NMPCExpert.from_env(env)
    policies = {"random": lambda obs, info: env.action_space.sample(), "NMPC expert": expert}
    for name, policy in policies.items():
        ret, status, t, dist = episode(env, policy, args.seed)
        print(f"{name:>12}: return {ret:8.2f}  ({status} at t = {t:.1f} s, "
              f"{dist:.1f} m from the goal)")
    env.close()


if __name__ == "__main__":
    main()
