"""Command-line entry of the planner (hooked into the main CLI as ``sailnav plan``).

Examples
--------
``sailnav plan --reference 4 --sigma 0.1 --out out/plan``
    solve the authors' reference problem at granularity 4 with sigma = 0.1;
``sailnav plan scenario.toml --mc 2000 --start 80 0 1 --seed 1``
    solve the ``[planner]`` table of a TOML file and simulate 2000 paths from r = 80 m,
    theta = 0, tack 1.

Outputs in ``--out``: ``plan.nc`` (the result), ``problem.toml`` (the resolved settings),
``summary.json`` (statistics, seed, versions) and, unless ``--no-figures``, ``plan.png`` and
``arrival.png``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from sailnav.errors import ConfigError
from sailnav.io import atomic_path, atomic_write_text, package_versions
from sailnav.planner.montecarlo import simulate
from sailnav.planner.problem import PlannerProblem
from sailnav.planner.solver import solve

__all__ = ["build_parser", "plan_main"]


def build_parser() -> argparse.ArgumentParser:
    """Argument parser of ``sailnav plan``."""
    p = argparse.ArgumentParser(prog="sailnav plan", description="Solve a stochastic "
                                "minimum-expected-time sailing problem and write the plan.")
    p.add_argument("config", nargs="?", help="TOML file with a [planner] table")
    p.add_argument("--reference", type=int, metavar="G", help="the authors' non-dimensional "
                   "reference problem at granularity G (instead of a file)")
    p.add_argument("--sigma", type=float, help="override the volatility (rad/sqrt(s))")
    p.add_argument("--drift", type=float, help="override the drift a (rad/s)")
    p.add_argument("--out", default="out/plan", help="output folder (default: out/plan)")
    p.add_argument("--mc", type=int, default=0, metavar="N", help="simulate N Monte Carlo paths")
    p.add_argument("--start", type=float, nargs=3, metavar=("R", "THETA", "TACK"),
                   help="start of the Monte Carlo paths (default: 0.9 r_max, 0, 1)")
    p.add_argument("--dt", type=float, help="Monte Carlo time step (default: dr / (10 s_max))")
    p.add_argument("--seed", type=int, default=0, help="Monte Carlo seed (default 0)")
    p.add_argument("--no-figures", action="store_true", help="do not draw figures")
    return p


def _problem(ns: argparse.Namespace) -> PlannerProblem:
    if (ns.config is None) == (ns.reference is None):
        raise ConfigError("give either a TOML file or --reference G", key="config")
    if ns.reference is not None:
        problem = PlannerProblem.reference(g=ns.reference)
    else:
        problem = PlannerProblem.from_toml(ns.config)
    changes = {}
    if ns.sigma is not None:
        changes["volatility"] = ns.sigma
    if ns.drift is not None:
        changes["drift"] = ns.drift
    return problem.with_changes(**changes) if changes else problem


def plan_main(argv: list[str] | None = None) -> int:
    """Run ``sailnav plan``; returns the exit code (2 on bad input)."""
    ns = build_parser().parse_args(argv)
    try:
        problem = _problem(ns)
        plan = solve(problem)
        out = Path(ns.out)
        plan.save(out / "plan.nc")
        import tomli_w

        atomic_write_text(out / "problem.toml",
                          tomli_w.dumps({"planner": problem.model_dump(exclude_none=True)}))
        summary: dict = {"problem": problem.model_dump(), "grid": [plan.grid.n_r, 2,
                         plan.grid.n_theta], "sweeps": plan.stats.sweeps,
                         "converged": plan.stats.converged, "wall_time_s": plan.stats.wall_time,
                         "threads": plan.stats.threads,
                         "threading_layer": plan.stats.threading_layer,
                         "versions": package_versions()}
        print(f"solved {plan.grid.n_r} x {plan.grid.n_theta} x 2 nodes in "
              f"{plan.stats.sweeps} sweeps, {plan.stats.wall_time:.2f} s "
              f"(converged: {plan.stats.converged})")
        mc = None
        if ns.mc > 0:
            start = ns.start or (0.9 * problem.r_max, 0.0, 1)
            dt = ns.dt or plan.grid.dr / (10.0 * plan.controls.max_speed)
            mc = simulate(plan, (start[0], start[1], int(start[2])), ns.mc,
                          np.random.default_rng(ns.seed), dt, record=5)
            summary["monte_carlo"] = {"start": list(mc.start), "n_paths": ns.mc, "dt": dt,
                                      "seed": ns.seed, "mean": mc.mean,
                                      "std_error": mc.std_error, "value": mc.value}
            print(f"V(start) = {mc.value:.4f}; Monte Carlo mean of {ns.mc} paths = "
                  f"{mc.mean:.4f} +- {mc.std_error:.4f}")
        atomic_write_text(out / "summary.json", json.dumps(summary, indent=2, default=str))
        if not ns.no_figures:
            import matplotlib

            matplotlib.use("Agg")
            figures = {"plan.png": plan.plot(paths=mc)}
            if mc is not None:
                figures["arrival.png"] = mc.plot()
            for name, fig in figures.items():
                with atomic_path(out / name) as tmp:
                    fig.savefig(tmp, format="png", dpi=110)
        print(f"wrote {out}")
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(plan_main())
