"""Scenario-tree branches of the wind for a multi-stage NMPC.

The direction follows the planner's model ``d beta = a dt + sigma dW``, so its increment over
a duration ``tau`` (the robust horizon) is ``N(a tau, sigma^2 tau)``. The branches are the
``M``-point Gauss-Hermite rule of that normal law (probabilists' Hermite polynomials,
:func:`numpy.polynomial.hermite_e.hermegauss`, weights divided by ``sqrt(2 pi)``)::

    increment_i = a tau + sigma sqrt(tau) x_i,     weight_i = w_i / sqrt(2 pi)

which integrates every polynomial of degree ``<= 2 M - 1`` in the increment exactly (``M = 1``:
the mean; ``M = 3``: the mean and ``+- sqrt(3)`` standard deviations, weights 1/6, 2/3, 1/6).
With ``sigma = 0`` every node is ``a tau``.

Along the horizon, branch ``i`` follows the conditional mean of the direction given its
increment over ``tau`` (the Brownian bridge mean, linear in time), then drifts::

    path_i(t) = increment_i t / tau                 for t <= tau
    path_i(t) = increment_i + a (t - tau)           for t > tau

so the weighted mean of the paths is the forecast ``a t`` at every time, and every branch holds
the measured direction at ``t = 0`` (the first stage, whose input is shared).

Optional speed branches: a Gauss-Hermite rule of a speed offset ``N(0, std^2)`` (``std`` for
instance the gust intensity times the mean speed, or the estimated speed spread), ramped in
over ``tau`` like the direction and held after it; a speed is never below 0. Direction and
speed branches combine as a product tree (:func:`wind_branches`), direction outer.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.polynomial.hermite_e import hermegauss
from numpy.typing import ArrayLike

from sailnav.errors import ConfigError
from sailnav.wind._checks import check_finite, check_nonnegative, check_positive

__all__ = ["MAX_BRANCHES", "DirectionBranches", "SpeedBranches", "WindBranches",
           "direction_branches", "speed_branches", "wind_branches"]

MAX_BRANCHES = 9
"""Most nodes of one factor's rule (the controller is meant for M = 1, 3, 5)."""


def _check_m(owner: str, m: int) -> int:
    if isinstance(m, bool) or not isinstance(m, int | np.integer) or not 1 <= m <= MAX_BRANCHES:
        raise ConfigError(f"{owner}: parameter 'm' = {m!r} is not allowed; allowed range: an "
                          f"integer in [1, {MAX_BRANCHES}]", key="m")
    return int(m)


def _rule(m: int) -> tuple[np.ndarray, np.ndarray]:
    """Standard-normal Gauss-Hermite nodes and weights (weights sum to 1)."""
    x, w = hermegauss(m)
    return x, w / math.sqrt(2.0 * math.pi)


def _ramp(t: np.ndarray, tau: float) -> np.ndarray:
    return np.clip(t / tau, 0.0, 1.0)


@dataclass(frozen=True)
class DirectionBranches:
    """Gauss-Hermite branches of the direction increment over ``tau``.

    Attributes
    ----------
    increments
        Direction increment of each branch over ``tau``, rad, (M,) ascending.
    weights
        Probabilities of the branches, (M,), summing to 1.
    standard_nodes
        The rule's standard-normal nodes ``x_i``.
    drift, sigma, tau
        ``a`` (rad/s), volatility (rad/sqrt(s)) and the duration (s) of the increment.
    """

    increments: np.ndarray
    weights: np.ndarray
    standard_nodes: np.ndarray
    drift: float
    sigma: float
    tau: float

    @property
    def m(self) -> int:
        """Number of branches."""
        return int(self.increments.size)

    def path(self, times: ArrayLike) -> np.ndarray:
        """Direction change of each branch at ``times`` (s from now), (M, len(times)), rad."""
        t = np.atleast_1d(np.asarray(times, dtype=float))
        lin = self.increments[:, None] * _ramp(t, self.tau)[None, :]
        return lin + self.drift * np.maximum(t - self.tau, 0.0)[None, :]


@dataclass(frozen=True)
class SpeedBranches:
    """Gauss-Hermite branches of a speed offset ``N(0, std^2)``.

    Attributes
    ----------
    offsets
        Speed offset of each branch, m/s, (M,).
    weights
        Probabilities, (M,), summing to 1.
    std
        Standard deviation of the offset, m/s.
    """

    offsets: np.ndarray
    weights: np.ndarray
    std: float

    @property
    def m(self) -> int:
        """Number of branches."""
        return int(self.offsets.size)


