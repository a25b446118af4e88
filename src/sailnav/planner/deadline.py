"""The risk-aware planner: the largest probability of arriving within a time ``s``, for all ``s``.

``w(r, theta, q, s)`` (Wang, Patnaik, Somalwar, Wu and Vladimirsky; see ``docs/planner.md``,
"Deadline planner") is marched explicitly in the remaining time ``s = k ds``::

    w_steer  = max_u 1/2 sum_pm w(foot_u, theta_u +- sigma sqrt(ds), q, s - ds)
    w_switch = sum_m omega_m w(r, theta + a C + sigma sqrt(2 C) x_m, 3 - q, s - C)   (s > C)
    w        = max(w_steer, w_switch),  w = 1 in the target, 0 at s = 0 outside it,

and ``w = 0`` where ``(r - R_B) / s_max > s`` (not even the fastest straight line arrives). The
problem object, grid, polar and Gauss-Hermite switch are those of the expected-time planner
(:func:`sailnav.planner.solve`); the deadline settings are the horizon ``S`` (the largest
``s``), the step ``ds`` and how many ``s`` layers of ``w`` are kept.
"""

from __future__ import annotations

import math
import time
from typing import Literal

import numba
import numpy as np
from pydantic import Field

from sailnav.errors import ConfigError, validate_mapping
from sailnav.model.polar import Polar
from sailnav.planner import deadline_kernels as dk
from sailnav.planner.controls import ControlSet
from sailnav.planner.deadline_result import DeadlineResult, DeadlineStats
from sailnav.planner.grid import Grid
from sailnav.planner.problem import MAX_TIME, PlannerProblem
from sailnav.planner.solver import _controls, check_drift, gauss_hermite_shifts
from sailnav.planner.threads import configure_threading, resolve_threads, threading_layer
from sailnav.schema import Strict

__all__ = ["MAX_LAYERS", "DeadlineSettings", "check_deadline", "estimate_deadline_memory",
           "hull_controls", "solve_deadline"]

MAX_LAYERS = 1_000_000
"""Largest number of ``s`` layers (``horizon / ds``)."""


class DeadlineSettings(Strict):
    """The ``s`` axis of the deadline planner."""

    horizon: float = Field(gt=0.0, le=MAX_TIME, description="S: the largest remaining time "
                           "(s) for which w is computed, in (0, 1e6]")
    ds: Literal["auto"] | float = Field("auto", description="step of the remaining time (s): "
                                        "'auto' (1.5 dr / s_max, the shortest move of the "
                                        "expected-time scheme, at most tack_time) or a "
                                        "number in (0, tack_time]; rounded down so that the "
                                        "horizon is a whole number of steps")
    hull: bool = Field(True, description="steer only with the controls whose velocity is a "
                       "vertex of the convex hull of both tacks' velocity sets (to first "
                       "order in ds no other control is ever optimal)")
    store_every: int = Field(1, ge=1, le=MAX_LAYERS, description="keep w on every n-th s "
                             "layer (and the last); the policy is kept on every layer")

    @classmethod
    def from_mapping(cls, data: dict, source: str = "<deadline settings>") -> DeadlineSettings:
        """Validate a mapping; errors are :class:`~sailnav.errors.ConfigError` naming keys."""
        return validate_mapping(cls, data, source)


def hull_controls(controls: ControlSet) -> ControlSet:
    """The controls whose velocity is a vertex of the convex hull of both tacks' velocities.

    The hull is taken over ``s(u) (cos u, +-sin u)`` and the origin (the boat at rest); the
    steering step maximises ``w`` at ``x + ds v(u)``, to first order a linear function of
    ``v``, whose maximum over the velocity set lies on a vertex of its hull.
    """
    from scipy.spatial import ConvexHull, QhullError

    a, s = controls.angle, controls.speed
    pts = np.concatenate([np.c_[s * np.cos(a), s * np.sin(a)],
                          np.c_[s * np.cos(a), -s * np.sin(a)], [[0.0, 0.0]]])
    try:
        vertices = set(ConvexHull(pts).vertices.tolist())
    except (QhullError, ValueError):  # a degenerate set (e.g. one control): keep every one
        return controls
    n = a.size
    keep = np.array([k in vertices or k + n in vertices for k in range(n)])
    return ControlSet(a[keep].copy(), s[keep].copy(), controls.table_angle,
                      controls.table_speed)


