"""Plant simulation with an explicit termination status.

:class:`Plant` advances the yacht over control intervals (inputs held) with a finer RK4
step, checking every sub-step BEFORE it is accepted: the state must be finite, the heel below
the capsize limit, the speed and the roll and yaw rates below their bounds and the boat
inside the domain. :func:`simulate` runs a feedback policy ``u = policy(t, x)`` on it and
returns a :class:`SimResult`. A simulation never produces silent NaNs: it stops with a
:class:`Status` at the first sub-step that violates a limit, keeps the last state within every
limit (the last physically valid one) as its final state and names the violation, with the
violating values and their time, in the message.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np

from sailnav.model.yacht import YachtModel
from sailnav.sim.bounds import MAX_SIM_DURATION, MAX_SIM_STEPS
from sailnav.sim.integrators import Disturbance, RK4Integrator, WindSampler
from sailnav.sim.result import SimResult
from sailnav.wind.base import Wind

__all__ = ["MAX_SIM_DURATION", "MAX_SIM_STEPS", "Limits", "Plant", "Status", "simulate",
           "wind_sampler"]


class Status(StrEnum):
    """How a simulation ended."""

    COMPLETED = "completed"
    """Reached the requested end time."""
    ARRIVED = "arrived"
    """Reached the goal (set by closed-loop runs that have a goal)."""
    CAPSIZED = "capsized"
    """|phi| exceeded ``Limits.max_heel_deg``."""
    NONFINITE = "nonfinite"
    """The state became NaN or infinite (the integrator diverged)."""
    LEFT_DOMAIN = "left_domain"
    """The boat left the domain (position radius), or the speed or a rate bound."""


@dataclass(frozen=True)
class Limits:
    """Termination limits of a simulation.

    Parameters
    ----------
    max_heel_deg
        Capsize limit on |phi| (deg).
    max_radius
        The domain: distance from the origin (m) beyond which the run stops.
    max_speed
        Bound on the body speed sqrt(u^2 + v^2) (m/s); beyond it the state is not physical.
    max_rate_deg_s
        Bound on the roll and yaw rates |p|, |r| (deg/s); beyond it the integration has
        diverged (a yacht rolls and turns at a few tens of deg/s).
    """

    max_heel_deg: float = 60.0
    max_radius: float = 1.0e4
    max_speed: float = 25.0
    max_rate_deg_s: float = 720.0

    def __post_init__(self) -> None:
        if not 0 < self.max_heel_deg <= 180:
            raise ValueError(f"Limits.max_heel_deg must be in (0, 180], got {self.max_heel_deg}")
        for name in ("max_radius", "max_speed", "max_rate_deg_s"):
            val = getattr(self, name)
            if not (val > 0 and np.isfinite(val)):
                raise ValueError(f"Limits.{name} must be finite and > 0, got {val}")

    def check(self, x: np.ndarray) -> tuple[Status | None, str]:
        """The violated limit for state ``x`` (or ``None``) and a message."""
        x = np.asarray(x, dtype=float)
        if not np.all(np.isfinite(x)):
            return Status.NONFINITE, "state is not finite"
        # rates first: a blow-up of the integration is reported as such, not as a capsize
        rate = np.rad2deg(max(abs(x[6]), abs(x[7])))
        if rate > self.max_rate_deg_s:
            return Status.LEFT_DOMAIN, (f"roll or yaw rate {rate:.4g} deg/s > "
                                        f"{self.max_rate_deg_s:g} deg/s (diverged)")
        heel = np.rad2deg(abs(x[2]))
        if heel > self.max_heel_deg:
            return Status.CAPSIZED, f"|heel| = {heel:.4g} deg > {self.max_heel_deg:g} deg"
        speed = np.hypot(x[4], x[5])
        if speed > self.max_speed:
            return Status.LEFT_DOMAIN, f"speed {speed:.4g} m/s > {self.max_speed:g} m/s"
        dist = np.hypot(x[0], x[1])
        if dist > self.max_radius:
            return Status.LEFT_DOMAIN, (f"distance from origin {dist:.4g} m > "
                                        f"{self.max_radius:g} m")
        return None, ""


def wind_sampler(wind: Wind) -> WindSampler:
    """Adapt a :class:`~sailnav.wind.base.Wind` to the ``(n,) -> (n, 2)`` sampler form."""

    def sample(t: np.ndarray) -> np.ndarray:
        s = wind.at(np.asarray(t, dtype=float))
        return np.column_stack([np.ravel(s.speed), np.ravel(s.direction_to)])

    return sample


@dataclass
class Plant:
    """The simulated yacht: model, wind, optional disturbance, integrator and limits.

    Parameters
    ----------
    model
        The yacht model (normally the exact ``pchip`` variant).
    wind
        True wind (a :class:`~sailnav.wind.base.Wind` or a sampler ``t -> (n, 2)``).
    disturbance
        Generalized wave force sampler ``t -> (n, 4)`` (an object with ``at(t)`` works too).
    dt
        Internal RK4 step (s).
    limits
        Termination limits.
    """

    model: YachtModel
    wind: Wind | WindSampler
    disturbance: Disturbance | object | None = None
    dt: float = 0.05
    limits: Limits = field(default_factory=Limits)

    def __post_init__(self) -> None:
        self._wind = wind_sampler(self.wind) if hasattr(self.wind, "at") else self.wind
        dist = self.disturbance
        self._dist = dist.at if hasattr(dist, "at") else dist
        self.integrator = RK4Integrator(self.model, self.dt)

    def wind_at(self, t: np.ndarray | float) -> np.ndarray:
        """True wind ``[V_tw, alpha_tw]`` at time(s) ``t``, shape (n, 2)."""
        return self._wind(np.atleast_1d(np.asarray(t, dtype=float)))

    def advance(self, x: np.ndarray, u: np.ndarray, t0: float,
                duration: float) -> tuple[np.ndarray, Status | None, str, float]:
        """Advance one control interval.

        Returns
        -------
        x_next, status, message, t_stop
            The state at the end (or the last good state), the violated limit (``None`` if
            none), its message and the time of that state.
        """
        with np.errstate(all="ignore"):
            xs = self.integrator.advance(x, u, t0, duration, self._wind, self._dist)
        n = xs.shape[0]
        h = duration / n
        good = np.asarray(x, dtype=float)
        for k in range(n):
            status, msg = self.limits.check(xs[k])
            if status is not None:
                # the sub-step is refused: keep the last state within every limit
                return good, status, f"{msg} at t = {t0 + h * (k + 1):.4g} s", t0 + h * k
            good = xs[k]
        return xs[-1], None, "", t0 + duration


Policy = Callable[[float, np.ndarray], np.ndarray]


def simulate(plant: Plant, x0: np.ndarray, policy: Policy, t_end: float,
             dt_control: float = 0.2) -> SimResult:
    """Run ``u = policy(t, x)`` on the plant from ``x0`` for ``t_end`` seconds.

    The policy is called every ``dt_control`` seconds; its input is held over the interval.
    The run stops early with the status of the first violated limit.

    Returns
    -------
    SimResult
        Times, states, inputs, wind and status.
    """
    if not (t_end > 0 and np.isfinite(t_end)) or not (dt_control > 0
                                                      and np.isfinite(dt_control)):
        raise ValueError("t_end and dt_control must be finite and > 0")
    n_int = int(round(t_end / dt_control))
    x = np.asarray(x0, dtype=float).copy()
    status, msg = plant.limits.check(x)
    ts, xs, us = [0.0], [x], []
    t = 0.0
    if status is None:
        for k in range(n_int):
            u = plant.model.pad_inputs(policy(t, x))
            x, status, msg, t_stop = plant.advance(x, u, t, dt_control)
            if status is not None and t_stop <= ts[-1]:
                break  # refused at the first sub-step: the last row already holds x
            us.append(u)
            ts.append(t_stop)
            xs.append(x)
            t = (k + 1) * dt_control
            if status is not None:
                break
    status = status or Status.COMPLETED
    t_arr = np.array(ts)
    u_arr = np.array(us).reshape(len(us), plant.model.nu)
    return SimResult(t=t_arr, x=np.array(xs), u=u_arr, wind=plant.wind_at(t_arr),
                     status=status.value, message=msg)
