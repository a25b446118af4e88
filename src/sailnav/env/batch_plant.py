"""Several boats of one model over a control interval in one mapped CasADi call.

:class:`BatchPlant` is :class:`sailnav.env.plant.StepPlant` for ``n`` boats at once: the
same interval function (:func:`sailnav.env.plant.interval_function`, the model's own
``rk4`` ``mapaccum``-ed over the sub-steps), mapped over the boats with
``casadi.Function.map`` and called through one buffer bound to NumPy arrays, so every boat
is integrated by the same compiled code as the single environment's plant, bit for bit.
The limits are checked for all boats at once: first a screen that can only pass boats
clear of every limit (:func:`~sailnav.env.kernels.clear_of_limits_rows`, with the bounds of
:func:`screen_thresholds`), then, for a boat it does not pass,
:func:`sailnav.env.plant.within_limits` (the single plant's fast check), and for a boat
that fails that, sub-step by sub-step as the single plant does. The screen is
conservative, so the outcome is the single plant's whichever check decides.
"""

from __future__ import annotations

import numpy as np

from sailnav.env.kernels import clear_of_limits_rows, plant_arguments
from sailnav.env.plant import first_violation, interval_function, within_limits
from sailnav.model.yacht import YachtModel
from sailnav.sim.simulate import Limits, Status

__all__ = ["BatchPlant", "screen_thresholds"]

_MARGIN = 1e-9
"""The screen's relative margin below each limit (far above rounding)."""


def screen_thresholds(limits: Limits) -> tuple[np.ndarray, np.ndarray]:
    """The screen's bounds: on the per-boat maxima of ``|x|`` (8,), and on (distance, speed).

    Each limit of :meth:`sailnav.sim.simulate.Limits.check` lowered by the relative margin
    :data:`_MARGIN`; the rates and the heel in radians; a state without a limit bounded by
    the largest finite float (an infinite or NaN state never passes). The screen
    (:func:`~sailnav.env.kernels.clear_of_limits_rows`) compares the speed and the distance
    as the ``hypot`` of the maxima of their components, which bounds every sub-step's: a
    boat that passes is within the limits by :func:`~sailnav.env.plant.within_limits` too;
    one that does not may still be, and is checked by it.
    """
    big = np.finfo(float).max
    keep = 1.0 - _MARGIN
    rate = np.deg2rad(limits.max_rate_deg_s) * keep
    thr = np.array([big, big, np.deg2rad(limits.max_heel_deg) * keep, big, big, big,
                    rate, rate])
    thr2 = np.array([limits.max_radius * keep, limits.max_speed * keep])
    return thr, thr2


class BatchPlant:
    """``n`` boats of one model over control intervals of a fixed length.

    Parameters
    ----------
    model
        The boats' model (one model for all; a plant drawn per episode cannot be batched).
    dt
        Internal RK4 step (s); an interval takes ``ceil(dt_control / dt)`` equal sub-steps.
    dt_control
        The control interval (s).
    limits
        Termination limits, checked at every sub-step.
    n
        Number of boats.
    compiled
        Map the compiled interval function (else the CasADi virtual machine runs it).
    """

    def __init__(self, model: YachtModel, dt: float, dt_control: float, limits: Limits,
                 n: int, compiled: bool = True):
        self.model, self.limits, self.dt_control, self.n = model, limits, float(dt_control), n
        self.n_sub = max(1, int(np.ceil(dt_control / dt - 1e-9)))
        self.h = self.dt_control / self.n_sub
        single, self.mode = interval_function(model, self.n_sub, compiled)
        self.function = single.map(n, "serial")
        nx, nu = model.nx, model.nu
        n_par = single.size1_in(0)
        # column i of the mapped function's (n_par x n) input is row i of this C-order array
        self._arg = np.zeros((n, n_par))
        self._arg[:, -1] = self.h
        self._res = np.zeros((n, self.n_sub, nx))
        self._buf, self._eval = self.function.buffer()
        self._buf.set_arg(0, memoryview(self._arg))
        self._buf.set_res(0, memoryview(self._res))
        self.forcing_size = n_par - 1 - (nx + nu)
        self._thr, self._thr2 = screen_thresholds(limits)
        self._ok = np.empty(n, dtype=bool)

    def advance(self, x: np.ndarray, u: np.ndarray, forcing: np.ndarray, k: np.ndarray,
                last: int) -> tuple[np.ndarray, list[tuple[int, Status, str, float]]]:
        """Advance every boat over its interval ``k[i]`` with its input ``u[i]`` held.

        Parameters
        ----------
        x, u
            States (n, 8) and inputs (n, 2).
        forcing
            (n, n_intervals + 1, forcing_size): every boat's whole :attr:`StepPlant.forcing`
            (the wind and wave force at the stage times of each interval); boat ``i`` takes
            its row ``min(k[i], last)``, gathered by a compiled loop
            (:func:`~sailnav.env.kernels.plant_arguments`).
        k
            (n,) interval indices (the start times are ``k dt_control``).
        last
            The last interval with a forcing row.

        Returns
        -------
        x_next, stops
            The states at the end of the interval, (n, 8), a new array; for a boat that
            violated a limit, the last state within every limit. ``stops`` lists
            ``(i, status, message, t_stop)`` for those boats.
        """
        plant_arguments(x, u, forcing, k, last, self._arg)
        self._eval()
        xs = self._res
        x_next = xs[:, -1, :].copy()
        stops: list[tuple[int, Status, str, float]] = []
        ok = self._ok
        if clear_of_limits_rows(xs, self._thr, self._thr2, ok):
            return x_next, stops
        rest = np.flatnonzero(~ok)
        ok[rest] = within_limits(self.limits, xs[rest])
        if ok.all():
            return x_next, stops
        for i in np.flatnonzero(~ok):
            t0 = float(k[i]) * self.dt_control
            xi, status, msg, t_stop = first_violation(
                self.limits, x[i], xs[i], t0, self.h, (float(k[i]) + 1) * self.dt_control)
            x_next[i] = xi
            if status is not None:
                stops.append((int(i), status, msg, t_stop))
        return x_next, stops
