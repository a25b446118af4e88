"""Reference providers: what the controller is asked to track at each control step.

A provider is built once per run and asked every step for the :class:`ReferenceWindow`
the controller tracks, from the time, the boat's (measured) position and heading and the
measured wind. ``RolloutReference`` reads a plan rolled out once before the run, at the
clock time or from the path point nearest the boat; ``OnlineReference`` re-plans from the
boat at every step. :func:`nominal_reference` and :func:`online_planner` build either from
an expected-time plan or from a deadline plan (whose policy depends on the time left to the
deadline), so every controller tracks either the same way.
"""

from __future__ import annotations

from typing import Any, Literal, Protocol

import numpy as np

from sailnav.control.base import ReferenceWindow
from sailnav.errors import ConfigError
from sailnav.planner import (
    DeadlineResult,
    OnlineDeadlinePlanner,
    OnlinePlanner,
    Reference,
    rollout,
    rollout_deadline,
)
from sailnav.wind.base import Wind

__all__ = ["OnlineReference", "ReferenceProvider", "RolloutReference", "nominal_reference",
           "online_planner"]


def _deadline_of(deadline: float | None) -> float:
    if deadline is None:
        raise ConfigError("a deadline plan needs the deadline (planner.deadline)",
                          key="planner.deadline")
    return float(deadline)


def nominal_reference(plan: Any, start: Any, goal: Any, wind: Wind, *,
                      deadline: float | None = None, **kwargs: Any) -> Reference:
    """The plan rolled out open-loop, whichever its objective.

    :func:`~sailnav.planner.rollout` for an expected-time plan,
    :func:`~sailnav.planner.rollout_deadline` (``deadline``: clock time, s) for a deadline
    plan; ``kwargs`` as theirs.
    """
    if isinstance(plan, DeadlineResult):
        return rollout_deadline(plan, start, goal, wind, _deadline_of(deadline), **kwargs)
    return rollout(plan, start, goal, wind, **kwargs)


def online_planner(plan: Any, goal: Any, *, deadline: float | None = None,
                   **kwargs: Any) -> OnlinePlanner | OnlineDeadlinePlanner:
    """The re-planner of a plan, whichever its objective.

    :class:`~sailnav.planner.OnlinePlanner`, or :class:`~sailnav.planner.OnlineDeadlinePlanner`
    (``deadline``: clock time, s) for a deadline plan; ``kwargs`` as theirs.
    """
    if isinstance(plan, DeadlineResult):
        return OnlineDeadlinePlanner(plan, goal, _deadline_of(deadline), **kwargs)
    return OnlinePlanner(plan, goal, **kwargs)


class ReferenceProvider(Protocol):
    """What the loop asks for at every control step."""

    def at(self, t: float, position: np.ndarray, heading: float,
           wind: np.ndarray) -> ReferenceWindow:
        """The reference to track from time ``t``."""
        ...


class RolloutReference:
    """A plan rolled out before the run, read by clock time or by progress along it.

    Parameters
    ----------
    window
        The rolled-out plan.
    timing
        ``"time"``: at the clock time; ``"progress"``: from the path point nearest the boat
        onwards, at the plan's speed.
    dt
        The control interval (s): how far the progress search looks ahead of the last point.
    """

    def __init__(self, window: ReferenceWindow, timing: Literal["time", "progress"],
                 dt: float):
        self.window = window
        self.timing = timing
        self.dt = dt
        self._progress = 0.0

    def at(self, t: float, position: np.ndarray, heading: float,
           wind: np.ndarray) -> ReferenceWindow:
        """The reference to track from time ``t``."""
        if self.timing == "progress":
            self._progress = self.window.nearest_time(position, self._progress + self.dt)
            return self.window.retimed(self._progress - t)
        return self.window


class OnlineReference:
    """The planner's policy rolled out from the boat in the measured wind at every step."""

    def __init__(self, planner: OnlinePlanner | OnlineDeadlinePlanner):
        self.planner = planner

    def at(self, t: float, position: np.ndarray, heading: float,
           wind: np.ndarray) -> ReferenceWindow:
        """The reference to track from time ``t``."""
        return self.planner.step(t, position, wind[0], wind[1], heading=heading)