def _step(problem: PlannerProblem, settings: DeadlineSettings, dr: float, s_max: float
          ) -> tuple[float, int]:
    C = float(problem.tack_time)
    if settings.ds == "auto":
        want = min(1.5 * dr / s_max, C)
    else:
        want = float(settings.ds)
        if not (math.isfinite(want) and 0.0 < want <= C):
            raise ConfigError(f"key 'ds': the step of the remaining time must lie in (0, "
                              f"tack_time] = (0, {C:g}] s (a switch reads the layer C "
                              f"earlier), got {want:g}", key="ds")
    n = math.ceil(settings.horizon / want - 1e-9)
    if n > MAX_LAYERS:
        raise ConfigError(f"key 'horizon': {settings.horizon:g} s in steps of {want:.4g} s are "
                          f"{n} layers, above {MAX_LAYERS}; shorten the horizon or raise ds",
                          key="horizon")
    return settings.horizon / n, n


def estimate_deadline_memory(grid: Grid, n_controls: int, n_layers: int, store_every: int,
                             ) -> float:
    """Memory (MB) of a deadline solve: policy per layer, stored w, foot points, work layers."""
    nodes = grid.n_nodes
    ctrl_bytes = 1 if n_controls < 127 else 2
    n_store = n_layers // store_every + 2
    return (nodes * (n_layers + 1) * (ctrl_bytes + 1) + nodes * n_store * 4
            + nodes * n_controls * 10 + nodes * 8 * 4) / 1.0e6


def check_deadline(problem: PlannerProblem, settings: DeadlineSettings,
                   polar: Polar | None = None) -> tuple[ControlSet, Grid, float, int, float]:
    """Check a deadline solve without computing it: controls, grid, ``ds``, layers, memory (MB).

    Raises
    ------
    ConfigError
        For a bad polar, a step above ``tack_time``, too many layers or a memory estimate
        above ``solver.max_memory_mb``.
    """
    controls = _controls(problem, polar)
    if settings.hull:
        controls = hull_controls(controls)
    grid = Grid.from_spacing(problem.target_radius, problem.r_max, problem.grid.dr,
                             problem.grid.dtheta)
    check_drift(problem, controls, grid.dr)
    ds, n_s = _step(problem, settings, grid.dr, controls.max_speed)
    n_u = controls.speed.size
    mb = estimate_deadline_memory(grid, n_u, n_s, settings.store_every)
    limit = problem.solver.max_memory_mb
    if mb > limit:
        raise ConfigError(
            f"key 'horizon': {n_s} layers of {grid.n_r} x {grid.n_theta} x 2 nodes need about "
            f"{mb:.0f} MB, above solver.max_memory_mb = {limit:g} MB; shorten the horizon, "
            "raise ds or store_every, coarsen the grid or raise the limit", key="horizon")
    return controls, grid, ds, n_s, mb


