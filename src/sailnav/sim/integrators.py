"""Integrators of the yacht model with inputs held over a control interval.

:class:`RK4Integrator` takes fixed RK4 sub-steps inside each interval, evaluating wind and
disturbance at every stage time; one compiled CasADi call per interval (``mapaccum`` over
the sub-steps) keeps Python overhead out of the loop. :func:`integrate_adaptive` is the
reference integrator (SciPy ``solve_ivp``, tight tolerances) used for validation.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.integrate import solve_ivp

from sailnav.control.buffered import BufferedFunction
from sailnav.model.yacht import YachtModel

__all__ = ["Disturbance", "RK4Integrator", "WindSampler", "integrate_adaptive"]

WindSampler = Callable[[np.ndarray], np.ndarray]
"""Maps times (n,) to wind ``[V_tw, alpha_tw]`` of shape (n, 2)."""
Disturbance = Callable[[np.ndarray], np.ndarray]
"""Maps times (n,) to generalized forces of shape (n, 4)."""


def _zero_disturbance(t: np.ndarray) -> np.ndarray:
    return np.zeros((np.size(t), 4))


class RK4Integrator:
    """Fixed-step RK4 over control intervals.

    Parameters
    ----------
    model
        The yacht model (its ``rk4`` step function is used).
    dt
        Internal step (s). An interval of length ``T`` takes ``ceil(T / dt)`` equal sub-steps.
    """

    def __init__(self, model: YachtModel, dt: float = 0.05):
        if not dt > 0:
            raise ValueError(f"internal step dt must be > 0, got {dt}")
        self.model = model
        self.dt = float(dt)
        self._interval_functions: dict[int, BufferedFunction] = {}

    def _interval_function(self, n_sub: int) -> BufferedFunction:
        f = self._interval_functions.get(n_sub)
        if f is None:
            f = self._interval_functions[n_sub] = BufferedFunction(
                self.model.rk4.mapaccum("yacht_interval", n_sub))
        return f

    def n_substeps(self, duration: float) -> int:
        """Number of equal sub-steps used for an interval of length ``duration``."""
        return max(1, int(np.ceil(duration / self.dt - 1e-9)))

    def stage_times(self, t0: float, duration: float) -> np.ndarray:
        """Times of the (start, middle, end) stages of every sub-step, shape (n_sub, 3)."""
        n = self.n_substeps(duration)
        h = duration / n
        starts = t0 + h * np.arange(n)
        return starts[:, None] + h * np.array([0.0, 0.5, 1.0])[None, :]

    def advance(self, x0: np.ndarray, u: np.ndarray, t0: float, duration: float,
                wind: WindSampler, disturbance: Disturbance | None = None) -> np.ndarray:
        """Integrate one interval with the input held; returns the states after each sub-step.

        Returns
        -------
        numpy.ndarray
            Shape (n_sub, 8): the state at the end of every sub-step (the last row is the
            state at ``t0 + duration``).
        """
        n = self.n_substeps(duration)
        h = duration / n
        ts = self.stage_times(t0, duration).ravel()
        w = np.asarray(wind(ts), dtype=float).reshape(n * 3, 2).T  # (2, 3n)
        dist = disturbance or _zero_disturbance
        d = np.asarray(dist(ts), dtype=float).reshape(n * 3, 4).T  # (4, 3n)
        f = self._interval_function(n)
        u = self.model.pad_inputs(u)
        # the mapped step takes the input of every sub-step: the held input n times
        xs = f(x0, np.tile(u, n), w, d, h)
        return xs.T


def integrate_adaptive(model: YachtModel, x0: np.ndarray, u_of_interval: np.ndarray,
                       t_grid: np.ndarray, wind: WindSampler,
                       disturbance: Disturbance | None = None, rtol: float = 1e-10,
                       atol: float = 1e-10, method: str = "DOP853") -> np.ndarray:
    """Reference solution with SciPy's adaptive integrator (inputs piecewise constant).

    Parameters
    ----------
    model
        The yacht model.
    x0
        Initial state.
    u_of_interval
        Inputs, shape (len(t_grid) - 1, nu): held on ``[t_grid[k], t_grid[k+1])``.
    t_grid
        Interval boundaries (s).
    wind, disturbance
        As for :meth:`RK4Integrator.advance`.

    Returns
    -------
    numpy.ndarray
        States at ``t_grid``, shape (len(t_grid), 8).
    """
    f = model.f
    dist = disturbance or _zero_disturbance
    out = [np.asarray(x0, dtype=float)]
    x = out[0]
    for k in range(len(t_grid) - 1):
        u = model.pad_inputs(u_of_interval[k])

        def rhs(t: float, y: np.ndarray, u: np.ndarray = u) -> np.ndarray:
            tt = np.array([t])
            return np.asarray(f(y, u, wind(tt)[0], dist(tt)[0])).ravel()

        sol = solve_ivp(rhs, (t_grid[k], t_grid[k + 1]), x, method=method, rtol=rtol,
                        atol=atol)
        x = sol.y[:, -1]
        out.append(x)
    return np.array(out)
