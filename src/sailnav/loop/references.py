"""Reference providers: what the controller is asked to track at each control step.

A provider is built once per run and asked every step for the :class:`ReferenceWindow`
the controller tracks, from the time, the boat's (measured) position and heading and the
measured wind. ``RolloutReference`` reads a plan rolled out once before the run, at the
clock time or from the path point nearest the boat; ``OnlineReference`` re-plans from the
boat at every step.
"""

from __future__ import annotations

from typing import Literal, Protocol

import numpy as np

from sailnav.control.base import ReferenceWindow
from sailnav.planner import OnlinePlanner

__all__ = ["OnlineReference", "ReferenceProvider", "RolloutReference"]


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

    def __init__(self, planner: OnlinePlanner):
        self.planner = planner

    def at(self, t: float, position: np.ndarray, heading: float,
           wind: np.ndarray) -> ReferenceWindow:
        """The reference to track from time ``t``."""
        return self.planner.step(t, position, wind[0], wind[1], heading=heading)
