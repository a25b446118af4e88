"""Deadline planner benchmark: the targets of the risk-aware planner.

Run with ``python3 dev.py bench bench_deadline``
(or ``.venv/bin/python benchmarks/bench_deadline.py [--g 4] [--paths 4000]``).

1. Time and memory: the authors' reference problem (sigma = 0.1 rad/sqrt(s), about
   5.7 deg/sqrt(s)) at granularity g with ``s`` up to 1.5 x the expected-time value at the
   start (1.8, 0, tack 1); targets <= 20 s on 2 cores and <= 2 GB. The solve runs in a fresh
   process after compilation, so the peak resident set is its own; the CPU time (user +
   system) is printed next to the wall time because the machine may be shared.
2. The deadline policy against the expected-time (risk-neutral) policy: the point-mass
   closed loop of the planner's own model (:func:`sailnav.planner.monte_carlo` and
   :func:`sailnav.planner.monte_carlo_deadline`, Euler-Maruyama with feedback at every step,
   the wind direction a Brownian motion of volatility sigma), with the deadline set at the
   risk-neutral policy's median arrival time; both policies sail the same seeds (path ``i``
   of both uses seed ``i``), and the paired difference of the arrival-by-deadline indicator
   is reported with its 95 % interval. Also printed: ``w`` at the start against the risk-
   neutral empirical CDF (``w`` must bound it) and against the deadline policy's own
   frequency (equal up to the scheme's first-order error and sampling error).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import numpy as np

from sailnav.planner import monte_carlo, monte_carlo_deadline

START = (1.8, 0.0, 1)

_SUBPROCESS = """
import json, resource, sys, time
from sailnav.planner import PlannerProblem, solve, solve_deadline
sys.path.insert(0, sys.argv[-1])
from bench_deadline import compare_policies
g, n, seed = int(sys.argv[1]), int(sys.argv[3]), int(sys.argv[5])
sigma, dt = float(sys.argv[2]), float(sys.argv[4])
solve_deadline(PlannerProblem.reference(g=1, volatility=sigma), 5.0)  # compile or load cache
problem = PlannerProblem.reference(g=g, volatility=sigma)
plan = solve(problem)
v0 = float(plan.value_at(1.8, 0.0, 1))
horizon = 1.5 * v0
base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
r0 = resource.getrusage(resource.RUSAGE_SELF)
t0 = time.perf_counter()
res = solve_deadline(problem, horizon)
wall = time.perf_counter() - t0
r1 = resource.getrusage(resource.RUSAGE_SELF)
cpu = r1.ru_utime - r0.ru_utime + r1.ru_stime - r0.ru_stime
out = {"v0": v0, "horizon": horizon, "wall": wall, "cpu": cpu,
       "peak_mb": r1.ru_maxrss / 1024.0, "base_mb": base,
       "estimate_mb": res.stats.memory_mb, "layers": res.stats.layers,
       "ds": res.ds, "threads": res.stats.threads,
       "nodes": res.grid.n_nodes, "controls": int(res.controls.speed.size),
       "kept_w": int(res.value.shape[0]), "w_mb": res.value.nbytes / 1e6,
       "policy_mb": (res.control.nbytes + res.switch.nbytes) / 1e6}
if n > 0:
    out["compare"] = compare_policies(plan, res, n, dt, seed)
