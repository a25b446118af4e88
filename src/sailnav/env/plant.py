"""The environment's plant: one CasADi call per control step, forcing sampled at reset.

:class:`StepPlant` integrates the yacht over one control interval exactly as
:class:`sailnav.sim.simulate.Plant` does (the model's own ``rk4`` step, ``mapaccum``-ed over
the interval's sub-steps, every sub-step checked by the plant's
:class:`~sailnav.sim.simulate.Limits` before it is accepted), with two differences that
keep Python out of the inner loop:

- the interval function is expanded to one SX function and, when a C compiler is found,
  compiled once (cached on disk by :func:`sailnav.control.compile.compiled_function`); it
  is called through a CasADi buffer bound to NumPy arrays, so no ``DM`` is built per step;
- the wind and the wave force are sampled once per episode, at every stage time of every
  interval (:meth:`StepPlant.bind`). A random process is realised once on its own grid
  and then sampled, so these are the values the loop's plant would read step by step.
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from sailnav.model.yacht import YachtModel
from sailnav.sim.simulate import Limits, Status

__all__ = ["StepPlant", "first_violation", "interval_function", "within_limits"]

def interval_function(model: YachtModel, n_sub: int, compiled: bool = True
                      ) -> tuple[ca.Function, str]:
    """``F(p) -> xs``: ``n_sub`` RK4 sub-steps of ``model`` with the input held.

    ``p = [x (8), u (nu), w (2 x 3 n_sub), d (4 x 3 n_sub), h]`` (matrices column-major:
    the wind and the force at the start, middle and end stage of each sub-step in turn);
    ``xs`` is 8 x ``n_sub``, the state after each sub-step. Cached per model object.

    Returns
    -------
    function, mode
        The function and how it runs (``"compiled"``, ``"compiled (cached)"`` or
        ``"interpreted: <why>"``).
    """
    from sailnav.control.compile import compiled_per_model

    def build() -> ca.Function:
        nx, nu, ns = model.nx, model.nu, 3 * n_sub
        p = ca.SX.sym("p", nx + nu + 6 * ns + 1)
        x, u = p[:nx], p[nx:nx + nu]
        w = ca.reshape(p[nx + nu:nx + nu + 2 * ns], 2, ns)
        d = ca.reshape(p[nx + nu + 2 * ns:nx + nu + 6 * ns], 4, ns)
        acc = model.rk4.mapaccum("yacht_interval", n_sub).expand()
        return ca.Function(f"sailnav_env_interval_{n_sub}", [p], [acc(x, u, w, d, p[-1])])

    return compiled_per_model(model, ("env_interval", n_sub), build, compiled)


def within_limits(limits: Limits, xs: np.ndarray) -> np.ndarray:
    """Per boat, whether every sub-step is within every limit (the fast path of the check).

    ``xs`` is (n_boats, n_sub, 8). The conditions of
    :meth:`sailnav.sim.simulate.Limits.check` on all sub-steps at once; where one fails,
    :func:`first_violation` checks the sub-steps one by one with ``Limits.check`` itself,
    which names the violation.
    """
    m = np.abs(xs).max(axis=1)  # NaN and inf propagate into the maxima
    rate = np.rad2deg(np.maximum(m[:, 6], m[:, 7]))
    heel = np.rad2deg(m[:, 2])
    speed = np.hypot(xs[:, :, 4], xs[:, :, 5]).max(axis=1)
    dist = np.hypot(xs[:, :, 0], xs[:, :, 1]).max(axis=1)
    return np.isfinite(m).all(axis=1) & (rate <= limits.max_rate_deg_s) \
        & (heel <= limits.max_heel_deg) & (speed <= limits.max_speed) \
        & (dist <= limits.max_radius)


class StepPlant:
    """The yacht over control intervals of a fixed length, with the plant's limits.

    Parameters
    ----------
    model
        The plant's model.
    dt
        Internal RK4 step (s); an interval takes ``ceil(dt_control / dt)`` equal sub-steps.
    dt_control
        The control interval (s).
    limits
        Termination limits, checked at every sub-step.
    compiled
        Compile the interval function to C (else the CasADi virtual machine runs it).
    """

    def __init__(self, model: YachtModel, dt: float, dt_control: float,
                 limits: Limits, compiled: bool = True):
        self.model, self.limits, self.dt_control = model, limits, float(dt_control)
        self.n_sub = max(1, int(np.ceil(dt_control / dt - 1e-9)))
        self.h = self.dt_control / self.n_sub
        self.function, self.mode = interval_function(model, self.n_sub, compiled)
        nx, nu, ns = model.nx, model.nu, 3 * self.n_sub
        self._arg = np.zeros(nx + nu + 6 * ns + 1)
        self._arg[-1] = self.h
        self._res = np.zeros(nx * self.n_sub)
        self._buf, self._eval = self.function.buffer()
        self._buf.set_arg(0, memoryview(self._arg))
        self._buf.set_res(0, memoryview(self._res))
        self._u = slice(nx, nx + nu)
        self._w = slice(nx + nu, nx + nu + 2 * ns)
        self._d = slice(nx + nu + 2 * ns, nx + nu + 6 * ns)
        self._forcing = np.zeros((0, 6 * ns))
        self.wind0 = np.zeros((0, 2))

    def stage_times(self, n_steps: int) -> np.ndarray:
        """Stage times of every interval, shape (n_steps, n_sub, 3), as the loop's plant.

        The same arithmetic as :meth:`sailnav.sim.integrators.RK4Integrator.stage_times`
        with ``t0 = k dt_control``, so the samples are bit for bit the loop's.
        """
        t0 = np.arange(n_steps) * self.dt_control
        starts = t0[:, None] + self.h * np.arange(self.n_sub)[None, :]
        return starts[:, :, None] + self.h * np.array([0.0, 0.5, 1.0])

    def bind(self, wind: Any, waves: Any | None, n_steps: int) -> None:
        """Sample the episode's wind and wave force at every stage time of ``n_steps``.

        ``wind``: a :class:`~sailnav.wind.base.Wind`; ``waves``: an object with ``at(t)``
        returning (n, 4) generalized forces, or ``None`` (calm water).
        """
        ts = self.stage_times(n_steps).reshape(-1)
        s = wind.at(ts)
        w = np.column_stack([np.ravel(s.speed), np.ravel(s.direction_to)])
        d = np.zeros((ts.size, 4)) if waves is None else np.asarray(waves.at(ts), dtype=float)
        ns = 3 * self.n_sub
        self.wind0 = w.reshape(n_steps, ns, 2)[:, 0, :].copy()
        self._forcing = np.hstack([w.reshape(n_steps, ns * 2), d.reshape(n_steps, ns * 4)])

    @property
    def forcing(self) -> np.ndarray:
        """The bound episode's forcing, (n_steps, 6 x 3 n_sub), one row per interval.

        The wind, then the wave force, at the interval's stage times, as the interval
        function takes them.
        """
        return self._forcing

    def _within(self, xs: np.ndarray) -> bool:
        """Whether every sub-step is within every limit (the fast path of the check)."""
        return bool(within_limits(self.limits, xs[None])[0])

    def advance(self, x: np.ndarray, u: np.ndarray, k: int
                ) -> tuple[np.ndarray, Status | None, str, float]:
        """Advance interval ``k`` (from ``t = k dt_control``) with the input ``u`` held.

        Returns
        -------
        x_next, status, message, t_stop
            As :meth:`sailnav.sim.simulate.Plant.advance`: the state at the end (or the
            last state within every limit), the violated limit (``None`` if none), its
            message and the time of the returned state.
        """
        nx = self.model.nx
        arg = self._arg
        arg[:nx] = x
        arg[self._u] = u
        f = self._forcing[k]
        arg[self._w] = f[:self._w.stop - self._w.start]
        arg[self._d] = f[self._w.stop - self._w.start:]
        with np.errstate(all="ignore"):
            self._eval()
        xs = self._res.reshape(self.n_sub, nx)
        if self._within(xs):
            return xs[-1].copy(), None, "", (k + 1) * self.dt_control
        return first_violation(self.limits, x, xs, k * self.dt_control, self.h,
                               (k + 1) * self.dt_control)


def first_violation(limits: Limits, x: np.ndarray, xs: np.ndarray, t0: float, h: float,
                    t_end: float) -> tuple[np.ndarray, Status | None, str, float]:
    """Check the sub-steps ``xs`` (n_sub x 8) of an interval from ``x`` at ``t0`` one by one.

    ``h`` is the sub-step and ``t_end`` the interval's end (returned when no sub-step
    violates a limit).

    The slow path of :meth:`StepPlant.advance`, after the fast check failed: the first
    sub-step that :meth:`~sailnav.sim.simulate.Limits.check` rejects ends the interval.

    Returns
    -------
    x_next, status, message, t_stop
        As :meth:`StepPlant.advance`.
    """
    good = np.asarray(x, dtype=float)
    for j in range(len(xs)):
        status, msg = limits.check(xs[j])
        if status is not None:
            return good.copy(), status, f"{msg} at t = {t0 + h * (j + 1):.4g} s", t0 + h * j
        good = xs[j]
    return xs[-1].copy(), None, "", t_end
