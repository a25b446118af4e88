"""Real-time figures of the controllers as the closed loop times them, on matrix cells.

Targets, for the default aware controller with its tack decision:
- the controller step: median <= 6 ms, p95 <= 20 ms, max < 100 ms;
- >= 99.5 % of steps solved without fallback;
- the NLP solver call alone: median <= 3 ms.

Each run is ``sailnav.loop.run`` of a cell of ``studies/robustness.toml``: the comparison case,
90 s, stopping at arrival, nominal plant, perfect sensing. Every step's records are pooled
per controller:
- ``loop`` is the whole step as the loop times it (sensing, reference, controller);
- ``ctrl`` is the controller's ``step``;
- ``nlp`` is the solver call alone;
- ``cont/cold`` counts the steps whose warm-started solve was continued from its iterate,
  and those solved again from a cold start (``retry`` of the runs' records);
- ``ctrl cpu`` is the processor time of the controller's ``step`` in its thread: what the
  step costs, without the time it waited for a core (on idle cores it is close to ``ctrl``;
  when other jobs share the machine the wall-clock columns grow with the waiting, and this
  one only with the sharing of caches and of a physical core by its hyperthreads).

The load average and the share of processor time stolen by the host (``/proc/stat``,
virtual machines) over the measurement are printed with the figures.

The first run of each controller loads or builds its compiled solver; its first step is
the cold start.

Usage::

    python benchmarks/bench_realtime.py [--seeds 3] [--cells reconstruction,unexpected,...]
        [--controllers aware,baseline] [--nmpc '{"continue_iterations": 0}']
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np
from _timing import cpu_counters, stolen_share

from sailnav.study.closedloop import run
from sailnav.study.commands import scenario_path
from sailnav.study.scenario import load_scenario

CELLS = {
    "reconstruction": {},
    "sigma10": {"wind": {"sigma": 0.1745}},
    "backing_slow": {"wind": {"drift": -0.06}},
    "backing_fast": {"wind": {"drift": -0.2}},
    "light_gusty": {"wind": {"speed": 2.5,
                             "gusts": {"intensity": 0.2, "correlation_time": 5.0}}},
    "unexpected": {"wind": {"drift": 0.0},
                   "planner": {"reference_wind": "planner", "drift": -0.11906}},
}


def _stats(ms: np.ndarray) -> str:
    ms = ms[np.isfinite(ms)]
    return (f"{np.median(ms):6.2f} {np.percentile(ms, 95):6.2f} {ms.max():7.1f}"
            if ms.size else "   n/a")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--cells", default=",".join(CELLS))
    ap.add_argument("--controllers", default="aware,baseline")
    ap.add_argument("--nmpc", default="{}", type=json.loads,
                    help="NMPC settings merged into every controller, as JSON "
                         "(e.g. '{\"continue_iterations\": 0}')")
    args = ap.parse_args()
    base = load_scenario(scenario_path("comparison")).with_changes(
        duration=90.0, goal={"on_arrival": "stop"})
    print(f"cells: {args.cells}; seeds 1..{args.seeds}; times in ms per step "
          "(median, p95, max)")
    print(f"{'controller':10s} {'steps':>6s} {'loop':>21s} {'ctrl':>21s} {'nlp':>21s} "
          f"{'ctrl cpu':>21s} {'iter med':>8s} {'no fallback %':>13s} {'cont/cold':>11s} "
          f"{'wall s':>7s}")
    for kind in args.controllers.split(","):
        loop, ctrl, nlp, cpu, it, fb, rt = [], [], [], [], [], [], []
        t0, c0 = time.perf_counter(), cpu_counters()
        load0 = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
        for cell in args.cells.split(","):
            spec = {"kind": kind, **({"nmpc": args.nmpc} if args.nmpc else {})}
            sc = base.with_changes(**CELLS[cell], controller=spec)
            for seed in range(1, args.seeds + 1):
                d = run(sc, seed).data
                loop.append(d.step_time.values[:-1])
                ctrl.append(d.solve_time.values[:-1])
                nlp.append(d.solver_time.values[:-1])
                cpu.append(d.cpu_time.values[:-1])
                it.append(d.iterations.values[:-1])
                fb.append(d.fallback.values[:-1])
                rt.append(d.retry.values[:-1])
        loop, ctrl, nlp, cpu, it, fb, rt = (np.concatenate(a)
                                            for a in (loop, ctrl, nlp, cpu, it, fb, rt))
        ok = 100.0 * (1.0 - np.nanmean(fb))
        load1 = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
        print(f"{kind:10s} {len(loop):6d} {_stats(1e3 * loop):>21s} {_stats(1e3 * ctrl):>21s} "
              f"{_stats(1e3 * nlp):>21s} {_stats(1e3 * cpu):>21s} {np.nanmedian(it):8.0f} "
              f"{ok:13.2f} {int(np.sum(rt == 1)):5d}/{int(np.sum(rt == 2)):<5d}"
              f"{time.perf_counter() - t0:7.1f}   (load {load0:.2f} -> "
              f"{load1:.2f}, stolen {stolen_share(c0, cpu_counters())})", flush=True)
    print("targets (aware): ctrl median <= 6, p95 <= 20, max < 100; nlp median <= 3; "
          ">= 99.5 % without fallback")


if __name__ == "__main__":
    main()
