"""The multiple-shooting optimal control problem of the NMPC, as one CasADi NLP.

Decision variables are ordered stage by stage (what structure-exploiting solvers need)::

    w = [z_0, u_0, s_0, z_1, u_1, s_1, ..., z_{N-1}, u_{N-1}, s_{N-1}, z_N]

with the augmented state ``z = [x (8), u_prev (2)]``: carrying the previous input as a state
keeps the input-rate penalty inside one stage (a cost coupling two stages silently breaks
fatrop's structure detection). ``s_k`` are the slacks of the soft path constraints at stage
``k`` (the controllability margins). The last stage holds states only: the terminal set and
the margins at stage N are written on ``Phi(z_{N-1}, u_{N-1})`` (the same expression node as
the last shooting constraint, so it is evaluated once) and their slacks sit in ``s_{N-1}``.
Every constraint row therefore depends on the variables of one stage only.

Constraint rows per stage are ``[z_{k+1} - Phi(z_k, u_k); path_k]``: ``path_0`` is the
initial-state equality ``z_0 = z_init`` (a parameter) and the margins at stage 0 (with the
state fixed they constrain the first input, the one that is applied), ``path_k`` the margins
``g(x_k, u_k) + s_k >= 0``, and ``path_{N-1}`` adds the margins at stage N and the terminal box.

The cost is a sum of squares of residuals that are linear in ``w`` (tracking, inputs,
rates, L2 slack) plus the linear L1 slack term, so its Hessian is constant (used by the
optional Gauss-Newton Hessian).

:func:`build_ocp` assembles the NLP from its parts, in this order: the parameters
(:func:`_parameters`), the simple bounds (:func:`_bounds`), the decision variables
(:func:`_variables`), the cost (:func:`_cost`: tracking, input effort, input rate, slack),
the constraint rows (:func:`_constraints`: shooting gaps, initial state, gated margins,
terminal box) and the approximate Hessians (:func:`_hessians`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from sailnav.control.settings import NMPCSettings
from sailnav.model.yacht import YachtModel

__all__ = ["NU", "NZ", "OCP", "build_ocp", "euler_step", "stage_dynamics"]

NZ = 10
"""Augmented state size: the 8 model states and the previous 2 inputs."""
NU = 2
"""Optimised inputs: rudder angle and sheet."""
N_TERM = 4
"""Rows of the terminal box on the final position (two sides per axis)."""


@dataclass
class OCP:
    """A built NLP and the index bookkeeping to read and shift its solutions.

    Attributes
    ----------
    nlp
        ``{"x": w, "p": p, "f": J, "g": g}`` for ``casadi.nlpsol``.
    lbx, ubx, lbg, ubg
        Bounds (NumPy arrays).
    equality
        Per-row flag: equality constraint (for fatrop's structure detection).
    z_idx, u_idx, s_idx
        Indices in ``w`` of each stage's augmented state (N + 1 arrays), input (N arrays) and
        slack (N arrays, possibly empty).
    margin_rows
        Row indices in ``g`` of the margins at stages ``0..N`` (N + 1 arrays; no arrays
        without margins), in the order of ``margin_slack``.
    margin_slack
        Indices in ``w`` of the slacks of those rows (N + 1 arrays; the slacks of stage N
        sit in ``s_{N-1}``, after those of stage N - 1).
    terminal_rows, terminal_slack
        Rows of the terminal box and their slacks.
    n_margins
        Number of margin rows per stage.
    hess_gn, hess_gn_triu
        Gauss-Newton Hessian of the Lagrangian (constant), as ``hess_lag`` Function (full,
        for sqpmethod; upper triangle, for IPOPT).
    hess_euler, hess_euler_triu
        The Lagrangian Hessian with the shooting map's second derivatives taken from one
        explicit Euler step of the model (``hessian = "euler"``).
    p_layout
        Slices of the parameter vector: ``z_init``, ``ref``, ``wind``, ``sign`` (2 x (N + 1),
        column-major), ``gate`` (n_margins x (N + 1), column-major).
    n_w, n_g, n_p
        Sizes of the primal vector, the constraints and the parameters.
    shift_w, shift_g
        Index maps ``new <- old`` shifting a primal (and bound multipliers) or a constraint
        multiplier vector by one stage, for warm starts.
    """

    nlp: dict
    lbx: np.ndarray
    ubx: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    equality: list[bool]
    z_idx: list[np.ndarray]
    u_idx: list[np.ndarray]
    s_idx: list[np.ndarray]
    margin_rows: list[np.ndarray]
    margin_slack: list[np.ndarray]
    terminal_rows: np.ndarray
    terminal_slack: np.ndarray
    n_margins: int
    hess_gn: ca.Function
    hess_gn_triu: ca.Function
    hess_euler: ca.Function
    hess_euler_triu: ca.Function
    p_layout: dict[str, slice]
    n_w: int
    n_g: int
    n_p: int
    shift_w: np.ndarray
    shift_g: np.ndarray


def stage_dynamics(model: YachtModel, dt: float, n_sub: int) -> ca.Function:
    """``Phi(z, u, w) -> z_next``: RK4 over one interval with ``n_sub`` sub-steps.

    The wind ``w`` is held over the interval; the augmented state's input part becomes ``u``.
    """
    x = ca.SX.sym("x", 8)
    up = ca.SX.sym("up", NU)
    u = ca.SX.sym("u", NU)
    w = ca.SX.sym("w", 2)
    uu = ca.vertcat(u, *([0] if model.nu == 3 else []))
    w3 = ca.repmat(w, 1, 3)
    d3 = ca.DM.zeros(4, 3)
    h = dt / n_sub
    xn = x
    for _ in range(n_sub):
        xn = model.rk4(xn, uu, w3, d3, h)
    return ca.Function("stage_dynamics", [ca.vertcat(x, up), u, w], [ca.vertcat(xn, u)],
                       ["z", "u", "w"], ["z_next"])


def euler_step(model: YachtModel, dt: float) -> ca.Function:
    """``z_next = [x + dt f(x, u, w), u]``: the shooting map of the approximate Hessian."""
    x = ca.SX.sym("x", 8)
    up = ca.SX.sym("up", NU)
    u = ca.SX.sym("u", NU)
    w = ca.SX.sym("w", 2)
    uu = ca.vertcat(u, *([0] if model.nu == 3 else []))
    xn = x + dt * model.f(x, uu, w, ca.DM.zeros(4))
    return ca.Function("euler_step", [ca.vertcat(x, up), u, w], [ca.vertcat(xn, u)],
                       ["z", "u", "w"], ["z_next"])


class _Builder:
    """Accumulates variables and constraint rows in solver order."""

    def __init__(self) -> None:
        self.w: list[ca.MX] = []
        self.lbx: list[float] = []
        self.ubx: list[float] = []
        self.g: list[ca.MX] = []
        self.lbg: list[float] = []
        self.ubg: list[float] = []
        self.eq: list[bool] = []
        self.nw = 0

    def var(self, sym: ca.MX, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        self.w.append(sym)
        self.lbx.extend(np.broadcast_to(lo, (sym.numel(),)))
        self.ubx.extend(np.broadcast_to(hi, (sym.numel(),)))
        idx = np.arange(self.nw, self.nw + sym.numel())
        self.nw += sym.numel()
        return idx

    def con(self, expr: ca.MX, lo: float, hi: float, is_eq: bool) -> np.ndarray:
        k = int(expr.numel())
        start = len(self.lbg)
        if k:
            self.g.append(expr)
            self.lbg.extend([lo] * k)
            self.ubg.extend([hi] * k)
            self.eq.extend([is_eq] * k)
        return np.arange(start, start + k)


# ---------------------------------------------------------------------------- parameters
@dataclass(frozen=True)
class _Parameters:
    """The symbolic parameters of a solve and their layout in the vector ``p``."""

    z_init: ca.MX
    """Measured augmented state, (NZ,)."""
    ref: ca.MX
    """Reference ``[x, y, angle, speed]`` at stages 0..N, (4, N + 1)."""
    wind: ca.MX
    """Wind ``[V_tw, alpha_tw]`` over each interval, (2, N)."""
    sign: ca.MX
    """Signs ``[s_v, s_r]`` of the sign-locked rows at stages 0..N, (2, N + 1)."""
    gate: ca.MX
    """1: margin row on, 0: off, at stages 0..N, (n_margins, N + 1)."""
    p: ca.MX
    layout: dict[str, slice]


def _parameters(n: int, n_m: int) -> _Parameters:
    """``p = [z_init, vec(ref), vec(wind), vec(sign), vec(gate)]`` (column-major)."""
    z_init = ca.MX.sym("z_init", NZ)
    ref = ca.MX.sym("ref", 4, n + 1)
    wind = ca.MX.sym("wind", 2, n)
    sign = ca.MX.sym("sign", 2, n + 1)
    gate = ca.MX.sym("gate", n_m, n + 1)
    p = ca.vertcat(z_init, ca.vec(ref), ca.vec(wind), ca.vec(sign), ca.vec(gate))
    o_ref = NZ
    o_wind = o_ref + 4 * (n + 1)
    o_sign = o_wind + 2 * n
    o_gate = o_sign + 2 * (n + 1)
    layout = {"z_init": slice(0, NZ), "ref": slice(o_ref, o_wind),
              "wind": slice(o_wind, o_sign), "sign": slice(o_sign, o_gate),
              "gate": slice(o_gate, o_gate + n_m * (n + 1))}
    return _Parameters(z_init, ref, wind, sign, gate, p, layout)


# -------------------------------------------------------------------------------- bounds
@dataclass(frozen=True)
class _Bounds:
    """Simple bounds of a stage's variables."""

    z_lo: np.ndarray
    z_hi: np.ndarray
    u_lo: np.ndarray
    u_hi: np.ndarray
    s_hi: float


def _bounds(st: NMPCSettings) -> _Bounds:
    """The input box (rudder, sheet), the heel limit of 80 deg, the slacks' sign.

    The previous-input part of the augmented state lies in the input box; slacks are
    ``>= 0``, and fixed at 0 when the constraints are hard.
    """
    inf = np.inf
    u_lo = np.array([-st.delta_r_max, st.delta_s_bar_min])
    u_hi = np.array([st.delta_r_max, st.delta_s_bar_max])
    z_lo = np.r_[-inf, -inf, -np.deg2rad(80), -inf, -inf, -inf, -inf, -inf, u_lo]
    z_hi = np.r_[inf, inf, np.deg2rad(80), inf, inf, inf, inf, inf, u_hi]
    c = st.constraints
    soft = c.soft if c is not None else True
    return _Bounds(z_lo, z_hi, u_lo, u_hi, inf if soft else 0.0)


# ----------------------------------------------------------------------------- variables
@dataclass
class _Stages:
    """The decision variables stage by stage and their indices in ``w``."""

    z: list[ca.MX] = field(default_factory=list)
    u: list[ca.MX] = field(default_factory=list)
    s: list[ca.MX] = field(default_factory=list)
    z_idx: list[np.ndarray] = field(default_factory=list)
    u_idx: list[np.ndarray] = field(default_factory=list)
    s_idx: list[np.ndarray] = field(default_factory=list)


def _variables(b: _Builder, n: int, n_m: int, bounds: _Bounds) -> _Stages:
    """``w = [z_0, u_0, s_0, ..., z_{N-1}, u_{N-1}, s_{N-1}, z_N]`` with their bounds.

    ``s_k`` holds the slacks of the margins at stage ``k``; ``s_{N-1}`` also those of the
    margins at stage N and of the terminal box (the rows written on ``Phi(z_{N-1}, u_{N-1})``).
    """
    v = _Stages()
    for k in range(n + 1):
        z = ca.MX.sym(f"z_{k}", NZ)
        v.z_idx.append(b.var(z, bounds.z_lo, bounds.z_hi))
        v.z.append(z)
        if k == n:
            break
        u = ca.MX.sym(f"u_{k}", NU)
        v.u_idx.append(b.var(u, bounds.u_lo, bounds.u_hi))
        v.u.append(u)
        n_s = n_m + ((n_m + N_TERM) if k == n - 1 else 0)
        s = ca.MX.sym(f"s_{k}", n_s)
        v.s_idx.append(b.var(s, 0.0, bounds.s_hi))
        v.s.append(s)
    return v


# ---------------------------------------------------------------------------------- cost
def _tracking(st: NMPCSettings, z: ca.MX, ref_k: ca.MX) -> ca.MX:
    """``sum_i q_i e_i^2`` of the errors in position, angle and surge speed."""
    wt = st.weights
    if st.angle_term == "heading":
        angle = z[3]
    else:  # course over ground: heading plus the leeway angle
        angle = z[3] + ca.atan(z[5] * ca.cos(z[2]) / ca.sqrt(z[4] ** 2 + st.leeway_speed**2))
    e = ca.vertcat(z[0] - ref_k[0], z[1] - ref_k[1], angle - ref_k[2], z[4] - ref_k[3])
    return ca.sum1(ca.DM([wt.x, wt.y, wt.psi, wt.speed]) * e**2)


def _effort(st: NMPCSettings, u: ca.MX) -> ca.MX:
    """The input penalty ``w_r delta_r^2 + w_s delta_s^2``."""
    wt = st.weights
    return wt.delta_r * u[0] ** 2 + wt.delta_s_bar * u[1] ** 2


def _rate(st: NMPCSettings, z: ca.MX, u: ca.MX) -> ca.MX:
    """The input-rate penalty against the previous input held in the augmented state."""
    wt = st.weights
    return wt.rate_delta_r * (u[0] - z[8]) ** 2 + wt.rate_delta_s_bar * (u[1] - z[9]) ** 2


def _slack(st: NMPCSettings, s: ca.MX) -> ca.MX:
    """The exact (L1) plus small L2 penalty of the slacks."""
    c = st.constraints
    l1, l2 = (c.slack_l1, c.slack_l2) if c is not None else (100.0, 10.0)
    return l1 * ca.sum1(s) + l2 * ca.sumsqr(s)


def _cost(st: NMPCSettings, v: _Stages, par: _Parameters) -> ca.MX:
    """``J = sum_{k=1}^{N} c_k track_k + sum_{k=0}^{N-1} (slack_k + effort_k + rate_k)``.

    ``c_N = weights.terminal``, 1 otherwise; summed stage by stage.
    """
    n = st.horizon
    cost = 0
    for k in range(n + 1):
        if k >= 1:
            cost += (st.weights.terminal if k == n else 1.0) * _tracking(st, v.z[k],
                                                                         par.ref[:, k])
        if k == n:
            break
        if v.s[k].numel():
            cost += _slack(st, v.s[k])
        cost += _effort(st, v.u[k])
        cost += _rate(st, v.z[k], v.u[k])
    return cost


# --------------------------------------------------------------------------- constraints
def _margins(margin_fn: ca.Function, par: _Parameters, x: ca.MX, u: ca.MX, k: int,
             n: int) -> ca.MX:
    """The margin rows at stage ``k``; a row whose gate is 0 reads 1 (satisfied, flat)."""
    g_k = margin_fn(x, u, par.wind[:, min(k, n - 1)], par.sign[:, k])
    return par.gate[:, k] * g_k + (1 - par.gate[:, k])


def _terminal_box(z_end: ca.MX, ref_end: ca.MX, r_f: float) -> ca.MX:
    """``r_f -+ (p - p_ref) >= 0`` per axis: the final position within the square."""
    ex, ey = z_end[0] - ref_end[0], z_end[1] - ref_end[1]
    return ca.vertcat(r_f - ex, r_f + ex, r_f - ey, r_f + ey)


def _constraints(b: _Builder, step: ca.Function, st: NMPCSettings, v: _Stages,
                 par: _Parameters, margin_fn: ca.Function | None) -> dict:
    """The rows in solver order, with the shooting map ``step``; returns the bookkeeping.

    Per stage ``k``: the shooting gap ``z_{k+1} - step(z_k, u_k) = 0``; at ``k = 0`` the
    initial state ``z_0 = z_init``; then the inequalities ``[margins_k, margins_N,
    terminal] + s_k >= 0`` (the last two at ``k = N - 1`` only, on the shooting map's
    output, the same expression node as the gap).
    """
    n = st.horizon
    n_m = 0 if margin_fn is None else int(margin_fn.size1_out(0))
    out: dict = {"dyn": [], "path": [], "margin_rows": [], "margin_slack": [],
                 "terminal_rows": np.arange(0), "terminal_slack": np.arange(0)}
    for k in range(n):
        z, u, s = v.z[k], v.u[k], v.s[k]
        z_next = step(z, u, par.wind[:, k])
        out["dyn"].append(b.con(v.z[k + 1] - z_next, 0.0, 0.0, True))
        rows = b.con(z - par.z_init, 0.0, 0.0, True) if k == 0 else np.arange(0)
        parts = []
        if n_m:
            parts.append(_margins(margin_fn, par, z[:8], u, k, n))
        if k == n - 1:
            if n_m:
                parts.append(_margins(margin_fn, par, z_next[:8], u, n, n))
            parts.append(_terminal_box(z_next, par.ref[:, n], st.terminal_radius))
        if parts:
            ineq = b.con(ca.vertcat(*parts) + s, 0.0, np.inf, False)
            rows = np.r_[rows, ineq]
            if n_m:
                out["margin_rows"].append(ineq[:n_m])
                out["margin_slack"].append(v.s_idx[k][:n_m])
            if k == n - 1:
                if n_m:
                    out["margin_rows"].append(ineq[n_m:2 * n_m])
                    out["margin_slack"].append(v.s_idx[k][n_m:2 * n_m])
                out["terminal_rows"] = ineq[-N_TERM:]
                out["terminal_slack"] = v.s_idx[k][-N_TERM:]
        out["path"].append(rows)
    return out


# ----------------------------------------------------------------------------- Hessians
def _hessians(model: YachtModel, st: NMPCSettings, v: _Stages, par: _Parameters,
              margin_fn: ca.Function | None, w: ca.MX, cost: ca.MX, n_g: int
              ) -> dict[str, ca.Function]:
    """The approximate Hessians of the Lagrangian, as ``hess_lag`` Functions.

    ``hess_euler``: the shooting map replaced by one explicit Euler step (same rows, same
    multipliers), exact in the cost and the margins. ``hess_gn``: the (constant) Hessian of
    the cost (Gauss-Newton). ``*_triu``: the upper triangles (for IPOPT).
    """
    p = par.p
    lam_f = ca.MX.sym("lam_f")
    lam_g = ca.MX.sym("lam_g", n_g)
    args, names = [w, p, lam_f, lam_g], ["x", "p", "lam_f", "lam_g"]
    b_euler = _Builder()
    _constraints(b_euler, euler_step(model, st.dt), st, v, par, margin_fn)
    lag = lam_f * cost + ca.dot(lam_g, ca.vertcat(*b_euler.g))
    h_euler = ca.hessian(lag, w)[0]
    h_cost = ca.hessian(cost, w)[0]
    out = {"hess_euler": h_euler, "hess_euler_triu": ca.triu(h_euler),
           "hess_gn": lam_f * h_cost, "hess_gn_triu": lam_f * ca.triu(h_cost)}
    return {name: ca.Function(name, args, [h], names,
                              ["hess_gamma_x_x"]) for name, h in out.items()}


# --------------------------------------------------------------------------------- build
def build_ocp(model: YachtModel, settings: NMPCSettings,
              margin_fn: ca.Function | None = None) -> OCP:
    """Build the NLP for ``model`` (the smooth variant is expected) and ``settings``.

    Parameters
    ----------
    model
        Prediction model.
    settings
        NMPC settings.
    margin_fn
        ``g(x, u, w, sign) -> (n_m,)`` margins that must be >= 0 (the controllability
        constraints, normalised), or ``None`` for the baseline NMPC. ``sign`` is ``[s_v, s_r]``
        of the stage (parameters, stages 0..N). Each row can be switched off per stage and
        solve by its ``gate`` parameter (0: the row reads 1, always satisfied).

    Returns
    -------
    OCP
        The NLP and its index bookkeeping.
    """
    st = settings
    n = st.horizon
    n_m = 0 if margin_fn is None else int(margin_fn.size1_out(0))
    par = _parameters(n, n_m)
    b = _Builder()
    v = _variables(b, n, n_m, _bounds(st))
    cost = _cost(st, v, par)
    rows = _constraints(b, stage_dynamics(model, st.dt, st.rk4_steps), st, v, par, margin_fn)
    w = ca.vertcat(*b.w)
    g = ca.vertcat(*b.g)
    n_w, n_g = int(w.numel()), int(g.numel())
    hess = _hessians(model, st, v, par, margin_fn, w, cost, n_g)
    return OCP(nlp={"x": w, "p": par.p, "f": cost, "g": g},
               lbx=np.array(b.lbx), ubx=np.array(b.ubx), lbg=np.array(b.lbg),
               ubg=np.array(b.ubg), equality=b.eq, z_idx=v.z_idx, u_idx=v.u_idx,
               s_idx=v.s_idx, margin_rows=rows["margin_rows"],
               margin_slack=rows["margin_slack"], terminal_rows=rows["terminal_rows"],
               terminal_slack=rows["terminal_slack"], n_margins=n_m, **hess,
               p_layout=par.layout, n_w=n_w, n_g=n_g, n_p=int(par.p.numel()),
               shift_w=_shift_map(n_w, [v.z_idx, v.u_idx, rows["margin_slack"]]),
               shift_g=_shift_map(n_g, [[rows["path"][0][:NZ], *rows["dyn"]],
                                        rows["margin_rows"]]))


def _shift_map(size: int, groups: list[list[np.ndarray]]) -> np.ndarray:
    """Index map ``new <- old`` that moves every stage block one stage earlier.

    Each group is a chain of equally sized per-stage blocks; a block takes the values of the
    next block of its chain, the last keeps its own. Entries in no chain stay in place.
    """
    m = np.arange(size)
    for blocks in groups:
        for a, c in zip(blocks[:-1], blocks[1:], strict=True):
            m[a] = c
    return m
