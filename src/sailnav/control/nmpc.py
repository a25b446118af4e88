"""The NMPC: the paper's baseline (eq 2) and the controllability-aware controller (eq 20).

One class, configured by :class:`~sailnav.control.settings.NMPCSettings`. The solver is
built once; each step passes the measured state, the reference over the horizon, the wind
and the sign schedule of the sign-locked constraints as parameters, and warm-starts from the
previous primal and dual solution shifted by one stage (the last stage propagated with the
model). A failed solve never raises: the next input of the shifted previous plan is applied
(or a safe default), and the failure is counted.
"""

from __future__ import annotations

import functools
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import casadi as ca
import numpy as np

from sailnav.control.base import RETRY_KINDS, ReferenceWindow, StepInfo
from sailnav.control.buffered import BufferedSolver, buffered
from sailnav.control.compile import compiled_function, compiled_library, compiled_nlpsol
from sailnav.control.ocp import NU, NZ, OCP, build_ocp, stage_dynamics
from sailnav.control.settings import NMPCSettings, parse_nmpc_settings
from sailnav.control.signs import SignSchedule
from sailnav.control.tacking import TackEvent, TackPilot
from sailnav.model.yacht import YachtModel
from sailnav.wind.base import wrap_pi

__all__ = ["ABORTED", "NMPC", "RETRY_KINDS", "SolveResult", "StatusFallback",
           "solver_options", "solver_stats"]

_QP_OPTIONS: dict[str, dict] = {
    # piqp: proximal interior point; sparse backend. Its default tolerances (1e-8, 1e-9)
    # are far below what an SQP step needs.
    "piqp": {"error_on_fail": False,
             "piqp": {"verbose": False, "eps_abs": 1e-7, "eps_rel": 1e-8, "max_iter": 100}},
    # qrqp: active set; a rare hard QP otherwise takes 100s of ms.
    "qrqp": {"print_iter": False, "print_header": False, "print_info": False,
             "error_on_fail": False, "max_iter": 100},
    # hpipm: Riccati-based interior point; detects the stage structure of the QP.
    "hpipm": {"error_on_fail": False, "hpipm": {"iter_max": 50}},
    "osqp": {"error_on_fail": False, "warm_start_primal": True,
             "osqp": {"verbose": False, "eps_abs": 1e-6, "eps_rel": 1e-6, "max_iter": 4000,
                      "polish": True}},
}

# Statuses of an iterate stopped early (iteration cap, no more progress) that may be applied
# when it satisfies the constraints; any other unsuccessful status is a failure. (sqpmethod's
# "Solve_Succeeded" with success False is the stale status of an aborted call: see
# solver_stats, which reports those calls as ABORTED.)
_EARLY_STOP = ("Maximum_Iterations_Exceeded", "Search_Direction_Becomes_Too_Small",
               "Maximum_CpuTime_Exceeded", "Maximum_WallTime_Exceeded",
               "Solved_To_Acceptable_Level", "Solve_Succeeded", "Feasible_Point_Found",
               "MAXITER", "MAX_ITER")

_ITERATION_CAP = ("Maximum_Iterations_Exceeded", "MAXITER", "MAX_ITER")
"""Statuses of a solve stopped by its iteration cap (a chunked continuation resumes it)."""


_FATROP_FLAGS = {0: "Solve_Succeeded", 1: "Maximum_Iterations_Exceeded"}


ABORTED = "Aborted_Without_Status"

"""The status :func:`solver_stats` gives a call that ended without one of its own."""


def solver_stats(solver: object) -> dict:
    """The statistics of ``solver``'s last call, with a return status of that call.

    CasADi's ``sqpmethod`` (3.8) sets ``return_status`` only where an iteration ends
    normally and never clears it: a call that aborts (its Hessian, or the convexification of
    the Hessian, fails: ``solve`` returns 1) keeps the status of the solver's previous call
    (and ``iter_count`` = the iteration it aborted in, 0 at the first); before any status
    was ever set, ``stats()`` raises. So an abort would be read as whatever the previous
    call did, and a controller's step would depend on its history. Such a call is
    recognised by its own counters, which are per call: every iteration that reached the
    QP evaluated the Hessian once, so ``n_call_nlp_hess_l > iter_count`` means the last
    Hessian evaluation was not followed by a QP, i.e. the call aborted there. Its status is
    replaced by :data:`ABORTED` (``success`` False), as is a ``stats()`` that raises, and
    its ``iter_count`` by 0: a ``stats()`` that raises gives no count, so the iterations of
    an aborted call are never counted (``aborted_in_iteration`` keeps it when known). The
    test is made for sqpmethod only (recognised by its ``BFGS`` timer); other plugins'
    statistics are returned as they are.

    Parameters
    ----------
    solver
        An ``nlpsol`` (or anything with its ``stats()``) that has just been called.

    Returns
    -------
    dict
        The statistics; ``return_status`` is :data:`ABORTED` for an aborted call.
    """
    try:
        stats = dict(solver.stats())
    except Exception:  # sqpmethod: aborted before any call of this solver set a status
        return {"success": False, "return_status": ABORTED, "iter_count": 0}
    sqp = "n_call_BFGS" in stats and "n_call_nlp_hess_l" in stats  # sqpmethod's own timers
    if sqp and int(stats["n_call_nlp_hess_l"]) > int(stats.get("iter_count", 0)):
        stats.update(success=False, return_status=ABORTED, iter_count=0,
                     stale_status=stats.get("return_status"),
                     aborted_in_iteration=stats["iter_count"])
    return stats


