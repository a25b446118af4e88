"""The multiple-shooting optimal control problem of the NMPC, as one CasADi NLP.

Decision variables are ordered stage by stage (what structure-exploiting solvers need)::

    w = [z_0, u_0, z_1, u_1, s_1, ..., z_{N-1}, u_{N-1}, s_{N-1}, z_N, s_N]

with the augmented state ``z = [x (8), u_prev (2)]``: carrying the previous input as a state
keeps the input-rate penalty inside one stage. ``s_k`` are the slacks of the soft path
constraints at stage k (the controllability margins) and, at the last stage, of the
terminal set. Constraint rows per stage are ``[z_{k+1} - Phi(z_k, u_k); path_k]``, the
initial state enters as the equality ``z_0 = z_init`` (a parameter).

The cost is a sum of squares of residuals that are linear in ``w`` (tracking, inputs,
rates, L2 slack) plus the L1 slack term, so its Hessian is constant: the Gauss-Newton
Hessian of the Lagrangian is exact for the cost and ignores constraint curvature, and
second derivatives of the dynamics are never evaluated.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from sailnav.control.settings import NMPCSettings
from sailnav.model.yacht import YachtModel

__all__ = ["OCP", "build_ocp", "stage_dynamics"]

NZ = 10  # augmented state: 8 states + previous 2 inputs
NU = 2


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
        Indices in ``w`` of each stage's augmented state (N + 1 arrays), input (N arrays),
        slack (per stage, possibly empty).
    n_margins
        Number of margin rows per constrained stage.
    hess_gn, hess_gn_triu
        Gauss-Newton Hessian of the Lagrangian (constant), as ``hess_lag`` Function (full,
        for sqpmethod; upper triangle, for IPOPT).
    margin_fn
        The margin function used in the path constraints (or ``None``).
    p_layout
        Slices of the parameter vector: ``z_init``, ``ref``, ``wind``, ``sign``.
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
    n_margins: int
    hess_gn: ca.Function
    hess_gn_triu: ca.Function
    margin_fn: ca.Function | None
    p_layout: dict[str, slice]
    n_w: int
    n_p: int
    shift_w: np.ndarray
    shift_g: np.ndarray


def stage_dynamics(model: YachtModel, dt: float, n_sub: int) -> ca.Function:
    """``Phi(z, u, w) -> z_next``: RK4 over one interval with ``n_sub`` sub-steps."""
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
        constraints), or ``None`` for the baseline NMPC.
    """
    st = settings
    n = st.horizon
    wt = st.weights
    phi = stage_dynamics(model, st.dt, st.rk4_steps)
    n_m = 0 if margin_fn is None else int(margin_fn.size1_out(0))
    n_term = 4  # terminal box on (x, y): two sides each
    soft = st.constraints.soft if st.constraints is not None else True

    z_init = ca.MX.sym("z_init", NZ)
    ref = ca.MX.sym("ref", 4, n + 1)
    wind = ca.MX.sym("wind", 2, n)
    sign = ca.MX.sym("sign", 2)
    p = ca.vertcat(z_init, ca.vec(ref), ca.vec(wind), sign)
    p_layout = {"z_init": slice(0, NZ), "ref": slice(NZ, NZ + 4 * (n + 1)),
                "wind": slice(NZ + 4 * (n + 1), NZ + 4 * (n + 1) + 2 * n),
                "sign": slice(NZ + 4 * (n + 1) + 2 * n, NZ + 4 * (n + 1) + 2 * n + 2)}

    w_parts, lbx, ubx = [], [], []
    g_parts, lbg, ubg, eq = [], [], [], []
    z_idx, u_idx, s_idx = [], [], []
    cost = 0
    offset = 0

    def add_var(sym: ca.MX, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        nonlocal offset
        w_parts.append(sym)
        lbx.extend(lo)
        ubx.extend(hi)
        idx = np.arange(offset, offset + sym.numel())
        offset += sym.numel()
        return idx

    def add_con(expr: ca.MX, lo: float, hi: float, is_eq: bool) -> np.ndarray:
        g_parts.append(expr)
        k = expr.numel()
        start = len(lbg)
        lbg.extend([lo] * k)
        ubg.extend([hi] * k)
        eq.extend([is_eq] * k)
        return np.arange(start, start + k)

    inf = np.inf
    u_lo = np.array([-st.delta_r_max, st.delta_s_bar_min])
    u_hi = np.array([st.delta_r_max, st.delta_s_bar_max])
    z_lo = np.r_[[-inf] * 2, -np.deg2rad(80), -inf, -inf, -inf, -inf, -inf, u_lo]
    z_hi = np.r_[[inf] * 2, np.deg2rad(80), inf, inf, inf, inf, inf, u_hi]
    q_diag = np.array([wt.x, wt.y, wt.psi, wt.speed])
    slack_lo = 0.0
    slack_hi = inf if soft else 0.0

    def track(z: ca.MX, k: int, weight: float = 1.0) -> ca.MX:
        e = ca.vertcat(z[0] - ref[0, k], z[1] - ref[1, k], z[3] - ref[2, k], z[4] - ref[3, k])
        return weight * ca.sum1(ca.DM(q_diag) * e**2)

    def slack_cost(s: ca.MX) -> ca.MX:
        c = st.constraints
        l1, l2 = (c.slack_l1, c.slack_l2) if c is not None else (100.0, 10.0)
        return l1 * ca.sum1(s) + l2 * ca.sumsqr(s)

    # Variables and cost, stage by stage.
    zs, us, ss = [], [], []
    for k in range(n + 1):
        z = ca.MX.sym(f"z_{k}", NZ)
        z_idx.append(add_var(z, z_lo, z_hi))
        zs.append(z)
        if k == n:
            break
        u = ca.MX.sym(f"u_{k}", NU)
        u_idx.append(add_var(u, u_lo, u_hi))
        us.append(u)
        s = None
        if k >= 1 and n_m:
            s = ca.MX.sym(f"s_{k}", n_m)
            s_idx.append(add_var(s, [slack_lo] * n_m, [slack_hi] * n_m))
            cost += slack_cost(s)
        else:
            s_idx.append(np.arange(0))
        ss.append(s)
        if k >= 1:
            cost += track(z, k)
        cost += wt.delta_r * u[0] ** 2 + wt.delta_s_bar * u[1] ** 2
        cost += wt.rate_delta_r * (u[0] - z[8]) ** 2 + wt.rate_delta_s_bar * (u[1] - z[9]) ** 2
    s_term = ca.MX.sym("s_N", n_m + n_term)
    s_idx.append(add_var(s_term, [slack_lo] * (n_m + n_term), [slack_hi] * (n_m + n_term)))

    # Constraint rows in solver order: [dynamics_k; path_k] for each stage, then the last.
    dyn_rows, path_rows = [], []
    for k in range(n):
        z, u, s = zs[k], us[k], ss[k]
        dyn_rows.append(add_con(zs[k + 1] - phi(z, u, wind[:, k]), 0.0, 0.0, True))
        if k == 0:
            path_rows.append(add_con(z - z_init, 0.0, 0.0, True))
        elif n_m:
            path_rows.append(add_con(margin_fn(z[:8], u, wind[:, k], sign) + s, 0.0, inf,
                                     False))
        else:
            path_rows.append(np.arange(0))
    z_n = zs[n]
    r_f = st.terminal_radius
    ex, ey = z_n[0] - ref[0, n], z_n[1] - ref[1, n]
    term = ca.vertcat(r_f - ex, r_f + ex, r_f - ey, r_f + ey)
    if n_m:
        term = ca.vertcat(margin_fn(z_n[:8], z_n[8:10], wind[:, n - 1], sign), term)
    path_rows.append(add_con(term + s_term, 0.0, inf, False))
    cost += track(z_n, n, wt.terminal) + slack_cost(s_term)

    w = ca.vertcat(*w_parts)
    g = ca.vertcat(*g_parts)
    nlp = {"x": w, "p": p, "f": cost, "g": g}

    # Gauss-Newton Hessian: the (constant) Hessian of the cost.
    h_cost = ca.hessian(cost, w)[0]
    lam_f = ca.MX.sym("lam_f")
    lam_g = ca.MX.sym("lam_g", g.numel())
    hess_gn = ca.Function("hess_gn", [w, p, lam_f, lam_g], [lam_f * h_cost],
                          ["x", "p", "lam_f", "lam_g"], ["hess_gamma_x_x"])
    hess_gn_triu = ca.Function("hess_gn_triu", [w, p, lam_f, lam_g], [lam_f * ca.triu(h_cost)],
                               ["x", "p", "lam_f", "lam_g"], ["hess_gamma_x_x"])
    return OCP(nlp=nlp, lbx=np.array(lbx), ubx=np.array(ubx), lbg=np.array(lbg),
               ubg=np.array(ubg), equality=eq, z_idx=z_idx, u_idx=u_idx, s_idx=s_idx,
               n_margins=n_m, hess_gn=hess_gn, hess_gn_triu=hess_gn_triu, margin_fn=margin_fn,
               p_layout=p_layout,
               n_w=int(w.numel()), n_p=int(p.numel()),
               shift_w=_shift_map(int(w.numel()), [z_idx, u_idx, s_idx]),
               shift_g=_shift_map(int(g.numel()), [dyn_rows, path_rows[1:]]))


def _shift_map(size: int, groups: list[list[np.ndarray]]) -> np.ndarray:
    """Index map ``new <- old`` that moves every stage block one stage earlier.

    A block takes the values of the next stage's block of the same group when the sizes
    match; otherwise (and for the last stage) it keeps its own.
    """
    m = np.arange(size)
    for blocks in groups:
        for k in range(len(blocks) - 1):
            a, b = blocks[k], blocks[k + 1]
            if a.size and a.size == b.size:
                m[a] = b
    return m
