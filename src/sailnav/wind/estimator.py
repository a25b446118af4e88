"""Online estimates of the wind's statistics from the measured wind.

The direction model is the planner's: ``d beta = a dt + sigma dW`` (see
:class:`sailnav.wind.direction.SDEDirectionWind`). From directions ``d_0, ..., d_m`` sampled
every ``dt`` over a window ``T = m dt`` the increments ``D_i = d_i - d_{i-1}`` are independent
``N(a dt, sigma^2 dt)``, so the maximum-likelihood drift and the unbiased variance are::

    a_hat     = (d_m - d_0) / T                      (the mean increment over dt)
    sigma_hat = sqrt( sum (D_i - mean D)^2 / ((m - 1) dt) )

with the sampling errors (standard deviations of the estimators)::

    se(a_hat)     = sigma / sqrt(T)                   (independent of dt: only T helps)
    se(sigma_hat) ~ sigma / sqrt(2 (m - 1))           (relative error ~ 1 / sqrt(2 m))

reported with ``sigma_hat`` in place of ``sigma``. The speed's mean and standard deviation are
the sample mean and the ``ddof = 1`` standard deviation over the same window; the standard
error of the mean, ``std / sqrt(n)``, treats the samples as independent, so it is optimistic
for gusts correlated over longer than ``dt``.

Directions may arrive wrapped (any branch of the angle): each new sample is put on the branch
nearest the previous one, which assumes the true change over one ``dt`` is below ``pi``.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from sailnav.errors import ConfigError
from sailnav.wind._checks import check_positive
from sailnav.wind.base import wrap_pi

__all__ = ["MIN_SAMPLES", "RollingWindEstimator", "WindStatistics", "estimate_wind_statistics"]

MIN_SAMPLES = 3
"""Fewest direction samples with an estimate: two increments give a sample variance."""


@dataclass(frozen=True)
class WindStatistics:
    """Estimated wind statistics over a window, with their sampling errors.

    Attributes
    ----------
    drift, drift_se
        Direction drift ``a`` (rad/s) and its standard error ``sigma / sqrt(T)``.
    sigma, sigma_se
        Direction volatility (rad/sqrt(s)) and its standard error ``sigma / sqrt(2 (m - 1))``.
    speed_mean, speed_std, speed_mean_se
        Speed mean and standard deviation (m/s), and the mean's standard error
        ``std / sqrt(n)``; NaN when no speed was given.
    n_samples
        Direction samples in the window (``m + 1``).
    duration
        Window length ``T = m dt``, s.
    direction
        The last (continuous) direction, rad.
    """

    drift: float
    drift_se: float
    sigma: float
    sigma_se: float
    speed_mean: float
    speed_std: float
    speed_mean_se: float
    n_samples: int
    duration: float
    direction: float


def _unwrap_onto(prev: float, x: float) -> float:
    """``x`` on the branch of the angle nearest ``prev``."""
    return prev + float(wrap_pi(x - prev))


def estimate_wind_statistics(directions: ArrayLike, dt: float,
                             speeds: ArrayLike | None = None) -> WindStatistics:
    """Drift, volatility and speed statistics of one equally sampled series.

    Parameters
    ----------
    directions
        ``direction_to`` (rad) at ``t = 0, dt, 2 dt, ...``, wrapped or not (at least
        :data:`MIN_SAMPLES` values).
    dt
        Sampling step, s (> 0).
    speeds
        Speeds (m/s) over the same window (any length >= 2), or ``None``.

    Returns
    -------
    WindStatistics
        The estimates and their standard errors (see the module docstring).
    """
    dt = check_positive("estimate_wind_statistics", "dt", dt, "s")
    d = np.asarray(directions, dtype=float).ravel()
    if d.size < MIN_SAMPLES:
        raise ValueError(f"a wind estimate needs at least {MIN_SAMPLES} samples; got {d.size}")
    if not np.all(np.isfinite(d)):
        raise ValueError("directions must be finite")
    d = np.unwrap(d)
    inc = np.diff(d)
    m = inc.size
    t_win = m * dt
    drift = float((d[-1] - d[0]) / t_win)
    sigma = math.sqrt(max(float(np.var(inc, ddof=1)), 0.0) / dt)
    v_mean = v_std = v_se = math.nan
    if speeds is not None:
        v = np.asarray(speeds, dtype=float).ravel()
        if not np.all(np.isfinite(v)):
            raise ValueError("speeds must be finite")
        if v.size >= 2:
            v_mean = float(v.mean())
            v_std = float(v.std(ddof=1))
            v_se = v_std / math.sqrt(v.size)
    return WindStatistics(drift=drift, drift_se=sigma / math.sqrt(t_win), sigma=sigma,
                          sigma_se=sigma / math.sqrt(2.0 * (m - 1)), speed_mean=v_mean,
                          speed_std=v_std, speed_mean_se=v_se, n_samples=m + 1,
                          duration=t_win, direction=float(d[-1]))


class RollingWindEstimator:
    """Rolling estimate of the wind's drift, volatility and speed over the last ``window`` s.

    Push one measurement every ``dt``; :meth:`statistics` estimates from the last
    ``round(window / dt) + 1`` samples (``round(window / dt)`` increments), see
    :func:`estimate_wind_statistics` and the module docstring for the estimators and their
    sampling errors. A window of ``T`` s gives the drift to ``sigma / sqrt(T)``: at
    ``sigma = 5 deg/sqrt(s)`` and ``T = 60 s``, 0.65 deg/s.

    Parameters
    ----------
    dt
        Sampling step, s (> 0).
    window
        Window length, s (>= 2 dt, so that the window holds at least three samples).

    Examples
    --------
    >>> est = RollingWindEstimator(dt=1.0, window=2.0)
    >>> for d in (0.0, 0.1, 0.2, 0.3):
    ...     est.push(d, 4.0)
    >>> round(est.statistics().drift, 12)
    0.1
    """

    _owner = "RollingWindEstimator"

    def __init__(self, dt: float, window: float) -> None:
        self.dt = check_positive(self._owner, "dt", dt, "s")
        self.window = check_positive(self._owner, "window", window, "s")
        steps = int(round(self.window / self.dt))
        if steps < MIN_SAMPLES - 1:
            raise ConfigError(
                f"{self._owner}: parameter 'window' = {window!r} is not allowed; allowed "
                f"range: >= 2 dt = {2 * self.dt!r} s (at least {MIN_SAMPLES} samples)",
                key="window")
        self._dirs: deque[float] = deque(maxlen=steps + 1)
        self._speeds: deque[float] = deque(maxlen=steps + 1)

    def reset(self) -> None:
        """Forget every sample."""
        self._dirs.clear()
        self._speeds.clear()

    def push(self, direction_to: float, speed: float | None = None) -> None:
        """Add one measurement (``direction_to`` rad, any branch; ``speed`` m/s or ``None``)."""
        x = float(direction_to)
        v = None if speed is None else float(speed)
        if not math.isfinite(x) or (v is not None and not math.isfinite(v)):
            raise ValueError(f"{self._owner}: samples must be finite; got direction {x!r}, "
                             f"speed {v!r}")
        if self._dirs:
            x = _unwrap_onto(self._dirs[-1], x)
        self._dirs.append(x)
        if v is not None:
            self._speeds.append(v)

    @property
    def n_samples(self) -> int:
        """Direction samples currently in the window."""
        return len(self._dirs)

    @property
    def ready(self) -> bool:
        """Whether the window holds enough samples for an estimate."""
        return len(self._dirs) >= MIN_SAMPLES

    @property
    def direction(self) -> float:
        """The last direction, continuous (unwrapped from the first sample on), rad."""
        if not self._dirs:
            raise ValueError(f"{self._owner}: no sample yet")
        return self._dirs[-1]

    def statistics(self) -> WindStatistics:
        """The estimates over the current window (raises before :data:`MIN_SAMPLES`)."""
        if not self.ready:
            raise ValueError(f"{self._owner}: a wind estimate needs at least {MIN_SAMPLES} "
                             f"samples; got {len(self._dirs)}")
        speeds = list(self._speeds) if len(self._speeds) >= 2 else None
        return estimate_wind_statistics(np.fromiter(self._dirs, float), self.dt, speeds)
