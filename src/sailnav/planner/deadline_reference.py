"""The bridge from the deadline policy to a reference ``X_d(t)`` in the NED frame.

Frames, tack switches and the returned :class:`~sailnav.planner.reference.Reference` are those
of :mod:`sailnav.planner.reference`; the only difference is the policy, which depends on the
time left to the deadline: at clock time ``t`` the point mass steers with the deadline
policy of remaining time ``deadline - t`` (:mod:`sailnav.planner.deadline_lookup`).
``deadline`` is a clock time (s), in the frame of ``t0`` / the ``t`` passed to
:meth:`OnlineDeadlinePlanner.step`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numba import njit

from sailnav.errors import ConfigError
from sailnav.planner.deadline_lookup import policy_in_time
from sailnav.planner.lookup import rule_code
from sailnav.planner.reference import (
    _COLS,
    Reference,
    _build,
    _check_motion,
    _hit,
    _wrap,
    relative_state,
    tack_from_heading,
)
from sailnav.wind.base import Wind, wrap_pi

if TYPE_CHECKING:
    from sailnav.planner.deadline_result import DeadlineResult

__all__ = ["OnlineDeadlinePlanner", "rollout_deadline"]


@njit(cache=True)
def _run(x, y, q, gx, gy, dt, beta_from, sw_k, sw_n, z_from, z_to, z_prev, remaining, ds,
         ctrl, switch, r_min, dr, ang, spd, tab_ang, tab_spd, rule, coast, out, sw_info):
    """Integrate the point mass under the deadline policy; (rows written, arrival fraction).

    As :func:`sailnav.planner.reference._run`, with ``remaining`` the time to the deadline at
    step 0: the policy of step ``n`` is the one of ``remaining - n dt``.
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
            rem = remaining - n * dt
            do_sw, k = policy_in_time(ctrl, switch, ds, rem, r_min, dr, r, _wrap(bf - los), q,
                                      rule)
            sg = -1.0 if q == 0 else 1.0
            if do_sw:
                m = n + sw_n if n + sw_n <= n_steps else n_steps
                _, k2 = policy_in_time(ctrl, switch, ds, rem - (m - n) * dt, r_min, dr, r,
                                       _wrap(beta_from[m] - los), 1 - q, rule)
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



def _arrays(result: DeadlineResult) -> tuple[Any, ...]:
    c = result.controls
    return (result.control, result.switch, result.grid.r_min, result.grid.dr, c.angle,
            c.speed, c.table_angle, c.table_speed)


def _switch_steps(result: DeadlineResult, dt_int: float) -> int:
    return max(1, round(result.problem.tack_time / dt_int))


def _best_tack(result: DeadlineResult, r: float, theta: float, remaining: float) -> int:
    w = result.value_at(r, theta, [1, 2], remaining)
    return int(np.argmax(w)) + 1


def _check_deadline(deadline: float) -> float:
    if not np.isfinite(deadline):
        raise ConfigError(f"key 'deadline': must be a finite time (s), got {deadline}",
                          key="deadline")
    return float(deadline)


def rollout_deadline(result: DeadlineResult, start: Any, goal: Any, wind: Wind,
                     deadline: float, *, tack: int | None = None, t0: float = 0.0,
                     dt: float = 0.2, substeps: int = 10, t_max: float | None = None,
                     rule: str = "majority",
                     switch_motion: Literal["hold", "coast"] = "coast") -> Reference:
    """Open-loop reference under the deadline policy, as :func:`~sailnav.planner.rollout`.

    Parameters
    ----------
    result
        A solved deadline plan.
    start, goal, wind, t0, dt, substeps, rule, switch_motion
        As in :func:`sailnav.planner.rollout`.
    deadline
        Clock time (s) by which to arrive; the remaining time at ``t0`` is ``deadline - t0``.
    tack
        Initial tack; default the one with the larger ``w`` at the start.
    t_max
        Length of the rollout (s); default ``2 (deadline - t0) + 10 C``.
    """
    coast = _check_motion(switch_motion)
    deadline = _check_deadline(deadline)
    if dt <= 0.0 or substeps < 1:
        raise ConfigError(f"key 'dt'/'substeps': need dt > 0 and substeps >= 1, got {dt}, "
                          f"{substeps}", key="dt")
    x0, y0 = (float(v) for v in start)
    gx, gy = (float(v) for v in goal)
    dt_int = dt / substeps
    w0 = wind.at(np.array([t0]))
    r0, th0 = relative_state((x0, y0), (gx, gy), np.asarray(w0.direction_to)[0])
    remaining = deadline - t0
    if tack is None:
        tack = _best_tack(result, float(r0), float(th0), remaining)
    if t_max is None:
        t_max = 2.0 * max(remaining, 0.0) + 10.0 * result.problem.tack_time
    n_steps = max(1, int(np.ceil(t_max / dt_int)))
    times = t0 + dt_int * np.arange(n_steps + 1)
    beta = np.asarray(wind.at(times).direction_to, float) - np.pi
    out = np.zeros((n_steps + 1, _COLS))
    n, frac = _run(x0, y0, int(tack) - 1, gx, gy, dt_int, beta, -1,
                   _switch_steps(result, dt_int), 0.0, 0.0, np.nan, remaining, result.ds,
                   *_arrays(result), rule_code(rule), coast, out, np.zeros(3))
    return _build(out, t0, dt_int, n, frac, substeps, None)


