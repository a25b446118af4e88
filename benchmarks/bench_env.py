"""Speed of the Gymnasium environment and its vector environments against the targets.

Targets (issue 15): a single env >= 3000 steps/s (0.2 s control step, plant RK4 at 0.05 s),
random actions, resets included; a vector of 2 async envs >= 1.6 x one env on this
2-core machine. Figures are env-steps per second (boat-steps: a vector step of n boats
counts n), random actions, autoresets included. "x one env" divides by the single env
with the same settings (the lean info, as the vector environments use by default).

Reported: the single env (default and lean info), the plant's step alone, gymnasium's
``SyncVectorEnv(2)`` and ``AsyncVectorEnv(2)`` (its options with ``--explore``), the batched
``YachtVectorEnv`` (one process) and ``YachtAsyncVectorEnv`` over 2 processes for 2, 8 and
32 boats with each hand-off (``ASYNC_VARIANTS``: pickled messages through pipes, 2 worker
processes; the shared-memory hand-off spinning then blocking, and blocking at once, 2
worker processes; the caller stepping the first batch itself next to 1 worker process,
spinning then blocking, and blocking at once), and the NMPC expert's step. The load
average is printed with each scenario: the machine is shared, and the multi-process
figures depend on idle cores; each vector figure is a median of rounds, each round
divided by the single env measured just before and after it.

``--profile`` prints where ``AsyncVectorEnv(2)``'s step goes instead: the env's step, the
pickling of its result, gymnasium's info merging, the shared-memory copies, the step of an
``AsyncVectorEnv`` of envs that do nothing, the time inside the workers' ``step``, and
the round trip of ``YachtAsyncVectorEnv``'s hand-offs to a worker that does nothing, and
where the step of ``YachtAsyncVectorEnv(2)`` with the caller stepping boat 0 goes.

``--async-only`` prints the single env, ``YachtVectorEnv(1)`` in one process (the batched
code's speed per boat, against which the async lines' scaling reads) and the
``YachtAsyncVectorEnv`` lines only.

``--host-scaling`` prints what two processes can give on this machine at all: the single
env stepped in one process, then two single envs stepped at the same time in two
independent processes (no hand-off, nothing shared), their summed rate against the one.
No vector of two envs over two processes can exceed that ratio.

Usage: ``python benchmarks/bench_env.py [--explore] [--quick] [--no-expert] [--profile]
[--async-only] [--host-scaling]``
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np
from _timing import load_text
from gymnasium.vector import AsyncVectorEnv, AutoresetMode, SyncVectorEnv

import sailnav.env  # noqa: F401  (registers sailnav/Yacht-v0)
from sailnav.env import NMPCExpert
from sailnav.env.vector import YachtVectorEnv
from sailnav.env.vector_async import DEFAULT_SPIN, YachtAsyncVectorEnv

SCENARIOS = ("tacking_deterministic", "tacking_stochastic_waves")
BOATS = (2, 8, 32)
LEAN = {"expert_info": False}


def _actions(shape):
    """The benchmark's random actions in [-1, 1] (the same for every figure)."""
    return np.random.default_rng(0).uniform(-1, 1, shape).astype(np.float32)


WARMUP = 200
"""Steps taken before every timed stretch, single env and vector env alike (untimed): a
fresh worker process first touches its copy-on-write pages and warms its caches."""


def _stepping_rate(env, actions, warmup=0):
    """Steps/s of ``env`` under ``actions[warmup:]``, resetting at every episode's end."""
    t0 = 0.0
    for i, a in enumerate(actions):
        if i == warmup:
            t0 = time.perf_counter()
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()
    return (len(actions) - warmup) / (time.perf_counter() - t0)


def single_rate(scenario, n=6000, **kw):
    """Steps/s of one env (random actions, resets included) and the plant's step (us)."""
    env = gym.make("sailnav/Yacht-v0", scenario=scenario, **kw)
    env.reset(seed=1)
    rate = _stepping_rate(env, _actions((n + WARMUP, 2)), WARMUP)
    plant = env.unwrapped._plant
    x, u = env.unwrapped.state, np.array([0.0, 0.5])
    t0 = time.perf_counter()
    for _ in range(n):
        plant.advance(x, u, 0)
    plant_us = (time.perf_counter() - t0) / n * 1e6
    env.close()
    return rate, plant_us, plant.mode


