"""Compiled loops over the boats of :class:`~sailnav.env.vector.YachtVectorEnv`'s step.

For the few boats of a vector env, a NumPy expression costs more in its call than in its
arithmetic: a step of one boat took about 65 us, of which the plant's compiled interval
was 7 us and a few dozen NumPy calls on arrays of one or two rows most of the rest. Each
kernel here is one of those groups of NumPy calls as one loop over the boats (Numba,
compiled on first use and cached on disk), with the same operations in the same order:
the inputs from the actions, the plant's argument rows, the limits' screen, the distance
and reward of a step and its ends, and the observation of perfect sensing. The
observation's sines and cosines may differ from NumPy's in the last bit of a float64
before its rounding to float32.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["action_inputs", "clear_of_limits_rows", "perfect_observation", "plant_arguments",
           "step_progress"]


@njit(cache=True)
def action_inputs(a: np.ndarray, scale: np.ndarray, offset: np.ndarray, sheet_min: float,
                  u: np.ndarray) -> None:  # pragma: no cover  (compiled)
    """``u = (clip(a, -1, 1) + offset) * scale``, then ``u[:, 1] += sheet_min`` (in place).

    ``a`` is (n, 2) in any float type (converted to float64 first, as
    ``np.asarray(a, dtype=float)``); a NaN stays NaN, as with ``np.maximum``.
    """
    for i in range(a.shape[0]):
        for j in range(2):
            v = np.float64(a[i, j])
            if v < -1.0:
                v = -1.0
            elif v > 1.0:
                v = 1.0
            u[i, j] = (v + offset[j]) * scale[j]
        u[i, 1] += sheet_min


@njit(cache=True)
def plant_arguments(x: np.ndarray, u: np.ndarray, forcing: np.ndarray, k: np.ndarray,
                    last: int, arg: np.ndarray) -> None:  # pragma: no cover  (compiled)
    """Row ``i`` of the mapped plant's argument: ``[x_i, u_i, forcing[i, min(k_i, last)]]``.

    The argument's last column (the sub-step) is left as it is.
    """
    nx, nu, nf = x.shape[1], u.shape[1], forcing.shape[2]
    for i in range(x.shape[0]):
        kk = min(k[i], last)
        for j in range(nx):
            arg[i, j] = x[i, j]
        for j in range(nu):
            arg[i, nx + j] = u[i, j]
        for j in range(nf):
            arg[i, nx + nu + j] = forcing[i, kk, j]


@njit(cache=True)
def clear_of_limits_rows(xs: np.ndarray, thr: np.ndarray, thr2: np.ndarray,
                         ok: np.ndarray) -> bool:  # pragma: no cover  (compiled)
    """The batched plant's screen of the limits into ``ok``; whether all pass.

    A boat passes when every sub-step's state is finite, the per-boat maxima of ``|x|``
    are within ``thr`` and the ``hypot`` of the maxima of ``(x, y)`` and ``(u, v)`` within
    ``thr2`` (:func:`sailnav.env.batch_plant.screen_thresholds`).
    """
    n, n_sub, nx = xs.shape
    m = np.empty(nx)
    every = True
    for i in range(n):
        finite = True
        for j in range(nx):
            m[j] = 0.0
        for s in range(n_sub):
            for j in range(nx):
                v = abs(xs[i, s, j])
                if not math.isfinite(v):
                    finite = False
                elif v > m[j]:
                    m[j] = v
        good = finite
        if good:
            for j in range(nx):
                if not m[j] <= thr[j]:
                    good = False
        if good:
            good = math.hypot(m[0], m[1]) <= thr2[0] and math.hypot(m[4], m[5]) <= thr2[1]
        ok[i] = good
        every = every and good
    return every


@njit(cache=True)
def step_progress(x: np.ndarray, goal: np.ndarray, dist_prev: np.ndarray,
                  radius: np.ndarray, domain: float, k: np.ndarray, n_steps: int,
                  w_progress: float, w_time_dt: float, dist: np.ndarray, reward: np.ndarray,
                  trunc: np.ndarray) -> int:  # pragma: no cover  (compiled)
    """The distance to the goal, the base reward and the truncation of a step, per boat.

    ``dist = hypot(x - goal)``, ``reward = w_progress (dist_prev - dist) - w_time_dt``,
    ``trunc = k + 1 >= n_steps`` (``k`` the steps taken before this one). Returns the
    number of boats inside their goal's radius or outside the domain: those need the
    step's full logic (an arrival, a departure).
    """
    special = 0
    for i in range(x.shape[0]):
        d = math.hypot(x[i, 0] - goal[i, 0], x[i, 1] - goal[i, 1])
        dist[i] = d
        reward[i] = w_progress * (dist_prev[i] - d) - w_time_dt
        trunc[i] = k[i] + 1 >= n_steps
        if d <= radius[i] or d > domain:
            special += 1
    return special


@njit(cache=True)
def perfect_observation(rows: np.ndarray, goal: np.ndarray, x: np.ndarray, k: np.ndarray,
                        wind0: np.ndarray, noise: np.ndarray, sd: np.ndarray, low: np.ndarray,
                        high: np.ndarray, out: np.ndarray) -> None:  # pragma: no cover
    """The observation of perfect sensing of boat ``i = rows[j]`` into ``out[j]`` (float32).

    ``[goal - (x, y), phi, sin psi, cos psi, u, v, p, r, V_meas, sin a_meas, cos a_meas]``
    with the measured wind ``wind0[i, k_i] + sd * noise[i, k_i]`` (its speed at least 0),
    clipped to ``[low, high]``, as :meth:`YachtEnv._observe` with perfect sensing.
    """
    vec = np.empty(12)
    for j in range(rows.shape[0]):
        i = rows[j]
        kk = k[i]
        speed = wind0[i, kk, 0] + sd[0] * noise[i, kk, 0]
        if speed < 0.0:
            speed = 0.0
        direction = wind0[i, kk, 1] + sd[1] * noise[i, kk, 1]
        vec[0] = goal[i, 0] - x[i, 0]
        vec[1] = goal[i, 1] - x[i, 1]
        vec[2] = x[i, 2]
        vec[3] = math.sin(x[i, 3])
        vec[4] = math.cos(x[i, 3])
        vec[5] = x[i, 4]
        vec[6] = x[i, 5]
        vec[7] = x[i, 6]
        vec[8] = x[i, 7]
        vec[9] = speed
        vec[10] = math.sin(direction)
        vec[11] = math.cos(direction)
        for m in range(12):
            v = vec[m]
            if v < low[m]:
                v = low[m]
            elif v > high[m]:
                v = high[m]
            out[j, m] = np.float32(v)
