"""Real-time figures of the multi-stage NMPC as the closed loop times them.

Targets (issue 14), per controller step: M = 3 median <= 15 ms, p95 <= 40 ms; M = 5 median
<= 25 ms; >= 99 % of steps solved without fallback.

Each run is ``sailnav.loop.run`` of
- ``comparison``: the comparison leg as shipped (45 s, ``scenarios/comparison.toml``);
- ``sigma10``: the robustness matrix's cell (``studies/robustness.toml``: the comparison case,
  90 s, stopping at arrival, sigma 10 deg/sqrt(s), nominal plant, perfect sensing).

For each controller (the deterministic aware NMPC for reference, then the multi-stage aware
NMPC with M = 1, 3, 5 direction branches; defaults otherwise: robust horizon 1, mean cost,
``tau`` = the horizon, the statistics estimated online with no prior: the held wind in
every branch for the first 30 s; the continuation of a capped solve in calls of 2, one call
of 6 for the deterministic NMPC: ``--nmpc '{"continue_chunk": 6}'`` gives the tree one
call too) every step's records are pooled:
- ``ctrl``: the controller's ``step`` as the loop records it (``solve_time``);
- ``nlp``: the solver calls alone (``info.extra["solver_time"]``);
- ``ok %``: steps solved without fallback.

The first run of each controller loads or builds its compiled solver; its first step is
the cold start. Run under ``nice -n 10`` on a shared machine.

Usage::

    python benchmarks/bench_multistage.py [--seeds 2] [--branches 1,3,5]
        [--cells comparison,sigma10] [--solver sqpmethod] [--qpsol piqp] [--max-iter 3]
        [--nmpc '{"continue_iterations": 0}'] [--no-reference]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from sailnav.study.closedloop import run
from sailnav.study.commands import scenario_path
from sailnav.study.scenario import load_scenario

CELLS = {
    "comparison": {},
    "sigma10": {"duration": 90.0, "goal": {"on_arrival": "stop"},
                "wind": {"sigma": 0.1745}},
    "light_gusty": {"duration": 90.0, "goal": {"on_arrival": "stop"},
                    "wind": {"speed": 2.5, "gusts": {"intensity": 0.2,
                                                     "correlation_time": 5.0}}},
    "unexpected": {"duration": 90.0, "goal": {"on_arrival": "stop"},
                   "wind": {"drift": 0.0},
                   "planner": {"reference_wind": "planner", "drift": -0.11906}},
}

TARGETS = {3: (15.0, 40.0), 5: (25.0, None)}


def _stats(ms: np.ndarray) -> tuple[float, float, float]:
    ms = ms[np.isfinite(ms)]
    if not ms.size:
        return (np.nan, np.nan, np.nan)
    return float(np.median(ms)), float(np.percentile(ms, 95)), float(ms.max())


def _fmt(s: tuple[float, float, float]) -> str:
    return f"{s[0]:6.2f} {s[1]:6.2f} {s[2]:7.1f}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--branches", default="1,3,5")
    ap.add_argument("--cells", default="comparison,sigma10")
    ap.add_argument("--solver", default=None, help="NMPC solver override (e.g. fatrop)")
    ap.add_argument("--qpsol", default=None, help="QP solver override (e.g. hpipm)")
    ap.add_argument("--robust-horizon", type=int, default=1)
    ap.add_argument("--max-iter", type=int, default=None,
                    help="warm iteration cap override (nmpc.max_iter)")
    ap.add_argument("--nmpc", default="{}", type=json.loads,
                    help="further NMPC settings for every controller, as JSON "
                         "(e.g. '{\"continue_iterations\": 0}')")
    ap.add_argument("--no-reference", action="store_true",
                    help="skip the deterministic aware NMPC")
    args = ap.parse_args()
    nmpc: dict = dict(args.nmpc)
    if args.solver:
        nmpc["solver"] = args.solver
    if args.qpsol:
        nmpc["qpsol"] = args.qpsol
    if args.max_iter:
        nmpc["max_iter"] = args.max_iter
    base = load_scenario(scenario_path("comparison"))
    configs: list[tuple[str, dict]] = []
    if not args.no_reference:
        configs.append(("aware", {"kind": "aware", "nmpc": nmpc}))
    for m in (int(v) for v in args.branches.split(",")):
        configs.append((f"ms M={m}", {"kind": "multistage", "nmpc": nmpc,
                                      "multistage": {"branches": m,
                                                     "robust_horizon": args.robust_horizon}}))
    print(f"cells: {args.cells}; seeds 1..{args.seeds}; nmpc overrides {nmpc or 'none'}; "
          f"robust horizon {args.robust_horizon}; times in ms per step (median, p95, max)")
    for cell in args.cells.split(","):
        print(f"\n[{cell}]")
        print(f"{'controller':10s} {'steps':>6s} {'ctrl (med p95 max)':>22s} "
              f"{'nlp (med p95 max)':>22s} {'nlp/branch':>10s} {'iter':>5s} {'ok %':>7s} "
              f"{'arrived':>7s} {'wall s':>7s}")
        for label, ctl in configs:
            ctrl, nlp, it, fb, arrived = [], [], [], [], []
            t0 = time.perf_counter()
            sc = base.with_changes(**CELLS[cell], controller=ctl)
            for seed in range(1, args.seeds + 1):
                res = run(sc, seed)
                d = res.data
                ctrl.append(d.solve_time.values[:-1])
                nlp.append(d.solver_time.values[:-1])
                it.append(d.iterations.values[:-1])
                fb.append(d.fallback.values[:-1])
                arrived.append(bool(res.metrics["arrived"]))
            ctrl, nlp, it, fb = (np.concatenate(a) for a in (ctrl, nlp, it, fb))
            m = ctl.get("multistage", {}).get("branches", 1)
            s_ctrl, s_nlp = _stats(1e3 * ctrl), _stats(1e3 * nlp)
            ok = 100.0 * (1.0 - np.nanmean(fb))
            verdict = ""
            if ctl["kind"] == "multistage" and m in TARGETS:
                med, p95 = TARGETS[m]
                good = s_ctrl[0] <= med and (p95 is None or s_ctrl[1] <= p95) and ok >= 99.0
                verdict = "  target met" if good else "  target MISSED"
            print(f"{label:10s} {len(ctrl):6d} {_fmt(s_ctrl):>22s} {_fmt(s_nlp):>22s} "
                  f"{s_nlp[0] / m:10.2f} {np.nanmedian(it):5.0f} {ok:7.2f} "
                  f"{sum(arrived):3d}/{len(arrived):<3d} {time.perf_counter() - t0:7.1f}"
                  f"{verdict}", flush=True)
    print("\ntargets: M = 3 ctrl median <= 15 ms, p95 <= 40 ms; M = 5 median <= 25 ms; "
          ">= 99 % of steps without fallback")


if __name__ == "__main__":
    main()