class StatusFallback:
    """An ``nlpsol`` that repeats a solve with a second solver when the first aborts.

    An abort is a call without a return status of its own (:func:`solver_stats`);
    ``stats()`` here are the statistics of the solver that ran last.
    """

    def __init__(self, first: BufferedSolver, second: BufferedSolver):
        self.first, self.second = first, second
        self._last = first

    def __call__(self, **kwargs: Any) -> dict:
        """Solve with the first solver; with the second if the first aborted."""
        self._last = self.first
        sol = self.first(**kwargs)
        if solver_stats(self.first)["return_status"] == ABORTED:
            self._last = self.second
            sol = self.second(**kwargs)
        return sol

    def stats(self) -> dict:
        """The statistics of the solver that ran last."""
        return self._last.stats()


def _status_name(status: object) -> str:
    """A readable status (fatrop reports its return flag as an integer)."""
    if isinstance(status, int | float) and not isinstance(status, bool):
        return _FATROP_FLAGS.get(int(status), f"return flag {int(status)}")
    return str(status)


@dataclass(frozen=True)
class SolveResult:
    """The outcome of one step's solve (with its continuation and cold retry, if needed).

    Attributes
    ----------
    ok
        Whether the solution is applied (converged, or stopped early at a point that meets
        the hard constraints).
    status
        The solver's return status, readable.
    iterations
        Iterations of every attempt together.
    violation
        Largest violation of a hard constraint or a bound (NaN: not finite).
    retry
        The last attempt of the step: ``"none"`` (the first solve's iterate, applied or
        not), ``"continued"`` (the continuation of the warm solve) or ``"cold"`` (the cold
        start after a warm solve). One of :data:`RETRY_KINDS`.
    w, lam_x, lam_g
        Primal solution and the multipliers of the bounds and the constraints (``None``
        when no solve ran).
    cost
        The objective at ``w``.
    shortfall
        Largest shortfall of a soft row (slack not yet raised; reported as slack).
    solver_time
        Wall time (s) of the NLP solver calls alone (every attempt).
    """

    ok: bool
    status: str
    iterations: int
    violation: float
    retry: str = "none"
    w: np.ndarray | None = None
    lam_x: np.ndarray | None = None
    lam_g: np.ndarray | None = None
    cost: float = float("nan")
    shortfall: float = 0.0
    solver_time: float = 0.0

    @property
    def retried(self) -> bool:
        """Whether a continuation or a cold start followed the warm-started solve."""
        return self.retry != "none"

    @classmethod
    def failed(cls, status: str) -> SolveResult:
        """A step that stopped before or inside the solver (no solution)."""
        return cls(ok=False, status=status, iterations=0, violation=float("nan"))


def solver_options(settings: NMPCSettings, ocp: OCP, full: bool = False,
                   cold: bool = False, cap: int | None = None) -> tuple[str, dict]:
    """The ``nlpsol`` plugin and options for ``settings``.

    Parameters
    ----------
    settings
        NMPC settings.
    ocp
        The built problem (for the Gauss-Newton Hessian and fatrop's equality flags).
    full
        For ``rti``: the options of the full SQP solve that initialises the iteration.
    cold
        The options of a solve from a cold start (``settings.cold_iteration_cap``).
    cap
        An iteration cap that overrides both (the continuation of a warm-started solve).

    Returns
    -------
    plugin, options
        Arguments of ``casadi.nlpsol``.
    """
    st = settings
    common = {"print_time": False, "record_time": True, "calc_lam_p": False}
    custom = {"gauss-newton": (ocp.hess_gn, ocp.hess_gn_triu),
              "euler": (ocp.hess_euler, ocp.hess_euler_triu)}.get(st.hessian)
    if cap is None:
        cap = st.cold_iteration_cap if cold else st.iteration_cap
    if st.solver in ("sqpmethod", "rti"):
        rti = st.solver == "rti" and not full
        # eigen-clip convexification; its eigen-solver needs more than the default iterations
        hess = {"convexify_strategy": "eigen-clip", "max_iter_eig": 5000}
        if custom is not None:
            hess["hess_lag"] = custom[0]
            if st.hessian == "gauss-newton":  # positive semi-definite already
                hess = {"hess_lag": custom[0]}
        return "sqpmethod", {
            **common, "qpsol": st.qpsol, "qpsol_options": _QP_OPTIONS[st.qpsol], **hess,
            "max_iter": 1 if rti else cap, "tol_pr": st.tol, "tol_du": st.tol_du,
            "min_step_size": st.min_step, "print_header": False, "print_iteration": False,
            "print_status": False, "error_on_fail": False,
            # the real-time iteration takes the full step
            "max_iter_ls": 0 if rti else st.line_search_steps}
    if st.solver == "ipopt":
        hess = {"hess_lag": custom[1]} if custom is not None else {}
        return "ipopt", {
            **common, **hess, "ipopt.print_level": 0, "ipopt.sb": "yes",
            "ipopt.max_iter": cap, "ipopt.tol": st.tol_du,
            "ipopt.constr_viol_tol": st.tol, "ipopt.acceptable_tol": 10 * st.tol_du,
            "ipopt.acceptable_iter": 2,
            "ipopt.warm_start_init_point": "yes", "ipopt.mu_init": 1e-3,
            "ipopt.warm_start_bound_push": 1e-6, "ipopt.warm_start_mult_bound_push": 1e-6,
            "ipopt.mu_strategy": "adaptive", "error_on_fail": False}
    if st.solver == "fatrop":
        return "fatrop", {
            **common, "structure_detection": "auto", "equality": ocp.equality,
            "fatrop": {"print_level": 0, "max_iter": cap, "tol": st.tol_du,
                       "mu_init": 1e-2}, "error_on_fail": False}
    raise ValueError(f"unknown solver {st.solver!r}")  # unreachable: settings are validated


