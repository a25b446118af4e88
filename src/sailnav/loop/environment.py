"""A run's environment: the wind and waves realised from the run's seed.

Also the wind the nominal plan is rolled out in (``planner.reference_wind``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sailnav.study import cache
from sailnav.study.scenario import Scenario
from sailnav.wind.base import ForecastView
from sailnav.wind.direction import ScriptedShiftWind

__all__ = ["Environment", "reference_wind"]


@dataclass
class Environment:
    """The realised wind and waves of one run.

    Attributes
    ----------
    wind
        The true wind (realised once on its own grid, sampled at any time).
    waves
        The generalized wave force (``None``: calm water).
    w0
        Speed and direction (``direction_to``, rad) of the wind at t = 0.
    """

    wind: object
    waves: object | None
    w0: tuple[float, float]

    @classmethod
    def realise(cls, sc: Scenario, rng: np.random.Generator) -> Environment:
        """Wind first, then waves, from ``rng`` (the run's environment generator)."""
        wind = sc.wind.build(rng, sc.duration + 10.0)
        waves = sc.waves.build(rng, sc.duration, wind_speed=sc.wind.speed) \
            if sc.waves is not None else None
        at0 = wind.at(np.array([0.0]))
        w0 = (float(np.ravel(at0.speed)[0]), float(np.ravel(at0.direction_to)[0]))
        return cls(wind, waves, w0)


def reference_wind(sc: Scenario, wind: object, w0: tuple[float, float],
                   t0: float = 0.0) -> object:
    """The wind a plan made at ``t0`` is rolled out in (``planner.reference_wind``).

    ``w0``: the wind's speed and direction at ``t0`` (the start, or the start of a
    mission's leg). ``"realised"``: the wind that will blow; ``"forecast"``: the wind
    expected at ``t0``; ``"planner"``: the direction at ``t0`` turning at the planner's drift.
    """
    kind = sc.planner.reference_wind
    if kind == "realised":
        return wind
    if kind == "forecast":
        return ForecastView(wind, t0)
    span = sc.duration + 10.0
    drift = cache.planner_problem(sc)["drift"]
    return ScriptedShiftWind(w0[0], w0[1] - drift * t0, w0[1] + drift * (span - t0), 0.0,
                             span)
