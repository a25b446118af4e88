"""Command-line entry of the planner (hooked into the main CLI as ``sailnav plan``).

Examples
--------
``sailnav plan --reference 4 --sigma 0.1 --out out/plan``
    solve the authors' reference problem at granularity 4 with sigma = 0.1;
``sailnav plan scenario.toml --mc 2000 --start 80 0 1 --seed 1``
    solve the ``[planner]`` table of a TOML file and simulate 2000 paths from r = 80 m,
    theta = 0, tack 1;
``sailnav plan --reference 2 --sigma 0.1 --objective deadline --deadline 55 --mc 2000``
    the largest probability of arriving within s for every s up to 55 (the deadline planner),
    and 2000 paths of the deadline policy and of the expected-time policy each.

Outputs in ``--out``: ``plan.nc`` (the result), ``problem.toml`` (the resolved settings),
``summary.json`` (statistics, seed, versions) and, unless ``--no-figures``, ``plan.png`` and
``arrival.png``. With ``--objective deadline`` also ``deadline.nc`` (the deadline plan),
``deadline_value.png``, ``deadline_policy.png`` and ``deadline_cdf.png``.
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from sailnav.cliargs import number_arg, seed_arg
from sailnav.errors import ConfigError, OutputError
from sailnav.exitcodes import ExitCode
from sailnav.io import atomic_path, atomic_write_text, ensure_writable, jsonable, package_versions
from sailnav.planner.deadline import (
    MAX_LAYERS,
    DeadlineSettings,
    check_deadline,
    solve_deadline,
)
from sailnav.planner.deadline_montecarlo import monte_carlo_deadline
from sailnav.planner.montecarlo import monte_carlo
from sailnav.planner.problem import (
    DEFAULT_MAX_MEMORY_MB,
    MAX_DRIFT,
    MAX_TIME,
    MAX_VOLATILITY,
    PlannerProblem,
)
from sailnav.planner.result import PlanResult
from sailnav.planner.solver import solve

__all__ = ["build_parser", "plan_main"]


MAX_PATHS = 10_000_000
"""Largest accepted ``--mc``."""

MAX_MC_STEPS = 1.0e10
"""Largest accepted total number of Monte Carlo time steps (paths x steps per path)."""

MAX_GRANULARITY = 1000
"""Largest accepted ``--reference`` (the memory limit usually refuses far less)."""


def build_parser() -> argparse.ArgumentParser:
    """Argument parser of ``sailnav plan``; every option is range-checked (exit code 2)."""
    p = argparse.ArgumentParser(prog="sailnav plan", description="Solve a stochastic "
                                "minimum-expected-time sailing problem and write the plan.")
    p.add_argument("config", nargs="?", help="TOML file with a [planner] table")
    p.add_argument("--reference", type=number_arg(1, MAX_GRANULARITY, integer=True), metavar="G",
                   help="the authors' non-dimensional reference problem at granularity G, "
                   f"an integer in [1, {MAX_GRANULARITY}] (instead of a file)")
    p.add_argument("--sigma", type=number_arg(0.0, MAX_VOLATILITY), help="override the "
                   f"volatility (rad/sqrt(s)), in [0, {MAX_VOLATILITY:g}]")
    p.add_argument("--drift", type=number_arg(-MAX_DRIFT, MAX_DRIFT), help="override the drift a "
                   f"(rad/s), in [-{MAX_DRIFT:g}, {MAX_DRIFT:g}] (the solver may allow less: "
                   "at most a turn of pi/8 per move)")
    p.add_argument("--max-memory", type=number_arg(0.0, 1.0e7, lo_open=True), metavar="MB",
                   help="override solver.max_memory_mb: refuse a grid above this estimate "
                   f"(default {DEFAULT_MAX_MEMORY_MB:g} MB)")
    p.add_argument("--out", default="out/plan", help="output folder (default: out/plan)")
    p.add_argument("--mc", type=number_arg(0, MAX_PATHS, integer=True), default=0, metavar="N",
                   help=f"simulate N Monte Carlo paths, in [0, {MAX_PATHS}]")
    p.add_argument("--start", type=number_arg(-1.0e7, 1.0e7), nargs=3,
                   metavar=("R", "THETA", "TACK"), help="start of the Monte Carlo paths "
                   "(default: 0.9 r_max, 0, 1); R in (target_radius, r_max], TACK 1 or 2")
    p.add_argument("--dt", type=number_arg(0.0, 1.0e6, lo_open=True), help="Monte Carlo time "
                   "step, > 0 (default: dr / (10 s_max)); at most "
                   f"{MAX_MC_STEPS:.0e} steps in all")
    p.add_argument("--seed", type=seed_arg(), default=0,
                   help="Monte Carlo seed, an integer in [0, 2**63 - 1] (default 0)")
    p.add_argument("--no-figures", action="store_true", help="do not draw figures")
    p.add_argument("--objective", choices=("expected_time", "deadline"),
                   default="expected_time", help="expected_time (default): minimise the "
                   "expected time; deadline: also maximise the probability of arriving "
                   "within --deadline")
    p.add_argument("--deadline", type=number_arg(0.0, MAX_TIME, lo_open=True), metavar="S",
                   help=f"the deadline (s) of --objective deadline, in (0, {MAX_TIME:g}]")
    p.add_argument("--horizon", type=number_arg(0.0, MAX_TIME, lo_open=True), metavar="H",
                   help="largest remaining time of the deadline plan (s), at least the "
                   "deadline (default: the deadline)")
    p.add_argument("--ds", type=number_arg(0.0, MAX_TIME, lo_open=True), help="step of the "
                   "remaining time (s), in (0, tack_time] (default: 1.5 dr / s_max)")
    p.add_argument("--store-every", type=number_arg(1, MAX_LAYERS, integer=True), default=1,
                   metavar="N", help="keep w on every N-th s layer of deadline.nc (default 1)")
    return p


def _deadline_settings(ns: argparse.Namespace) -> DeadlineSettings | None:
    """The deadline settings of the options, or None for the expected-time objective."""
    if ns.objective != "deadline":
        for opt in ("deadline", "horizon", "ds"):
            if getattr(ns, opt) is not None:
                raise ConfigError(f"--{opt} applies to --objective deadline only",
                                  key=f"--{opt}")
        return None
    if ns.deadline is None:
        raise ConfigError("--objective deadline needs --deadline S (s), S in (0, "
                          f"{MAX_TIME:g}]", key="--deadline")
    horizon = ns.deadline if ns.horizon is None else ns.horizon
    if horizon < ns.deadline:
        raise ConfigError(f"--horizon must be at least the deadline {ns.deadline:g} s, got "
                          f"{horizon:g}", key="--horizon")
    return DeadlineSettings.from_mapping({"horizon": horizon, "ds": ns.ds or "auto",
                                          "store_every": ns.store_every}, "--deadline")


def _interval(p: float, n: int) -> list[float]:
    """95 % Wilson interval of a frequency ``p`` over ``n`` trials."""
    z = 1.96
    c = (p + z * z / (2 * n)) / (1 + z * z / n)
    h = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return [float(c - h), float(c + h)]


def _problem(ns: argparse.Namespace) -> PlannerProblem:
    if (ns.config is None) == (ns.reference is None):
        raise ConfigError("give either a TOML file or --reference G", key="config")
    memory = {} if ns.max_memory is None else {"max_memory_mb": ns.max_memory}
    if ns.reference is not None:
        problem = PlannerProblem.reference(g=ns.reference, **memory)
    else:
        problem = PlannerProblem.from_toml(ns.config, solver=memory)
    changes = {}
    if ns.sigma is not None:
        changes["volatility"] = ns.sigma
    if ns.drift is not None:
        changes["drift"] = ns.drift
    return problem.with_changes(**changes) if changes else problem


def _mc_start(ns: argparse.Namespace, problem: PlannerProblem) -> tuple[float, float, int]:
    """Start of the Monte Carlo paths, checked against the problem (ConfigError)."""
    start = ns.start or (0.9 * problem.r_max, 0.0, 1)
    if start[2] not in (1.0, 2.0):
        raise ConfigError(f"--start: TACK must be 1 or 2, got {start[2]:g}", key="--start")
    if not problem.target_radius < start[0] <= problem.r_max:
        raise ConfigError(f"--start: R must lie in (target_radius, r_max] = "
                          f"({problem.target_radius:g}, {problem.r_max:g}], got {start[0]:g}",
                          key="--start")
    return float(start[0]), float(start[1]), int(start[2])


def _mc_dt(ns: argparse.Namespace, plan: PlanResult, start: tuple[float, float, int]) -> float:
    """Time step of the Monte Carlo; refuses more than :data:`MAX_MC_STEPS` steps."""
    dt = ns.dt or plan.grid.dr / (10.0 * plan.controls.max_speed)
    v0 = plan.value_at(*start)
    if np.isfinite(v0):
        t_max = 10.0 * v0 + 20.0 * plan.problem.tack_time
        steps = ns.mc * (t_max / dt)
        if steps > MAX_MC_STEPS:
            raise ConfigError(f"--dt/--mc: {ns.mc} paths of up to {t_max:.4g} s at dt = "
                              f"{dt:.4g} s are {steps:.3g} steps, above {MAX_MC_STEPS:.0e}; "
                              "raise --dt or lower --mc", key="--dt")
    return float(dt)


def plan_main(argv: list[str] | None = None) -> int:
    """Run ``sailnav plan``; returns an :class:`~sailnav.exitcodes.ExitCode`.

    2 (``BAD_INPUT``) on a bad file, key or option, before anything is computed; 4
    (``OUTPUT``) when the results cannot be written.
    """
    ns = build_parser().parse_args(argv)
    risk = None
    try:
        problem = _problem(ns)
        settings = _deadline_settings(ns)
        start = _mc_start(ns, problem) if ns.mc > 0 or settings is not None else None
        if settings is not None:
            check_deadline(problem, settings)
        out = ensure_writable(ns.out)
        plan = solve(problem)
        summary: dict = {"problem": problem.model_dump(), "grid": [plan.grid.n_r, 2,
                         plan.grid.n_theta], "sweeps": plan.stats.sweeps,
                         "converged": plan.stats.converged, "wall_time_s": plan.stats.wall_time,
                         "threads": plan.stats.threads,
                         "threading_layer": plan.stats.threading_layer,
                         "versions": package_versions()}
        print(f"solved {plan.grid.n_r} x {plan.grid.n_theta} x 2 nodes in "
              f"{plan.stats.sweeps} sweeps, {plan.stats.wall_time:.2f} s "
              f"(converged: {plan.stats.converged})")
        mc = own = None
        if settings is not None:
            risk = solve_deadline(problem, settings)
            w0 = float(risk.value_at(*start, ns.deadline))
            summary["deadline"] = {"deadline": ns.deadline, "horizon": risk.horizon,
                                   "ds": risk.ds, "layers": risk.stats.layers,
                                   "wall_time_s": risk.stats.wall_time,
                                   "memory_mb": risk.stats.memory_mb, "start": list(start),
                                   "w_start": w0}
            print(f"deadline plan: {risk.stats.layers} layers of ds = {risk.ds:.4g} s in "
                  f"{risk.stats.wall_time:.2f} s; w(start, {ns.deadline:g}) = {w0:.4f}")
        if start is not None and ns.mc > 0:
            dt = _mc_dt(ns, plan, start)
            mc = monte_carlo(plan, start, ns.mc, np.random.default_rng(ns.seed), dt, record=5)
            summary["monte_carlo"] = {"start": list(mc.start), "n_paths": ns.mc, "dt": dt,
                                      "seed": ns.seed, "mean": mc.mean,
                                      "std_error": mc.std_error, "value": mc.value}
            print(f"V(start) = {mc.value:.4f}; Monte Carlo mean of {ns.mc} paths = "
                  f"{mc.mean:.4f} +- {mc.std_error:.4f}")
            if risk is not None:
                own = monte_carlo_deadline(risk, start, ns.deadline, ns.mc,
                                           np.random.default_rng(ns.seed), dt)
                p_own, p_neutral = float(own.cdf(ns.deadline)), float(mc.cdf(ns.deadline))
                summary["deadline"]["monte_carlo"] = {
                    "n_paths": ns.mc, "dt": dt, "seed": ns.seed,
                    "p_deadline_policy": p_own, "interval_deadline_policy":
                    _interval(p_own, ns.mc), "p_expected_time_policy": p_neutral,
                    "interval_expected_time_policy": _interval(p_neutral, ns.mc)}
                print(f"P(arrive by {ns.deadline:g}): deadline policy {p_own:.4f}, "
                      f"expected-time policy {p_neutral:.4f} ({ns.mc} paths each)")
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return ExitCode.BAD_INPUT
    except OutputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return ExitCode.OUTPUT
    written: list[str] = []
    try:
        import tomli_w

        plan.save(out / "plan.nc")
        written.append("plan.nc")
        atomic_write_text(out / "problem.toml",
                          tomli_w.dumps({"planner": problem.model_dump(exclude_none=True)}))
        written.append("problem.toml")
        atomic_write_text(out / "summary.json", json.dumps(jsonable(summary), indent=2,
                                                           default=str, allow_nan=False))
        written.append("summary.json")
        if risk is not None:
            risk.save(out / "deadline.nc")
            written.append("deadline.nc")
        if not ns.no_figures:
            import matplotlib

            matplotlib.use("Agg")
            figures = {"plan.png": plan.plot(paths=mc)}
            if mc is not None:
                figures["arrival.png"] = mc.plot()
            if risk is not None:
                figures["deadline_value.png"] = risk.plot_value([ns.deadline / 2, ns.deadline],
                                                                tack=start[2])
                figures["deadline_policy.png"] = risk.plot_policy(ns.deadline, tack=start[2])
                figures["deadline_cdf.png"] = risk.plot_cdf(
                    start, baseline=mc, own=None if own is None else {ns.deadline: own})
            for name, fig in figures.items():
                with atomic_path(out / name) as tmp:
                    fig.savefig(tmp, format="png", dpi=110)
                written.append(name)
    except (OSError, RuntimeError) as exc:
        kept = ", ".join(written) or "nothing"
        print(f"error: cannot write the results in {out}: {exc}; written: {kept}",
              file=sys.stderr)
        return ExitCode.OUTPUT
    print(f"wrote {out}")
    if not plan.stats.converged:
        print(f"warning: the solver did not converge in {plan.stats.sweeps} sweeps "
              f"(last change {plan.stats.changes[-1]:.3g} >= tol {problem.solver.tol:g})",
              file=sys.stderr)
        return ExitCode.ABNORMAL
    return ExitCode.OK


if __name__ == "__main__":
    sys.exit(plan_main())
