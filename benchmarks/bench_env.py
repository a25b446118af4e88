"""Speed of the Gymnasium environment against its targets.

Targets: a single env >= 3000 steps/s (0.2 s control step, plant RK4 at 0.05 s), random
actions, resets included; a vector of 2 async envs >= 1.6 x one env (on a 2-core machine).
Also reported: the plant's step alone, the synchronous vector, the NMPC expert's step.
"""

import time

import gymnasium as gym
import numpy as np

import sailnav.env  # noqa: F401  (registers sailnav/Yacht-v0)
from sailnav.env import NMPCExpert

SCENARIOS = ("tacking_deterministic", "tacking_stochastic_waves")


def single_rate(scenario, n=6000, **kw):
    env = gym.make("sailnav/Yacht-v0", scenario=scenario, **kw)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (n, 2)).astype(np.float32)
    env.reset(seed=1)
    t0 = time.perf_counter()
    for a in actions:
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()
    rate = n / (time.perf_counter() - t0)
    plant = env.unwrapped._plant
    x, u = env.unwrapped.state, np.array([0.0, 0.5])
    t0 = time.perf_counter()
    for _ in range(n):
        plant.advance(x, u, 0)
    plant_us = (time.perf_counter() - t0) / n * 1e6
    env.close()
    return rate, plant_us, plant.mode


def vector_rate(scenario, mode, n=3000, **kw):
    vec = gym.make_vec("sailnav/Yacht-v0", num_envs=2, vectorization_mode=mode,
                       scenario=scenario, **kw)
    vec.reset(seed=[1, 2])
    actions = np.random.default_rng(0).uniform(-1, 1, (n, 2, 2)).astype(np.float32)
    for a in actions[:200]:  # warm-up
        vec.step(a)
    t0 = time.perf_counter()
    for a in actions:
        vec.step(a)
    rate = 2 * n / (time.perf_counter() - t0)
    vec.close()
    return rate


def expert_step(scenario, n=100):
    env = gym.make("sailnav/Yacht-v0", scenario=scenario)
    expert = NMPCExpert.from_env(env)
    obs, info = env.reset(seed=1)
    times, total = [], 0.0
    for _ in range(n):
        t0 = time.perf_counter()
        a = expert(obs, info)
        times.append(time.perf_counter() - t0)
        obs, r, term, trunc, info = env.step(a)
        total += r
        if term or trunc:
            break
    return float(np.median(times)) * 1e3, float(np.percentile(times, 95)) * 1e3


def main():
    for sc, kw in [(s, {}) for s in SCENARIOS] + [(SCENARIOS[0], {"expert_info": False})]:
        rate, plant_us, mode = single_rate(sc, **kw)
        print(f"== {sc} {kw or ''}")
        print(f"  single env: {rate:,.0f} steps/s (target >= 3000) "
              f"[{'ok' if rate >= 3000 else 'MISSED'}]; plant step {plant_us:.1f} us ({mode})")
        sync = vector_rate(sc, "sync", **kw)
        asyn = vector_rate(sc, "async", **kw)
        print(f"  2 envs, sync: {sync:,.0f} steps/s ({sync / rate:.2f} x one env)")
        print(f"  2 envs, async: {asyn:,.0f} steps/s ({asyn / rate:.2f} x one env, target "
              f">= 1.6) [{'ok' if asyn >= 1.6 * rate else 'MISSED'}]")
    med, p95 = expert_step(SCENARIOS[0])
    print(f"== NMPC expert ({SCENARIOS[0]}): median {med:.1f} ms, p95 {p95:.1f} ms per step")


if __name__ == "__main__":
    main()
