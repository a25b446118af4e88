"""Planner benchmark: every figure of the planner issue against its target.

Run with ``python3 dev.py bench bench_planner``
(or ``.venv/bin/python benchmarks/bench_planner.py``).
Timings are after compilation (the kernels are compiled or loaded from Numba's cache first);
each is repeated (``--repeat``) and reported as best and median. The g = 8 cases run in fresh
processes so that their peak memory (maximum resident set size of the whole process) is
their own. The load test occupies one core with a busy loop in another process.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

import numpy as np
from _timing import load_text

from sailnav.planner import (
    PUBLISHED_SCHEME,
    OnlinePlanner,
    PlannerProblem,
    compile_kernels,
    load_polar,
    monte_carlo,
    rollout,
    solve,
)
from sailnav.wind import ConstantWind

ROWS: list[tuple[str, str, str, bool | None]] = []


def report(name: str, value: str, target: str, ok: bool | None) -> None:
    ROWS.append((name, value, target, ok))
    flag = "" if ok is None else ("  ok" if ok else "  MISSED")
    print(f"  {name:<52s} {value:>24s}   target {target}{flag}", flush=True)


def timed(fn, repeat: int):
    out, times = None, []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return out, min(times), float(np.median(times))


_SUBPROCESS = """
import json, resource, sys, time
import numpy as np
t0 = time.perf_counter()
from sailnav.planner import PlannerProblem, compile_kernels, solve
compile_kernels()
ready = time.perf_counter() - t0
g, sigma, repeat = int(sys.argv[1]), float(sys.argv[2]), int(sys.argv[3])
base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
walls = []
for _ in range(repeat):
    plan = solve(PlannerProblem.reference(g=g, volatility=sigma))
    walls.append(plan.stats.wall_time)
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
print(json.dumps({"ready": ready, "walls": walls, "sweeps": plan.stats.sweeps,
                  "shape": [plan.grid.n_r, 2, plan.grid.n_theta], "base": base, "peak": peak,
                  "v": float(plan.value_at(1.8, 0.0, 1)), "layer": plan.stats.threading_layer}))