print(json.dumps(out))
"""


def compare_policies(plan, risk, n: int, dt: float, seed: int) -> dict:
    """Paired point-mass Monte Carlo of both policies; the deadline at the risk-neutral median."""
    neutral = monte_carlo(plan, START, n, np.random.default_rng(seed), dt=dt)
    deadline = min(float(np.median(neutral.times)), risk.horizon)
    own = monte_carlo_deadline(risk, START, deadline, n, np.random.default_rng(seed), dt=dt)
    a = (own.times <= deadline).astype(float)
    b = (neutral.times <= deadline).astype(float)
    d = a - b
    s = np.quantile(neutral.times[np.isfinite(neutral.times)], [0.1, 0.25, 0.5, 0.75, 0.9])
    return {"n": n, "dt": dt, "deadline": deadline, "p_deadline": float(a.mean()),
            "p_neutral": float(b.mean()), "diff": float(d.mean()),
            "half": float(1.96 * d.std(ddof=1) / np.sqrt(n)),
            "w": float(risk.value_at(*START, deadline)), "q_s": s.tolist(),
            "q_cdf": neutral.cdf(s).tolist(), "q_w": risk.cdf_at(START, s).tolist()}


def bench(g: int, sigma: float, n: int, dt: float, seed: int) -> None:
    here = str(Path(__file__).resolve().parent)
    out = subprocess.run([sys.executable, "-c", _SUBPROCESS, str(g), str(sigma), str(n),
                          str(dt), str(seed), here], capture_output=True, text=True, check=True)
    m = json.loads(out.stdout.strip().splitlines()[-1])
    print(f"reference problem, g = {g}, sigma = {sigma:g}: V(start) = {m['v0']:.3f}, "
          f"horizon 1.5 V = {m['horizon']:.2f} s")
    print(f"  {m['layers']} layers of ds = {m['ds']:.4f} s, {m['nodes']} nodes, "
          f"{m['controls']} hull controls, {m['threads']} threads")
    ok_t = "ok" if m["wall"] <= 20.0 else "MISSED (compare the CPU time: a shared machine?)"
    print(f"  solve: wall {m['wall']:.2f} s, CPU {m['cpu']:.2f} s   target <= 20 s on 2 cores"
          f"  {ok_t}")
    ok_m = "ok" if m["peak_mb"] <= 2000.0 else "MISSED"
    print(f"  memory: peak RSS {m['peak_mb']:.0f} MB (process before the solve "
          f"{m['base_mb']:.0f} MB; estimate {m['estimate_mb']:.0f} MB)   target <= 2 GB  {ok_m}")
    print(f"  stored: w (float32) on {m['kept_w']} layers = {m['w_mb']:.0f} MB, policy "
          f"(control + switch, int8) on every layer = {m['policy_mb']:.0f} MB")
    c = m.get("compare")
    if not c:
        return
    lo, hi = c["diff"] - c["half"], c["diff"] + c["half"]
    print(f"point-mass closed loop, sigma = {sigma:g} rad/sqrt(s) ({np.rad2deg(sigma):.1f} "
          f"deg/sqrt(s)), {c['n']} paired paths, dt = {c['dt']:g} s")
    print(f"  deadline = the risk-neutral median arrival = {c['deadline']:.3f} s")
    print(f"  P(arrive by the deadline): deadline policy {c['p_deadline']:.4f}, risk-neutral "
          f"{c['p_neutral']:.4f}; paired difference {c['diff']:+.4f} [{lo:+.4f}, {hi:+.4f}] "
          f"(95 %)  {'ok' if lo > 0 else 'MISSED'}")
    se = np.sqrt(c["p_deadline"] * (1 - c["p_deadline"]) / c["n"])
    print(f"  w(start, deadline) = {c['w']:.4f} against the deadline policy's own frequency "
          f"{c['p_deadline']:.4f} +- {se:.4f} (difference {c['w'] - c['p_deadline']:+.4f}: "
          "sampling error and the scheme's first-order error)")
    pairs = zip(c["q_w"], c["q_cdf"], strict=True)
    ok = all(w >= p - 2.6 * np.sqrt(p * (1 - p) / c["n"]) for w, p in zip(c["q_w"], c["q_cdf"],
                                                                          strict=True))
    print("  w >= risk-neutral empirical CDF at its 10/25/50/75/90 % quantiles: "
          + ", ".join(f"{w:.3f} >= {p:.3f}" for w, p in pairs) + f"  {'ok' if ok else 'MISSED'}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--g", type=int, default=4, help="granularity (default 4)")
    ap.add_argument("--sigma", type=float, default=0.1, help="volatility (default 0.1)")
    ap.add_argument("--paths", type=int, default=4000, help="Monte Carlo paths per policy")
    ap.add_argument("--dt", type=float, default=0.01, help="Monte Carlo step (s)")
    ap.add_argument("--seed", type=int, default=2024)
    args = ap.parse_args()
    bench(args.g, args.sigma, args.paths, args.dt, args.seed)


if __name__ == "__main__":
    main()
