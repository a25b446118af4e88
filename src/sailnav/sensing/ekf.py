"""An extended Kalman filter on the one yacht model (``estimator.kind = "ekf"``).

Prediction: the model's own RK4 step (``YachtModel.rk4``), ``substeps`` of
``dt / substeps`` over one control interval, with the inputs applied over that interval, the
current true-wind estimate held constant and no disturbance; the transition matrix is the
CasADi Jacobian of that map. Process noise ``Q = diag(PROCESS_SD^2) dt`` stands for what the
prediction does not know (waves, wind estimate errors, model errors).

Update: every channel with a new sample (GNSS ``[x, y]``, attitude ``[phi, psi]``, speed
``[u, v]``, gyro ``[p, r]``) is a direct measurement of two states, with the variance its
``[sensing]`` noise gives (floored at ``R_FLOOR``). A delayed sample, taken ``d`` steps ago,
is compared with the estimate stored for that step; the correction (Kalman gain of the
current covariance, Joseph form) is added to the current estimate and to the stored ones
since that step. This is the usual first-order treatment of delayed measurements; it is exact
when the prediction is. A prediction that is not finite restarts the filter from the readings.

The prediction and its Jacobian are one compiled function per (model, control interval),
built at the first filter on that model in a process and reused by every later one
(:func:`prediction_function`).
"""

from __future__ import annotations

import math
from collections import deque

import casadi as ca
import numpy as np

from sailnav.control.buffered import BufferedFunction
from sailnav.sensing.channel import Reading

__all__ = ["CHANNEL_STATES", "PROCESS_SD", "R_FLOOR", "ExtendedKalmanFilter",
           "prediction_function", "substeps_for"]

PROCESS_SD = np.array([0.05, 0.05, 0.02, 0.01, 0.05, 0.05, 0.02, 0.01])
"""Process noise of ``[x, y, phi, psi, u, v, p, r]`` per sqrt(second) (m, rad, m/s, rad/s)."""
R_FLOOR = 1.0e-10
"""Smallest measurement variance (a noise-free channel)."""
CHANNEL_STATES = {"gnss": (0, 1), "attitude": (2, 3), "speed": (4, 5), "gyro": (6, 7)}
"""The state indices each channel measures."""
MAX_SUBSTEP = 0.05
"""Largest RK4 sub-step of the prediction (s), the plant's default step."""


def substeps_for(dt: float) -> int:
    """RK4 sub-steps per control interval: steps of at most ``MAX_SUBSTEP``."""
    return max(1, math.ceil(dt / MAX_SUBSTEP - 1e-9))


def prediction_function(model: object, dt: float) -> ca.Function:
    """``(x, u, w) -> (x_next, dx_next/dx)``: the filter's prediction over ``dt``.

    :func:`substeps_for` RK4 sub-steps of ``model`` with the input and the wind held, and the
    Jacobian of that map; compiled like the NMPC's functions
    (:func:`sailnav.control.compile.compiled_function`; interpreted when no C compiler is
    found). Cached per model object and interval, so that the runs of a process that share
    a model build it once.
    """
    from sailnav.control.compile import compiled_per_model

    def build() -> ca.Function:
        x = ca.SX.sym("x", 8)
        u = ca.SX.sym("u", int(model.nu))  # type: ignore[attr-defined]
        w = ca.SX.sym("w", 2)
        n = substeps_for(dt)
        w3, d3 = ca.repmat(w, 1, 3), ca.SX.zeros(4, 3)
        xn = x
        for _ in range(n):
            xn = model.rk4(xn, u, w3, d3, dt / n)  # type: ignore[attr-defined]
        return ca.Function(f"ekf_predict_{n}", [x, u, w], [xn, ca.jacobian(xn, x)])

    return compiled_per_model(model, ("ekf_predict", float(dt)), build)[0]


class ExtendedKalmanFilter:
    """EKF of the 8-state ``[x, y, phi, psi, u, v, p, r]`` on a ``YachtModel``.

    Parameters
    ----------
    model
        The :class:`~sailnav.model.yacht.YachtModel` of the prediction.
    dt
        Control interval (s).
    variances
        Measurement variance of each state (8,), by the channel that measures it.
    delays
        Largest channel delay in control steps (the stored track covers it).
    """

    def __init__(self, model: object, dt: float, variances: np.ndarray, delays: int):
        self.dt = dt
        self.nu = int(model.nu)  # type: ignore[attr-defined]
        self._step = BufferedFunction(prediction_function(model, dt))
        self.R = np.maximum(np.asarray(variances, float), R_FLOOR)
        self.Q = np.diag(PROCESS_SD**2 * dt)
        self._track: deque[tuple[int, np.ndarray]] = deque(maxlen=delays + 2)
        self.P = np.diag(self.R)

    def reset(self) -> None:
        """Forget the estimate (a new run)."""
        self._track.clear()
        self.P = np.diag(self.R)

    def _start(self, k: int, readings: dict[str, Reading]) -> np.ndarray:
        """The readings as the estimate (the first step, or after a failed prediction)."""
        x = np.zeros(8)
        for name, idx in CHANNEL_STATES.items():
            x[list(idx)] = readings[name].value
        self._track.append((k, x))
        return x.copy()

    def update(self, k: int, readings: dict[str, Reading], u_prev: np.ndarray,
               wind: np.ndarray) -> np.ndarray:
        """The state estimate at step ``k``.

        Parameters
        ----------
        k
            The control step (0, 1, 2, ... in order).
        readings
            This step's readings of ``gnss``, ``attitude``, ``speed`` and ``gyro``.
        u_prev
            The inputs applied over the last interval (unused at ``k = 0``).
        wind
            The true-wind estimate held over the last interval.
        """
        if not self._track:
            return self._start(k, readings)
        u = np.zeros(self.nu)
        u_prev = np.asarray(u_prev, float).ravel()
        u[: min(self.nu, u_prev.size)] = u_prev[: self.nu]
        xn, a = self._step(self._track[-1][1], u, wind)
        x = xn.ravel()
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(a))):
            # The prediction left the model's domain: start again from the readings.
            self.reset()
            return self._start(k, readings)
        p = a @ self.P @ a.T + self.Q
        self._track.append((k, x))
        eye = np.eye(8)
        for name, idx in CHANNEL_STATES.items():
            rd = readings[name]
            if not rd.new:
                continue
            stored = next((s for j, s in self._track if j == rd.taken), x)
            ii = list(idx)
            h = eye[ii]
            r = np.diag(self.R[ii])
            s_mat = h @ p @ h.T + r
            gain = p @ h.T @ np.linalg.inv(s_mat)
            dx = gain @ (rd.value - stored[ii])
            for j, s in self._track:
                if j >= rd.taken:
                    s += dx
            ikh = eye - gain @ h
            p = ikh @ p @ ikh.T + gain @ r @ gain.T
        self.P = 0.5 * (p + p.T)
        return self._track[-1][1].copy()
