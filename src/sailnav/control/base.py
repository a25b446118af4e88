"""The controller interface shared by the NMPC and the guidance baselines.

A controller maps the measured state, the time and a reference to an input::

    u, info = controller.step(x, t, reference, wind)

``reference`` is a :class:`ReferenceWindow` (or anything with ``sample(times)``) giving the
desired position, heading and speed at future times; ``wind`` is the measured true wind
``[V_tw, alpha_tw]``. ``info`` is a :class:`StepInfo`. A controller never raises inside a
closed loop: a failed solve is reported in ``info`` and a fallback input is returned.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

__all__ = ["REFERENCE_FIELDS", "RETRY_KINDS", "Controller", "ReferenceWindow", "StepInfo"]

REFERENCE_FIELDS = ("x", "y", "psi", "speed")
"""Columns of a reference sample: NED position (m), heading (rad), speed (m/s)."""

RETRY_KINDS = ("none", "continued", "cold")
"""How a step's solve ended (``info.extra["retry"]``), in the order the attempts are made:
the first solve's iterate (applied or not), the continuation of a warm-started solve whose
iterate was not applied, the cold start after that. Controllers without retries report
``"none"``."""


@dataclass(frozen=True)
class ReferenceWindow:
    """A reference trajectory sampled on a time grid, linearly interpolated in between.

    Parameters
    ----------
    t
        Strictly increasing times (s).
    values
        Shape (len(t), 4): ``x, y, psi, speed`` (see :data:`REFERENCE_FIELDS`). Headings are
        unwrapped along time before interpolation.
    switching
        Optional flags, one per sample: the reference is in a planned tack switch there
        (the planner's deliberate passage through the wind).
    goal
        Optional ``(x, y)`` the path leads to (the planner's goal), for a controller that
        leaves the path (the tack pilot's beat heads there).
    """

    t: np.ndarray
    values: np.ndarray
    switching: np.ndarray | None = None
    goal: np.ndarray | None = None

    def __post_init__(self) -> None:
        t = np.asarray(self.t, dtype=float)
        v = np.array(self.values, dtype=float).reshape(len(t), len(REFERENCE_FIELDS))
        v[:, 2] = np.unwrap(v[:, 2])
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "values", v)
        if self.switching is not None:
            sw = np.asarray(self.switching, dtype=bool).reshape(len(t))
            object.__setattr__(self, "switching", sw)
        if self.goal is not None:
            object.__setattr__(self, "goal", np.asarray(self.goal, dtype=float).reshape(2))

    def switching_near(self, times: np.ndarray, pad: float = 0.0) -> np.ndarray:
        """Whether a planned switch is within ``pad`` seconds of each of ``times``."""
        times = np.atleast_1d(np.asarray(times, dtype=float))
        if self.switching is None or not self.switching.any():
            return np.zeros(times.shape, dtype=bool)
        ts = self.t[self.switching]
        return np.min(np.abs(times[:, None] - ts[None, :]), axis=1) <= pad + 1e-9

    def sample(self, times: np.ndarray) -> np.ndarray:
        """Reference at ``times`` (held constant beyond the ends), shape (len(times), 4)."""
        times = np.atleast_1d(np.asarray(times, dtype=float))
        return np.column_stack([np.interp(times, self.t, self.values[:, j])
                                for j in range(self.values.shape[1])])

    def nearest_time(self, point: np.ndarray, around: float, behind: float = 2.0,
                     ahead: float = 4.0) -> float:
        """Time of the path point nearest ``point = (x, y)``, searched near ``around``.

        Only the part of the path between ``around - behind`` and ``around + ahead`` (s) is
        searched, so that a path that comes back near itself (a tack, a loop) does not make
        the result jump to another leg. The segments between samples are searched exactly.
        """
        lo, hi = np.searchsorted(self.t, [around - behind, around + ahead])
        lo, hi = max(int(lo) - 1, 0), min(int(hi) + 1, len(self.t))
        if hi - lo < 2:
            return float(np.clip(around, self.t[0], self.t[-1]))
        a = self.values[lo:hi - 1, :2]
        ab = self.values[lo + 1:hi, :2] - a
        ap = np.asarray(point, dtype=float)[:2] - a
        s = np.clip(np.einsum("ij,ij->i", ap, ab) / np.maximum(
            np.einsum("ij,ij->i", ab, ab), 1e-12), 0.0, 1.0)
        d2 = np.sum((ap - s[:, None] * ab) ** 2, axis=1)
        j = int(np.argmin(d2))
        return float(self.t[lo + j] + s[j] * (self.t[lo + j + 1] - self.t[lo + j]))

    def retimed(self, offset: float) -> ReferenceWindow:
        """The same path with its clock shifted: ``retimed(d).sample(t)`` is ``sample(t + d)``.

        Called every control step with progress timing: the values (already unwrapped) and
        the flags are shared, not validated again.
        """
        out = object.__new__(ReferenceWindow)
        object.__setattr__(out, "t", self.t - offset)
        object.__setattr__(out, "values", self.values)
        object.__setattr__(out, "switching", self.switching)
        object.__setattr__(out, "goal", self.goal)
        return out

    @classmethod
    def straight_line(cls, start: np.ndarray, heading: float, speed: float,
                      t_end: float, dt: float = 0.2) -> ReferenceWindow:
        """A constant-heading, constant-speed line from ``start = (x, y)``."""
        t = np.arange(0.0, t_end + dt / 2, dt)
        x = start[0] + speed * t * np.cos(heading)
        y = start[1] + speed * t * np.sin(heading)
        return cls(t, np.column_stack([x, y, np.full_like(t, heading), np.full_like(t, speed)]))


@dataclass
class StepInfo:
    """What one controller step did.

    Attributes
    ----------
    status
        ``"ok"``, ``"failed"`` (fallback applied) or a solver-specific status string.
    success
        Whether the solver reported success.
    iterations
        Solver iterations (0 for non-iterative controllers).
    solve_time
        Wall time of the solve (s).
    cost
        Optimal cost (NaN when not applicable).
    max_slack
        Largest slack of the soft constraints (0 when none). The NMPC reports the
        controllability margins here (normalised units); its terminal set's slack is in
        ``extra["terminal_slack"]``.
    fallback
        Whether the returned input came from the fallback rule.
    margins
        Constraint margins along the prediction, shape (N + 1, n_margins) for the NMPC
        (nodes 0..N), if computed. A controller may defer them (:meth:`defer_margins`):
        they are a report, not an input, so the NMPC evaluates them when they are first
        read, outside the step that the closed loop times.
    predicted
        Predicted states, shape (N + 1, 8), if any.
    extra
        Solver-specific details.
    """

    status: str = "ok"
    success: bool = True
    iterations: int = 0
    solve_time: float = 0.0
    cost: float = float("nan")
    max_slack: float = 0.0
    fallback: bool = False
    predicted: np.ndarray | None = None
    extra: dict[str, Any] = field(default_factory=dict)
    _margins: np.ndarray | None = field(default=None, repr=False)
    _deferred: Callable[[], np.ndarray] | None = field(default=None, repr=False,
                                                        compare=False)

    @property
    def margins(self) -> np.ndarray | None:
        """The margins (evaluated now if they were deferred)."""
        if self._deferred is not None:
            self._margins, self._deferred = np.asarray(self._deferred()), None
        return self._margins

    @margins.setter
    def margins(self, value: np.ndarray | None) -> None:
        self._margins, self._deferred = value, None

    def defer_margins(self, evaluate: Callable[[], np.ndarray]) -> None:
        """Let ``margins`` be computed by ``evaluate()`` when first read (then kept)."""
        self._deferred = evaluate


@runtime_checkable
class Controller(Protocol):
    """Anything with ``step(x, t, reference, wind) -> (u, StepInfo)`` and ``reset()``.

    Attributes
    ----------
    dt
        Control interval (s).
    horizon
        Reference samples the controller reads ahead (at ``dt`` spacing).
    wants_forecast
        Whether ``step`` uses a wind forecast over the horizon (its ``wind_forecast``).
    families
        The controllability-constraint families of ``StepInfo.margins``' columns, in order
        (empty when the controller reports none).
    """

    dt: float
    horizon: int
    wants_forecast: bool
    families: tuple[str, ...]

    def step(self, x: np.ndarray, t: float, reference: ReferenceWindow,
             wind: np.ndarray, wind_forecast: np.ndarray | None = None
             ) -> tuple[np.ndarray, StepInfo]:
        """Input for state ``x`` at time ``t``."""
        ...

    def reset(self) -> None:
        """Forget warm starts and counters (a new run)."""
        ...
