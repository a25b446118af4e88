"""The controller's own tack decision: beat to windward when the reference heads into the wind.

A reference rolled out in a wind the planner expected can point into the true wind's no-go
zone, where no input gives surge authority (the controllability analysis: the sail's thrust
vanishes head to wind). Tracking it stalls the boat head to wind; refusing to tack keeps it
sailing away. :class:`TackPilot` sits between the reference and the NMPC:

- While the reference's heading over the horizon is sailable, the reference passes
  unchanged; its planned tacks are followed (no decision near a planned switch).
- When its present heading has been within ``enter_deg`` of the measured wind's direction
  for ``dwell`` seconds, and the measured wind turns more slowly than ``max_turn_rate_deg``
  (a line fitted to its direction over ``rate_window`` seconds: in a wind turning faster the
  wind itself takes the goal out of the no-go zone sooner than a tack would),
  the pilot beats towards the reference's goal (``ReferenceWindow.goal``; its last point
  when it has none) or its look-ahead point (``target``): a reference from the boat along
  the close-hauled course ``wind_from + q * beat_angle`` of tack ``q``, at the reference's
  speed, or straight at the target once it can be fetched.
- It tacks (``q -> -q``) when the boat is more than ``band`` metres to the side of the wind
  axis through the target, or when the target lies beyond the other tack's lay line, and
  at most once per ``min_interval`` seconds (hysteresis). A tack is a heading turn over
  ``turn_time`` seconds flagged as a planned switch, so the NMPC suspends its
  controllability rows over the turn exactly as for a tack of the planner.
- It returns to the reference when the reference's heading is ``exit_deg`` or more off the
  wind again. After the plan's end (its last point held), the test reads the bearing to
  its goal, and a beat begun there goes on to the goal (the held end is no course to
  follow).

Every change of mode or tack is an event (``TackPilot.events``, and the step's
``info.extra["tack_event"]``).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from sailnav.control.base import ReferenceWindow

__all__ = ["TackEvent", "TackPilot"]


def _wrap(a: float) -> float:
    return float(np.arctan2(np.sin(a), np.cos(a)))


@dataclass(frozen=True)
class TackEvent:
    """A decision of the pilot: ``kind`` is ``"beat"``, ``"tack"`` or ``"follow"``."""

    t: float
    kind: str
    side: int
    detail: str


class TackPilot:
    """Shapes the reference into a beat when it heads into the wind (see module docstring).

    Parameters
    ----------
    settings
        :class:`~sailnav.control.settings.TackSettings`.
    dt
        The controller's sampling time (s): the shaped reference's sample spacing.
    span
        Seconds the shaped reference must cover (the horizon plus the sign look-ahead).
    """

    def __init__(self, settings: object, dt: float, span: float,
                 horizon_span: float | None = None):
        self.settings = settings
        self.dt = float(dt)
        self.span = float(span)
        self.horizon_span = float(span if horizon_span is None else horizon_span)
        self.polar: object | None = None
        """Speed polar (``speed_at(twa_deg, tws)``) of the beat's speeds; without one the
        beat keeps the reference's speed."""
        self.polar_tws: float | None = None
        """Wind speed the polar is read at (default: the measured one)."""
        self.reset()

    def reset(self) -> None:
        """Forget the mode, the tack and the events (a new run)."""
        self.active = False
        self.side = 0
        self._t_decision = -np.inf
        self._turn: tuple[float, float, float] | None = None  # (t0, heading0, heading1)
        self._t_into: float | None = None  # since when the reference heads into the wind
        self._times: deque[float] = deque()  # the measured wind's recent directions
        self._dirs: deque[float] = deque()
        self.events: list[TackEvent] = []
        self.last_event: TackEvent | None = None

    # ---------------------------------------------------------------- geometry
    def _off_wind(self, reference: ReferenceWindow, t: float, wind_from: float,
                  position: np.ndarray | None = None) -> float:
        """How far (rad) the reference's present heading lies off the measured wind.

        ``pi`` (sailable) when a planned switch is within ``turn_time`` (a planned tack
        passes through the wind; it is the plan's own, and followed). The present heading
        only: further along the horizon the plan's headings are for the wind expected then.
        After the plan's end, the bearing from ``position`` to its goal.
        """
        if reference.switching_near([t], self.settings.turn_time)[0]:
            return np.pi
        psi = float(reference.sample([t])[0, 2])
        if t >= reference.t[-1] and position is not None:
            # The plan has ended (its last heading is held, stale): the course it asks for
            # is the one to its goal.
            d = self._target(reference, t) - position
            if np.hypot(*d) > 1e-6:
                psi = float(np.arctan2(d[1], d[0]))
        return abs(_wrap(psi - wind_from))

    def _turn_rate(self, t: float, direction: float) -> float:
        """The measured wind's turning rate (rad/s): a line fitted over ``rate_window`` s."""
        if self._dirs:  # on the branch of the previous direction
            direction += 2 * np.pi * round((self._dirs[-1] - direction) / (2 * np.pi))
        self._times.append(t)
        self._dirs.append(direction)
        while self._times[0] < t - self.settings.rate_window - 1e-9:
            self._times.popleft()
            self._dirs.popleft()
        if len(self._times) < 3:
            return 0.0
        ts = np.asarray(self._times)
        ts = ts - ts.mean()
        return float(np.dot(ts, np.asarray(self._dirs)) / np.dot(ts, ts))

    def _target(self, reference: ReferenceWindow, t: float) -> np.ndarray:
        """What the beat heads for: the reference's goal, or its look-ahead point."""
        s = self.settings
        b = reference.sample([t + s.lookahead])[0]
        if s.target == "goal":
            goal = getattr(reference, "goal", None)
            return (np.asarray(goal, dtype=float) if goal is not None
                    else reference.values[-1, :2])
        return b[:2]

    def _event(self, t: float, kind: str, detail: str) -> None:
        ev = TackEvent(t=float(t), kind=kind, side=int(self.side), detail=detail)
        self.events.append(ev)
        self.last_event = ev

    # ------------------------------------------------------------------- step
    def shape(self, t: float, x: np.ndarray, reference: ReferenceWindow,
              wind: np.ndarray) -> ReferenceWindow:
        """The reference the NMPC tracks from time ``t`` (the given one, or a beat).

        Parameters
        ----------
        t
            Time (s).
        x
            Measured state (8): position, heel, heading, surge, sway, roll and yaw rates.
        reference
            The planner's reference.
        wind
            Measured true wind ``[V_tw, alpha_tw]`` (``alpha_tw``: the direction it blows
            to).
        """
        self.last_event = None
        s = self.settings
        beat = np.deg2rad(s.beat_angle_deg)
        wind_from = float(wind[1]) + np.pi
        off = self._off_wind(reference, t, wind_from, np.asarray(x[:2], dtype=float))
        rate = self._turn_rate(t, float(wind[1]))
        if not self.active:
            if off >= np.deg2rad(s.enter_deg) or abs(rate) > np.deg2rad(s.max_turn_rate_deg):
                self._t_into = None
                return reference
            if self._t_into is None:
                self._t_into = t
            if t - self._t_into < s.dwell - 1e-9:
                return reference
            self.active = True
            self.side = 1 if _wrap(float(x[3]) - wind_from) >= 0 else -1
            self._t_decision = t
            self._turn = None
            self._event(t, "beat", f"reference heading {np.rad2deg(off):.0f} deg off the wind")
        elif off >= np.deg2rad(s.exit_deg) and self._turn is None and t < reference.t[-1]:
            self.active = False
            self._event(t, "follow", "reference heading sailable again")
            return reference

        p = np.asarray(x[:2], dtype=float)
        rel = p - self._target(reference, t)
        axis = np.array([np.cos(wind_from), np.sin(wind_from)])
        lateral = float(axis[0] * rel[1] - axis[1] * rel[0])
        # Sailing on tack q moves the boat sideways by q * sin(beat) per metre: the boat
        # is on the far side of its corridor when side * lateral > band.
        bearing = float(np.arctan2(-rel[1], -rel[0]))
        gamma = _wrap(bearing - wind_from)
        # The lay line of the other tack at the angle the boat really makes good (its course
        # over ground, leeway included), mirrored: at least the beat angle.
        made_good = beat
        if self._turn is None and x[4] > 0.3:
            cog = float(x[3]) + float(np.arctan2(x[5] * np.cos(x[2]), x[4]))
            made_good = max(beat, abs(_wrap(cog - wind_from)))
        fetch_other = -self.side * gamma >= made_good + np.deg2rad(s.layline_margin_deg)
        if self._turn is None and t - self._t_decision >= s.min_interval and (
                self.side * lateral > s.band or fetch_other):
            h0 = wind_from + self.side * beat
            self.side = -self.side
            self._t_decision = t
            self._turn = (t, h0, wind_from + self.side * beat)
            why = "lay line" if fetch_other else f"{abs(lateral):.0f} m off the wind axis"
            self._event(t, "tack", why)
        if self._turn is not None and t - self._turn[0] >= s.turn_time:
            self._turn = None
        heading = wind_from + self.side * beat
        fetch = self.side * gamma >= beat and self._turn is None
        if fetch:
            heading = bearing
        speed = self._speed(reference, t, abs(_wrap(heading - wind_from)), float(wind[0]))
        return self._window(t, p, heading, speed, float(x[3]))

    def _speed(self, reference: ReferenceWindow, t: float, twa: float, tws: float) -> float:
        """The polar's speed at true wind angle ``twa`` (rad), or the reference's."""
        if self.polar is None:
            return float(reference.sample([t])[0, 3])
        at = self.polar_tws if self.polar_tws is not None else tws
        return float(self.polar.speed_at(np.rad2deg(twa), at))

    def _window(self, t: float, p: np.ndarray, heading: float, speed: float,
                psi: float) -> ReferenceWindow:
        """The beat reference from the boat: a straight course, or the tack's turn."""
        s = self.settings
        ts = t + np.arange(0.0, self.span + self.dt, self.dt)
        hd = np.full(ts.shape, heading)
        switching = np.zeros(ts.shape, dtype=bool)
        if self._turn is not None:
            t0, h0, h1 = self._turn
            dh = _wrap(h1 - h0)
            # Through the wind: the turn passes the wind axis, the short way between the
            # two close-hauled headings.
            frac = np.clip((ts - t0) / s.turn_time, 0.0, 1.0)
            hd = h0 + dh * frac
            switching = (ts - t0 <= s.turn_time) & (ts - t0 >= 0.0)
        # Headings on the branch of the measured one.
        hd = hd + 2 * np.pi * np.round((psi - hd[0]) / (2 * np.pi))
        step = speed * self.dt
        xy = p + np.vstack([np.zeros(2), np.cumsum(
            step * np.column_stack([np.cos(hd[:-1]), np.sin(hd[:-1])]), axis=0)])
        values = np.column_stack([xy, hd, np.full(ts.shape, speed)])
        return ReferenceWindow(ts, values, switching if switching.any() else None)