def solve_deadline(problem: PlannerProblem, settings: DeadlineSettings | float,
                   polar: Polar | None = None) -> DeadlineResult:
    """Compute ``w`` on ``(r, theta, tack, s)`` for ``s`` up to the horizon, and its policy.

    Parameters
    ----------
    problem
        The planner problem (the same object :func:`sailnav.planner.solve` takes); its
        ``solver.max_memory_mb`` bounds the memory, its ``solver.gauss_hermite`` the switch
        quadrature and ``solver.threads`` the threads.
    settings
        :class:`DeadlineSettings`, or just the horizon ``S`` (s).
    polar
        The boat's polar, as for :func:`sailnav.planner.solve`.

    Returns
    -------
    DeadlineResult
        ``w`` on the kept layers, the policy on every layer, grid, controls and settings.

    Raises
    ------
    ConfigError
        For a bad polar, step, horizon or a solve above the memory limit, before computing.
    """
    if not isinstance(problem, PlannerProblem):
        raise ConfigError(f"solve_deadline() needs a PlannerProblem, got "
                          f"{type(problem).__name__}")
    if not isinstance(settings, DeadlineSettings):
        settings = DeadlineSettings.from_mapping({"horizon": settings})
    controls, grid, ds, n_s, mb = check_deadline(problem, settings, polar)
    n_u = controls.speed.size
    a, sigma, C = float(problem.drift), float(problem.volatility), float(problem.tack_time)
    gh_k, gh_f, gh_w = gauss_hermite_shifts(problem.solver.gauss_hermite, a, sigma, C,
                                            grid.dtheta)

    configure_threading()
    n_threads = resolve_threads(problem.solver.threads)
    previous = numba.get_num_threads()
    numba.set_num_threads(n_threads)
    t0 = time.perf_counter()
    try:
        shape4 = (*grid.shape, n_u)
        foot_i = np.empty(shape4, dtype=np.int16)
        foot_f = np.empty(shape4, dtype=np.float32)
        foot_p = np.empty(shape4, dtype=np.float32)
        dk.feet(grid.r_min, grid.dr, grid.n_r, grid.n_theta, np.cos(controls.angle),
                np.sin(controls.angle), controls.speed, ds, a, foot_i, foot_f, foot_p)
        cdtype = np.int8 if n_u < 127 else np.int16
        fallback = np.empty(grid.shape, dtype=cdtype)
        dk.greedy(foot_i, foot_f, fallback)
        ctrl = np.empty((n_s + 1, *grid.shape), dtype=cdtype)
        switch = np.zeros((n_s + 1, *grid.shape), dtype=np.int8)
        ctrl[0] = fallback
        kept = list(range(0, n_s + 1, settings.store_every))
        if kept[-1] != n_s:
            kept.append(n_s)
        slot = {k: m for m, k in enumerate(kept)}
        value = np.zeros((len(kept), *grid.shape), dtype=np.float32)
        value[:, 0] = 1.0
        c_steps = C / ds
        n_ring = int(math.ceil(c_steps)) + 2
        ring = np.zeros((n_ring, *grid.shape))
        ring[:, 0] = 1.0
        prev = np.zeros((grid.n_r, 2, grid.n_theta + 1), dtype=np.float32)
        dp = sigma * math.sqrt(ds) / grid.dtheta
        row_lo = np.zeros((grid.n_r, 2))
        row_hi = np.zeros((grid.n_r, 2))
        dr_s = controls.max_speed * ds / grid.dr  # rows the cone grows by per layer
        span = int(math.ceil(dr_s)) + 1
        for k in range(1, n_s + 1):
            last = ring[(k - 1) % n_ring]
            reach = min(grid.n_r - 1, int(math.floor(k * dr_s + 1e-9)))
            n_read = min(grid.n_r, reach + int(math.ceil(dr_s)) + 3)
            dk.smooth(last, prev, dp, n_read, row_lo, row_hi)
            x = k - c_steps
            allow = x > 1e-9
            lo = int(math.floor(x + 1e-9)) if allow else 0
            beta = x - lo if allow else 0.0
            if beta < 1e-9:
                beta = 0.0
            hi = lo if beta == 0.0 else lo + 1
            cur = ring[k % n_ring]
            dk.step_layer(prev, cur, ctrl[k], switch[k], foot_i, foot_f, foot_p,
                          ring[lo % n_ring], ring[hi % n_ring], beta, allow, gh_k, gh_f,
                          gh_w, reach + 1, row_lo, row_hi, span, fallback)
            ctrl[k, 0] = fallback[0]
            if k in slot:
                value[slot[k]] = cur
    finally:
        wall = time.perf_counter() - t0
        numba.set_num_threads(previous)
    stats = DeadlineStats(layers=n_s, ds=ds, wall_time=wall, threads=n_threads,
                          threading_layer=threading_layer(), memory_mb=mb)
    return DeadlineResult(problem=problem, settings=settings, grid=grid, controls=controls,
                          value=value, value_layers=np.asarray(kept, dtype=np.int64),
                          control=ctrl, switch=switch, stats=stats)