"""


def fresh_process(g: int, sigma: float, repeat: int) -> dict:
    out = subprocess.run([sys.executable, "-c", _SUBPROCESS, str(g), str(sigma), str(repeat)],
                         capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def bench_compile() -> None:
    print("\nCompilation cache", flush=True)
    t0 = time.perf_counter()
    compile_kernels()
    report("compile/load all kernels in this process (s)", f"{time.perf_counter() - t0:.2f}",
           "-", None)
    info = fresh_process(1, 0.0, 1)
    report("second process: import + load cached kernels (s)", f"{info['ready']:.2f}",
           "no recompile (< 3 s)", info["ready"] < 3.0)


def bench_reference(repeat: int) -> float:
    print("\nReference problem, sigma = a = 0, 24 table controls, g = 4", flush=True)
    p = PlannerProblem.reference(g=4)
    plan, best, med = timed(lambda: solve(p), repeat)
    v, exact = float(plan.value_at(1.8, 0.0, 1)), plan.closed_form_upwind(1.8)
    print(f"  grid {plan.grid.n_r} x {plan.grid.n_theta} x 2, {plan.controls.angle.size} "
          f"controls of positive speed, threads {plan.stats.threads} "
          f"({plan.stats.threading_layer})")
    report("V(1.8, 0) vs closed form 59.699", f"{v:.3f} (err {exact - v:.3f})", "|err| <= 0.25",
           abs(exact - v) <= 0.25)
    report("row-wise sweeps", f"{plan.stats.sweeps}", "<= 6", plan.stats.sweeps <= 6)
    report("wall time (s), best / median", f"{best:.3f} / {med:.3f}", "<= 1.0", best <= 1.0)
    one, b1, m1 = timed(lambda: solve(p.with_changes(solver={"threads": 1})), repeat)
    report("  same, 1 thread (s), best / median", f"{b1:.3f} / {m1:.3f}",
           "(reference impl. 1.35)", None)
    lit = dict(PUBLISHED_SCHEME)
    gs = solve(p.with_changes(solver=lit))
    report("  published scheme (linearised step, node-wise GS): V(1.8, 0)",
           f"{float(gs.value_at(1.8, 0.0, 1)):.3f} (err {exact - gs.value_at(1.8, 0.0, 1):.3f})",
           "-", None)
    gs = solve(p.with_changes(volatility=0.1, solver=lit))
    report("  published scheme, sigma 0.1: sweeps", f"{gs.stats.sweeps}", "(authors: 3-6)",
           None)
    return best


def bench_fine(repeat: int) -> None:
    print("\nReference problem, g = 8 (fresh process each)", flush=True)
    for sigma, target in ((0.0, 3.0), (0.1, 6.0)):
        info = fresh_process(8, sigma, repeat)
        walls = info["walls"]
        shape = "x".join(str(n) for n in info["shape"])
        report(f"g = 8 sigma = {sigma:g} wall (s), best / median [{shape}]",
               f"{min(walls):.2f} / {np.median(walls):.2f}", f"<= {target:g} (ref. impl. "
               f"{5.5 if sigma == 0 else 11:g})", min(walls) <= target)
        report(f"g = 8 sigma = {sigma:g} sweeps; V(1.8, 0)",
               f"{info['sweeps']}; {info['v']:.3f}", "-", None)
        report(f"g = 8 sigma = {sigma:g} peak RSS of the process (MB)",
               f"{info['peak']:.0f} (+{info['peak'] - info['base']:.0f} solve)", "<= 300",
               info["peak"] <= 300.0)


def bench_montecarlo(repeat: int) -> None:
    print("\nMonte Carlo, 2000 paths, dt = 0.01, from (1.8, 0), sigma = 0.1, g = 4", flush=True)
    plan = solve(PlannerProblem.reference(g=4, volatility=0.1))
    mc, best, med = timed(lambda: monte_carlo(plan, (1.8, 0.0, 1), 2000,
                                           np.random.default_rng(2024), dt=0.01), repeat)
    rel = mc.mean / mc.value - 1.0
    report("wall time (s), best / median", f"{best:.3f} / {med:.3f}", "<= 1.0", best <= 1.0)
    report("mean vs V(1.8, 0, 1)", f"{mc.mean:.3f} vs {mc.value:.3f} ({100 * rel:+.2f} %)",
           "within 1 %", abs(rel) <= 0.01)
    report("  standard error of the mean", f"{mc.std_error:.3f}", "-", None)
    plan_a = solve(PlannerProblem.reference(g=4, volatility=0.05, drift=0.1))
    mca = monte_carlo(plan_a, (1.8, 0.0, 1), 2000, np.random.default_rng(2024), dt=0.01)
    rel = mca.mean / mca.value - 1.0
    report("  sigma 0.05, a 0.1: mean vs V", f"{mca.mean:.3f} vs {mca.value:.3f} "
           f"({100 * rel:+.2f} %)", "within 1 %", abs(rel) <= 0.01)


def bench_load(repeat: int) -> None:
    print("\nUnder load: a busy loop occupies one core (g = 4, sigma = 0.1)", flush=True)
    p = PlannerProblem.reference(g=4, volatility=0.1)
    p1 = p.with_changes(solver={"threads": 1})
    _, idle2, _ = timed(lambda: solve(p), repeat)
    _, idle1, _ = timed(lambda: solve(p1), repeat)
    busy = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        time.sleep(0.5)
        _, load2, med2 = timed(lambda: solve(p), repeat)
        _, load1, _ = timed(lambda: solve(p1), repeat)
    finally:
        busy.kill()
        busy.wait()
    report("idle: 2 threads / 1 thread (s)", f"{idle2:.3f} / {idle1:.3f}", "-", None)
    report("loaded: 2 threads best / median (s)", f"{load2:.3f} / {med2:.3f}", "-", None)
    report("loaded: 1 thread (s)", f"{load1:.3f}", "-", None)
    report("loaded 2 threads / loaded 1 thread", f"{load2 / load1:.2f}",
           "no collapse (<= 1.25)", load2 <= 1.25 * load1)
    report("loaded 2 threads / idle 2 threads", f"{load2 / idle2:.2f}", "(spinning OpenMP: 7-20)",
           None)
    report("OMP_WAIT_POLICY", os.environ.get("OMP_WAIT_POLICY", "(unset)"), "PASSIVE for omp",
           None)


def physical_polar():
    try:
        from sailnav.model.vpp import compute_polar
    except ImportError:
        factor = 4.0 / (8.0 * 1852.0 / 3600.0)
        print("  note: sailnav.model.vpp.compute_polar is not available; using the Sun "
              f"Odyssey table scaled by wind speed ({factor:.3f})")
        base = load_polar("sun_odyssey_40_8kn")
        return base.scaled(float(base.speed.max()) * factor), "Sun Odyssey 40 (scaled)"
    t0 = time.perf_counter()
    polar = compute_polar(tws=4.0)
    report("model polar at 4 m/s (s, not part of the plan)", f"{time.perf_counter() - t0:.2f}",
           "-", None)
    return polar, "the yacht model's polar"


PHYSICAL = {"target_radius": 2.0, "r_max": 100.0, "tack_time": 5.0, "volatility": 0.05,
            "polar": {"wind_speed": 4.0}, "grid": {"dr": 0.5, "dtheta": 0.025}}
"""The closed-loop planning problem: goal 80 m away, R_B 2 m, C 5 s, sigma 0.05 rad/sqrt(s)."""


def bench_physical(repeat: int) -> None:
    print("\nPhysical case: goal 80 m upwind, 4 m/s wind, R_B 2 m, C 5 s, sigma 0.05", flush=True)
    polar, name = physical_polar()
    p = PlannerProblem.from_mapping(PHYSICAL)
    plan, best, med = timed(lambda: solve(p, polar=polar), repeat)
    print(f"  polar: {name}; grid dr {plan.grid.dr:g} m, dtheta {plan.grid.dtheta:.4f} rad: "
          f"{plan.grid.n_r} x {plan.grid.n_theta} x 2, {plan.controls.angle.size} controls, "
          f"max speed {plan.controls.max_speed:.2f} m/s")
    report("plan wall time (s), best / median", f"{best:.3f} / {med:.3f}", "<= 1.0",
           best <= 1.0)
    report("  sweeps (row updates in full sweeps); V(80, 0)", f"{plan.stats.sweeps} "
           f"({plan.stats.row_updates:.1f}); {float(plan.value_at(80.0, 0.0, 1)):.2f} s", "-",
           None)
    fine = p.with_changes(grid={"dr": 0.25, "dtheta": 0.0125})
    pf, bf, _ = timed(lambda: solve(fine, polar=polar), 1)
    report("  twice finer grid: wall (s); V(80, 0)", f"{bf:.2f}; "
           f"{float(pf.value_at(80.0, 0.0, 1)):.2f} s", "-", None)
    det = solve(p.with_changes(volatility=0.0), polar=polar)
    wind = ConstantWind(4.0, np.pi)
    ref = rollout(det, (0.0, 0.0), (80.0, 0.0), wind, switch_motion="hold")
    report("  sigma 0: reference arrival vs V vs closed form (s)",
           f"{ref.arrival_time:.1f} / {float(det.value_at(80.0, 0.0, 1)):.1f} / "
           f"{det.closed_form_upwind(80.0):.1f}", "-", None)
    online = OnlinePlanner(plan, (80.0, 0.0))
    n = 500
    t0 = time.perf_counter()
    pos = (0.0, 0.0)
    for k in range(n):
        r = online.step(0.2 * k, pos, 4.0, np.pi)
        pos = (r.x[1], r.y[1])
    report("online re-plan, 10 steps of 0.2 s (ms per call)",
           f"{1e3 * (time.perf_counter() - t0) / n:.3f}", "<< 200", None)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=3, help="repetitions per timing")
    args = ap.parse_args(argv)
    print(f"bench_planner: {os.cpu_count()} CPUs, {load_text()}")
    bench_compile()
    bench_reference(args.repeat)
    bench_fine(args.repeat)
    bench_montecarlo(args.repeat)
    bench_load(args.repeat)
    bench_physical(args.repeat)
    missed = [r[0] for r in ROWS if r[3] is False]
    print(f"\n{sum(r[3] is True for r in ROWS)} targets met, {len(missed)} missed"
          + (f": {missed}" if missed else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
