"""Line-of-sight line following (Jaulin & Le Bars 2012), the usual sailing-robot baseline.

The controller follows a line segment ``a -> b`` with a corridor of half-width ``r``:

- cross-track error ``e = det(unit(b - a), m - a)`` (``m`` the boat's NED position; in NED,
  ``e > 0`` means the boat is to starboard of the line, looking from ``a`` to ``b``);
- tack side ``q = sign(e)`` when ``|e| > r``, kept otherwise (hysteresis: the boat tacks
  only at the corridor's edges);
- nominal heading ``theta* = phi - (2 gamma_inf / pi) atan(e / r)`` with ``phi`` the
  bearing of ``b - a``;
- if ``cos(psi_w - theta*) + cos(zeta) < 0`` (``theta*`` in the no-go zone), or
  ``|e| < r`` and ``cos(psi_w - phi) + cos(zeta) < 0`` (the line itself is upwind), the
  target is close-hauled, ``theta_bar = pi + psi_w - q zeta``; else ``theta_bar = theta*``;
- rudder ``delta_r = -delta_r_max sin(psi - theta_bar)`` when ``cos(psi - theta_bar) >= 0``,
  else ``-delta_r_max sign(sin(psi - theta_bar))`` (full rudder for a large error);
- sheet ``delta_s_bar = (pi / 2) ((cos(psi_w - theta_bar) + 1) / 2)^(log(pi / (2 beta)) /
  log 2)``.

``psi_w`` is the direction the wind blows TO (``alpha_tw``). Every angle is a bearing in the
NED plane (clockwise from North, ``atan2(dy, dx)``), so the paper's formulas carry over
unchanged; only the rudder changes sign: here a positive ``delta_r`` turns the boat to
starboard (increases ``psi``), while the paper's positive rudder decreases the heading.

Where the line comes from (:data:`LINE_MODES`, see :class:`LOSController`):

``"ends"`` (default)
    From the first to the last sample of the reference window. With the closed loop's
    open-loop plan rollout (``planner.mode = "rollout"``) that is the start -> arrival-point
    line: the controller does its own tacking inside the corridor, independent of the
    planner's tack decisions (the classic use of the law). With online re-planning the
    window starts at the boat, so the line is the planner's local direction.
``"lookahead"``
    From the reference at ``t`` to the reference at ``t + lookahead`` seconds: the line
    follows the planned legs (and so the planner's tacks).

The target heading ``theta_bar`` is never inside the no-go zone (``cos(psi_w - theta_bar) +
cos(zeta) >= 0``), so the law never steers head to wind; the boat passes through the zone
only while tacking (with full rudder once the heading error exceeds 90 deg). The rudder law
is proportional: a steady sail yaw moment leaves a steady heading error (the boat pinches a
few degrees close-hauled), as in the published law.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import Field

from sailnav.control.base import ReferenceWindow, StepInfo
from sailnav.model.yacht import YachtModel
from sailnav.schema import Strict

__all__ = ["LINE_MODES", "LOSController", "LOSParams", "LOSSettings", "los_law"]

LINE_MODES = ("ends", "lookahead")
"""Where the followed segment comes from (see the module docstring)."""


class LOSSettings(Strict):
    """Line-of-sight guidance (Jaulin & Le Bars 2012) settings, as a file gives them.

    The ``[controller.los]`` table of a scenario (and the ``los`` table of a study's
    controller). ``corridor`` r (m), ``gamma_inf`` (deg), close-hauled angle ``zeta`` (deg),
    rudder gain ``delta_r_max`` (deg) and the sail law's ``beta`` (deg). ``line``: the line
    followed, ``"ends"`` (from the start to the plan's last point) or ``"lookahead"`` (the
    reference from now to ``lookahead`` seconds ahead, re-taken every step).
    :meth:`LOSParams.from_settings` converts them to the law's SI parameters.
    """

    corridor: Annotated[float, Field(gt=0, le=1000, allow_inf_nan=False)] = 8.0
    gamma_inf_deg: Annotated[float, Field(gt=0, lt=90)] = 45.0
    zeta_deg: Annotated[float, Field(gt=0, lt=90)] = 55.0
    delta_r_max_deg: Annotated[float, Field(gt=0, le=90)] = 45.0
    beta_deg: Annotated[float, Field(gt=0, lt=90)] = 45.0
    line: Literal["ends", "lookahead"] = "ends"
    lookahead: Annotated[float, Field(gt=0, le=600, allow_inf_nan=False)] = 5.0


@dataclass(frozen=True)
class LOSParams:
    """Parameters of the line-following law, in SI units (rad, m, s).

    Parameters
    ----------
    corridor
        Corridor half-width ``r`` (m): the boat tacks when ``|e|`` exceeds it.
    gamma_inf
        Heading offset towards the line far from it (rad).
    zeta
        Close-hauled angle to the true wind (rad): the no-go half-angle.
    delta_r_max
        Rudder gain and bound (rad); clipped to the boat's rudder limit.
    beta
        Sail law parameter (rad): the sheet on a beam reach.
    line
        ``"ends"`` or ``"lookahead"`` (:data:`LINE_MODES`).
    lookahead
        Length in time (s) of the ``"lookahead"`` segment.
    """

    corridor: float = 8.0
    gamma_inf: float = math.radians(45.0)
    zeta: float = math.radians(55.0)
    delta_r_max: float = math.radians(45.0)
    beta: float = math.radians(45.0)
    line: Literal["ends", "lookahead"] = "ends"
    lookahead: float = 5.0

    def __post_init__(self) -> None:
        checks = {"corridor": self.corridor > 0, "gamma_inf": 0 < self.gamma_inf < math.pi / 2,
                  "zeta": 0 < self.zeta < math.pi / 2,
                  "delta_r_max": 0 < self.delta_r_max <= math.pi / 2,
                  "beta": 0 < self.beta < math.pi / 2, "lookahead": self.lookahead > 0}
        bad = [k for k, ok in checks.items() if not ok]
        if bad:
            raise ValueError(f"LOSParams: out of range: {', '.join(bad)} (corridor, lookahead "
                             "> 0; gamma_inf, zeta, beta in (0, pi/2); delta_r_max in (0, "
                             "pi/2])")
        if self.line not in LINE_MODES:
            raise ValueError(f"LOSParams.line must be one of {LINE_MODES}, got {self.line!r}")

    @classmethod
    def from_settings(cls, settings: LOSSettings | LOSParams | None = None,
                      **overrides: Any) -> LOSParams:
        """The law's parameters from :class:`LOSSettings` (degrees), from parameters, or defaults.

        ``overrides`` replace single parameters (SI units, e.g. ``delta_r_max`` in rad).
        """
        if settings is None:
            return cls(**overrides)
        if isinstance(settings, LOSParams):
            return replace(settings, **overrides)
        if not isinstance(settings, LOSSettings):
            raise TypeError(f"LOS settings must be LOSSettings or LOSParams, got "
                            f"{type(settings).__name__}")
        kw: dict[str, Any] = {
            "corridor": settings.corridor, "line": settings.line,
            "lookahead": settings.lookahead,
            "gamma_inf": math.radians(settings.gamma_inf_deg),
            "zeta": math.radians(settings.zeta_deg),
            "delta_r_max": math.radians(settings.delta_r_max_deg),
            "beta": math.radians(settings.beta_deg)}
        return cls(**{**kw, **overrides})


def _wrap(a: float) -> float:
    return math.atan2(math.sin(a), math.cos(a))


def los_law(m: np.ndarray, psi: float, psi_w: float, a: np.ndarray, b: np.ndarray, q: float,
            p: LOSParams) -> tuple[float, float, float, dict[str, Any]]:
    """One evaluation of the Jaulin & Le Bars law.

    Parameters
    ----------
    m
        Boat NED position (m).
    psi
        Heading (rad, clockwise from North).
    psi_w
        Direction the true wind blows TO (rad).
    a, b
        Segment ends (NED, m); ``b != a``.
    q
        Current tack side (+-1; 0 lets the law pick it from ``e``).
    p
        Parameters.

    Returns
    -------
    delta_r, delta_s_bar, q, details
        Rudder (positive: to starboard), sheet, the updated tack side, and ``e``,
        ``theta_bar``, ``close_hauled``.
    """
    d = np.asarray(b, dtype=float) - np.asarray(a, dtype=float)
    norm = math.hypot(d[0], d[1])
    ux, uy = d[0] / norm, d[1] / norm
    rel = np.asarray(m, dtype=float) - np.asarray(a, dtype=float)
    e = ux * rel[1] - uy * rel[0]
    r = p.corridor
    if abs(e) > r or q == 0:
        q = 1.0 if e >= 0 else -1.0
    phi = math.atan2(d[1], d[0])
    theta_star = phi - (2.0 * p.gamma_inf / math.pi) * math.atan(e / r)
    cz = math.cos(p.zeta)
    close = (math.cos(psi_w - theta_star) + cz < 0) or (
        abs(e) < r and math.cos(psi_w - phi) + cz < 0)
    theta_bar = _wrap(math.pi + psi_w - q * p.zeta) if close else _wrap(theta_star)
    err = psi - theta_bar
    if math.cos(err) >= 0:
        delta_r = -p.delta_r_max * math.sin(err)
    else:
        delta_r = -p.delta_r_max * math.copysign(1.0, math.sin(err))
    expo = math.log(math.pi / (2.0 * p.beta)) / math.log(2.0)
    base = max((math.cos(psi_w - theta_bar) + 1.0) / 2.0, 0.0)
    delta_s = (math.pi / 2.0) * base**expo
    return delta_r, delta_s, q, {"e": e, "theta_bar": theta_bar, "close_hauled": close}


class LOSController:
    """Line-of-sight line following behind the controller interface.

    Parameters
    ----------
    model
        The yacht model (only its rudder limit is used).
    settings
        :class:`LOSSettings` (a scenario's ``[controller.los]``, degrees), the law's
        :class:`LOSParams`, or ``None`` for the defaults.
    line, lookahead
        Override the segment mode and the look-ahead time (default: the settings' when they
        have them, else ``"ends"`` and 5 s).
    dt
        Nominal control interval (s); the law itself is static.

    Attributes
    ----------
    params
        The resolved :class:`LOSParams`.
    q
        Current tack side (+1: the boat was last beyond the starboard edge of the corridor).
    n_tack_switches
        Changes of ``q`` since the last reset.
    """

    def __init__(self, model: YachtModel, settings: LOSSettings | LOSParams | None = None, *,
                 line: Literal["ends", "lookahead"] | None = None,
                 lookahead: float | None = None, dt: float = 0.2):
        over: dict[str, Any] = {}
        if line is not None:
            over["line"] = line
        if lookahead is not None:
            over["lookahead"] = lookahead
        self.params = LOSParams.from_settings(settings, **over)
        rmax = math.radians(model.boat.rudder.max_angle_deg)
        if self.params.delta_r_max > rmax:
            self.params = replace(self.params, delta_r_max=rmax)
        self.model = model
        self.dt = float(dt)
        self.settings = settings
        self.reset()

    wants_forecast = False
    """Guidance acts on the measured wind only."""
    families: tuple[str, ...] = ()
    """No controllability margins are predicted."""

    @property
    def horizon(self) -> int:
        """Reference samples wanted ahead (enough for the look-ahead segment)."""
        return max(10, math.ceil(self.params.lookahead / self.dt))

    def reset(self) -> None:
        """Forget the tack side and the last line (a new run)."""
        self.q = 0.0
        self.n_tack_switches = 0
        self._line: tuple[np.ndarray, np.ndarray] | None = None

    def _segment(self, t: float, reference: Any) -> tuple[np.ndarray, np.ndarray]:
        p = self.params
        if p.line == "ends" and hasattr(reference, "t"):
            ends = reference.sample([reference.t[0], reference.t[-1]])
        else:
            ends = np.asarray(reference.sample([t, t + p.lookahead]))
        a, b = ends[0, :2], ends[1, :2]
        if math.hypot(*(b - a)) > 1e-6:
            self._line = (a, b)
        elif self._line is None:  # a degenerate first segment: along the reference heading
            psi = float(ends[0, 2])
            self._line = (a, a + np.array([math.cos(psi), math.sin(psi)]))
        return self._line

    def _initial_side(self, psi: float, psi_w: float) -> float:
        """The tack whose close-hauled heading is nearer the current heading."""
        z = self.params.zeta
        d_plus = abs(_wrap(psi - (math.pi + psi_w - z)))
        d_minus = abs(_wrap(psi - (math.pi + psi_w + z)))
        return 1.0 if d_plus <= d_minus else -1.0

    def step(self, x: np.ndarray, t: float, reference: ReferenceWindow | Any,
             wind: np.ndarray, wind_forecast: np.ndarray | None = None
             ) -> tuple[np.ndarray, StepInfo]:
        """Input ``[delta_r, delta_s_bar]`` for state ``x`` at time ``t``.

        Parameters
        ----------
        x
            Measured state (8).
        t
            Time (s).
        reference
            A :class:`~sailnav.control.base.ReferenceWindow` (or anything with ``sample``).
        wind
            Measured true wind ``[V_tw, alpha_tw]``.
        wind_forecast
            Ignored (the law uses the measured wind).
        """
        t0 = time.perf_counter()
        p = self.params
        x = np.asarray(x, dtype=float)
        psi, psi_w = float(x[3]), float(np.asarray(wind, dtype=float)[1])
        a, b = self._segment(t, reference)
        q_in = self.q
        if q_in == 0:
            # Start on the tack the boat is already on if it is inside the corridor.
            d = b - a
            n = math.hypot(*d)
            e = (d[0] * (x[1] - a[1]) - d[1] * (x[0] - a[0])) / n
            q_in = self._initial_side(psi, psi_w) if abs(e) <= p.corridor else 0.0
        delta_r, delta_s, q, det = los_law(x[:2], psi, psi_w, a, b, q_in, p)
        if self.q != 0 and q != self.q:
            self.n_tack_switches += 1
        self.q = q
        u = np.array([float(np.clip(delta_r, -p.delta_r_max, p.delta_r_max)),
                      float(np.clip(delta_s, 0.0, math.pi / 2.0))])
        info = StepInfo(status="ok", success=True, iterations=0,
                        solve_time=time.perf_counter() - t0,
                        extra={**det, "q": q, "line_a": a, "line_b": b})
        return u, info
