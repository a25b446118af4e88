"""Scalar random processes realised once on a fixed time grid and sampled by interpolation.

A process draws its randomness on the grid ``t_k = k dt`` and is sampled at any time by
linear interpolation between grid values, so one realisation gives the same value at a time
``t`` whatever step size (or order) its user samples it with.

Extension beyond ``duration``
    The grid is first realised over ``[0, duration]``. Sampling later times extends the
    realisation in chunks of the same length, drawn from a private generator that the process
    derives from the caller's generator at construction. The path is therefore fixed by the
    caller's generator alone: it does not depend on when, how often or how far it is sampled,
    nor on what else later draws from the caller's generator. Because the grid values are drawn
    and accumulated strictly in sequence, the path does not depend on ``duration`` either;
    ``duration`` only sets how much is realised up front. With ``extend=False`` sampling past
    the realised horizon raises :class:`RealisationRangeError` instead.

Times must be finite and ``>= 0``; the realisation starts at ``t = 0``.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike
from scipy.signal import lfilter

from sailnav.errors import ConfigError
from sailnav.wind._checks import check_finite, check_nonnegative, check_positive

__all__ = [
    "MAX_CHUNK_STEPS",
    "MAX_TOTAL_STEPS",
    "BrownianMotion",
    "GridProcess",
    "OrnsteinUhlenbeck",
    "RealisationRangeError",
    "derive_generator",
]

MAX_CHUNK_STEPS = 10_000_000
"""Largest number of grid steps realised up front (``duration / dt``)."""

MAX_TOTAL_STEPS = 50_000_000
"""Largest number of grid steps a realisation may be extended to (400 MB of values)."""

_EDGE_TOL = 1e-9  # grid steps: a time this close past the horizon counts as the horizon


class RealisationRangeError(ValueError):
    """A time outside the realised range of a process that does not extend."""


def derive_generator(rng: np.random.Generator, owner: str) -> np.random.Generator:
    """Derive a private generator from ``rng`` (consumes four draws of ``rng``).

    Parameters
    ----------
    rng
        The caller's generator.
    owner
        Name used in the error message when ``rng`` is not a generator.

    Returns
    -------
    numpy.random.Generator
        An independent generator determined by the state of ``rng``.
    """
    if not isinstance(rng, np.random.Generator):
        raise ConfigError(
            f"{owner}: parameter 'rng' must be a numpy.random.Generator "
            f"(e.g. numpy.random.default_rng(seed)); got {type(rng).__name__}",
            key="rng",
        )
    return np.random.default_rng(rng.integers(0, 2**63, size=4).tolist())


def as_times(t: ArrayLike, owner: str) -> np.ndarray:
    """Times as a float array, checked to be finite and ``>= 0``."""
    ta = np.asarray(t, dtype=float)
    if ta.size and not (np.all(np.isfinite(ta)) and ta.min() >= 0.0):
        bad = ta[~(np.isfinite(ta) & (ta >= 0.0))].flat[0]
        raise ValueError(f"{owner}: times must be finite and >= 0 s; got {bad!r}")
    return ta


class GridProcess:
    """Base class: a scalar path realised on ``t_k = k dt`` and linearly interpolated.

    Subclasses implement :meth:`_first_chunk` and :meth:`_next_chunk`.

    Parameters
    ----------
    rng
        Source of randomness; a private generator is derived from it at construction.
    dt
        Grid step, s (> 0).
    duration
        Length realised up front and chunk length of later extensions, s (> 0).
    extend
        Extend the realisation when sampled past the horizon (default) or raise
        :class:`RealisationRangeError`.
    """

    _owner = "GridProcess"

    def __init__(
        self, rng: np.random.Generator, *, dt: float, duration: float, extend: bool = True
    ) -> None:
        owner = self._owner
        self.dt = check_positive(owner, "dt", dt, "s")
        self.duration = check_positive(owner, "duration", duration, "s")
        steps = math.ceil(self.duration / self.dt - _EDGE_TOL)
        if steps > MAX_CHUNK_STEPS:
            raise ConfigError(
                f"{owner}: parameters 'duration' / 'dt' = {steps} grid steps; allowed range: "
                f"<= {MAX_CHUNK_STEPS} (raise dt or shorten duration)",
                key="duration",
            )
        self._chunk_steps = max(steps, 1)
        self.extend = bool(extend)
        self._rng = derive_generator(rng, owner)
        self._values = self._first_chunk(self._rng, self._chunk_steps)

    # -- to implement -------------------------------------------------------------------------
    def _first_chunk(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """Grid values at ``k = 0..n`` (length ``n + 1``)."""
        raise NotImplementedError

    def _next_chunk(self, rng: np.random.Generator, last: float, n: int) -> np.ndarray:
        """The ``n`` grid values following the value ``last``."""
        raise NotImplementedError

    # -- realisation --------------------------------------------------------------------------
    @property
    def horizon(self) -> float:
        """End of the currently realised range, s."""
        return (self._values.size - 1) * self.dt

    @property
    def grid_values(self) -> np.ndarray:
        """The realised grid values (read-only view); value ``k`` is at ``k * dt``."""
        v = self._values.view()
        v.flags.writeable = False
        return v

    def _ensure(self, s_max: float) -> None:
        """Realise the grid up to index ``s_max`` (in grid steps)."""
        last_index = self._values.size - 1
        if s_max <= last_index + _EDGE_TOL:
            return
        if not self.extend:
            raise RealisationRangeError(
                f"{self._owner}: time {s_max * self.dt!r} s is beyond the realised horizon "
                f"{self.horizon!r} s (extend=False); raise 'duration' or set extend=True"
            )
        n_chunks = math.ceil((s_max - last_index) / self._chunk_steps)
        n_new = n_chunks * self._chunk_steps
        if last_index + n_new > MAX_TOTAL_STEPS:
            raise RealisationRangeError(
                f"{self._owner}: time {s_max * self.dt!r} s needs more than "
                f"{MAX_TOTAL_STEPS} grid steps of {self.dt!r} s"
            )
        # Draws are sequential, so realising several chunks in one call gives the same
        # values as one chunk at a time.
        nxt = self._next_chunk(self._rng, float(self._values[-1]), n_new)
        self._values = np.concatenate((self._values, nxt))

    def sample(self, t: ArrayLike) -> np.ndarray:
        """Value of the path at time(s) ``t`` (s), linearly interpolated on the grid.

        Parameters
        ----------
        t
            Time or array of times, finite and ``>= 0``.

        Returns
        -------
        numpy.ndarray
            Values with the shape of ``t`` (a NumPy scalar for a scalar ``t``).
        """
        if isinstance(t, float | int) and not isinstance(t, bool):
            x = float(t)
            if not (math.isfinite(x) and x >= 0.0):
                raise ValueError(f"{self._owner}: times must be finite and >= 0 s; got {t!r}")
            s = x / self.dt
            self._ensure(s)
            v = self._values
            k = min(int(s), v.size - 2)
            return np.float64(v[k] + (s - k) * (v[k + 1] - v[k]))
        ta = as_times(t, self._owner)
        s = ta / self.dt
        if s.size:
            self._ensure(float(s.max()))
        v = self._values
        k = np.minimum(np.floor(s).astype(np.intp), v.size - 2)
        out = v[k] + (s - k) * (v[k + 1] - v[k])
        return out if out.ndim else out[()]

    __call__ = sample


class BrownianMotion(GridProcess):
    """Brownian motion with drift: ``X(t) = x0 + drift t + sigma W(t)``.

    The Wiener increments are exact on the grid (independent ``N(0, dt)``); between grid
    points the path is the straight line through the exact grid values, so
    ``E[X(t)] = x0 + drift t`` and ``Var[X(t)] = sigma^2 t`` hold exactly at grid times.

    Parameters
    ----------
    rng
        Source of randomness.
    sigma
        Volatility, units of ``X`` per sqrt(s) (>= 0).
    drift
        Mean rate, units of ``X`` per s.
    x0
        Value at ``t = 0``.
    dt, duration, extend
        See :class:`GridProcess`.
    """

    _owner = "BrownianMotion"

    def __init__(
        self,
        rng: np.random.Generator,
        *,
        sigma: float,
        drift: float = 0.0,
        x0: float = 0.0,
        dt: float = 0.01,
        duration: float = 60.0,
        extend: bool = True,
    ) -> None:
        self.sigma = check_nonnegative(self._owner, "sigma", sigma, "(units per sqrt(s))")
        self.drift = check_finite(self._owner, "drift", drift)
        self.x0 = check_finite(self._owner, "x0", x0)
        super().__init__(rng, dt=dt, duration=duration, extend=extend)

    def _first_chunk(self, rng: np.random.Generator, n: int) -> np.ndarray:
        return self._next_chunk(rng, 0.0, n, keep_first=True)

    def _next_chunk(
        self, rng: np.random.Generator, last: float, n: int, keep_first: bool = False
    ) -> np.ndarray:
        steps = rng.standard_normal(n) * math.sqrt(self.dt)
        w = np.cumsum(np.concatenate(([last], steps)))
        return w if keep_first else w[1:]

    def sample(self, t: ArrayLike) -> np.ndarray:
        """Value of ``X`` at time(s) ``t`` (s); see :meth:`GridProcess.sample`."""
        w = super().sample(t)
        return self.x0 + self.drift * np.asarray(t, dtype=float)[()] + self.sigma * w

    __call__ = sample

    def standard(self, t: ArrayLike) -> np.ndarray:
        """The standard Wiener path ``W(t)`` behind this process."""
        return super().sample(t)


class OrnsteinUhlenbeck(GridProcess):
    """Stationary Ornstein-Uhlenbeck process with exact discretisation on the grid.

    The path starts from the stationary distribution ``N(mean, std^2)``.

    ``dX = -(X - mean) / tau dt + std sqrt(2 / tau) dW``: stationary standard deviation
    ``std`` and autocorrelation ``exp(-|s| / tau)``. Grid values follow the exact transition
    ``X_{k+1} = mean + rho (X_k - mean) + std sqrt(1 - rho^2) Z_k`` with
    ``rho = exp(-dt / tau)``, so the statistics hold for any ``dt``.

    Parameters
    ----------
    rng
        Source of randomness.
    std
        Stationary standard deviation, units of ``X`` (>= 0).
    correlation_time
        ``tau``, s (> 0).
    mean
        Long-term mean.
    dt, duration, extend
        See :class:`GridProcess`.
    """

    _owner = "OrnsteinUhlenbeck"

    def __init__(
        self,
        rng: np.random.Generator,
        *,
        std: float,
        correlation_time: float,
        mean: float = 0.0,
        dt: float = 0.01,
        duration: float = 60.0,
        extend: bool = True,
    ) -> None:
        owner = self._owner
        self.std = check_nonnegative(owner, "std", std)
        self.correlation_time = check_positive(owner, "correlation_time", correlation_time, "s")
        self.mean = check_finite(owner, "mean", mean)
        self._rho = math.exp(-check_positive(owner, "dt", dt, "s") / self.correlation_time)
        super().__init__(rng, dt=dt, duration=duration, extend=extend)

    def _first_chunk(self, rng: np.random.Generator, n: int) -> np.ndarray:
        # The grid holds the unit-variance deviation (X - mean) / std, started from the
        # stationary distribution.
        first = float(rng.standard_normal())
        return np.concatenate(([first], self._next_chunk(rng, first, n)))

    def _next_chunk(self, rng: np.random.Generator, last: float, n: int) -> np.ndarray:
        rho = self._rho
        z = rng.standard_normal(n) * math.sqrt(1.0 - rho * rho)
        y, _ = lfilter([1.0], [1.0, -rho], z, zi=[rho * last])
        return y

    def sample(self, t: ArrayLike) -> np.ndarray:
        """Value of ``X`` at time(s) ``t`` (s); see :meth:`GridProcess.sample`."""
        return self.mean + self.std * super().sample(t)

    __call__ = sample

    def standard(self, t: ArrayLike) -> np.ndarray:
        """The unit-variance path ``(X - mean) / std`` behind this process."""
        return super().sample(t)

    def conditional_mean(self, t0: float, t: ArrayLike) -> np.ndarray:
        """``E[X(t) | X(t0)]`` for ``t >= t0``; the realised value for ``t <= t0``."""
        ta = as_times(t, self._owner)
        x0 = self.sample(float(t0))
        decay = np.exp(-np.maximum(ta - t0, 0.0) / self.correlation_time)
        pred = self.mean + (x0 - self.mean) * decay
        out = np.where(ta <= t0, self.sample(np.minimum(ta, t0)), pred)
        return out if out.ndim else out[()]
