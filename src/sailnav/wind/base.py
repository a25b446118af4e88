"""The true-wind interface every wind process implements, and the file-boundary conversion.

Inside sailnav the wind is a speed (m/s) and ``direction_to`` (rad): the direction the wind
blows TO, measured like the heading ``psi`` (clockwise from North in the NED frame). This is
the model's ``alpha_tw``; a wind *from* the North has ``direction_to = pi``. Scenario files
give the direction the wind comes FROM in degrees clockwise from North; convert once, here.
"""

from __future__ import annotations

from typing import NamedTuple, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

__all__ = [
    "ForecastView",
    "Wind",
    "WindSample",
    "direction_to_from_deg",
    "from_deg_from_direction_to",
    "wrap_pi",
]


class WindSample(NamedTuple):
    """True wind at one or more times.

    Attributes
    ----------
    speed
        True wind speed, m/s.
    direction_to
        Direction the wind blows to, rad, clockwise from North (the model's ``alpha_tw``).
    """

    speed: np.ndarray
    direction_to: np.ndarray


@runtime_checkable
class Wind(Protocol):
    """A true-wind realisation: deterministic once constructed (randomness drawn at init)."""

    def at(self, t: ArrayLike) -> WindSample:
        """Wind at time(s) ``t`` (s); vectorised over arrays of times."""
        ...

    def forecast(self, t0: float, t: ArrayLike) -> WindSample:
        """Expected wind at times ``t >= t0`` given the realisation up to ``t0``.

        Used by controllers that predict the wind over their horizon; a process without
        a predictable part returns the value at ``t0`` (persistence).
        """
        ...


class ForecastView:
    """The wind as forecast at ``t0``: ``at(t)`` is ``wind.forecast(t0, t)``.

    What a plan made at ``t0`` expects (for the planner's SDE wind: the drift, none of the
    Brownian part that follows; for a scripted shift: the script). Deterministic.
    """

    def __init__(self, wind: Wind, t0: float = 0.0):
        self.wind = wind
        self.t0 = float(t0)

    def at(self, t: ArrayLike) -> WindSample:
        """Forecast wind at time(s) ``t``."""
        return self.wind.forecast(self.t0, t)

    def forecast(self, t0: float, t: ArrayLike) -> WindSample:
        """The forecast itself (it does not change with later information)."""
        return self.wind.forecast(self.t0, t)


def wrap_pi(angle: ArrayLike) -> np.ndarray:
    """Wrap angles (rad) into [-pi, pi)."""
    a = np.asarray(angle, dtype=float)
    return (a + np.pi) % (2.0 * np.pi) - np.pi


def direction_to_from_deg(from_deg: ArrayLike) -> np.ndarray:
    """Convert a file's 'wind from' bearing (deg, clockwise from North) to ``direction_to`` (rad).

    Examples
    --------
    >>> float(direction_to_from_deg(0.0))  # wind from the North blows to the South
    3.141592653589793
    """
    return np.deg2rad(np.asarray(from_deg, dtype=float)) + np.pi


def from_deg_from_direction_to(direction_to: ArrayLike) -> np.ndarray:
    """Inverse of :func:`direction_to_from_deg`: 'wind from' bearing in degrees in [0, 360)."""
    return np.rad2deg(np.asarray(direction_to, dtype=float) - np.pi) % 360.0
