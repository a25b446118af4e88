"""True-wind processes with a constant speed and a constant, stochastic or scripted direction.

Directions are ``direction_to`` (rad, the direction the wind blows TO, clockwise from North,
the model's ``alpha_tw``). The returned direction is continuous in time, not wrapped, so that
it can be differenced and interpolated; wrap it with :func:`sailnav.wind.base.wrap_pi` for
display. Every class here satisfies the :class:`sailnav.wind.base.Wind` protocol.

Random parts draw from the generator passed in (four draws at construction, whatever the
parameter values, so that later users of the same generator see the same stream whether or
not a fluctuation is switched on).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from sailnav.wind._checks import (
    check_choice,
    check_finite,
    check_nonnegative,
    check_positive,
)
from sailnav.wind.base import WindSample
from sailnav.wind.processes import (
    BrownianMotion,
    OrnsteinUhlenbeck,
    as_times,
    derive_generator,
)

__all__ = ["SHIFT_SHAPES", "ConstantWind", "SDEDirectionWind", "ScriptedShiftWind"]

SHIFT_SHAPES = ("linear", "cosine")
"""Allowed ``shape`` values of :class:`ScriptedShiftWind`."""


def _wants_noise(rng: np.random.Generator | None, sigma: float, owner: str) -> bool:
    """Whether a fluctuation is realised; consumes the same draws of ``rng`` either way."""
    if sigma > 0.0:
        if not isinstance(rng, np.random.Generator):
            derive_generator(rng, owner)  # raises: a generator is required
        return True
    if rng is not None:
        derive_generator(rng, owner)
    return False


def _is_scalar(t: object) -> bool:
    """A plain Python/NumPy real scalar (the fast path of single-time sampling)."""
    return isinstance(t, float | int) and not isinstance(t, bool)


def _checked_scalar(t: float, owner: str) -> float:
    x = float(t)
    if not (math.isfinite(x) and x >= 0.0):
        raise ValueError(f"{owner}: times must be finite and >= 0 s; got {t!r}")
    return x


def _full(t: ArrayLike, value: float) -> np.ndarray:
    if _is_scalar(t):
        return np.float64(value)
    ta = np.asarray(t, dtype=float)
    return np.full(ta.shape, value)[()]


def _scalar_or_array(x: np.ndarray) -> np.ndarray:
    x = np.asarray(x, dtype=float)
    return x if x.ndim else x[()]


class ConstantWind:
    """Wind of constant speed and direction.

    Parameters
    ----------
    speed
        True wind speed, m/s (>= 0).
    direction_to
        Direction the wind blows to, rad, clockwise from North.

    Examples
    --------
    >>> w = ConstantWind(4.0, np.pi)  # 4 m/s from the North
    >>> float(w.at(3.0).direction_to)
    3.141592653589793
    """

    def __init__(self, speed: float, direction_to: float) -> None:
        self.speed = check_nonnegative("ConstantWind", "speed", speed, "m/s")
        self.direction_to = check_finite("ConstantWind", "direction_to", direction_to)

    def at(self, t: ArrayLike) -> WindSample:
        """Wind at time(s) ``t`` (s), arrays of the shape of ``t``."""
        return WindSample(_full(t, self.speed), _full(t, self.direction_to))

    def forecast(self, t0: float, t: ArrayLike) -> WindSample:
        """The constant wind (exact)."""
        return self.at(t)

    def __repr__(self) -> str:
        return f"ConstantWind(speed={self.speed!r}, direction_to={self.direction_to!r})"


class SDEDirectionWind:
    """Constant speed, direction following the planner's stochastic model.

    The wind-FROM bearing ``beta`` (clockwise from North) obeys ``d beta = a dt + sigma dW``;
    ``direction_to = beta + pi`` obeys the same equation. With the planner's relative angle
    ``theta = beta - beta_LoS`` a positive drift ``a`` makes ``theta`` increase, as the
    planner's ``+a`` term does, so the planner's ``(a, sigma)`` are used here unchanged.

    Parameters
    ----------
    speed
        True wind speed, m/s (>= 0).
    direction_to0
        Direction the wind blows to at ``t = 0``, rad.
    drift
        ``a``: mean rotation rate of the direction, rad/s (positive: clockwise seen from
        above, i.e. the wind veers).
    sigma
        Volatility, rad/sqrt(s) (>= 0).
    rng
        Source of randomness; required when ``sigma > 0``.
    dt
        Grid step of the realisation, s (> 0).
    duration
        Range realised up front and extension chunk, s (> 0); see
        :mod:`sailnav.wind.processes`.
    extend
        Extend past ``duration`` (default) or raise
        :class:`~sailnav.wind.processes.RealisationRangeError`.
    """

    _owner = "SDEDirectionWind"

    def __init__(
        self,
        speed: float,
        direction_to0: float,
        drift: float = 0.0,
        sigma: float = 0.0,
        *,
        rng: np.random.Generator | None = None,
        dt: float = 0.01,
        duration: float = 60.0,
        extend: bool = True,
    ) -> None:
        o = self._owner
        self.speed = check_nonnegative(o, "speed", speed, "m/s")
        self.direction_to0 = check_finite(o, "direction_to0", direction_to0)
        self.drift = check_finite(o, "drift", drift)
        self.sigma = check_nonnegative(o, "sigma", sigma, "rad/sqrt(s)")
        check_positive(o, "dt", dt, "s")
        check_positive(o, "duration", duration, "s")
        self._noise: BrownianMotion | None = None
        if _wants_noise(rng, self.sigma, o):
            self._noise = BrownianMotion(rng, sigma=1.0, dt=dt, duration=duration, extend=extend)

    def direction_to(self, t: ArrayLike) -> np.ndarray:
        """Realised ``direction_to`` (rad, continuous) at time(s) ``t`` (s)."""
        if _is_scalar(t):
            x = _checked_scalar(t, self._owner)
            d = self.direction_to0 + self.drift * x
            if self._noise is not None:
                d += self.sigma * float(self._noise.sample(x))
            return np.float64(d)
        ta = as_times(t, self._owner)
        d = self.direction_to0 + self.drift * ta
        if self._noise is not None:
            d = d + self.sigma * self._noise.sample(ta)
        return _scalar_or_array(d)

    def at(self, t: ArrayLike) -> WindSample:
        """Wind at time(s) ``t`` (s), arrays of the shape of ``t``."""
        return WindSample(_full(t, self.speed), self.direction_to(t))

    def forecast(self, t0: float, t: ArrayLike) -> WindSample:
        """Conditional mean given the path up to ``t0``: ``beta(t0) + a (t - t0)``.

        Times ``t <= t0`` return the realised values.
        """
        ta = as_times(t, self._owner)
        d0 = self.direction_to(float(t0))
        pred = d0 + self.drift * (ta - t0)
        d = np.where(ta <= t0, self.direction_to(np.minimum(ta, t0)), pred)
        return WindSample(_full(ta, self.speed), _scalar_or_array(d))


class ScriptedShiftWind:
    """Constant speed, direction shifted on a script, plus an optional random fluctuation.

    The scripted (mean) direction is ``start`` before ``t_start``, ``end`` after
    ``t_start + shift_duration``, and in between moves by ``end - start`` (taken as given,
    not wrapped: ``start = pi, end = pi + 1`` turns by +1 rad, ``end = pi - 2 pi + 1`` by the
    long way round) with the ``shape``:

    - ``'linear'``: constant rate;
    - ``'cosine'``: ``(1 - cos(pi s)) / 2`` of the way at fraction ``s`` of the shift, with
      zero rate at both ends.

    The fluctuation added to it has volatility ``sigma`` (rad/sqrt(s)); it is a Brownian
    motion started at 0 (``correlation_time=None``) or a stationary Ornstein-Uhlenbeck process
    ``df = -f / tau dt + sigma dW`` (``correlation_time = tau``), whose stationary standard
    deviation is ``sigma sqrt(tau / 2)`` (use :meth:`sigma_for_std` to set that instead).
    Either way the mean of the direction is the script.

    Parameters
    ----------
    speed
        True wind speed, m/s (>= 0).
    direction_to_start, direction_to_end
        Direction the wind blows to before and after the shift, rad.
    t_start
        Start of the shift, s (>= 0).
    shift_duration
        Length of the shift, s (> 0).
    shape
        ``'linear'`` or ``'cosine'``.
    sigma
        Fluctuation volatility, rad/sqrt(s) (>= 0).
    correlation_time
        ``None`` for a Brownian fluctuation, else the OU correlation time, s (> 0).
    rng
        Source of randomness; required when ``sigma > 0``.
    dt, duration, extend
        Realisation grid, as for :class:`SDEDirectionWind`.
    """

    _owner = "ScriptedShiftWind"

    def __init__(
        self,
        speed: float,
        direction_to_start: float,
        direction_to_end: float,
        t_start: float,
        shift_duration: float,
        shape: str = "linear",
        sigma: float = 0.0,
        correlation_time: float | None = None,
        *,
        rng: np.random.Generator | None = None,
        dt: float = 0.01,
        duration: float = 60.0,
        extend: bool = True,
    ) -> None:
        o = self._owner
        self.speed = check_nonnegative(o, "speed", speed, "m/s")
        self.direction_to_start = check_finite(o, "direction_to_start", direction_to_start)
        self.direction_to_end = check_finite(o, "direction_to_end", direction_to_end)
        self.t_start = check_nonnegative(o, "t_start", t_start, "s")
        self.shift_duration = check_positive(o, "shift_duration", shift_duration, "s")
        self.shape = check_choice(o, "shape", shape, SHIFT_SHAPES)
        self.sigma = check_nonnegative(o, "sigma", sigma, "rad/sqrt(s)")
        self.correlation_time = (
            None
            if correlation_time is None
            else check_positive(o, "correlation_time", correlation_time, "s")
        )
        check_positive(o, "dt", dt, "s")
        check_positive(o, "duration", duration, "s")
        self._noise: BrownianMotion | OrnsteinUhlenbeck | None = None
        if _wants_noise(rng, self.sigma, o):
            if self.correlation_time is None:
                self._noise = BrownianMotion(
                    rng, sigma=self.sigma, dt=dt, duration=duration, extend=extend
                )
            else:
                self._noise = OrnsteinUhlenbeck(
                    rng,
                    std=self.sigma * math.sqrt(self.correlation_time / 2.0),
                    correlation_time=self.correlation_time,
                    dt=dt,
                    duration=duration,
                    extend=extend,
                )

    @staticmethod
    def sigma_for_std(std: float, correlation_time: float) -> float:
        """Volatility ``sigma`` giving an OU fluctuation of stationary std ``std`` (rad)."""
        return float(std) * math.sqrt(2.0 / float(correlation_time))

    def scripted_direction(self, t: ArrayLike) -> np.ndarray:
        """The scripted (mean) ``direction_to`` at time(s) ``t`` (s), rad."""
        if _is_scalar(t):
            u = min(max((float(t) - self.t_start) / self.shift_duration, 0.0), 1.0)
            if self.shape == "cosine":
                u = 0.5 * (1.0 - math.cos(math.pi * u))
            return np.float64(
                self.direction_to_start + (self.direction_to_end - self.direction_to_start) * u
            )
        ta = np.asarray(t, dtype=float)
        s = np.clip((ta - self.t_start) / self.shift_duration, 0.0, 1.0)
        if self.shape == "cosine":
            s = 0.5 * (1.0 - np.cos(np.pi * s))
        d = self.direction_to_start + (self.direction_to_end - self.direction_to_start) * s
        return _scalar_or_array(d)

    def direction_to(self, t: ArrayLike) -> np.ndarray:
        """Realised ``direction_to`` (rad, continuous) at time(s) ``t`` (s)."""
        if _is_scalar(t):
            x = _checked_scalar(t, self._owner)
            d = float(self.scripted_direction(x))
            if self._noise is not None:
                d += float(self._noise.sample(x))
            return np.float64(d)
        ta = as_times(t, self._owner)
        d = self.scripted_direction(ta)
        if self._noise is not None:
            d = d + self._noise.sample(ta)
        return _scalar_or_array(d)

    def at(self, t: ArrayLike) -> WindSample:
        """Wind at time(s) ``t`` (s), arrays of the shape of ``t``."""
        return WindSample(_full(t, self.speed), self.direction_to(t))

    def forecast(self, t0: float, t: ArrayLike) -> WindSample:
        """Conditional mean given the path up to ``t0``.

        The script plus the fluctuation at ``t0`` (Brownian: held; OU: decaying as
        ``exp(-(t - t0) / tau)``). Times ``t <= t0`` return the realised values.
        """
        ta = as_times(t, self._owner)
        pred = self.scripted_direction(ta)
        if self._noise is not None:
            f0 = self._noise.sample(float(t0))
            if isinstance(self._noise, OrnsteinUhlenbeck):
                f0 = f0 * np.exp(-np.maximum(ta - t0, 0.0) / self._noise.correlation_time)
            pred = pred + f0
        d = np.where(ta <= t0, self.direction_to(np.minimum(ta, t0)), pred)
        return WindSample(_full(ta, self.speed), _scalar_or_array(d))
