"""Point-mass Monte Carlo of the deadline policy (the same model as :mod:`montecarlo`).

Every path starts with ``deadline`` seconds to go and steers with the policy of its remaining
time (:mod:`sailnav.planner.deadline_lookup`). The arrival times are returned as a
:class:`~sailnav.planner.montecarlo.MonteCarloResult` whose ``value`` is ``w`` at the start
for the deadline, so ``mc.cdf(deadline)`` is the estimate of that probability.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numba
import numpy as np
from numba import njit, prange

from sailnav.errors import ConfigError
from sailnav.planner.deadline_lookup import policy_in_time
from sailnav.planner.lookup import rule_code
from sailnav.planner.montecarlo import MonteCarloResult, _record
from sailnav.planner.threads import configure_threading, resolve_threads

if TYPE_CHECKING:
    from sailnav.planner.deadline_result import DeadlineResult

__all__ = ["monte_carlo_deadline"]


@njit(cache=True)
def _path(seed, r, th, q, deadline, dt, t_max, ctrl, switch, ds, r_min, dr, ang, spd, a,
          sigma, C, rule, rec):
    """Run one path; returns (time, arrived, switches, recorded rows)."""
    np.random.seed(seed)  # noqa: NPY002 (Numba per-thread generator, reseeded per path)
    t = 0.0
    n_sw = 0
    n_rec = 0
    sq_dt = np.sqrt(dt)
    sq_c = np.sqrt(C)
    while t < t_max:
        n_rec = _record(rec, n_rec, t, r, th, q)
        do_sw, k = policy_in_time(ctrl, switch, ds, deadline - t, r_min, dr, r, th, q, rule)
        if do_sw:
            th += a * C + sigma * sq_c * np.random.standard_normal()  # noqa: NPY002
            t += C
            q = 1 - q
            n_sw += 1
            continue
        sg = -1.0 if q == 0 else 1.0
        s = spd[k]
        d = th - sg * ang[k]
        r_new = r - s * np.cos(d) * dt
        if r_new <= r_min:
            t += dt * (r - r_min) / (r - r_new)
            return t, True, n_sw, _record(rec, n_rec, t, r_min, th, q)
        th += (s * np.sin(d) / r + a) * dt
        if sigma > 0.0:
            th += sigma * sq_dt * np.random.standard_normal()  # noqa: NPY002
        r = r_new
        t += dt
    return t, False, n_sw, n_rec


@njit(cache=True, parallel=True)
def _batch(seeds, r0, th0, q0, deadline, dt, t_max, ctrl, switch, ds, r_min, dr, ang, spd, a,
           sigma, C, rule, out_t, out_ok, out_sw):
    empty = np.zeros((0, 4))
    for p in prange(seeds.shape[0]):
        t, ok, n_sw, _ = _path(seeds[p], r0, th0, q0, deadline, dt, t_max, ctrl, switch, ds,
                               r_min, dr, ang, spd, a, sigma, C, rule, empty)
        out_t[p] = t
        out_ok[p] = ok
        out_sw[p] = n_sw


def monte_carlo_deadline(result: DeadlineResult, start: tuple[float, float, int],
                         deadline: float, n_paths: int, rng: np.random.Generator, dt: float,
                         *, t_max: float | None = None, rule: str = "majority",
                         record: int = 0, threads: int | str = "auto") -> MonteCarloResult:
    """Simulate ``n_paths`` point-mass paths from ``start`` under the deadline policy.

    Parameters
    ----------
    result
        A solved deadline plan.
    start
        ``(r, theta, tack)``.
    deadline
        Time to go at the start (s), in ``(0, horizon]``.
    n_paths, rng, dt, rule, record, threads
        As in :func:`sailnav.planner.monte_carlo`.
    t_max
        Time limit per path (s); default ``4 deadline + 20 C``.
    """
    r0, th0, tack = float(start[0]), float(start[1]), int(start[2])
    if tack not in (1, 2):
        raise ConfigError(f"key 'start': tack must be 1 or 2, got {tack}", key="start")
    if not result.grid.r_min < r0 <= result.grid.r_max:
        raise ConfigError(f"key 'start': r must lie in ({result.grid.r_min:g}, "
                          f"{result.grid.r_max:g}], got {r0:g}", key="start")
    if not np.isfinite(th0):
        raise ConfigError(f"key 'start': theta must be finite, got {th0}", key="start")
    if not (np.isfinite(deadline) and 0.0 < deadline <= result.horizon * (1 + 1e-9)):
        raise ConfigError(f"key 'deadline': must lie in (0, horizon] = (0, "
                          f"{result.horizon:g}] s, got {deadline}", key="deadline")
    if int(n_paths) < 1 or not (np.isfinite(dt) and dt > 0.0):
        raise ConfigError(f"key 'n_paths'/'dt': need n_paths >= 1 and a finite dt > 0, got "
                          f"{n_paths}, {dt}", key="n_paths")
    pr = result.problem
    if t_max is None:
        t_max = 4.0 * deadline + 20.0 * pr.tack_time
    if not (np.isfinite(t_max) and t_max > 0.0):
        raise ConfigError(f"key 't_max': must be finite and > 0, got {t_max}", key="t_max")
    code = rule_code(rule)
    seeds = rng.integers(0, 2**32 - 1, size=n_paths, dtype=np.uint64).astype(np.int64)
    args = (r0, th0, tack - 1, float(deadline), float(dt), float(t_max), result.control,
            result.switch, result.ds, result.grid.r_min, result.grid.dr,
            result.controls.angle, result.controls.speed, float(pr.drift),
            float(pr.volatility), float(pr.tack_time), code)
    out_t = np.empty(n_paths)
    out_ok = np.zeros(n_paths, dtype=np.bool_)
    out_sw = np.zeros(n_paths, dtype=np.int64)
    configure_threading()
    previous = numba.get_num_threads()
    numba.set_num_threads(resolve_threads(threads))
    try:
        _batch(seeds, *args, out_t, out_ok, out_sw)
    finally:
        numba.set_num_threads(previous)
    out_t[~out_ok] = np.inf
    paths = []
    n_max = int(t_max / dt) + 2
    for p in range(min(int(record), int(n_paths))):
        rec = np.zeros((n_max, 4))
        _, _, _, n = _path(seeds[p], *args, rec)
        paths.append(rec[:n].copy())
    w0 = float(result.value_at(r0, th0, tack, deadline))
    return MonteCarloResult(out_t, out_sw, (r0, th0, tack), float(dt), float(t_max), rule,
                            tuple(paths), w0)
