"""The bridge from the planner's policy to a reference ``X_d(t)`` in the NED frame.

Frames. NED: ``x`` North, ``y`` East, bearings and the heading ``psi`` clockwise from North.
The wind is ``direction_to`` (where it blows to); it comes FROM ``beta_from = direction_to - pi``.
The planner's ``theta`` (counter-clockwise from upwind to the line of sight, math frame) is

    theta = wrap(beta_from - beta_los),    beta_los = atan2(goal_y - y, goal_x - x),

and the course of control ``u`` on tack ``q`` is at math angle ``omega_from + (-1)^q u``, i.e.

    psi = beta_from - (-1)^q u = beta_from - zeta,   zeta = (-1)^q u  (signed angle off the wind).

Tack 1 (``zeta = -u``) steers ``psi = beta_from + u``: the wind comes over the PORT side (port
tack). Tack 2 (``zeta = +u``) has the wind over the STARBOARD side. A drift ``a > 0`` (theta
increases) is a wind-from bearing veering clockwise.

Tack switches. The solver's point mass stays in place for ``C`` seconds while switching. In
the reference the heading turns at a constant rate over the ``C`` seconds from the old signed
angle ``zeta`` to the new one, through the wind (a tack, ``|zeta_old| + |zeta_new| <= pi``) or
through dead downwind (a gybe, otherwise); the new angle is the new tack's control at the state
expected after the switch. ``switch_motion="hold"`` keeps the position (speed 0), exactly the
solver's model; ``"coast"`` (default for a real boat) moves along the turning heading at the
polar speed of the instantaneous angle off the wind (near 0 head to wind). During a switch
``tack`` still reports the tack being left and ``switching`` is True.

Speeds are those of the planner's controls (the polar the plan was solved with).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numba import njit

from sailnav.control.base import ReferenceWindow
from sailnav.errors import ConfigError
from sailnav.planner.lookup import policy_at, rule_code
from sailnav.wind.base import Wind, wrap_pi

if TYPE_CHECKING:
    from matplotlib.axes import Axes

    from sailnav.planner.result import PlanResult

__all__ = [
    "OnlinePlanner",
    "Reference",
    "compile_reference_kernels",
    "heading_of",
    "relative_state",
    "rollout",
    "tack_from_heading",
    "tack_side",
]

_COLS = 7  # x, y, psi, speed, tack, switching, zeta


def tack_side(tack: int) -> str:
    """Side the wind comes over on a tack: ``"port"`` for tack 1, ``"starboard"`` for tack 2."""
    return {1: "port", 2: "starboard"}[int(tack)]


def relative_state(position: Any, goal: Any, direction_to: Any) -> tuple[np.ndarray, np.ndarray]:
    """Planner coordinates ``(r, theta)`` of NED positions for a wind ``direction_to``.

    Parameters
    ----------
    position, goal
        NED ``(x, y)`` (m); arrays of shape ``(..., 2)`` broadcast.
    direction_to
        Direction the wind blows to (rad, clockwise from North).

    Returns
    -------
    r, theta
        Distance to the goal (m) and ``theta`` in ``[-pi, pi)`` (rad).
    """
    d = np.asarray(goal, float) - np.asarray(position, float)
    r = np.hypot(d[..., 0], d[..., 1])
    los = np.arctan2(d[..., 1], d[..., 0])
    return r, wrap_pi(np.asarray(direction_to, float) - np.pi - los)


def heading_of(direction_to: Any, angle: Any, tack: Any) -> np.ndarray:
    """NED heading ``psi`` in ``[-pi, pi)`` of control ``angle`` (rad off the wind) on ``tack``."""
    zeta = np.where(np.asarray(tack) == 1, -1.0, 1.0) * np.asarray(angle, float)
    return wrap_pi(np.asarray(direction_to, float) - np.pi - zeta)


def tack_from_heading(psi: Any, direction_to: Any) -> np.ndarray:
    """Tack (1 or 2) of a heading: 1 if the wind comes over the port side, else 2."""
    zeta = wrap_pi(np.asarray(direction_to, float) - np.pi - np.asarray(psi, float))
    return np.where(zeta < 0.0, 1, 2)


@njit(cache=True)
def _wrap(a):
    return (a + np.pi) % (2.0 * np.pi) - np.pi


@njit(cache=True)
def _hit(px, py, vx, vy, gx, gy, rb, dt):
    """Fraction of ``dt`` at which ``p + v t`` first enters the disc, or -1."""
    dx = gx - px
    dy = gy - py
    if dx * dx + dy * dy <= rb * rb:
        return 0.0
    vv = vx * vx + vy * vy
    if vv == 0.0:
        return -1.0
    dv = dx * vx + dy * vy
    disc = dv * dv - vv * (dx * dx + dy * dy - rb * rb)
    if disc < 0.0:
        return -1.0
    tau = (dv - np.sqrt(disc)) / vv
    if 0.0 <= tau <= dt:
        return tau / dt
    return -1.0


@njit(cache=True)
def _run(x, y, q, gx, gy, dt, beta_from, sw_k, sw_n, z_from, z_to, z_prev, ctrl, switch,
         r_min, dr, ang, spd, tab_ang, tab_spd, rule, coast, out, sw_info):
    """Integrate the point mass in the NED frame; returns (rows written, arrival fraction).

    ``out[n]`` holds the state at step ``n`` (see ``_COLS``). ``sw_info`` receives the first
    switch started in this run: (step, zeta_from, zeta_to) with step -1 if none.
    """
    n_steps = beta_from.shape[0] - 1
    sw_info[0] = -1.0
    psi = 0.0
    s = 0.0
    z = 0.0
    for n in range(n_steps):
        bf = beta_from[n]
        if sw_k < 0:
            dx = gx - x
            dy = gy - y
            r = np.sqrt(dx * dx + dy * dy)
            los = np.arctan2(dy, dx)
            do_sw, k = policy_at(ctrl, switch, r_min, dr, r, _wrap(bf - los), q, rule)
            sg = -1.0 if q == 0 else 1.0
            if do_sw:
                m = n + sw_n if n + sw_n <= n_steps else n_steps
                _, k2 = policy_at(ctrl, switch, r_min, dr, r, _wrap(beta_from[m] - los),
                                  1 - q, rule)
                z_from = z_prev if not np.isnan(z_prev) else sg * ang[k]
                z_to = -sg * ang[k2]
                if abs(z_from) + abs(z_to) > np.pi:
                    z_to = z_to - 2.0 * np.pi if z_to > 0.0 else z_to + 2.0 * np.pi
                sw_k = 0
                if sw_info[0] < 0.0:
                    sw_info[0] = n
                    sw_info[1] = z_from
                    sw_info[2] = z_to
            else:
                z = sg * ang[k]
                psi = bf - z
                s = spd[k]
                z_prev = z
        if sw_k >= 0:
            z = z_from + (z_to - z_from) * sw_k / sw_n
            psi = bf - z
            s = np.interp(abs(_wrap(z)), tab_ang, tab_spd) if coast else 0.0
        out[n, 0] = x
        out[n, 1] = y
        out[n, 2] = _wrap(psi)
        out[n, 3] = s
        out[n, 4] = q + 1
        out[n, 5] = 1.0 if sw_k >= 0 else 0.0
        out[n, 6] = _wrap(z)
        vx = s * np.cos(psi)
        vy = s * np.sin(psi)
        f = _hit(x, y, vx, vy, gx, gy, r_min, dt)
        if f >= 0.0:
            x += vx * f * dt
            y += vy * f * dt
            out[n + 1, 0] = x
            out[n + 1, 1] = y
            out[n + 1, 2] = out[n, 2]
            out[n + 1, 3] = 0.0
            out[n + 1, 4] = out[n, 4]
            out[n + 1, 5] = 0.0
            out[n + 1, 6] = out[n, 6]
            return n + 1, n + f
        x += vx * dt
        y += vy * dt
        if sw_k >= 0:
            sw_k += 1
            if sw_k == sw_n:
                sw_k = -1
                q = 1 - q
                z_prev = _wrap(z_to)
    n = n_steps
    out[n, 0] = x
    out[n, 1] = y
    out[n, 2] = out[n - 1, 2]
    out[n, 3] = out[n - 1, 3]
    out[n, 4] = q + 1
    out[n, 5] = 1.0 if sw_k >= 0 else 0.0
    out[n, 6] = out[n - 1, 6]
    return n, -1.0


@dataclass(frozen=True)
class Reference(ReferenceWindow):
    """A reference trajectory ``X_d(t)`` in the NED frame on a uniform time grid.

    It is the :class:`~sailnav.control.base.ReferenceWindow` the controllers track (rows
    ``x, y, psi, speed``, headings unwrapped along time, tack-switch flags), with what the
    planner knows besides.

    Attributes
    ----------
    t
        Times (s).
    values
        Rows ``(x, y, psi, speed)``: NED position (m), heading (rad, unwrapped), speed over
        the ground along ``psi`` (m/s).
    switching
        True during a tack switch.
    tack
        Tack in force (1: wind over port, 2: wind over starboard); during a switch the tack
        being left.
    arrival_time
        Time the point mass enters the target disc, ``nan`` if it does not within the span.
    """

    tack: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int8))
    arrival_time: float = float("nan")

    @property
    def x(self) -> np.ndarray:
        """North position (m)."""
        return self.values[:, 0]

    @property
    def y(self) -> np.ndarray:
        """East position (m)."""
        return self.values[:, 1]

    @property
    def psi(self) -> np.ndarray:
        """Heading (rad, clockwise from North, in ``[-pi, pi)``)."""
        return wrap_pi(self.values[:, 2])

    @property
    def speed(self) -> np.ndarray:
        """Speed over the ground along ``psi`` (m/s)."""
        return self.values[:, 3]

    def __len__(self) -> int:
        return int(self.t.size)

    @property
    def arrived(self) -> bool:
        """Whether the reference reaches the target."""
        return bool(np.isfinite(self.arrival_time))

    def states(self) -> np.ndarray:
        """Array of rows ``(x, y, psi, speed)``, shape ``(len, 4)``."""
        return np.column_stack([self.x, self.y, self.psi, self.speed])

    def plot(self, ax: Axes | None = None, goal: Any = None, **kwargs: Any) -> Axes:
        """Path in the North-East plane (see :func:`sailnav.viz.planner_plots.plot_reference`)."""
        from sailnav.viz.planner_plots import plot_reference

        return plot_reference(self, ax=ax, goal=goal, **kwargs)


def _plan_arrays(plan: PlanResult) -> tuple[Any, ...]:
    c = plan.controls
    return (plan.control, plan.switch.view(np.int8), plan.grid.r_min, plan.grid.dr, c.angle,
            c.speed, c.table_angle, c.table_speed)


def _switch_steps(plan: PlanResult, dt_int: float) -> int:
    return max(1, round(plan.problem.tack_time / dt_int))


def _check_motion(switch_motion: str) -> bool:
    if switch_motion not in ("hold", "coast"):
        raise ConfigError(f"key 'switch_motion': must be 'hold' or 'coast', got "
                          f"{switch_motion!r}", key="switch_motion")
    return switch_motion == "coast"


def _best_tack(plan: PlanResult, r: float, theta: float) -> int:
    v = plan.value_at(r, theta, [1, 2])
    return int(np.argmin(v)) + 1


def _build(out: np.ndarray, t0: float, dt_int: float, n: int, frac: float, substeps: int,
           n_samples: int | None, goal: Any = None) -> Reference:
    rows = out[: n + 1]
    arrival = t0 + dt_int * frac if frac >= 0.0 else float("nan")
    idx = np.arange(0, n + 1, substeps)
    t = t0 + dt_int * idx
    if n_samples is not None:
        idx = np.minimum(np.arange(n_samples) * substeps, n)
        t = t0 + dt_int * np.arange(n_samples) * substeps
    elif frac >= 0.0 and idx[-1] < n:
        idx = np.append(idx, n)
        t = np.append(t, t0 + dt_int * idx[-2] + dt_int * substeps)
    sel = rows[idx]
    return Reference(t=t, values=sel[:, :4], switching=sel[:, 5] > 0.5, goal=goal,
                     tack=sel[:, 4].astype(np.int8), arrival_time=arrival)


def rollout(plan: PlanResult, start: Any, goal: Any, wind: Wind, *, tack: int | None = None,
            t0: float = 0.0, dt: float = 0.2, substeps: int = 10, t_max: float | None = None,
            rule: str = "majority", switch_motion: Literal["hold", "coast"] = "coast"
            ) -> Reference:
    """Open-loop reference from an initial NED state for a given wind realisation.

    The point mass follows the plan's feedback policy in the NED frame, with the wind of
    ``wind`` sampled at every internal step (``dt / substeps``); the reference is returned
    every ``dt`` seconds (the controller's sampling time), up to and including the first
    sample after arrival (there the position is the entry point of the target disc).

    Parameters
    ----------
    plan
        A solved plan (its wind speed should match the realisation's).
    start, goal
        NED ``(x, y)`` of the boat and of the target centre (m).
    wind
        A :class:`~sailnav.wind.base.Wind` realisation (only the direction is used).
    tack
        Initial tack; default the better one at the start.
    t0, dt, substeps
        Start time, sampling time of the reference and internal steps per sample.
    t_max
        Length of the rollout (s); default ``4 V(start) + 10 C``.
    rule
        Switch lookup rule.
    switch_motion
        ``"coast"`` or ``"hold"`` (see the module docstring).
    """
    coast = _check_motion(switch_motion)
    if dt <= 0.0 or substeps < 1:
        raise ConfigError(f"key 'dt'/'substeps': need dt > 0 and substeps >= 1, got {dt}, "
                          f"{substeps}", key="dt")
    x0, y0 = (float(v) for v in start)
    gx, gy = (float(v) for v in goal)
    dt_int = dt / substeps
    w0 = wind.at(np.array([t0]))
    r0, th0 = relative_state((x0, y0), (gx, gy), np.asarray(w0.direction_to)[0])
    if tack is None:
        tack = _best_tack(plan, float(r0), float(th0))
    if t_max is None:
        v0 = float(plan.value_at(r0, th0, tack))
        t_max = 4.0 * (v0 if np.isfinite(v0) else 0.0) + 10.0 * plan.problem.tack_time
    n_steps = max(1, int(np.ceil(t_max / dt_int)))
    times = t0 + dt_int * np.arange(n_steps + 1)
    beta = np.asarray(wind.at(times).direction_to, float) - np.pi
    out = np.zeros((n_steps + 1, _COLS))
    n, frac = _run(x0, y0, int(tack) - 1, gx, gy, dt_int, beta, -1, _switch_steps(plan, dt_int),
                   0.0, 0.0, np.nan, *_plan_arrays(plan), rule_code(rule), coast, out,
                   np.zeros(3))
    return _build(out, t0, dt_int, n, frac, substeps, None, goal=(gx, gy))


class OnlinePlanner:
    """Re-planner for the closed loop: the reference over the next ``horizon`` steps.

    At every control step it takes the boat's position, the goal and the currently measured
    wind and rolls the plan's policy forward from there (no new solve: the value function is
    in wind-relative coordinates, valid for any wind direction at the plan's wind speed). Over
    the horizon the wind direction is predicted by the plan's drift, ``beta_from(t + s) =
    beta_from(t) + a s`` (persistence if ``predict_drift`` is False).

    A tack switch that starts within the first control interval is committed: later calls
    continue it to its end (the heading keeps turning) whatever the policy says meanwhile.

    Parameters
    ----------
    plan
        A solved plan.
    goal
        NED ``(x, y)`` of the target centre (m).
    dt, horizon, substeps
        Sampling time (s), number of steps of the reference and internal steps per step.
    rule, switch_motion
        As in :func:`rollout`.
    predict_drift
        Whether the horizon's wind direction drifts at the plan's ``a``.
    """

    def __init__(self, plan: PlanResult, goal: Any, *, dt: float = 0.2, horizon: int = 10,
                 substeps: int = 5, rule: str = "majority",
                 switch_motion: Literal["hold", "coast"] = "coast", predict_drift: bool = True):
        if dt <= 0.0 or horizon < 1 or substeps < 1:
            raise ConfigError(f"key 'dt'/'horizon'/'substeps': need dt > 0, horizon >= 1, "
                              f"substeps >= 1, got {dt}, {horizon}, {substeps}", key="horizon")
        self.plan = plan
        self.goal = (float(goal[0]), float(goal[1]))
        self.dt, self.horizon, self.substeps = float(dt), int(horizon), int(substeps)
        self._rule = rule_code(rule)
        self._coast = _check_motion(switch_motion)
        self._drift = float(plan.problem.drift) if predict_drift else 0.0
        self._dt_int = self.dt / self.substeps
        self._sw_n = _switch_steps(plan, self._dt_int)
        self._arrays = _plan_arrays(plan)
        self._out = np.zeros((self.horizon * self.substeps + 1, _COLS))
        self._info = np.zeros(3)
        self.reset()

    def reset(self, tack: int | None = None) -> None:
        """Forget the tack and any switch in progress (``tack``: impose the next tack)."""
        self.tack = tack
        self._switch: tuple[float, float, float] | None = None  # (t_start, zeta_from, zeta_to)
        self._zeta = np.nan

    @property
    def switching(self) -> bool:
        """Whether a committed tack switch is in progress."""
        return self._switch is not None

    def step(self, t: float, position: Any, wind_speed: float, wind_direction_to: float,
             heading: float | None = None, goal: Any = None) -> Reference:
        """Reference for the next ``horizon`` steps from the current state.

        Parameters
        ----------
        t
            Current time (s).
        position
            Boat NED ``(x, y)`` (m).
        wind_speed, wind_direction_to
            Measured true wind: speed (m/s; the plan is valid at its own wind speed) and
            direction it blows to (rad, clockwise from North).
        heading
            Boat heading (rad); sets the tack on the first call if given.
        goal
            A new goal (NED, m), if it changed.

        Returns
        -------
        Reference
            ``horizon + 1`` samples at ``t, t + dt, ...`` (the state held after arrival).
        """
        del wind_speed  # the plan is for one wind speed; its controls' speeds are used
        if goal is not None:
            self.goal = (float(goal[0]), float(goal[1]))
        x, y = (float(v) for v in position)
        gx, gy = self.goal
        sw_k, z_from, z_to = -1, 0.0, 0.0
        if self._switch is not None:
            t_s, z_from, z_to = self._switch
            sw_k = round((t - t_s) / self._dt_int)
            if sw_k >= self._sw_n:
                self.tack = 3 - self.tack
                self._zeta = float(wrap_pi(z_to))
                self._switch, sw_k = None, -1
        if self.tack is None:
            if heading is not None:
                self.tack = int(tack_from_heading(heading, wind_direction_to))
            else:
                r, th = relative_state((x, y), self.goal, wind_direction_to)
                self.tack = _best_tack(self.plan, float(r), float(th))
        s = self._dt_int * np.arange(self._out.shape[0])
        beta = (float(wind_direction_to) - np.pi) + self._drift * s
        n, frac = _run(x, y, self.tack - 1, gx, gy, self._dt_int, beta, sw_k, self._sw_n,
                       z_from, z_to, self._zeta, *self._arrays, self._rule, self._coast,
                       self._out, self._info)
        if self._switch is None:
            if 0.0 <= self._info[0] < self.substeps:
                self._switch = (t + self._info[0] * self._dt_int, self._info[1], self._info[2])
            elif n > 0 and self._out[0, 5] < 0.5:
                self._zeta = self._out[0, 6]
        return _build(self._out, t, self._dt_int, n, frac, self.substeps, self.horizon + 1,
                      goal=self.goal)


def compile_reference_kernels(plan: PlanResult) -> None:
    """Compile (or load from cache) the reference kernels with a short run on ``plan``."""
    r = 0.5 * (plan.grid.r_min + plan.grid.r_max)
    out = np.zeros((3, _COLS))
    _run(0.0, 0.0, 0, r, 0.0, 0.01, np.zeros(3), -1, 1, 0.0, 0.0, np.nan, *_plan_arrays(plan),
         0, True, out, np.zeros(3))