def direction_branches(drift: float, sigma: float, tau: float, m: int = 3) -> DirectionBranches:
    """Branches of the direction increment ``N(drift tau, sigma^2 tau)``.

    Parameters
    ----------
    drift
        ``a``, rad/s (finite).
    sigma
        Volatility, rad/sqrt(s) (>= 0).
    tau
        Duration of the increment (the robust horizon), s (> 0).
    m
        Number of branches, 1 ..  :data:`MAX_BRANCHES`.

    Returns
    -------
    DirectionBranches
        Nodes exact for the increment's moments up to order ``2 m - 1``.

    Examples
    --------
    >>> br = direction_branches(0.0, 1.0, 1.0, 3)
    >>> np.round(br.increments ** 2 @ br.weights, 12)
    np.float64(1.0)
    """
    o = "direction_branches"
    a = check_finite(o, "drift", drift)
    s = check_nonnegative(o, "sigma", sigma, "rad/sqrt(s)")
    tau = check_positive(o, "tau", tau, "s")
    x, w = _rule(_check_m(o, m))
    inc = a * tau + s * math.sqrt(tau) * x
    return DirectionBranches(increments=inc, weights=w, standard_nodes=x, drift=a, sigma=s,
                             tau=tau)


def speed_branches(std: float, m: int = 3) -> SpeedBranches:
    """Branches of a speed offset ``N(0, std^2)`` (m/s; ``std >= 0``, ``m`` as above)."""
    o = "speed_branches"
    s = check_nonnegative(o, "std", std, "m/s")
    x, w = _rule(_check_m(o, m))
    return SpeedBranches(offsets=s * x, weights=w, std=s)


@dataclass(frozen=True)
class WindBranches:
    """The branches of a scenario tree: direction increment and speed offset per branch.

    Attributes
    ----------
    direction
        The direction factor.
    speed
        The speed factor, or ``None`` (the measured speed in every branch).
    direction_increments, speed_offsets, weights
        Per branch (M = M_direction x M_speed, direction outer), the increment over ``tau``
        (rad), the speed offset (m/s) and the probability.
    direction_index
        The direction node of each branch.
    """

    direction: DirectionBranches
    speed: SpeedBranches | None
    direction_increments: np.ndarray
    speed_offsets: np.ndarray
    weights: np.ndarray
    direction_index: np.ndarray

    @property
    def m(self) -> int:
        """Number of branches."""
        return int(self.weights.size)

    @property
    def tau(self) -> float:
        """Duration over which the branches spread, s."""
        return self.direction.tau

    def winds(self, speed: float, direction_to: float, dt: float, n: int) -> np.ndarray:
        """The wind ``[V_tw, alpha_tw]`` of every branch at the shooting nodes ``k dt``.

        Parameters
        ----------
        speed, direction_to
            The measured wind (m/s, rad).
        dt
            Shooting interval, s.
        n
            Number of intervals (the wind is held over each).

        Returns
        -------
        numpy.ndarray
            (M, n, 2): each branch's wind parameters, stage by stage.
        """
        t = dt * np.arange(n)
        dirs = direction_to + self.direction.path(t)[self.direction_index]
        spd = np.maximum(speed + self.speed_offsets[:, None] * _ramp(t, self.tau)[None, :],
                         0.0)
        return np.stack([spd, dirs], axis=-1)


def wind_branches(direction: DirectionBranches,
                  speed: SpeedBranches | None = None) -> WindBranches:
    """The product tree of a direction factor and an optional speed factor."""
    if speed is None:
        return WindBranches(direction=direction, speed=None,
                            direction_increments=direction.increments.copy(),
                            speed_offsets=np.zeros(direction.m), weights=direction.weights.copy(),
                            direction_index=np.arange(direction.m))
    i_d, i_s = np.divmod(np.arange(direction.m * speed.m), speed.m)
    return WindBranches(direction=direction, speed=speed,
                        direction_increments=direction.increments[i_d],
                        speed_offsets=speed.offsets[i_s],
                        weights=direction.weights[i_d] * speed.weights[i_s],
                        direction_index=i_d)
