"""Point-mass Monte Carlo of the planner's feedback policy in relative coordinates.

Euler-Maruyama on ``dr = -s cos(theta - (-1)^q u) dt``,
``dtheta = [s sin(theta - (-1)^q u) / r + a] dt + sigma dW`` with the SAME ``+a`` drift as the
solver. A switch freezes ``r`` and lets the wind evolve for ``C``: ``theta += a C +
sigma sqrt(C) Z`` (exact), time ``+= C``. The arrival time is interpolated linearly within
the step that crosses ``r = R_B``.

Randomness: one seed per path is drawn from the caller's :class:`numpy.random.Generator`;
each path reseeds the compiled generator with it, so the result does not depend on how the
paths are spread over threads.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numba
import numpy as np
from numba import njit, prange

from sailnav.errors import ConfigError
from sailnav.planner.lookup import policy_at, rule_code
from sailnav.planner.threads import configure_threading, resolve_threads

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from sailnav.planner.result import PlanResult

__all__ = ["MonteCarloResult", "monte_carlo"]


@njit(cache=True)
def _record(rec, n_rec, t, r, th, q):
    """Append the row ``(t, r, theta, tack 1|2)`` while ``rec`` has room; the new count."""
    if n_rec < rec.shape[0]:
        rec[n_rec, 0] = t
        rec[n_rec, 1] = r
        rec[n_rec, 2] = th
        rec[n_rec, 3] = q + 1
        return n_rec + 1
    return n_rec


@njit(cache=True)
def _path(seed, r, th, q, dt, t_max, ctrl, switch, r_min, dr, ang, spd, a, sigma, C, rule,
          rec):
    """Run one path; returns (time, arrived, switches, recorded rows). ``rec``: (m, 4)."""
    np.random.seed(seed)  # noqa: NPY002 (Numba per-thread generator, reseeded per path)
    t = 0.0
    n_sw = 0
    n_rec = 0
    sq_dt = np.sqrt(dt)
    sq_c = np.sqrt(C)
    while t < t_max:
        n_rec = _record(rec, n_rec, t, r, th, q)
        do_sw, k = policy_at(ctrl, switch, r_min, dr, r, th, q, rule)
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
def _batch(seeds, r0, th0, q0, dt, t_max, ctrl, switch, r_min, dr, ang, spd, a, sigma, C,
           rule, out_t, out_ok, out_sw):
    empty = np.zeros((0, 4))
    for p in prange(seeds.shape[0]):
        t, ok, n_sw, _ = _path(seeds[p], r0, th0, q0, dt, t_max, ctrl, switch, r_min, dr, ang,
                               spd, a, sigma, C, rule, empty)
        out_t[p] = t
        out_ok[p] = ok
        out_sw[p] = n_sw


@dataclass(frozen=True)
class MonteCarloResult:
    """Arrival times of simulated paths under the plan's feedback policy.

    Attributes
    ----------
    times
        Arrival time of every path (s); ``inf`` where the path had not arrived by ``t_max``.
    switches
        Number of tack switches of every path.
    start
        ``(r, theta, tack)`` of the start.
    dt, t_max
        Time step and time limit (s).
    rule
        Switch lookup rule.
    paths
        Recorded sample paths, each an array of rows ``(t, r, theta, tack)``.
    value
        The plan's value at the start, for comparison.
    """

    times: np.ndarray
    switches: np.ndarray
    start: tuple[float, float, int]
    dt: float
    t_max: float
    rule: str
    paths: tuple[np.ndarray, ...]
    value: float

    @property
    def arrived(self) -> np.ndarray:
        """Mask of the paths that reached the target."""
        return np.isfinite(self.times)

    @property
    def mean(self) -> float:
        """Sample mean of the arrival time (``inf`` if a path did not arrive)."""
        return float(np.mean(self.times))

    @property
    def std_error(self) -> float:
        """Standard error of :attr:`mean`."""
        n = self.times.size
        return float(np.std(self.times, ddof=1) / np.sqrt(n)) if n > 1 else float("nan")

    def ecdf(self) -> tuple[np.ndarray, np.ndarray]:
        """Empirical CDF: sorted arrival times and ``P(T <= t)`` at each."""
        t = np.sort(self.times)
        return t, np.arange(1, t.size + 1) / t.size

    def cdf(self, t: Any) -> np.ndarray:
        """Empirical ``P(T <= t)`` at times ``t``."""
        s = np.sort(self.times)
        return np.searchsorted(s, np.asarray(t, float), side="right") / s.size

    def plot(self, **kwargs: Any) -> Figure:
        """Histogram and empirical CDF (see :func:`sailnav.viz.planner_plots.plot_arrival`)."""
        from sailnav.viz.planner_plots import plot_arrival

        return plot_arrival(self, **kwargs)


def monte_carlo(plan: PlanResult, start: tuple[float, float, int], n_paths: int,
             rng: np.random.Generator, dt: float, *, t_max: float | None = None,
             rule: str = "majority", record: int = 0, threads: int | str = "auto"
             ) -> MonteCarloResult:
    """Simulate ``n_paths`` point-mass paths from ``start`` under the plan's policy.

    Parameters
    ----------
    plan
        A solved plan.
    start
        ``(r, theta, tack)``: distance (m), angle (rad) and tack (1 or 2).
    n_paths
        Number of paths (>= 1).
    rng
        Source of the per-path seeds.
    dt
        Euler-Maruyama time step (s).
    t_max
        Time limit per path (s); default ``10 V(start) + 20 C``.
    rule
        Switch lookup rule (see :mod:`sailnav.planner.lookup`).
    record
        Number of paths (the first ones) whose states are recorded for plotting.
    threads
        Threads for the batch: ``"auto"`` or a number.
    """
    r0, th0, tack = float(start[0]), float(start[1]), int(start[2])
    if tack not in (1, 2):
        raise ConfigError(f"key 'start': tack must be 1 or 2, got {tack}", key="start")
    if not plan.grid.r_min < r0 <= plan.grid.r_max:
        raise ConfigError(f"key 'start': r must lie in ({plan.grid.r_min:g}, "
                          f"{plan.grid.r_max:g}], got {r0:g}", key="start")
    if not np.isfinite(th0):
        raise ConfigError(f"key 'start': theta must be finite, got {th0}", key="start")
    if int(n_paths) < 1 or not (np.isfinite(dt) and dt > 0.0):
        raise ConfigError(f"key 'n_paths'/'dt': need n_paths >= 1 and a finite dt > 0, got "
                          f"{n_paths}, {dt}", key="n_paths")
    v0 = float(plan.value_at(r0, th0, tack))
    pr = plan.problem
    if t_max is None:
        if not np.isfinite(v0):
            raise ConfigError(f"key 'start': the start ({r0:g}, {th0:g}, {tack}) cannot reach "
                              "the target (V = inf); give t_max to simulate it anyway",
                              key="start")
        t_max = 10.0 * v0 + 20.0 * pr.tack_time
    if not (np.isfinite(t_max) and t_max > 0.0):
        raise ConfigError(f"key 't_max': must be finite and > 0, got {t_max}", key="t_max")
    n_rec = min(int(record), int(n_paths)) * (t_max / dt + 2) * 32 / 1e6
    if n_rec > pr.solver.max_memory_mb:
        raise ConfigError(f"key 'record': recording {min(record, n_paths)} paths of up to "
                          f"{t_max / dt:.3g} steps needs about {n_rec:.0f} MB, above "
                          f"solver.max_memory_mb = {pr.solver.max_memory_mb:g} MB; raise dt or "
                          "record fewer paths", key="record")
    code = rule_code(rule)
    seeds = rng.integers(0, 2**32 - 1, size=n_paths, dtype=np.uint64).astype(np.int64)
    args = (r0, th0, tack - 1, float(dt), float(t_max), plan.control, plan.switch.view(np.int8),
            plan.grid.r_min, plan.grid.dr, plan.controls.angle, plan.controls.speed,
            float(pr.drift), float(pr.volatility), float(pr.tack_time), code)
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
    for p in range(min(record, n_paths)):
        rec = np.zeros((n_max, 4))
        _, _, _, n = _path(seeds[p], *args, rec)
        paths.append(rec[:n].copy())
    return MonteCarloResult(out_t, out_sw, (r0, th0, tack), float(dt), float(t_max), rule,
                            tuple(paths), v0)
