"""The NMPC: the paper's baseline (eq 2) and the controllability-aware controller (eq 20).

One class, configured by :class:`~sailnav.control.settings.NMPCSettings`. The solver is
built once; each step passes the measured state, the reference over the horizon and the
wind as parameters, and warm-starts from the previous primal and dual solution shifted by
one stage. A failed solve never raises: the next input of the shifted previous plan is
applied (or a safe default), and the failure is counted.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import casadi as ca
import numpy as np

from sailnav.control.base import ReferenceWindow, StepInfo
from sailnav.control.compile import compiled_nlpsol
from sailnav.control.ocp import NU, NZ, OCP, build_ocp, stage_dynamics
from sailnav.control.settings import NMPCSettings, parse_nmpc_settings
from sailnav.model.yacht import YachtModel

__all__ = ["NMPC"]

# qrqp's active-set iterations are capped: a rare hard QP otherwise takes 100s of ms.
_QUIET_QP = {"print_iter": False, "print_header": False, "print_info": False,
             "error_on_fail": False, "max_iter": 100}


def _solver_options(settings: NMPCSettings, ocp: OCP) -> tuple[str, dict]:
    st = settings
    common = {"print_time": False, "record_time": True}
    gn = st.hessian == "gauss-newton"
    if st.solver in ("sqpmethod", "rti"):
        # eigen-clip convexification; its eigen-solver needs more than the default iterations
        hess = {"hess_lag": ocp.hess_gn} if gn else {"convexify_strategy": "eigen-clip",
                                                      "max_iter_eig": 5000}
        return "sqpmethod", {
            **common, "qpsol": "qrqp", "qpsol_options": _QUIET_QP, **hess,
            "max_iter": 1 if st.solver == "rti" else st.max_iter, "tol_pr": st.tol,
            "tol_du": st.tol, "min_step_size": 1e-12, "print_header": False,
            "print_iteration": False, "print_status": False, "error_on_fail": False}
    if st.solver == "ipopt":
        hess = {"hess_lag": ocp.hess_gn_triu} if gn else {}
        return "ipopt", {
            **common, **hess, "ipopt.print_level": 0, "ipopt.sb": "yes",
            "ipopt.max_iter": st.max_iter, "ipopt.tol": st.tol,
            "ipopt.warm_start_init_point": "yes", "ipopt.mu_init": 1e-3,
            "ipopt.warm_start_bound_push": 1e-6, "ipopt.warm_start_mult_bound_push": 1e-6,
            "ipopt.mu_strategy": "adaptive", "error_on_fail": False}
    if st.solver == "fatrop":
        return "fatrop", {
            **common, "structure_detection": "auto", "equality": ocp.equality,
            "fatrop": {"print_level": 0, "max_iter": st.max_iter, "tol": st.tol,
                       "mu_init": 1e-2}, "error_on_fail": False}
    raise ValueError(f"unknown solver {st.solver!r}")


class NMPC:
    """Nonlinear MPC tracking a reference with the yacht model.

    Parameters
    ----------
    model
        The yacht model; the prediction uses its smooth variant (B-spline tables, smooth
        saturations) unless ``prediction_model`` is given.
    settings
        :class:`NMPCSettings` or a mapping validated into it.
    margin_fn
        Controllability margins ``g(x, u, w, sign) -> (n_m,)`` (>= 0 wanted). Default: built
        from :mod:`sailnav.analysis.margins` when ``settings.constraints`` switches any
        family on.
    prediction_model
        Override of the prediction model.

    Attributes
    ----------
    n_steps, n_failed
        Steps taken and solves that failed (fallback applied) since the last reset.
    """

    def __init__(self, model: YachtModel, settings: NMPCSettings | dict | None = None,
                 margin_fn: ca.Function | None = None,
                 prediction_model: YachtModel | None = None):
        self.settings = parse_nmpc_settings(settings)
        self.model = model
        self.prediction_model = prediction_model or model.smooth_variant
        if margin_fn is None and self.settings.aware:
            from sailnav.control.constraints import controllability_margins

            margin_fn = controllability_margins(self.prediction_model,
                                                self.settings.constraints)
        self.margin_fn = margin_fn
        self.ocp = build_ocp(self.prediction_model, self.settings, margin_fn)
        plugin, opts = _solver_options(self.settings, self.ocp)
        if self.settings.jit:
            self.solver, self.build_mode = compiled_nlpsol("nmpc", plugin, self.ocp.nlp, opts)
        else:
            self.solver = ca.nlpsol("nmpc", plugin, self.ocp.nlp, {**opts, "expand": True})
            self.build_mode = "interpreted"
        self.dt = self.settings.dt
        n = self.settings.horizon
        self._phi1 = stage_dynamics(self.prediction_model, self.dt, self.settings.rk4_steps)
        self._phi = self._phi1.mapaccum(n)
        self._margins_traj = margin_fn.map(n) if margin_fn is not None else None
        self.reset()

    # ----------------------------------------------------------------- state
    def reset(self) -> None:
        """Forget the warm start, the plan and the counters."""
        self._w = None
        self._lam_x = None
        self._lam_g = None
        self._plan_u: np.ndarray | None = None
        self._plan_age = 0
        self._u_prev = np.array([0.0, 0.5])
        self._sign = np.ones(2)
        self.n_steps = 0
        self.n_failed = 0

    @property
    def horizon_times(self) -> np.ndarray:
        """Offsets (s) of the N + 1 prediction nodes from the current time."""
        return self.dt * np.arange(self.settings.horizon + 1)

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
        ref = ref.copy()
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

    def _initial_guess(self, z0: np.ndarray, wind: np.ndarray) -> np.ndarray:
        """Roll the prediction model out with the previous input held."""
        ocp = self.ocp
        n = self.settings.horizon
        u = np.tile(z0[8:10][:, None], (1, n))
        zs = np.asarray(self._phi(z0, u, wind.T))
        w = np.zeros(ocp.n_w)
        w[ocp.z_idx[0]] = z0
        for k in range(n):
            w[ocp.z_idx[k + 1]] = zs[:, k]
            w[ocp.u_idx[k]] = z0[8:10]
        return w

    def _lock_signs(self, x: np.ndarray) -> np.ndarray:
        """Signs of ``[v, r]`` for the sign-locked constraints, with hysteresis.

        A sign changes only when the measured value has the other sign by more than the
        margin (``eps_v`` or ``eps_r``), so noise around zero does not flip the side the
        prediction must stay on from one step to the next.
        """
        c = self.settings.constraints
        eps = np.array([c.eps_v, c.eps_r]) if c is not None else np.zeros(2)
        val = np.array([x[5], x[7]])
        flip = np.sign(val) * self._sign < 0
        flip &= np.abs(val) > eps
        self._sign = np.where(flip, -self._sign, self._sign)
        return self._sign.copy()

    def _fallback(self, x: np.ndarray) -> np.ndarray:
        if self._plan_u is not None:
            k = min(self._plan_age + 1, len(self._plan_u) - 1)
            self._plan_age += 1
            return self._plan_u[k].copy()
        return np.array([0.0, self._u_prev[1]])

    # ----------------------------------------------------------------- step
    def step(self, x: np.ndarray, t: float, reference: ReferenceWindow | np.ndarray,
             wind: np.ndarray, wind_forecast: np.ndarray | None = None
             ) -> tuple[np.ndarray, StepInfo]:
        """Solve the OCP from state ``x`` at time ``t``; return the first input and details.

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
        """
        st, ocp = self.settings, self.ocp
        n = st.horizon
        x = np.asarray(x, dtype=float).ravel()
        self.n_steps += 1
        t0 = time.perf_counter()
        try:
            ref = self._reference(reference, t, x[3])
            wind_h = self._wind(wind, wind_forecast)
            z0 = np.r_[x, self._u_prev]
            sign = self._lock_signs(x)
            p = np.r_[z0, ref.ravel(), wind_h.ravel(), sign]
            if self._w is None:
                w0 = self._initial_guess(z0, wind_h)
                lam_x0 = np.zeros(ocp.n_w)
                lam_g0 = np.zeros(len(ocp.lbg))
            else:
                w0 = self._w[ocp.shift_w]
                lam_x0 = self._lam_x[ocp.shift_w]
                lam_g0 = self._lam_g[ocp.shift_g]
                w0[ocp.z_idx[0]] = z0
                # The last stage has no successor to shift from: propagate the model.
                w0[ocp.z_idx[n]] = np.asarray(self._phi1(
                    w0[ocp.z_idx[n - 1]], w0[ocp.u_idx[n - 1]], wind_h[-1])).ravel()
            sol = self.solver(x0=w0, p=p, lbx=ocp.lbx, ubx=ocp.ubx, lbg=ocp.lbg, ubg=ocp.ubg,
                              lam_x0=lam_x0, lam_g0=lam_g0)
            stats = self._stats()
            w = np.asarray(sol["x"]).ravel()
            status = str(stats.get("return_status", "unknown"))
            iters = int(stats.get("iter_count", 0))
            ok = self._acceptable(stats, status, w, np.asarray(sol["g"]).ravel())
        except Exception as exc:  # a solver must never stop the closed loop
            ok, status, iters, w, sol = False, f"exception: {exc}", 0, None, None
        solve_time = time.perf_counter() - t0
        info = StepInfo(status=status, success=ok, iterations=iters, solve_time=solve_time)
        if ok:
            self._w = w
            self._lam_x = np.asarray(sol["lam_x"]).ravel()
            self._lam_g = np.asarray(sol["lam_g"]).ravel()
            plan_u = np.array([w[i] for i in ocp.u_idx])
            self._plan_u, self._plan_age = plan_u, 0
            u = plan_u[0].copy()
            pred = np.array([w[i][:8] for i in ocp.z_idx])
            info.cost = float(sol["f"])
            slacks = np.concatenate([w[i] for i in ocp.s_idx]) if ocp.s_idx else np.zeros(0)
            info.max_slack = float(slacks.max()) if slacks.size else 0.0
            info.predicted = pred
            if self._margins_traj is not None:
                up = np.vstack([plan_u[1:], plan_u[-1:]])
                info.margins = np.asarray(self._margins_traj(
                    pred[1:].T, up.T, self._wind(wind, wind_forecast).T,
                    np.tile(sign[:, None], (1, n)))).T
        else:
            self.n_failed += 1
            info.fallback = True
            info.status = f"failed ({status})"
            u = self._fallback(x)
            self._w = None  # a failed solution is no warm start
        u = np.clip(u, [-st.delta_r_max, st.delta_s_bar_min],
                    [st.delta_r_max, st.delta_s_bar_max])
        self._u_prev = u
        return u, info

    _CONVERGED = ("Solve_Succeeded", "Solved_To_Acceptable_Level", "SUCCESS", "success")
    _CAPPED = ("Maximum_Iterations_Exceeded", "Maximum_CpuTime_Exceeded",
               "Maximum_WallTime_Exceeded")

    def _acceptable(self, stats: dict, status: str, w: np.ndarray, g: np.ndarray) -> bool:
        """Converged, or stopped by the real-time cap at a point that satisfies the model.

        An iterate stopped by the iteration cap is used when its constraint violation is
        below ``1e-3`` (the dynamics are met to that accuracy): the usual real-time
        compromise. Anything else (infeasible, diverged, non-finite) is a failure.
        """
        if not np.all(np.isfinite(w)):
            return False
        if "success" in stats:
            if bool(stats["success"]):
                return True
        elif status in self._CONVERGED:
            return True
        if status in self._CAPPED or self.settings.solver == "rti":
            viol = np.maximum(self.ocp.lbg - g, g - self.ocp.ubg)
            return bool(np.all(np.isfinite(g)) and viol.max(initial=0.0) < 1e-3)
        return False

    def _stats(self) -> dict:
        try:
            return dict(self.solver.stats())
        except Exception:  # stats() has been seen to raise on some sqpmethod exits
            return {"success": False, "return_status": "stats unavailable"}

    @property
    def nz(self) -> int:
        """Augmented state size (states plus the previous input)."""
        return NZ

    @property
    def nu(self) -> int:
        """Number of optimised inputs."""
        return NU
