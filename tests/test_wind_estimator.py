"""The rolling estimator of the wind direction's drift and volatility (known answers).

Synthetic directions are Brownian motion with drift, ``d(t) = d0 + a t + sigma W(t)``, sampled
every ``dt`` (exact increments ``N(a dt, sigma^2 dt)`` from an explicit generator). The
estimates must lie within their stated sampling error: a two-sided z-test at level 0.001
(|z| <= 3.29) per seed, and over many seeds the z-scores must look standard normal (mean and
spread), which checks the stated standard errors themselves.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from sailnav.errors import ConfigError
from sailnav.wind import wrap_pi
from sailnav.wind.estimator import RollingWindEstimator, WindStatistics, estimate_wind_statistics

Z_999 = 3.2905  # two-sided 0.1 % quantile of the standard normal


def brownian(rng: np.random.Generator, n: int, dt: float, a: float, sigma: float,
             d0: float = 0.0) -> np.ndarray:
    """``n`` samples of ``d0 + a t + sigma W(t)`` at ``t = 0, dt, ..``."""
    inc = a * dt + sigma * math.sqrt(dt) * rng.standard_normal(n - 1)
    return d0 + np.r_[0.0, np.cumsum(inc)]


def z_scores(stats: WindStatistics, a: float, sigma: float) -> tuple[float, float]:
    return ((stats.drift - a) / stats.drift_se, (stats.sigma - sigma) / stats.sigma_se)


@pytest.mark.parametrize("a, sigma", [(0.0, math.radians(5)), (0.02, math.radians(5)),
                                      (-0.05, math.radians(10)), (0.01, math.radians(1))])
@pytest.mark.parametrize("seed", range(5))
def test_recovers_drift_and_volatility_within_their_sampling_error(seed, a, sigma):
    dt, window = 0.2, 60.0
    n = int(round(window / dt)) + 1
    d = brownian(np.random.default_rng(seed), n, dt, a, sigma, d0=1.0)
    est = RollingWindEstimator(dt, window)
    for x in d:
        est.push(x, 4.0)
    s = est.statistics()
    assert s.n_samples == n and s.duration == pytest.approx(window)
    # the stated errors are the closed forms with the estimated sigma
    assert s.drift_se == pytest.approx(s.sigma / math.sqrt(window))
    assert s.sigma_se == pytest.approx(s.sigma / math.sqrt(2 * (n - 2)))
    za, zs = z_scores(s, a, sigma)
    assert abs(za) <= Z_999 and abs(zs) <= Z_999, (za, zs)


def test_the_z_scores_are_standard_normal_over_seeds():
    """Unbiased estimators with the right standard errors: z ~ N(0, 1) over 400 seeds."""
    dt, window, a, sigma = 0.1, 30.0, 0.03, math.radians(8)
    n = int(round(window / dt)) + 1
    z = np.array([z_scores(estimate_wind_statistics(
        brownian(np.random.default_rng(1000 + s), n, dt, a, sigma), dt), a, sigma)
        for s in range(400)])
    m = len(z)
    # mean within 3.29 standard errors of 0, variance within the chi-square 0.1 % band
    assert np.all(np.abs(z.mean(axis=0)) <= Z_999 / math.sqrt(m)), z.mean(axis=0)
    band = Z_999 * math.sqrt(2.0 / (m - 1))
    assert np.all(np.abs(z.var(axis=0, ddof=1) - 1.0) <= band), z.var(axis=0, ddof=1)


def test_sigma_zero_gives_the_drift_exactly():
    dt = 0.5
    d = 2.0 + 0.013 * dt * np.arange(41)
    s = estimate_wind_statistics(d, dt)
    assert s.drift == pytest.approx(0.013, rel=1e-9)
    assert s.sigma == pytest.approx(0.0, abs=1e-9)
    assert s.drift_se == pytest.approx(0.0, abs=1e-9)


def test_a_wrapped_series_that_crosses_pi_is_unwrapped():
    """Wind blowing to about South (direction_to near +-pi), veering across the wrap."""
    dt, window, a, sigma = 0.2, 40.0, 0.04, math.radians(6)
    n = int(round(window / dt)) + 1
    d = brownian(np.random.default_rng(7), n, dt, a, sigma, d0=math.pi - 0.2)
    wrapped = wrap_pi(d)
    assert np.any(np.abs(np.diff(wrapped)) > math.pi)  # the series jumps across +-pi
    est_w, est_u = RollingWindEstimator(dt, window), RollingWindEstimator(dt, window)
    for xw, xu in zip(wrapped, d, strict=True):
        est_w.push(xw)
        est_u.push(xu)
    sw, su = est_w.statistics(), est_u.statistics()
    assert sw.drift == pytest.approx(su.drift, rel=1e-9)
    assert sw.sigma == pytest.approx(su.sigma, rel=1e-9)
    assert abs(z_scores(sw, a, sigma)[0]) <= Z_999
    # the continuous direction tracks the unwrapped truth up to a whole number of turns
    turns = (est_w.direction - d[-1]) / (2 * math.pi)
    assert turns == pytest.approx(round(turns), abs=1e-9)
    # the batch function unwraps too
    sb = estimate_wind_statistics(wrapped, dt)
    assert sb.drift == pytest.approx(su.drift, rel=1e-9)


def test_the_window_rolls():
    """After a change of drift, only the last window counts: the estimate is the new drift."""
    dt, window = 0.2, 10.0
    n = int(round(window / dt))
    est = RollingWindEstimator(dt, window)
    d1 = 0.05 * dt * np.arange(3 * n)
    d2 = d1[-1] + (-0.02) * dt * np.arange(1, n + 1)
    for x in np.r_[d1, d2]:
        est.push(x)
    s = est.statistics()
    assert s.n_samples == n + 1
    assert s.drift == pytest.approx(-0.02, rel=1e-9)


def test_speed_mean_and_spread():
    dt, window = 0.2, 60.0
    n = int(round(window / dt)) + 1
    rng = np.random.default_rng(3)
    speed = 4.0 + 0.4 * rng.standard_normal(n)
    est = RollingWindEstimator(dt, window)
    for v in speed:
        est.push(0.0, v)
    s = est.statistics()
    assert abs(s.speed_mean - 4.0) <= Z_999 * 0.4 / math.sqrt(n)
    assert abs(s.speed_std - 0.4) <= Z_999 * 0.4 / math.sqrt(2 * (n - 1))
    assert s.speed_mean_se == pytest.approx(s.speed_std / math.sqrt(n))


def test_not_ready_until_three_samples():
    est = RollingWindEstimator(0.2, 10.0)
    assert not est.ready
    est.push(0.1, 3.0)
    est.push(0.2, 3.0)
    assert not est.ready
    with pytest.raises(ValueError, match="3 samples"):
        est.statistics()
    est.push(0.3, 3.0)
    assert est.ready
    est.reset()
    assert not est.ready and est.n_samples == 0


@pytest.mark.parametrize("kw, key", [({"dt": 0.0, "window": 10.0}, "dt"),
                                     ({"dt": 0.2, "window": -1.0}, "window"),
                                     ({"dt": 0.2, "window": 0.3}, "window"),
                                     ({"dt": float("nan"), "window": 1.0}, "dt")])
def test_bad_settings_are_config_errors(kw, key):
    with pytest.raises(ConfigError, match=key) as e:
        RollingWindEstimator(**kw)
    assert e.value.key == key


def test_non_finite_samples_are_refused():
    est = RollingWindEstimator(0.2, 10.0)
    with pytest.raises(ValueError, match="finite"):
        est.push(float("nan"), 4.0)
    with pytest.raises(ValueError, match="finite"):
        est.push(0.0, float("inf"))
    assert est.n_samples == 0
