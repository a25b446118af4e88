"""Solve the planner's quasi-variational inequality by Gauss-Seidel sweeps.

``V(r, theta, q) = min( min_u [steering candidate], C + E[V(r, theta', 3 - q)] )``, ``V = 0`` in
the target, with ``theta' ~ N(theta + a C, sigma^2 C)`` by Gauss-Hermite quadrature. See
:mod:`sailnav.planner.kernels` for the sweeps and ``docs/planner.md`` for the decisions.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numba
import numpy as np

from sailnav.errors import ConfigError
from sailnav.model.polar import Polar
from sailnav.planner import kernels
from sailnav.planner.controls import ControlSet, load_polar
from sailnav.planner.grid import Grid
from sailnav.planner.problem import GIVEN_POLAR, PlannerProblem
from sailnav.planner.result import PlanResult, SolveStats
from sailnav.planner.threads import configure_threading, resolve_threads, threading_layer

__all__ = ["MAX_TURN_PER_MOVE", "check_drift", "compile_kernels", "gauss_hermite_shifts",
           "solve"]

MAX_TURN_PER_MOVE = np.pi / 8.0
"""Largest turn of the wind direction (rad) during the shortest move of the scheme.

A semi-Lagrangian move goes straight for ``tau >= 1.5 dr / s_max`` seconds while the line of
sight turns by ``a tau`` from the drift; the move's foot point assumes the angle off the wind
stays close to the chosen control. With ``|a| 1.5 dr / s_max`` a sizeable fraction of pi the
discrete problem no longer approximates the continuous one (the value comes out far below the
Monte Carlo mean: 29 s against 106 s at ``a = 1e6`` on the reference grid). Hence
``|a| <= MAX_TURN_PER_MOVE s_max / (1.5 dr)``: at most 22.5 deg per move."""


def gauss_hermite_shifts(n: int, drift: float, volatility: float, tack_time: float,
                         dtheta: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Angle shifts of the switch operator as whole cells, cell fractions and weights.

    ``E[f(theta')] ~ sum_m w_m f(theta + a C + sqrt(2 C) sigma x_m)`` with the ``n``-point
    Gauss-Hermite nodes ``x_m`` and weights ``w_m`` (normalised to sum 1); for 3 points
    ``x = 0, +-sqrt(3/2)`` and ``w = 2/3, 1/6, 1/6``. With ``sigma = 0`` one point suffices.
    """
    if volatility == 0.0:
        x, w = np.zeros(1), np.ones(1)
    else:
        x, w = np.polynomial.hermite.hermgauss(n)
        w = w / np.sqrt(np.pi)
    shift = (drift * tack_time + np.sqrt(2.0 * tack_time) * volatility * x) / dtheta
    whole = np.floor(shift)
    return whole.astype(np.int64), shift - whole, w.astype(float)


def check_drift(problem: PlannerProblem, controls: ControlSet, dr: float) -> None:
    """Refuse a drift that turns the wind more than :data:`MAX_TURN_PER_MOVE` per move.

    Raises
    ------
    ConfigError
        Naming the key ``drift`` and the allowed range on this grid and polar.
    """
    limit = MAX_TURN_PER_MOVE * controls.max_speed / (1.5 * dr)
    a = float(problem.drift)
    tau = 1.5 * dr / controls.max_speed
    if not abs(a) <= limit:
        raise ConfigError(
            f"key 'drift': |a| = {abs(a):g} rad/s turns the wind by {abs(a) * tau:.3g} rad "
            f"during the shortest move of the scheme (1.5 dr / s_max = {tau:.3g} s); allowed "
            f"|a| <= {limit:.4g} rad/s (a turn of at most pi/8 per move); refine grid.dr to "
            "allow a larger drift", key="drift")


def _controls(problem: PlannerProblem, polar: Polar | None) -> ControlSet:
    ps = problem.polar
    if polar is None:
        if ps.source == GIVEN_POLAR:
            raise ConfigError(f"key 'polar.source': {GIVEN_POLAR!r} needs the polar passed to "
                              "solve(polar=...)", key="polar.source")
        polar = load_polar(ps.source, ps.speed_unit, ps.tws_unit)
    return ControlSet.from_polar(polar, ps.wind_speed, problem.grid.controls, ps.max_speed)