def _no_closer_than(xs: np.ndarray, ws: np.ndarray, angle: float,
                    inside: float = 0.0) -> np.ndarray:
    """States ``xs`` (rows) turned no closer than ``angle`` to the wind ``ws``.

    A row whose heading lies closer than ``angle`` to the wind of its row of ``ws``
    (``[V_tw, alpha_tw]``), but not closer than ``inside``, is turned onto the course
    ``angle`` off it, on its own side (head to wind: the positive side); the others are as
    they are.
    """
    off = wrap_pi(xs[:, 3] - ws[:, 1] - np.pi)  # the heading off the wind's origin
    pinched = (np.abs(off) < angle) & (np.abs(off) >= inside)
    if not pinched.any():
        return xs
    out = xs.copy()
    side = np.where(off >= 0.0, 1.0, -1.0)
    out[pinched, 3] = xs[pinched, 3] + (side * angle - off)[pinched]
    return out


class NMPC:
    """Nonlinear MPC tracking a reference with the yacht model.

    Parameters
    ----------
    model
        The yacht model; the prediction uses its smooth variant (B-spline tables, smooth
        saturations) unless ``prediction_model`` is given.
    settings
        :class:`NMPCSettings` or a mapping validated into it (a bad mapping raises
        :class:`~sailnav.errors.ConfigError`).
    margin_fn
        Controllability margins ``g(x, u, w, sign) -> (n_m,)`` (>= 0 wanted, ``sign`` the
        stage's ``[s_v, s_r]``). Default: built from :mod:`sailnav.analysis.margins` when
        ``settings.constraints`` switches any family on.
    prediction_model
        Override of the prediction model.

    Attributes
    ----------
    n_steps, n_failed, n_multiplier_resets, n_turn_choices
        Steps taken, solves that failed (fallback applied), applied solves whose
        multipliers were not carried on (``settings.multiplier_limit``) and turns chosen
        the other way (``constraints.turn_choice = "cheaper"``) since the last reset.
    build_mode
        ``"interpreted"``, ``"compiled"``, ``"compiled (cached)"`` or why compilation was
        not used.
    """

    def __init__(self, model: YachtModel, settings: NMPCSettings | dict | None = None,
                 margin_fn: ca.Function | None = None,
                 prediction_model: YachtModel | None = None):
        self.settings = parse_nmpc_settings(settings)
        self.model = model
        self.prediction_model = prediction_model or model.smooth_variant
        self.families: tuple[str, ...] = ()
        """The constraint families of the margin rows, in row order (empty: baseline or a
        user-supplied ``margin_fn``)."""
        if margin_fn is None and self.settings.aware:
            from sailnav.control.constraints import controllability_margins, enabled_families

            c = self.settings.constraints
            margin_fn = controllability_margins(self.prediction_model, c)
            self.families = enabled_families(c)
        self.margin_fn = margin_fn
        self._margin_map = (buffered(margin_fn.map(self.settings.horizon + 1))
                            if margin_fn is not None else None)
        self._surge_gate: ca.Function | None = None
        """``surge_gate = "attainable"`` or ``"relaxed"``: the surge margin at the best sheet,
        mapped over the stages (see :meth:`_gate_surge`)."""
        c = self.settings.constraints
        if (c is not None and c.surge and c.surge_gate != "always"
                and "surge" in self.families):
            from sailnav.control.constraints import margin_settings, surge_attainable

            gate_fn = surge_attainable(self.prediction_model, c).map(self.settings.horizon + 1)
            if self.settings.jit:
                gate_fn, _ = compiled_function(gate_fn)
            self._surge_gate = buffered(gate_fn)
            self._surge_row = self.families.index("surge")
            self._surge_scale = margin_settings(c).scale("surge")
        self.ocp = self._build_problem(margin_fn)
        self._soft: tuple[np.ndarray, np.ndarray, ca.Function | None] | None = None
        """The soft rows, their slacks' indices and the rows as a function of ``(w, p)``
        (built at the first cold start that needs them, :meth:`_feasible_slacks`)."""
        plugin, opts = self._solver_options()
        library = None
        hess = None
        if self.settings.jit:
            library, self.build_mode = compiled_library(self.solver_name, plugin,
                                                        self.ocp.nlp, opts)
            if "hess_lag" in opts:
                hess, _ = compiled_function(opts["hess_lag"].expand())
        else:
            self.build_mode = "interpreted"
            if "hess_lag" in opts:
                hess = opts["hess_lag"].expand()
        if hess is not None:
            opts["hess_lag"] = hess
        self._library, self._hess = library, hess
        self.solver = self._make_solver(plugin, opts, library)
        # A cold start (the first step, a retry) gets a larger iteration cap; the real-time
        # iteration starts (and restarts after a failure) from a full solve.
        self._init_solver = self._full_solver(cold=True, regularised=self.regularised_cold)
        self._continue_solver: BufferedSolver | StatusFallback | None = None
        """The continuation of a warm-started solve whose iterate is not applied
        (``settings.continue_iterations``; ``None``: off). A warm solve that aborted (its
        eigen-clip convexification failing at the first iterate) aborts again from the same
        point, so the continuation then runs regularised."""
        self._continue_calls = 0
        """Calls of the continuation per step (``continue_chunk``; 0: no continuation)."""
        if self.settings.continue_iterations > 0:
            chunk = (self.settings.continue_chunk or self.continue_chunk_default
                     or self.settings.continue_iterations)
            chunk = min(chunk, self.settings.continue_iterations)
            self._continue_solver = self._full_solver(cap=chunk, regularised=True)
            self._continue_calls = -(-self.settings.continue_iterations // chunk)
        self._last_solver = self.solver
        c = self.settings.constraints
        soft = c.soft if c is not None else True
        self._hard_rows = (np.asarray(self.ocp.equality, dtype=bool) if soft
                           else np.ones(self.ocp.n_g, dtype=bool))
        self.sign_schedule = SignSchedule(c, self.settings.horizon, self.settings.dt,
                                          self.families, self.ocp.n_margins)
        """The signs of the sign-locked rows and the gates of the margin rows."""
        self.pilot: TackPilot | None = None
        """The controller's own tack decision (aware, ``tacking.mode = "beat"``)."""
        if self.settings.aware and c.tacking.mode == "beat":
            span = self.settings.dt * (self.settings.horizon + 1) + c.sign_lookahead
            self.pilot = TackPilot(c.tacking, self.settings.dt, span,
                                   horizon_span=self.settings.dt * self.settings.horizon)
        self.dt = self.settings.dt
        n = self.settings.horizon
        phi1 = stage_dynamics(self.prediction_model, self.dt, self.settings.rk4_steps)
        self._phi1 = buffered(phi1)
        """One stage of the prediction, ``(z, u, w) -> z_next`` (the warm start's last one)."""
        self._phi = phi1.mapaccum(n)
        self.reset()

    solver_name = "nmpc"
    """Name of the solver and of its compiled library."""

    continue_chunk_default: int | None = None
    """Iterations per call of the continuation when ``settings.continue_chunk`` is ``None``
    (``None``: one call of ``continue_iterations``)."""

    regularised_cold = False
    """Whether a cold solve that aborts is repeated with ``convexify_strategy =
    "regularize"`` (eigen-clip convexification only)."""

    def _build_problem(self, margin_fn: ca.Function | None) -> OCP:
        """The NLP the controller solves (a subclass may build another with OCP's fields)."""
        return build_ocp(self.prediction_model, self.settings, margin_fn)

    def _solver_options(self, full: bool = False, cold: bool = False,
                        cap: int | None = None) -> tuple[str, dict]:
        """:func:`solver_options` of this controller's problem (a subclass may amend them)."""
        return solver_options(self.settings, self.ocp, full=full, cold=cold, cap=cap)

    def _full_solver(self, cold: bool = False, cap: int | None = None,
                     regularised: bool = False) -> BufferedSolver | StatusFallback:
        """A full solve's ``nlpsol`` (cold cap, or ``cap``) on the built library and Hessian.

        ``regularised``: wrapped in a :class:`StatusFallback` that repeats an aborted solve
        with ``convexify_strategy = "regularize"`` (where the strategy is eigen-clip).
        """
        plugin, opts = self._solver_options(full=True, cold=cold, cap=cap)
        if self._hess is not None:
            opts["hess_lag"] = self._hess
        solver = self._make_solver(plugin, opts, self._library)
        if regularised and opts.get("convexify_strategy") == "eigen-clip":
            opts = {**opts, "convexify_strategy": "regularize"}
            solver = StatusFallback(solver, self._make_solver(plugin, opts, self._library))
        return solver

    def _make_solver(self, plugin: str, opts: dict, library: object) -> BufferedSolver:
        """The ``nlpsol``, called through buffers (:class:`BufferedSolver`)."""
        name = self.solver_name
        if library is not None:
            solver, mode = compiled_nlpsol(name, plugin, self.ocp.nlp, opts, library=library)
            if mode.startswith("interpreted"):
                self.build_mode = mode
            return BufferedSolver(solver)
        return BufferedSolver(ca.nlpsol(name, plugin, self.ocp.nlp, {**opts, "expand": True}))

    # ----------------------------------------------------------------- state
    def reset(self) -> None:
        """Forget the warm start, the plan, the sign schedule and the counters."""
        self._w: np.ndarray | None = None
        self._lam_x: np.ndarray | None = None
        self._lam_g: np.ndarray | None = None
        self._pred: np.ndarray | None = None
        self._plan_u: np.ndarray | None = None
        self._plan_age = 0
        self._n_consecutive_failed = 0
        self._u_prev = np.array([0.0, 0.5])
        self.n_steps = 0
        self.n_failed = 0
        self.n_multiplier_resets = 0
        self.n_turn_choices = 0
        self._turn_held_until = -np.inf
        self.sign_schedule.reset()
        if self.pilot is not None:
            self.pilot.reset()

    def use_polar(self, polar: object, tws: float | None = None) -> None:
        """The speed polar the tack pilot's beat takes its speeds from (``speed_at``)."""
        if self.pilot is not None:
            self.pilot.polar = polar
            self.pilot.polar_tws = tws

    def set_previous_input(self, u: np.ndarray) -> None:
        """The input applied before the first step (enters the input-rate penalty)."""
        self._u_prev = np.asarray(u, dtype=float).ravel()[:NU].copy()

    @property
    def horizon(self) -> int:
        """Number of shooting intervals N."""
        return self.settings.horizon

    @property
    def wants_forecast(self) -> bool:
        """Whether the wind over the horizon is the forecast (``settings.wind``)."""
        return self.settings.wind == "forecast"

    @property
    def horizon_times(self) -> np.ndarray:
        """Offsets (s) of the N + 1 prediction nodes from the current time."""
        return self.dt * np.arange(self.settings.horizon + 1)

    @property
    def nz(self) -> int:
        """Augmented state size (states plus the previous input)."""
        return NZ

    @property
    def nu(self) -> int:
        """Number of optimised inputs."""
        return NU

    # -------------------------------------------------------------- helpers
    def _reference(self, reference: ReferenceWindow | Callable | np.ndarray, t: float,
                   psi: float) -> np.ndarray:
        n = self.settings.horizon
        if isinstance(reference, np.ndarray):
            ref = np.array(reference, dtype=float).reshape(n + 1, 4)
        elif hasattr(reference, "sample"):
            ref = reference.sample(t + self.horizon_times)
        else:
            ref = np.asarray(reference(t + self.horizon_times), dtype=float)
        ref = np.array(ref, dtype=float).reshape(n + 1, 4)
        ref[:, 2] = np.unwrap(ref[:, 2])
        # Put the reference heading on the branch nearest the measured heading.
        ref[:, 2] += 2 * np.pi * np.round((psi - ref[0, 2]) / (2 * np.pi))
        return ref

    def _wind(self, wind: np.ndarray, forecast: np.ndarray | None) -> np.ndarray:
        n = self.settings.horizon
        if self.settings.wind == "forecast" and forecast is not None:
            wf = np.asarray(forecast, dtype=float).reshape(-1, 2)[:n]
            if len(wf) < n:
                wf = np.vstack([wf, np.repeat(wf[-1:], n - len(wf), axis=0)])
            return wf
        return np.repeat(np.asarray(wind, dtype=float).reshape(1, 2), n, axis=0)

    def _initial_guess(self, z0: np.ndarray, wind: np.ndarray, ocp: OCP | None = None
                       ) -> np.ndarray:
        """Roll the prediction model out with the previous input held (in ``ocp``'s layout)."""
        ocp = self.ocp if ocp is None else ocp
        n = self.settings.horizon
        u = np.tile(z0[8:10][:, None], (1, n))
        zs = np.asarray(self._phi(z0, u, wind.T))
        w = np.zeros(ocp.n_w)
        w[ocp.z_idx[0]] = z0
        for k in range(n):
            w[ocp.z_idx[k + 1]] = zs[:, k]
            w[ocp.u_idx[k]] = z0[8:10]
        return w

    def _end_signs(self, x: np.ndarray, ref: np.ndarray, wind: np.ndarray,
                   target: np.ndarray) -> np.ndarray:
        """The signs the reference asks for at the last stage, seen from the present plan.

        See :meth:`~sailnav.control.signs.SignSchedule.end_signs`.
        """
        return self.sign_schedule.end_signs(x, ref, wind, target, self._pred)

    def _fallback(self, x: np.ndarray | None = None,
                  ref: np.ndarray | None = None) -> np.ndarray:
        """Input when the solve failed.

        The next input of the shifted previous plan while the plan lasts; after it (or
        without one) a heading hold towards the reference heading (rudder ``-K`` times the
        heading error, ``K = 1``, within the bounds) with the sheet held: holding the plan's
        last rudder angle indefinitely would turn the boat in circles.
        """
        if self._plan_u is not None and self._plan_age + 1 < len(self._plan_u):
            self._plan_age += 1
            return self._plan_u[self._plan_age].copy()
        sheet = self._u_prev[1]
        if x is None or ref is None or not np.all(np.isfinite(x)) or \
                not np.all(np.isfinite(ref[0])):
            return np.array([0.0, sheet])
        err = float(np.arctan2(np.sin(x[3] - ref[0, 2]), np.cos(x[3] - ref[0, 2])))
        rmax = self.settings.delta_r_max
        return np.array([float(np.clip(-1.0 * err, -rmax, rmax)), sheet])

    def _warm_start(self, z0: np.ndarray, wind_h: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        ocp = self.ocp
        n = self.settings.horizon
        if self._w is None:
            return (self._initial_guess(z0, wind_h), *self._initial_multipliers())
        w0 = self._w[ocp.shift_w]
        lam_x0 = self._lam_x[ocp.shift_w]
        lam_g0 = self._lam_g[ocp.shift_g]
        w0[ocp.z_idx[0]] = z0
        # The last stage has no successor to shift from: propagate the model.
        w0[ocp.z_idx[n]] = np.asarray(self._phi1(
            w0[ocp.z_idx[n - 1]], w0[ocp.u_idx[n - 1]], wind_h[-1])).ravel()
        return w0, lam_x0, lam_g0

    def _feasible_slacks(self, w: np.ndarray, p: np.ndarray) -> np.ndarray:
        """``w`` with the soft rows' slacks raised to what the rows lack there.

        A cold start's roll-out leaves every slack at 0, so a margin row it violates (a
        boat started head to wind, or turning out of a tack) starts the solve infeasible by
        the whole violation; with ``cold_slacks = "feasible"`` each slack starts at its
        row's shortfall instead, and the roll-out is a feasible point of the soft problem.
        """
        if self.settings.cold_slacks != "feasible":
            return w
        if self._soft is None:
            rows, idx = self._soft_rows()
            nlp = self.ocp.nlp
            fn = (ca.Function("soft_rows", [nlp["x"], nlp["p"]], [nlp["g"][rows.tolist()]])
                  if rows.size else None)
            self._soft = (rows, idx, fn)
        rows, idx, fn = self._soft
        if fn is None:
            return w
        g = np.asarray(fn(w, p)).ravel()
        if not np.all(np.isfinite(g)):
            return w
        w = w.copy()
        w[idx] += np.maximum(self.ocp.lbg[rows] - g, 0.0)
        return w

    def _soft_rows(self) -> tuple[np.ndarray, np.ndarray]:
        """Rows of ``g`` with a slack, and the slacks' indices in ``w`` (pairwise)."""
        ocp = self.ocp
        if self.settings.constraints is not None and not self.settings.constraints.soft:
            return np.arange(0), np.arange(0)
        rows = np.concatenate([*ocp.margin_rows, ocp.terminal_rows]).astype(int)
        idx = np.concatenate([*ocp.margin_slack, ocp.terminal_slack]).astype(int)
        return rows, idx

    def _initial_multipliers(self) -> tuple[np.ndarray, np.ndarray]:
        """``lam_x0, lam_g0`` of a cold start."""
        return np.zeros(self.ocp.n_w), np.zeros(self.ocp.n_g)

    def _bounded_multipliers(self, lam_x: np.ndarray, lam_g: np.ndarray
                             ) -> tuple[np.ndarray, np.ndarray, bool]:
        """The multipliers to carry on, and whether they were replaced.

        These, or a cold start's where one exceeds ``settings.multiplier_limit``.
        """
        limit = self.settings.multiplier_limit
        if limit is None or (np.abs(lam_x).max(initial=0.0) <= limit
                             and np.abs(lam_g).max(initial=0.0) <= limit):
            return lam_x, lam_g, False
        return (*self._initial_multipliers(), True)

    # ----------------------------------------------------------------- step
    def step(self, x: np.ndarray, t: float, reference: ReferenceWindow | np.ndarray,
             wind: np.ndarray, wind_forecast: np.ndarray | None = None
             ) -> tuple[np.ndarray, StepInfo]:
        """Solve the OCP from state ``x`` at time ``t``; return the first input and details.

        Never raises: on any failure the fallback input is returned with
        ``info.success = False`` and ``info.fallback = True``.

        Parameters
        ----------
        x
            Measured state (8).
        t
            Time (s).
        reference
            :class:`ReferenceWindow`, a callable of times, or an (N + 1, 4) array.
        wind
            Measured true wind ``[V_tw, alpha_tw]``.
        wind_forecast
            (N, 2) expected wind at the shooting nodes, used with ``settings.wind =
            "forecast"``.

        Returns
        -------
        u, info
            The input ``[delta_r, delta_s_bar]`` and a :class:`StepInfo`.
        """
        st = self.settings
        self.n_steps += 1
        t0 = time.perf_counter()
        sign = np.ones((2, st.horizon + 1))
        gate, suspended = None, False
        turn_event = None
        n_gated = 0
        wind_h = x_meas = ref_meas = None
        try:
            x = np.asarray(x, dtype=float).ravel()
            x_meas = x
            if x.size != 8 or not np.all(np.isfinite(x)):
                raise ValueError("the measured state is not a finite 8-vector")
            if self.pilot is not None and isinstance(reference, ReferenceWindow):
                reference = self.pilot.shape(t, x, reference, np.asarray(wind, dtype=float))
            ref = self._reference(reference, t, x[3])
            ref_meas = ref
            wind_h = self._wind(wind, wind_forecast)
            if not (np.all(np.isfinite(ref)) and np.all(np.isfinite(wind_h))):
                raise ValueError("reference or wind is not finite")
            z0 = np.r_[x, self._u_prev]
            target = self.sign_schedule.lookahead(reference, t, ref)
            sign = self.sign_schedule.signs(x, ref, wind_h, target, self._pred)
            gate, suspended = self.sign_schedule.gates(sign, reference, t)
            if self._surge_gate is not None:
                n_gated = self._gate_surge(x, gate, wind_h, reference, t)
            p = self._parameters(z0, ref, wind_h, sign, gate)
            res = self._solve(z0, wind_h, p)
            if res.ok and self._turn_choice:
                res, sign, gate, turn_event = self._other_turn(res, z0, ref, wind_h, sign,
                                                               gate, reference, t)
        except Exception as exc:  # a solver must never stop the closed loop
            res = SolveResult.failed(f"exception: {exc}")
        info = StepInfo(status=res.status, success=res.ok, iterations=res.iterations)
        info.extra.update(constraint_violation=float(res.violation), signs=sign,
                          cold_retry=res.retry == "cold", retry=res.retry,
                          tack_suspended=suspended,
                          soft_shortfall=res.shortfall, solver_time=res.solver_time,
                          surge_gated=n_gated)
        if self.pilot is not None:
            info.extra["tack_event"] = self.pilot.last_event
            info.extra["beating"] = self.pilot.active
        if turn_event is not None and res.ok:
            # the pilot decides at most one thing a step; a turn choice is reported after it
            info.extra["turn_event"] = turn_event
        if res.ok:
            u = self._adopt(res, info, sign, gate, wind_h)
        else:
            u = self._fail(res, info, x_meas, ref_meas)
        u = np.clip(u, [-st.delta_r_max, st.delta_s_bar_min],
                    [st.delta_r_max, st.delta_s_bar_max])
        self._u_prev = u
        info.solve_time = time.perf_counter() - t0
        return u, info

    @property
    def _turn_choice(self) -> bool:
        c = self.settings.constraints
        return (c is not None and c.turn_choice == "cheaper" and self.sign_schedule.receding
                and "yaw_rate" in self.families)

    def _other_turn(self, res: SolveResult, z0: np.ndarray, ref: np.ndarray,
                    wind_h: np.ndarray, sign: np.ndarray, gate: np.ndarray,
                    reference: object, t: float
                    ) -> tuple[SolveResult, np.ndarray, np.ndarray, TackEvent | None]:
        """The step's solve, signs and gates: the other turn's where that is cheaper.

        Tried only from a warm start, outside a held choice, when a yaw-rate row of stages
        1..N binds (``constraints.turn_choice``). One capped warm solve, no retries: a
        failed or dearer try changes nothing but the step's solver time and iterations.
        The fourth item is the choice's event (``None``: no choice).
        """
        c = self.settings.constraints
        unchanged = (res, sign, gate, None)
        if self._w is None or t < self._turn_held_until - 1e-9:
            return unchanged
        j = self.families.index("yaw_rate")
        rows = self._yaw_rows[gate[j, 1:] > 0]
        if not rows.size or np.abs(res.lam_g[rows]).max() < c.turn_choice_multiplier:
            return unchanged
        other = sign.copy()
        other[1, 1:] = -sign[1, 1]
        gate2, _ = self.sign_schedule.gates(other, reference, t)
        if self._surge_gate is not None:
            gate2[self._surge_row] = gate[self._surge_row]
        p2 = self._parameters(z0, ref, wind_h, other, gate2)
        w0, lam_x0, lam_g0 = self._warm_start(z0, wind_h)
        att = self._attempt(self.solver, w0, p2, lam_x0, lam_g0, warm=True)
        # the try's time and iterations count in the step's
        spent = {"iterations": res.iterations + att.iterations,
                 "solver_time": res.solver_time + att.solver_time}
        if not (att.ok and np.isfinite(att.cost)
                and att.cost < res.cost - c.turn_choice_gain * abs(res.cost)):
            return replace(res, **spent), sign, gate, None
        hold = int(round(c.turn_choice_dwell / self.settings.dt))
        self.sign_schedule.adopt(other, hold_steps=hold)
        self._turn_held_until = t + c.turn_choice_dwell
        self.n_turn_choices += 1
        side = int(other[1, 1])
        event = TackEvent(t=float(t), kind="turn", side=side,
                          detail=f"turn to {'starboard' if side > 0 else 'port'}: cost "
                                 f"{att.cost:.1f} against {res.cost:.1f}")
        return replace(att, retry=res.retry, **spent), other, gate2, event

    @functools.cached_property
    def _yaw_rows(self) -> np.ndarray:
        """Rows of ``g`` of the yaw-rate family at stages 1..N."""
        j = self.families.index("yaw_rate")
        return np.array([int(self.ocp.margin_rows[k][j])
                         for k in range(1, self.settings.horizon + 1)], dtype=int)

    def _gate_surge(self, x: np.ndarray, gate: np.ndarray, wind_h: np.ndarray,
                    reference: object = None, t: float = 0.0) -> int:
        """Switch off or relax the surge rows where no sheet gives surge authority; how many.

        ``surge_gate = "attainable"`` switches them off, ``"relaxed"`` lowers them.

        Stage ``k`` is judged at the previous plan's prediction for its time (the plan
        shifted one stage, its last state held; the measured state at stage 0), with that
        plan's inputs, or at the measured state and the last input without a plan.
        ``reference`` and ``t`` (the step's window and time) mark the stages near a planned
        switch (``surge_relax_at = "tack"``).
        """
        n = self.settings.horizon
        if self._pred is not None and self._plan_u is not None:
            xs = np.vstack([x[None, :], self._pred[2:], self._pred[-1:]])
            us = np.vstack([self._plan_u[1:], self._plan_u[-1:], self._plan_u[-1:]])
        else:
            xs = np.tile(x, (n + 1, 1))
            us = np.tile(self._u_prev, (n + 1, 1))
        ws = np.vstack([wind_h, wind_h[-1:]])
        c = self.settings.constraints
        if c.surge_gate == "relaxed" and c.surge_relax_at != "stage":
            inside = np.deg2rad(c.tacking.enter_deg) if c.surge_relax_at == "pinch" else 0.0
            turned = _no_closer_than(xs, ws, np.deg2rad(c.tacking.beat_angle_deg), inside)
            if c.surge_relax_at == "tack" and hasattr(reference, "switching_near"):
                turning = reference.switching_near(t + self.sign_schedule.times,
                                                   c.surge_relax_pad)
                turned = np.where(turning[:, None], xs, turned)
            xs = turned
        band = c.surge_gate_margin
        attainable = np.asarray(self._surge_gate(xs.T, us.T, ws.T)).ravel()
        off = attainable < -band
        if c.surge_gate == "relaxed":
            # gate g + 1 - gate >= 0 with gate = 1 / (1 + d) is g >= -d.
            d = np.where(off, (-band - attainable) / self._surge_scale, 0.0)
            gate[self._surge_row] /= 1.0 + d
        else:
            gate[self._surge_row, off] = 0.0
        return int(off.sum())

    def _parameters(self, z0: np.ndarray, ref: np.ndarray, wind_h: np.ndarray,
                    sign: np.ndarray, gate: np.ndarray) -> np.ndarray:
        """The NLP's parameter vector (``OCP.p_layout``)."""
        return np.r_[z0, ref.ravel(), wind_h.ravel(), sign.T.ravel(), gate.T.ravel()]

    def _plan_view(self, w: np.ndarray, wind_h: np.ndarray
                   ) -> tuple[OCP, np.ndarray, np.ndarray]:
        """The single-scenario problem, primal and wind over the horizon the plan is read from."""
        return self.ocp, w, wind_h

    def _adopt(self, res: SolveResult, info: StepInfo, sign: np.ndarray, gate: np.ndarray,
               wind_h: np.ndarray) -> np.ndarray:
        """Keep an applied solution as the plan and warm start; report it; its first input."""
        lam_x, lam_g, reset = self._bounded_multipliers(res.lam_x, res.lam_g)
        self._w, self._lam_x, self._lam_g = res.w, lam_x, lam_g
        if reset:
            self.n_multiplier_resets += 1
            info.extra["multipliers_reset"] = True
        ocp, w, wind_h = self._plan_view(res.w, wind_h)
        self._n_consecutive_failed = 0
        plan_u = np.array([w[i] for i in ocp.u_idx])
        self._plan_u, self._plan_age = plan_u, 0
        pred = np.array([w[i][:8] for i in ocp.z_idx])
        self._pred = pred
        info.cost = res.cost
        info.predicted = pred
        info.extra["plan_u"] = plan_u
        info.extra["terminal_slack"] = float(w[ocp.terminal_slack].max(initial=0.0))
        if ocp.n_margins:
            # A report, not an input: evaluated when read, outside the timed step.
            u_stage = np.vstack([plan_u, plan_u[-1:]])
            wind_stage = np.vstack([wind_h, wind_h[-1:]])
            margin_map = self._margin_map
            info.defer_margins(lambda: np.asarray(margin_map(
                pred.T, u_stage.T, wind_stage.T, sign)).T)
            active = gate.T > 0.0
            info.extra["margin_active"] = active
            slacks = np.array([w[s] for s in ocp.margin_slack])
            info.max_slack = float(max(slacks[active].max(initial=0.0), 0.0)
                                   + res.shortfall)
        return plan_u[0].copy()

    def _fail(self, res: SolveResult, info: StepInfo, x: np.ndarray | None,
              ref: np.ndarray | None) -> np.ndarray:
        """Count a failed solve, drop the warm start; the fallback input."""
        self.n_failed += 1
        self._n_consecutive_failed += 1
        info.fallback = True
        info.status = f"failed ({res.status})"
        u = self._fallback(x, ref)
        # A failed solution is no warm start: the next step starts from the roll-out.
        self._w = None
        if self._pred is not None:  # the sign schedule stays aligned with time
            self._pred = np.vstack([self._pred[1:], self._pred[-1:]])
        return u

    def _solve(self, z0: np.ndarray, wind_h: np.ndarray, p: np.ndarray) -> SolveResult:
        """One solve from the warm start, and its retries.

        An iterate that is not applied is continued from where it stopped
        (``settings.continue_iterations``); if that fails too, a cold start follows.
        """
        iters = 0
        t_solver = 0.0
        retry = "none"
        solver = self._init_solver if self._w is None else self.solver
        w0, lam_x0, lam_g0 = self._warm_start(z0, wind_h)
        if solver is self._init_solver:
            w0 = self._feasible_slacks(w0, p)
        calls = 0  # calls of the continuation so far
        while True:
            # only the warm solve is tested as a real-time iterate; the others are full solves
            att = self._attempt(solver, w0, p, lam_x0, lam_g0, warm=solver is self.solver)
            iters += att.iterations
            t_solver += att.solver_time
            if att.ok or solver is self._init_solver:
                return replace(att, iterations=iters, retry=retry, solver_time=t_solver)
            # continue the warm solve, or a continuation call stopped by its cap
            if (calls < self._continue_calls
                    and (solver is self.solver or att.status in _ITERATION_CAP)
                    and np.isfinite(att.violation) and np.all(np.isfinite(att.lam_x))
                    and np.all(np.isfinite(att.lam_g))):
                solver, retry = self._continue_solver, "continued"
                calls += 1
                w0 = att.w
                lam_x0, lam_g0, _ = self._bounded_multipliers(att.lam_x, att.lam_g)
            else:
                self._w = None  # the retry starts from the model's roll-out
                solver, retry = self._init_solver, "cold"
                w0, lam_x0, lam_g0 = self._warm_start(z0, wind_h)
                w0 = self._feasible_slacks(w0, p)

    def _attempt(self, solver: BufferedSolver | StatusFallback, w0: np.ndarray,
                 p: np.ndarray, lam_x0: np.ndarray, lam_g0: np.ndarray,
                 warm: bool) -> SolveResult:
        """One call of ``solver`` from ``w0`` and the multipliers; no retry.

        Judged by :meth:`_acceptable` (``warm``: as a real-time iterate). ``retry`` is
        ``"none"``; the caller sets it, and sums iterations and solver time over attempts.
        """
        ocp = self.ocp
        self._last_solver = solver
        t0 = time.perf_counter()
        sol = solver(x0=w0, p=p, lbx=ocp.lbx, ubx=ocp.ubx, lbg=ocp.lbg, ubg=ocp.ubg,
                     lam_x0=lam_x0, lam_g0=lam_g0)
        elapsed = time.perf_counter() - t0
        stats = self._stats()
        w = np.asarray(sol["x"]).ravel()
        g = np.asarray(sol["g"]).ravel()
        status = _status_name(stats.get("return_status", "unknown"))
        ok, viol, shortfall = self._acceptable(stats, status, w, g, warm=warm)
        return SolveResult(ok=ok, status=status, iterations=int(stats.get("iter_count", 0)),
                           violation=viol, w=w, lam_x=np.asarray(sol["lam_x"]).ravel(),
                           lam_g=np.asarray(sol["lam_g"]).ravel(),
                           cost=float(np.asarray(sol["f"]).ravel()[0]), shortfall=shortfall,
                           solver_time=elapsed)

    def _acceptable(self, stats: dict, status: str, w: np.ndarray, g: np.ndarray,
                    warm: bool = True) -> tuple[bool, float, float]:
        """Converged, or stopped early at a point that satisfies the constraints.

        An iterate stopped by the iteration cap (or a stalled step, or a real-time
        iteration) is applied when every hard constraint (the shooting gaps, the initial
        state, the bounds; the margin and terminal rows too when they are hard) holds to
        ``settings.accept_tol``: the usual real-time compromise. A soft row is not a test:
        its slack is a free variable, so a shortfall only means the iterate has not yet
        raised that slack (the margin rows, normalised by ``eps_r = 0.002`` rad/s, read a
        1e-4 rad/s linearisation error as 0.05); the shortfall is reported in the slack.
        Anything else (infeasible, diverged, non-finite) is a failure.

        Returns
        -------
        ok, violation, shortfall
            Whether to apply the solution, its largest constraint violation, and the largest
            shortfall of a soft row (both NaN for a non-finite iterate).
        """
        ocp = self.ocp
        if not (np.all(np.isfinite(w)) and np.all(np.isfinite(g))):
            return False, float("nan"), float("nan")
        row_viol = np.maximum(ocp.lbg - g, g - ocp.ubg)
        viol = float(row_viol[self._hard_rows].max(initial=0.0))
        viol = max(viol, float(np.maximum(ocp.lbx - w, w - ocp.ubx).max(initial=0.0)))
        # A soft row's shortfall is slack the iterate has not yet raised: any larger slack
        # satisfies it, so it is reported (as slack) but does not reject the iterate.
        shortfall = float(np.maximum(row_viol[~self._hard_rows], 0.0).max(initial=0.0))
        if bool(stats.get("success", False)):
            return True, viol, shortfall
        if self.settings.solver == "rti" and warm:
            return viol <= self.settings.rti_accept_tol, viol, shortfall
        return (bool(status in _EARLY_STOP and viol <= self.settings.accept_tol), viol,
                shortfall)

    def _stats(self) -> dict:
        return solver_stats(self._last_solver)
