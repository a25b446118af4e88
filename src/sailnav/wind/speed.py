"""Speed layers: gusts on top of any wind, and combining a direction with a speed process.

:class:`GustySpeed` multiplies the speed of a base wind by ``1 + I g(t)`` with ``g`` a
unit-variance Ornstein-Uhlenbeck process (correlation time ``tau``) and ``I`` the turbulence
intensity (standard deviation of the speed over its mean), clipped at zero so the speed is
never negative. The direction is the base wind's. :class:`CombinedWind` takes the direction
from one wind and the speed from another, so any direction process and any speed process
combine, e.g. ``CombinedWind(direction=ScriptedShiftWind(...), speed=GustySpeed(...))``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from sailnav.errors import ConfigError
from sailnav.wind._checks import check_nonnegative, check_positive
from sailnav.wind.base import Wind, WindSample
from sailnav.wind.processes import OrnsteinUhlenbeck, as_times

__all__ = ["CombinedWind", "GustySpeed"]


def _check_wind(owner: str, name: str, value: object) -> Wind:
    if not isinstance(value, Wind):
        raise ConfigError(
            f"{owner}: parameter '{name}' must implement the Wind protocol "
            f"(methods at(t) and forecast(t0, t)); got {type(value).__name__}",
            key=name,
        )
    return value


class GustySpeed:
    """Gusts: Ornstein-Uhlenbeck speed fluctuation layered on a base wind.

    ``speed(t) = max(0, U(t) (1 + intensity g(t)))``, ``U`` the base wind's speed and ``g``
    a stationary unit-variance OU process with correlation time ``tau``. Without the clip
    the speed has mean ``U`` and standard deviation ``intensity U``; the clip matters only
    for intensities approaching 1/3 and above.

    Parameters
    ----------
    base
        The wind whose speed is modulated (its direction is passed through).
    intensity
        Turbulence intensity (std / mean of the speed), dimensionless (>= 0).
    correlation_time
        ``tau`` of the gusts, s (> 0).
    rng
        Source of randomness.
    dt, duration, extend
        Realisation grid; see :mod:`sailnav.wind.processes`.
    """

    _owner = "GustySpeed"

    def __init__(
        self,
        base: Wind,
        intensity: float,
        correlation_time: float,
        *,
        rng: np.random.Generator,
        dt: float = 0.01,
        duration: float = 60.0,
        extend: bool = True,
    ) -> None:
        o = self._owner
        self.base = _check_wind(o, "base", base)
        self.intensity = check_nonnegative(o, "intensity", intensity, "(std / mean speed)")
        self.correlation_time = check_positive(o, "correlation_time", correlation_time, "s")
        self._gust = OrnsteinUhlenbeck(
            rng,
            std=1.0,
            correlation_time=self.correlation_time,
            dt=dt,
            duration=duration,
            extend=extend,
        )

    def factor(self, t: ArrayLike) -> np.ndarray:
        """Speed factor ``max(0, 1 + intensity g(t))`` at time(s) ``t`` (s)."""
        return np.maximum(1.0 + self.intensity * self._gust.sample(t), 0.0)

    def at(self, t: ArrayLike) -> WindSample:
        """Wind at time(s) ``t`` (s), arrays of the shape of ``t``."""
        b = self.base.at(t)
        return WindSample(b.speed * self.factor(t), b.direction_to)

    def forecast(self, t0: float, t: ArrayLike) -> WindSample:
        """Base forecast with the gust at ``t0`` decaying as ``exp(-(t - t0) / tau)``.

        The gust factor's conditional mean ``1 + intensity g(t0) exp(-(t - t0) / tau)``,
        clipped at zero; times ``t <= t0`` return the realised values.
        """
        ta = as_times(t, self._owner)
        b = self.base.forecast(t0, ta)
        g = self._gust.conditional_mean(t0, ta)
        f = np.maximum(1.0 + self.intensity * g, 0.0)
        return WindSample(b.speed * f, b.direction_to)


class CombinedWind:
    """Direction from one wind, speed from another.

    Parameters
    ----------
    direction
        Wind providing ``direction_to``.
    speed
        Wind providing ``speed``.
    """

    def __init__(self, direction: Wind, speed: Wind) -> None:
        self.direction = _check_wind("CombinedWind", "direction", direction)
        self.speed = _check_wind("CombinedWind", "speed", speed)

    def at(self, t: ArrayLike) -> WindSample:
        """Wind at time(s) ``t`` (s), arrays of the shape of ``t``."""
        return WindSample(self.speed.at(t).speed, self.direction.at(t).direction_to)

    def forecast(self, t0: float, t: ArrayLike) -> WindSample:
        """Each part's own forecast."""
        return WindSample(
            self.speed.forecast(t0, t).speed, self.direction.forecast(t0, t).direction_to
        )