def solve(problem: PlannerProblem, polar: Polar | None = None, *,
          progress: Callable[[int, float], None] | None = None) -> PlanResult:
    """Compute the value function and the feedback policy of a planner problem.

    Parameters
    ----------
    problem
        Validated settings (:class:`~sailnav.planner.problem.PlannerProblem`).
    polar
        The boat's polar (speeds in m/s), e.g. the yacht model's own; overrides
        ``problem.polar.source`` (``wind_speed`` and ``max_speed`` still apply).
    progress
        Called after every sweep with ``(sweep, largest change)``.

    Returns
    -------
    PlanResult
        Value, policy, grid, controls, settings and solver statistics.

    Raises
    ------
    ConfigError
        For a bad polar; the settings themselves were validated when ``problem`` was built.
    """
    if not isinstance(problem, PlannerProblem):
        raise ConfigError(f"solve() needs a PlannerProblem, got {type(problem).__name__}")
    controls = _controls(problem, polar)
    grid = Grid.from_spacing(problem.target_radius, problem.r_max, problem.grid.dr,
                             problem.grid.dtheta)
    check_drift(problem, controls, grid.dr)
    sv = problem.solver
    a, sigma, C = float(problem.drift), float(problem.volatility), float(problem.tack_time)
    gh_k, gh_f, gh_w = gauss_hermite_shifts(sv.gauss_hermite, a, sigma, C, grid.dtheta)

    configure_threading()
    n_threads = resolve_threads(sv.threads)
    V = np.full(grid.shape, kernels.BIG)
    V[0] = 0.0
    ctrl = np.full(grid.shape, -1, dtype=np.int16)
    switch = np.zeros(grid.shape, dtype=np.int8)
    bufs = [np.zeros((2, grid.n_theta + k)) for k in (0, 0, 1, 1)]
    cos_u, sin_u = np.cos(controls.angle), np.sin(controls.angle)
    args = (grid.r_min, grid.dr, cos_u, sin_u, controls.speed, a, sigma, C, gh_k, gh_f, gh_w)

    dirty = np.full(grid.n_r, kernels.BIG)
    dirty[0] = 0.0
    changes: list[float] = []
    row_updates = 0
    previous = numba.get_num_threads()
    numba.set_num_threads(n_threads)
    t0 = time.perf_counter()
    try:
        for sweep in range(1, sv.max_sweeps + 1):
            forward = sv.sweep_order == "forward" or sweep % 2 == 1
            if sv.step == "rowwise":
                change, rows = kernels.sweep_rowwise(V, ctrl, switch, *args, *bufs,
                                                     int(sv.switch_iterations), forward,
                                                     sv.foot == "exact", dirty, sv.tol)
            else:
                change, rows = kernels.sweep_standard(V, ctrl, switch, *args, forward, dirty,
                                                      sv.tol)
            row_updates += rows
            changes.append(float(change))
            if progress is not None:
                progress(sweep, float(change))
            if not np.isfinite(change) or change < sv.tol:
                break
    finally:
        wall = time.perf_counter() - t0
        numba.set_num_threads(previous)
    V[V >= kernels.BIG / 2] = np.inf
    converged = bool(np.isfinite(changes[-1]) and changes[-1] < sv.tol
                     and not np.any(np.isnan(V)))
    stats = SolveStats(sweeps=len(changes), converged=converged,
                       changes=tuple(changes), row_updates=row_updates / (grid.n_r - 1),
                       wall_time=wall, threads=n_threads,
                       threading_layer=threading_layer())
    return PlanResult(problem=problem, grid=grid, controls=controls, value=V, control=ctrl,
                      switch=switch.astype(bool), stats=stats)


def compile_kernels() -> None:
    """Compile (or load from the on-disk cache) every planner kernel on a tiny problem."""
    from sailnav.planner.deadline import solve_deadline
    from sailnav.planner.montecarlo import monte_carlo
    from sailnav.planner.reference import compile_reference_kernels

    for step in ("rowwise", "standard"):
        p = PlannerProblem.reference(g=1, volatility=0.1, step=step).with_changes(r_max=0.3)
        plan = solve(p)
    monte_carlo(plan, (0.25, 0.0, 1), n_paths=2, rng=np.random.default_rng(0), dt=0.05)
    plan.value_at(0.2, 0.0, 1)
    plan.policy_at(0.2, 0.0, 1)
    compile_reference_kernels(plan)
    solve_deadline(PlannerProblem.reference(g=1, volatility=0.1).with_changes(r_max=0.3), 1.0)
