"""The estimator: the controller's 8-state estimate and the filtered true wind.

State (:class:`StateEstimator`)
    ``phi, psi`` from the attitude sensor, carried forward through its delay with the
    model's kinematics (``phidot = p``, ``psidot = r cos phi``, the first rows of the model's
    ``xdot``) evaluated at the measured rates; ``u, v, p, r`` as measured (held, delayed).
    Position: a complementary filter of dead reckoning and GNSS. Each step the position is
    advanced by the model's NED velocity at the estimated state (trapezoidal rule between
    the previous and the current estimate); each new fix, taken ``d`` steps ago, is compared
    with the estimate stored for that step, and a fraction ``g = 1 - exp(-T / tau)`` of the
    difference (``T`` the GNSS sample period, ``tau`` the time constant; ``tau = 0``:
    ``g = 1``) is added to the current estimate and to the stored ones since that step, so
    that fixes still in flight are compared with the corrected track. For a boat moving at
    constant velocity without noise the estimate equals the true position.

True wind (:class:`WindFilter`)
    Each apparent-wind sample is turned into a true-wind vector by the inverse triangle
    (:mod:`sailnav.sensing.triangle`) with the state estimate of the step the sample was
    taken; the NED components over the last ``n = round(window / dt)`` control steps (fewer
    at the start; at least 1) are averaged (``"mean"``) or fitted by a least-squares line
    evaluated at the newest step (``"linear"``), and returned as ``[V_tw, alpha_tw]``.
    Filtering the vector (rather than speed and angle) has no wrap-around; both filters are
    exact for a constant wind, the line also for components changing linearly in time.
"""

from __future__ import annotations

import math
from collections import deque

import casadi as ca
import numpy as np

from sailnav.sensing.channel import Reading
from sailnav.sensing.triangle import to_polar

__all__ = ["Kinematics", "PositionFilter", "StateEstimator", "WindFilter", "gain"]


def gain(period_s: float, tau: float) -> float:
    """The complementary filter's gain per fix: ``1 - exp(-period / tau)`` (1 if tau = 0)."""
    return 1.0 if tau == 0.0 else 1.0 - math.exp(-period_s / tau)


class Kinematics:
    """``[xdot, ydot, phidot, psidot]`` of a state: the model's own kinematic rows.

    Parameters
    ----------
    model
        A :class:`sailnav.model.yacht.YachtModel`.
    """

    def __init__(self, model: object):
        xdot = model.expr["xdot"]  # type: ignore[attr-defined]
        self._f = ca.Function("kinematics", [model.x], [xdot[0:4]])  # type: ignore[attr-defined]

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """The kinematic rates at state ``x`` (4,)."""
        return np.asarray(self._f(np.asarray(x, float))).ravel()


class PositionFilter:
    """Complementary filter of dead reckoning and delayed GNSS fixes.

    Parameters
    ----------
    dt
        Control interval (s).
    g
        Gain per fix (:func:`gain`), in ``(0, 1]``.
    delay
        GNSS delay in control steps (the stored track covers it).
    """

    def __init__(self, dt: float, g: float, delay: int):
        self.dt, self.g = dt, g
        self._track: deque[tuple[int, np.ndarray]] = deque(maxlen=delay + 1)
        self._v_prev: np.ndarray | None = None

    def reset(self) -> None:
        """Forget the track (a new run)."""
        self._track.clear()
        self._v_prev = None

    def update(self, k: int, v_ned: np.ndarray, fix: Reading) -> np.ndarray:
        """The position estimate at step ``k``.

        Parameters
        ----------
        k
            The control step (0, 1, 2, ... in order).
        v_ned
            The NED velocity at the current state estimate (m/s).
        fix
            The GNSS reading at this step.
        """
        v_ned = np.asarray(v_ned, float)
        if not self._track:
            pos = fix.value.copy()
        else:
            pos = self._track[-1][1] + 0.5 * self.dt * (self._v_prev + v_ned)
        self._track.append((k, pos))
        self._v_prev = v_ned
        if fix.new and k > 0:
            stored = next((p for j, p in self._track if j == fix.taken), None)
            if stored is not None:
                corr = self.g * (fix.value - stored)
                for j, p in self._track:
                    if j >= fix.taken:
                        p += corr
        return self._track[-1][1].copy()


class WindFilter:
    """Moving filter of the true-wind vector over a window of control steps.

    Parameters
    ----------
    n
        Window length in control steps (>= 1).
    method
        ``"mean"``: the average of the window (lags a changing wind by ``(n - 1) / 2``
        steps); ``"linear"``: the least-squares straight line through the window, evaluated
        at the newest step (no lag for components changing linearly in time; its noise is
        about twice the mean's).
    """

    def __init__(self, n: int, method: str = "mean"):
        if method not in ("mean", "linear"):
            raise ValueError(f"method must be 'mean' or 'linear', got {method!r}")
        self.n = max(1, int(n))
        self.method = method
        self._buf: deque[np.ndarray] = deque(maxlen=self.n)
        self._weights: dict[int, np.ndarray] = {}

    def reset(self) -> None:
        """Forget the window (a new run)."""
        self._buf.clear()

    def weights(self, m: int) -> np.ndarray:
        """The filter's weights of the ``m`` samples in the window, oldest first."""
        if m not in self._weights:
            if self.method == "mean" or m < 3:
                w = np.full(m, 1.0 / m) if self.method == "mean" else np.eye(m)[-1]
            else:
                j = np.arange(m, dtype=float)
                jb = j.mean()
                w = 1.0 / m + (j - jb) * (m - 1 - jb) / np.sum((j - jb) ** 2)
            self._weights[m] = w
        return self._weights[m]

    def update(self, vec: np.ndarray) -> np.ndarray:
        """Add this step's NED vector and return the filtered ``[V_tw, alpha_tw]``."""
        self._buf.append(np.asarray(vec, float))
        return to_polar(self.weights(len(self._buf)) @ np.stack(self._buf))


class StateEstimator:
    """The 8-state estimate ``[x, y, phi, psi, u, v, p, r]`` from the sensor readings.

    Parameters
    ----------
    model
        The :class:`~sailnav.model.yacht.YachtModel` whose kinematics the estimator uses.
    dt
        Control interval (s).
    gnss_gain
        The position filter's gain per fix (:func:`gain`).
    gnss_delay
        GNSS delay in control steps.
    """

    def __init__(self, model: object, dt: float, gnss_gain: float, gnss_delay: int):
        self.dt = dt
        self.kinematics = Kinematics(model)
        self.position = PositionFilter(dt, gnss_gain, gnss_delay)

    def reset(self) -> None:
        """Forget the position track (a new run)."""
        self.position.reset()

    def update(self, k: int, gnss: Reading, attitude: Reading, rates: Reading,
               speeds: Reading) -> np.ndarray:
        """The state estimate at step ``k`` from the GNSS, attitude, gyro and speed readings.

        The readings hold ``[x, y]``, ``[phi, psi]``, ``[p, r]`` and ``[u, v]``. The
        attitude is carried forward by its age ``(k - taken) dt`` (delay plus hold) at the
        kinematic rates of the measured state.
        """
        xm = np.zeros(8)
        xm[2:4] = attitude.value
        xm[4:6] = speeds.value
        xm[6:8] = rates.value
        age = (k - attitude.taken) * self.dt
        if age > 0.0:
            xm[2:4] += age * self.kinematics(xm)[2:4]
        xm[0:2] = self.position.update(k, self.kinematics(xm)[0:2], gnss)
        return xm