def vector_rate(vec, n_boat_steps=6000, warmup=WARMUP):
    """Boat-steps/s of a vector env under random actions (its autoreset included)."""
    try:
        vec.reset(seed=1)
        n = max(n_boat_steps // vec.num_envs, 100)
        shape = (n + warmup, *vec.action_space.shape)
        actions = _actions(shape)
        for a in actions[:warmup]:
            vec.step(a)
        t0 = time.perf_counter()
        for a in actions[warmup:]:
            vec.step(a)
        return vec.num_envs * n / (time.perf_counter() - t0)
    finally:
        vec.close()


def gym_vector(scenario, kind, vector_kwargs=None, **kw):
    fns = [lambda: gym.make("sailnav/Yacht-v0", scenario=scenario, **kw) for _ in range(2)]
    cls = SyncVectorEnv if kind == "sync" else AsyncVectorEnv
    return cls(fns, **(vector_kwargs or {}))


GYM_ASYNC_OPTIONS = [
    ("default (shared memory, platform start method)", {}, {}),
    ("shared_memory=False", {"shared_memory": False}, {}),
    ("context=fork", {"context": "fork"}, {}),
    ("context=forkserver", {"context": "forkserver"}, {}),
    ("context=spawn", {"context": "spawn"}, {}),
    ("context=fork, copy=False", {"context": "fork", "copy": False}, {}),
    ("context=fork, autoreset SameStep", {"context": "fork",
                                          "autoreset_mode": AutoresetMode.SAME_STEP}, {}),
    ("context=fork, full info", {"context": "fork"}, {"expert_info": True}),
]
BEST_GYM_ASYNC = {"shared_memory": True, "context": "fork"}


ASYNC_VARIANTS = [
    ("pipe, 2 workers", {"handoff": "pipe", "inline": False}),
    ("shared, spin then block, 2 workers", {"handoff": "shared", "inline": False}),
    ("shared, block at once, 2 workers", {"handoff": "shared", "inline": False, "spin": 0.0}),
    ("inline + 1 worker, shared, spin then block", {"handoff": "shared", "inline": True}),
    ("inline + 1 worker, shared, block at once", {"handoff": "shared", "inline": True,
                                                  "spin": 0.0}),
]


def expert_step(scenario, n=100):
    env = gym.make("sailnav/Yacht-v0", scenario=scenario)
    expert = NMPCExpert.from_env(env)
    obs, info = env.reset(seed=1)
    times = []
    for _ in range(n):
        t0 = time.perf_counter()
        a = expert(obs, info)
        times.append(time.perf_counter() - t0)
        obs, _, term, trunc, info = env.step(a)
        if term or trunc:
            break
    return float(np.median(times)) * 1e3, float(np.percentile(times, 95)) * 1e3


def paired(sc, make, n, rounds):
    """Median rate of a vector env and its median ratio to the single env around it.

    Each round measures the single env (lean info), the vector env, and the single env
    again; the ratio is the vector's rate over the mean of the two single-env rates, so a
    change of the machine's load between rounds does not bias it.
    """
    rates, ratios = [], []
    for _ in range(rounds):
        before = single_rate(sc, n, **LEAN)[0]
        rate = vector_rate(make(), n)
        after = single_rate(sc, n, **LEAN)[0]
        rates.append(rate)
        ratios.append(rate / (0.5 * (before + after)))
    return float(np.median(rates)), float(np.median(ratios)), float(min(ratios)), \
        float(max(ratios))


def _line(label, figures, target=None):
    rate, ratio, lo, hi = figures
    mark = ""
    if target is not None:
        mark = f" (target >= {target}) [{'ok' if ratio >= target else 'MISSED'}]"
    print(f"  {label}: {rate:,.0f} steps/s = {ratio:.2f} x one env [{lo:.2f}-{hi:.2f}]{mark}",
          flush=True)


def scenario_report(sc, explore, n, rounds, async_only=False):
    print(f"== {sc} ({load_text()})", flush=True)
    full, plant_us, mode = single_rate(sc, n)
    lean, _, _ = single_rate(sc, n, **LEAN)
    print(f"  single env: {full:,.0f} steps/s (target >= 3000) "
          f"[{'ok' if full >= 3000 else 'MISSED'}]; lean info {lean:,.0f} steps/s; "
          f"plant step {plant_us:.1f} us ({mode})", flush=True)
    print(f"  vector envs, boat-steps/s, median of {rounds} rounds, x the lean single env "
          "measured around each [range of the rounds]:", flush=True)
    if not async_only:
        _line("gymnasium SyncVectorEnv(2)",
              paired(sc, lambda: gym_vector(sc, "sync", **LEAN), n, rounds))
        options = GYM_ASYNC_OPTIONS if explore else [
            (", ".join(f"{k}={v}" for k, v in BEST_GYM_ASYNC.items()), BEST_GYM_ASYNC, {})]
        for label, vkw, extra in options:
            kw = {**LEAN, **extra}
            _line(f"gymnasium AsyncVectorEnv(2), {label}",
                  paired(sc, lambda vkw=vkw, kw=kw: gym_vector(sc, "async", vkw, **kw), n,
                         rounds), 1.6)
        for b in BOATS:
            _line(f"YachtVectorEnv({b}), 1 process",
                  paired(sc, lambda b=b: YachtVectorEnv(b, sc), n, rounds),
                  1.6 if b == 2 else None)
    else:
        # the batched code's own speed per boat, for reading the async ratios against it
        _line("YachtVectorEnv(1), 1 process", paired(sc, lambda: YachtVectorEnv(1, sc), n,
                                                     rounds))
    for b in BOATS:
        for label, kw in ASYNC_VARIANTS:
            _line(f"YachtAsyncVectorEnv({b}), {label}",
                  paired(sc, lambda b=b, kw=kw: YachtAsyncVectorEnv(b, sc, workers=2, **kw),
                         n, rounds), 1.6 if b == 2 else None)
    print(f"  ({load_text()})", flush=True)


class _Timed(gym.Wrapper):
    """Accumulates the time spent in the wrapped env's ``step`` (read in the worker)."""

    def __init__(self, env):
        super().__init__(env)
        self.step_seconds, self.steps = 0.0, 0

    def step(self, action):
        t0 = time.perf_counter()
        out = self.env.step(action)
        self.step_seconds += time.perf_counter() - t0
        self.steps += 1
        return out

    def timing(self):
        return self.step_seconds, self.steps


class _Empty(gym.Env):
    """An env that does nothing: AsyncVectorEnv's own cost per step, with a lean info."""

    observation_space = gym.spaces.Box(-1.0, 1.0, (12,), np.float32)
    action_space = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return np.zeros(12, np.float32), {"t": 0.0, "seed": 0, "leg": 0, "distance": 1.0,
                                          "status": "running"}

    def step(self, action):
        return np.zeros(12, np.float32), 0.0, False, False, {
            "t": 0.0, "seed": 0, "leg": 0, "distance": 1.0, "status": "running"}


def _per_call(fn, n=20000):
    t0 = time.perf_counter()
    for _ in range(n):
        fn()
    return (time.perf_counter() - t0) / n * 1e6


def _async_step_us(fns, timed=False, n=2000):
    vec = AsyncVectorEnv(fns)
    try:
        vec.reset(seed=1)
        a = np.zeros((2, 2), np.float32)
        for _ in range(50):
            vec.step(a)
        t0 = time.perf_counter()
        for _ in range(n):
            vec.step(a)
        per_step = (time.perf_counter() - t0) / n * 1e6
        inside = [s / max(k, 1) * 1e6 for s, k in vec.call("timing")] if timed \
            else [0.0, 0.0]
        return per_step, inside
    finally:
        vec.close()


def _echo(link):
    """A worker that answers every command at once (the hand-off's own cost)."""
    link.attach()
    link.reply(0)
    while (got := link.receive()) is not None:
        link.reply(0)
        if got[0] == 3:
            return


def link_round_trip_us(handoff, spin, n=5000):
    """Median of 5 batches: microseconds per command and reply of an empty worker."""
    import multiprocessing as mp

    from sailnav.env.handoff import make_link

    ctx = mp.get_context("fork")
    link = make_link(handoff, ctx, spin)
    proc = ctx.Process(target=_echo, args=(link,), daemon=True)
    proc.start()
    link.started()
    link.wait(proc, 0, 60.0)
    batches = []
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(n // 5):
            link.send(1)
            link.wait(proc, 0, 60.0)
        batches.append((time.perf_counter() - t0) / (n // 5) * 1e6)
    link.send(3)
    link.wait(proc, 0, 60.0)
    proc.join(5)
    link.close()
    return float(np.median(batches))


def inline_breakdown(sc, spin, n=3000):
    """YachtAsyncVectorEnv(2), inline: us per step, in the caller's batch, waiting."""
    vec = YachtAsyncVectorEnv(2, sc, workers=2, inline=True, spin=spin)
    spent = {"batch": 0.0, "wait": 0.0}
    batch_step, collect = vec._local.step, vec._collect

    def timed(key, fn):
        def call(*args):
            t0 = time.perf_counter()
            out = fn(*args)
            spent[key] += time.perf_counter() - t0
            return out
        return call

    vec._local.step, vec._collect = timed("batch", batch_step), timed("wait", collect)
    try:
        vec.reset(seed=1)
        actions = _actions((n + 50, 2, 2))
        for a in actions[:50]:
            vec.step(a)
        spent.update(batch=0.0, wait=0.0)
        t0 = time.perf_counter()
        for a in actions[50:]:
            vec.step(a)
        total = time.perf_counter() - t0
    finally:
        vec.close()
    return total / n * 1e6, spent["batch"] / n * 1e6, spent["wait"] / n * 1e6


def profile(sc):
    """Where the time of AsyncVectorEnv(2)'s step goes (printed, in us per step)."""
    import pickle

    from gymnasium.vector.utils import (
        create_shared_memory,
        read_from_shared_memory,
        write_to_shared_memory,
    )

    print(f"== where AsyncVectorEnv(2)'s step goes, {sc} ({load_text()})", flush=True)
    for kw in (LEAN, {}):
        env = gym.make("sailnav/Yacht-v0", scenario=sc, **kw)
        env.reset(seed=1)
        a = np.zeros(2, np.float32)
        result = env.step(a)
        label = "lean info" if kw else "full info"
        step_us = 1e6 / single_rate(sc, 3000, **kw)[0]
        pick = _per_call(lambda result=result: pickle.loads(pickle.dumps(result)), 5000)
        vec = SyncVectorEnv([lambda kw=kw: gym.make("sailnav/Yacht-v0", scenario=sc, **kw)])
        info = result[4]
        merge = _per_call(lambda vec=vec, info=info: vec._add_info(
            vec._add_info({}, info, 0), info, 0), 5000)
        vec.close()
        print(f"  {label}: env step {step_us:.0f} us (resets included); pickling the step's "
              f"result there and back {pick:.1f} us; merging 2 infos (_add_info) "
              f"{merge:.1f} us", flush=True)
    space = gym.spaces.Box(-1.0, 1.0, (12,), np.float32)
    shm = create_shared_memory(space, n=2)
    obs = np.zeros(12, np.float32)
    sh = _per_call(lambda: (write_to_shared_memory(space, 0, obs, shm),
                            read_from_shared_memory(space, shm, n=2)))
    print(f"  shared-memory observation write and read: {sh:.1f} us", flush=True)
    empty, _ = _async_step_us([_Empty, _Empty])
    print(f"  AsyncVectorEnv(2) of an env that does nothing: {empty:.0f} us per step "
          "(pipes, wake-ups, its own bookkeeping)", flush=True)
    for label, handoff, spin in (("pipe", "pipe", 0.0),
                                 ("shared, spin then block", "shared", DEFAULT_SPIN),
                                 ("shared, block at once", "shared", 0.0)):
        print(f"  YachtAsyncVectorEnv's hand-off alone ({label}): "
              f"{link_round_trip_us(handoff, spin):.1f} us per command and reply of a "
              "worker that does nothing", flush=True)
    for label, spin in (("spin then block", DEFAULT_SPIN), ("block at once", 0.0)):
        total, batch, wait = inline_breakdown(sc, spin)
        print(f"  YachtAsyncVectorEnv(2), inline + 1 worker, {label}: {total:.0f} us per step; "
              f"the caller's own batch {batch:.0f} us, waiting for the worker {wait:.0f} us, "
              f"the rest (hand-off, info, copies) {total - batch - wait:.0f} us", flush=True)
    for kw in (LEAN, {}):
        fns = [lambda kw=kw: _Timed(gym.make("sailnav/Yacht-v0", scenario=sc, **kw))
               for _ in range(2)]
        total, inside = _async_step_us(fns, timed=True)
        print(f"  AsyncVectorEnv(2), {'lean' if kw else 'full'} info: {total:.0f} us per "
              f"step; inside the workers' env.step {inside[0]:.0f} and {inside[1]:.0f} us",
              flush=True)


def _scaling_child(scenario, n, barrier, out):
    """A worker of :func:`host_scaling`: one env's rate, started with the others."""
    env = gym.make("sailnav/Yacht-v0", scenario=scenario, **LEAN)
    actions = _actions((n, 2))
    env.reset(seed=1)
    _stepping_rate(env, actions[:WARMUP])  # warm up (the first reset compiles or loads the plant)
    barrier.wait()
    out.put(_stepping_rate(env, actions))
    env.close()


def host_scaling(scenario, n=20000, rounds=3):
    """Summed steps/s of 1 and of 2 independent single-env processes, per round."""
    import multiprocessing as mp

    ctx = mp.get_context("spawn")
    rows = []
    for _ in range(rounds):
        rates = {}
        for procs in (1, 2):
            barrier, out = ctx.Barrier(procs), ctx.Queue()
            ps = [ctx.Process(target=_scaling_child, args=(scenario, n, barrier, out),
                              daemon=True) for _ in range(procs)]
            for p in ps:
                p.start()
            got = [out.get(timeout=600) for _ in ps]
            for p in ps:
                p.join(timeout=60)
            rates[procs] = sum(got)
        rows.append((rates[1], rates[2]))
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--explore", action="store_true",
                    help="every AsyncVectorEnv option, not only the best")
    ap.add_argument("--quick", action="store_true", help="fewer steps per figure")
    ap.add_argument("--rounds", type=int, default=None,
                    help="rounds per vector figure (default 3, 1 with --quick)")
    ap.add_argument("--steps", type=int, default=None,
                    help="timed boat-steps per rate (default 4000, 2000 with --quick)")
    ap.add_argument("--no-expert", action="store_true", help="skip the NMPC expert's step")
    ap.add_argument("--async-only", action="store_true",
                    help="only the single env and the YachtAsyncVectorEnv variants")
    ap.add_argument("--profile", action="store_true",
                    help="only the breakdown of AsyncVectorEnv(2)'s step")
    ap.add_argument("--host-scaling", action="store_true",
                    help="only the rate of two independent env processes against one")
    args = ap.parse_args()
    if args.host_scaling:
        print(f"== host scaling ({SCENARIOS[0]}, lean info), {load_text()}")
        rows = host_scaling(SCENARIOS[0], n=5000 if args.quick else 20000)
        for one, two in rows:
            print(f"  1 process {one:8.0f} steps/s   2 processes {two:8.0f} steps/s   "
                  f"ratio {two / one:.2f} x")
        med = float(np.median([two / one for one, two in rows]))
        print(f"  median ratio {med:.2f} x: the ceiling of any vector of 2 envs over 2 "
              "processes here (target 1.6 x)")
        return
    if args.profile:
        profile(SCENARIOS[0])
        return
    n, rounds = (2000, 1) if args.quick else (4000, 3)
    n = args.steps if args.steps is not None else n
    rounds = args.rounds if args.rounds is not None else rounds
    for sc in SCENARIOS:
        scenario_report(sc, args.explore, n, rounds, args.async_only)
    if not args.no_expert:
        med, p95 = expert_step(SCENARIOS[0])
        print(f"== NMPC expert ({SCENARIOS[0]}): median {med:.1f} ms, p95 {p95:.1f} ms "
              "per step")


if __name__ == "__main__":
    main()
