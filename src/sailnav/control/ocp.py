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
"""

from __future__ import annotations

from dataclasses import dataclass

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
        Indices in ``w`` of the slacks of those rows (N arrays).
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
    wt = st.weights
    phi = stage_dynamics(model, st.dt, st.rk4_steps)
    n_m = 0 if margin_fn is None else int(margin_fn.size1_out(0))
    c = st.constraints
    soft = c.soft if c is not None else True
    l1, l2 = (c.slack_l1, c.slack_l2) if c is not None else (100.0, 10.0)

    z_init = ca.MX.sym("z_init", NZ)
    ref = ca.MX.sym("ref", 4, n + 1)
    wind = ca.MX.sym("wind", 2, n)
    sign = ca.MX.sym("sign", 2, n + 1)  # stages 0..N
    gate = ca.MX.sym("gate", n_m, n + 1)  # 1: margin row on, 0: off (stages 0..N)
    p = ca.vertcat(z_init, ca.vec(ref), ca.vec(wind), ca.vec(sign), ca.vec(gate))
    o_ref = NZ
    o_wind = o_ref + 4 * (n + 1)
    o_sign = o_wind + 2 * n
    o_gate = o_sign + 2 * (n + 1)
    p_layout = {"z_init": slice(0, NZ), "ref": slice(o_ref, o_wind),
                "wind": slice(o_wind, o_sign), "sign": slice(o_sign, o_gate),
                "gate": slice(o_gate, o_gate + n_m * (n + 1))}

    def margins(x: ca.MX, u: ca.MX, k: int) -> ca.MX:
        """The stage's margin rows; a row whose gate is 0 reads 1 (satisfied, flat)."""
        g_k = margin_fn(x, u, wind[:, min(k, n - 1)], sign[:, k])
        return gate[:, k] * g_k + (1 - gate[:, k])

    inf = np.inf
    u_lo = np.array([-st.delta_r_max, st.delta_s_bar_min])
    u_hi = np.array([st.delta_r_max, st.delta_s_bar_max])
    z_lo = np.r_[-inf, -inf, -np.deg2rad(80), -inf, -inf, -inf, -inf, -inf, u_lo]
    z_hi = np.r_[inf, inf, np.deg2rad(80), inf, inf, inf, inf, inf, u_hi]
    q_diag = ca.DM([wt.x, wt.y, wt.psi, wt.speed])
    s_hi = inf if soft else 0.0

    def angle(z: ca.MX) -> ca.MX:
        """The angle compared with the reference's: course over ground or heading."""
        if st.angle_term == "heading":
            return z[3]
        return z[3] + ca.atan(z[5] * ca.cos(z[2]) / ca.sqrt(z[4] ** 2 + st.leeway_speed**2))

    def track(z: ca.MX, k: int) -> ca.MX:
        e = ca.vertcat(z[0] - ref[0, k], z[1] - ref[1, k], angle(z) - ref[2, k],
                       z[4] - ref[3, k])
        return ca.sum1(q_diag * e**2)

    def slack_cost(s: ca.MX) -> ca.MX:
        return l1 * ca.sum1(s) + l2 * ca.sumsqr(s)

    b = _Builder()
    zs, us, ss = [], [], []
    z_idx, u_idx, s_idx = [], [], []
    cost = 0
    for k in range(n + 1):
        z = ca.MX.sym(f"z_{k}", NZ)
        z_idx.append(b.var(z, z_lo, z_hi))
        zs.append(z)
        if k >= 1:
            cost += (wt.terminal if k == n else 1.0) * track(z, k)
        if k == n:
            break
        u = ca.MX.sym(f"u_{k}", NU)
        u_idx.append(b.var(u, u_lo, u_hi))
        us.append(u)
        n_s = n_m + ((n_m + N_TERM) if k == n - 1 else 0)
        s = ca.MX.sym(f"s_{k}", n_s)
        s_idx.append(b.var(s, 0.0, s_hi))
        ss.append(s)
        if n_s:
            cost += slack_cost(s)
        cost += wt.delta_r * u[0] ** 2 + wt.delta_s_bar * u[1] ** 2
        cost += wt.rate_delta_r * (u[0] - z[8]) ** 2 + wt.rate_delta_s_bar * (u[1] - z[9]) ** 2

    r_f = st.terminal_radius

    def constraints(b: _Builder, step: ca.Function) -> dict:
        """Rows in solver order, with the shooting map ``step``; returns the bookkeeping."""
        out: dict = {"dyn": [], "path": [], "margin_rows": [], "margin_slack": [],
                     "terminal_rows": np.arange(0), "terminal_slack": np.arange(0)}
        for k in range(n):
            z, u, s = zs[k], us[k], ss[k]
            z_next = step(z, u, wind[:, k])
            out["dyn"].append(b.con(zs[k + 1] - z_next, 0.0, 0.0, True))
            rows = b.con(z - z_init, 0.0, 0.0, True) if k == 0 else np.arange(0)
            # Inequalities of stage k, slack layout [margins_k, margins_N, terminal].
            parts = []
            if n_m:
                parts.append(margins(z[:8], u, k))
            if k == n - 1:
                if n_m:
                    parts.append(margins(z_next[:8], u, n))
                ex, ey = z_next[0] - ref[0, n], z_next[1] - ref[1, n]
                parts.append(ca.vertcat(r_f - ex, r_f + ex, r_f - ey, r_f + ey))
            if parts:
                ineq = b.con(ca.vertcat(*parts) + s, 0.0, inf, False)
                rows = np.r_[rows, ineq]
                ofs = 0
                if n_m:
                    out["margin_rows"].append(ineq[:n_m])
                    out["margin_slack"].append(s_idx[k][:n_m])
                    ofs = n_m
                if k == n - 1:
                    if n_m:
                        out["margin_rows"].append(ineq[ofs:ofs + n_m])
                        out["margin_slack"].append(s_idx[k][ofs:ofs + n_m])
                    out["terminal_rows"] = ineq[-N_TERM:]
                    out["terminal_slack"] = s_idx[k][-N_TERM:]
            out["path"].append(rows)
        return out

    rows = constraints(b, phi)
    w = ca.vertcat(*b.w)
    g = ca.vertcat(*b.g)
    nlp = {"x": w, "p": p, "f": cost, "g": g}
    lam_f = ca.MX.sym("lam_f")
    lam_g = ca.MX.sym("lam_g", g.numel())
    hess_args = ([w, p, lam_f, lam_g], ["x", "p", "lam_f", "lam_g"])

    # Approximate Hessian: the Lagrangian with the shooting map replaced by one explicit
    # Euler step (same rows, same multipliers), exact in the cost and the margins.
    b_euler = _Builder()
    constraints(b_euler, euler_step(model, st.dt))
    lag = lam_f * cost + ca.dot(lam_g, ca.vertcat(*b_euler.g))
    h_euler = ca.hessian(lag, w)[0]
    hess_euler = ca.Function("hess_euler", hess_args[0], [h_euler], hess_args[1],
                             ["hess_gamma_x_x"])
    hess_euler_triu = ca.Function("hess_euler_triu", hess_args[0], [ca.triu(h_euler)],
                                  hess_args[1], ["hess_gamma_x_x"])

    # Gauss-Newton Hessian: the (constant) Hessian of the cost.
    h_cost = ca.hessian(cost, w)[0]
    hess_gn = ca.Function("hess_gn", [w, p, lam_f, lam_g], [lam_f * h_cost],
                          ["x", "p", "lam_f", "lam_g"], ["hess_gamma_x_x"])
    hess_gn_triu = ca.Function("hess_gn_triu", [w, p, lam_f, lam_g], [lam_f * ca.triu(h_cost)],
                               ["x", "p", "lam_f", "lam_g"], ["hess_gamma_x_x"])
    n_w, n_g = int(w.numel()), int(g.numel())
    return OCP(nlp=nlp, lbx=np.array(b.lbx), ubx=np.array(b.ubx), lbg=np.array(b.lbg),
               ubg=np.array(b.ubg), equality=b.eq, z_idx=z_idx, u_idx=u_idx, s_idx=s_idx,
               margin_rows=rows["margin_rows"], margin_slack=rows["margin_slack"],
               terminal_rows=rows["terminal_rows"], terminal_slack=rows["terminal_slack"],
               n_margins=n_m, hess_gn=hess_gn, hess_gn_triu=hess_gn_triu,
               hess_euler=hess_euler, hess_euler_triu=hess_euler_triu, p_layout=p_layout,
               n_w=n_w, n_g=n_g, n_p=int(p.numel()),
               shift_w=_shift_map(n_w, [z_idx, u_idx, rows["margin_slack"]]),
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