class OnlineDeadlinePlanner:
    """Re-planner for the closed loop under the deadline policy.

    As :class:`~sailnav.planner.OnlinePlanner`, with ``deadline`` the clock time (s) by which
    to arrive: each step rolls the deadline policy of the time left forward from the boat.
    """

    def __init__(self, result: DeadlineResult, goal: Any, deadline: float, *,
                 dt: float = 0.2, horizon: int = 10, substeps: int = 5,
                 rule: str = "majority", switch_motion: Literal["hold", "coast"] = "coast",
                 predict_drift: bool = True):
        if dt <= 0.0 or horizon < 1 or substeps < 1:
            raise ConfigError(f"key 'dt'/'horizon'/'substeps': need dt > 0, horizon >= 1, "
                              f"substeps >= 1, got {dt}, {horizon}, {substeps}", key="horizon")
        self.result = result
        self.goal = (float(goal[0]), float(goal[1]))
        self.deadline = _check_deadline(deadline)
        self.dt, self.horizon, self.substeps = float(dt), int(horizon), int(substeps)
        self._rule = rule_code(rule)
        self._coast = _check_motion(switch_motion)
        self._drift = float(result.problem.drift) if predict_drift else 0.0
        self._dt_int = self.dt / self.substeps
        self._sw_n = _switch_steps(result, self._dt_int)
        self._arrays = _arrays(result)
        self._out = np.zeros((self.horizon * self.substeps + 1, _COLS))
        self._info = np.zeros(3)
        self.reset()

    def reset(self, tack: int | None = None) -> None:
        """Forget the tack and any switch in progress (``tack``: impose the next tack)."""
        self.tack = tack
        self._switch: tuple[float, float, float] | None = None
        self._zeta = np.nan

    @property
    def switching(self) -> bool:
        """Whether a committed tack switch is in progress."""
        return self._switch is not None

    def step(self, t: float, position: Any, wind_speed: float, wind_direction_to: float,
             heading: float | None = None, goal: Any = None) -> Reference:
        """Reference for the next ``horizon`` steps from the current state.

        Arguments as in :meth:`sailnav.planner.OnlinePlanner.step`.
        """
        del wind_speed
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
        remaining = self.deadline - t
        if self.tack is None:
            if heading is not None:
                self.tack = int(tack_from_heading(heading, wind_direction_to))
            else:
                r, th = relative_state((x, y), self.goal, wind_direction_to)
                self.tack = _best_tack(self.result, float(r), float(th), remaining)
        s = self._dt_int * np.arange(self._out.shape[0])
        beta = (float(wind_direction_to) - np.pi) + self._drift * s
        n, frac = _run(x, y, self.tack - 1, gx, gy, self._dt_int, beta, sw_k, self._sw_n,
                       z_from, z_to, self._zeta, remaining, self.result.ds, *self._arrays,
                       self._rule, self._coast, self._out, self._info)
        if self._switch is None:
            if 0.0 <= self._info[0] < self.substeps:
                self._switch = (t + self._info[0] * self._dt_int, self._info[1], self._info[2])
            elif n > 0 and self._out[0, 5] < 0.5:
                self._zeta = self._out[0, 6]
        return _build(self._out, t, self._dt_int, n, frac, self.substeps, self.horizon + 1)
