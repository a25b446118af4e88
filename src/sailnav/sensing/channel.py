"""Sampling, hold and delay of one sensor on the control clock.

The loop sees the true state only at the control instants ``t_k = k dt``, so a sensor lives
on that clock: it takes a sample every ``period`` control steps (``k = 0, period, 2 period,
...``) and each sample becomes available ``delay`` steps after it was taken. At step ``k``
the reading is the latest available sample (held between updates); before the first sample
arrives the reading is the sample taken at ``k = 0`` (the instruments are on and settled
at the start).

Rate and delay in seconds are turned into whole steps by :func:`steps`: the nearest whole
multiple of ``dt``, halves rounded up; a rate at or above the control rate (or
``"control"``) gives a fresh sample every step.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

__all__ = ["Channel", "Reading", "Timing", "steps", "timing"]


def steps(seconds: float, dt: float) -> int:
    """``seconds`` as the nearest whole number of steps of ``dt`` (halves rounded up)."""
    return int(math.floor(seconds / dt + 0.5 + 1e-9))


@dataclass(frozen=True)
class Timing:
    """A sensor's clock in control steps.

    Attributes
    ----------
    period
        Steps between two samples (>= 1).
    delay
        Steps from a sample to its use (>= 0).
    dt
        The control interval (s).
    """

    period: int
    delay: int
    dt: float

    @property
    def period_s(self) -> float:
        """The effective sample period (s)."""
        return self.period * self.dt

    @property
    def delay_s(self) -> float:
        """The effective delay (s)."""
        return self.delay * self.dt


def timing(rate_hz: float | str, delay: float, dt: float) -> Timing:
    """The :class:`Timing` of a sensor sampled at ``rate_hz`` with ``delay`` seconds."""
    period = 1 if rate_hz == "control" else max(1, steps(1.0 / float(rate_hz), dt))
    return Timing(period=period, delay=steps(delay, dt), dt=dt)


@dataclass(frozen=True)
class Reading:
    """What a sensor delivers at one control step.

    Attributes
    ----------
    value
        The held, delayed sample.
    taken
        The control step at which that sample was taken.
    new
        Whether the sample arrived at this step (``False`` while it is held).
    """

    value: np.ndarray
    taken: int
    new: bool


class Channel:
    """Sample-and-hold with a delay of whole steps.

    Parameters
    ----------
    clock
        The sensor's :class:`Timing`.
    """

    def __init__(self, clock: Timing):
        self.clock = clock
        self._pending: deque[tuple[int, np.ndarray]] = deque()
        self._current: tuple[int, np.ndarray] | None = None

    def reset(self) -> None:
        """Forget every sample (a new run)."""
        self._pending.clear()
        self._current = None

    def is_sample_step(self, k: int) -> bool:
        """Whether a sample is taken at control step ``k``."""
        return k % self.clock.period == 0

    def update(self, k: int, sample: np.ndarray | None) -> Reading:
        """Record the sample taken at step ``k`` (if it is a sample step) and read.

        Parameters
        ----------
        k
            The control step, called once per step from 0 in order.
        sample
            The measured value at step ``k``; ignored (may be ``None``) if ``k`` is not a
            sample step.
        """
        if self.is_sample_step(k):
            if sample is None:
                raise ValueError(f"step {k} is a sample step: a sample is required")
            self._pending.append((k, np.array(sample, dtype=float)))
        new = False
        while self._pending and self._pending[0][0] + self.clock.delay <= k:
            self._current = self._pending.popleft()
            new = True
        if self._current is None:
            # Before the first sample arrives: the sample of step 0, not new.
            taken, value = self._pending[0]
            return Reading(value.copy(), taken, False)
        taken, value = self._current
        return Reading(value.copy(), taken, new)
