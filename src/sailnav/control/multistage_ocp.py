"""The multi-stage (scenario-tree) optimal control problem: M wind branches of the NMPC's OCP.

Each branch is a full copy of the single-scenario problem of :func:`sailnav.control.ocp.build_ocp`
(the same shooting map, margins, terminal box and cost, evaluated through one CasADi
``Function`` of that problem, so no equation is written twice), with its own wind parameters.
The branches differ only in their wind over the horizon (see
:meth:`sailnav.control.branches.WindBranches.winds`). They are tied by non-anticipativity: the
first ``robust_horizon`` inputs are equal across branches (equality rows
``u_k^b - u_k^0 = 0``, ``b = 1..M-1``, ``k < robust_horizon``), so the input that is applied
is one input that must serve every branch; the later inputs adapt to the branch.

The cost is the weighted branch mean ``sum_b p_b J_b`` (``risk = "mean"``) or the worst branch
(``risk = "worst"``): an epigraph variable ``t`` with rows ``J_b - t <= 0`` and cost ``t``
(start it at the largest branch cost and its rows' multipliers at the branch weights,
:meth:`MultistageOCP.initial_multipliers`: with zero multipliers an SQP step sees none of the
cost's curvature and does not converge).

Variables and rows are in stage order, the branches stacked inside each stage (a lifted state
of ``M x 10``)::

    w = [z_0^0..z_0^{M-1}, u_0^0..u_0^{M-1}, s_0^0..s_0^{M-1}, z_1^0.., ..., z_N^0..z_N^{M-1}]
    g = [gap_0^0..gap_0^{M-1}, path_0^0..path_0^{M-1}, na_0, gap_1^0.., ...]

so that with ``risk = "mean"`` every row depends on one stage (a shooting gap on two
consecutive ones), the structure fatrop and hpipm detect. The worst-branch epigraph couples
every stage (its variable ``t`` is the last entry of ``w``, its rows the last of ``g``).

The parameters are those of the single problem with one wind block per branch::

    p = [z_init, ref, wind^0, ..., wind^{M-1}, sign, gate]
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import casadi as ca
import numpy as np

from sailnav.control.ocp import NZ, OCP, build_ocp
from sailnav.control.settings import NMPCSettings
from sailnav.errors import ConfigError
from sailnav.model.yacht import YachtModel

__all__ = ["RISKS", "MultistageOCP", "build_multistage_ocp"]

RISKS = ("mean", "worst")
"""Allowed ``risk`` values: the weighted branch mean, or the worst branch (epigraph)."""


@dataclass
class MultistageOCP:
    """A built scenario-tree NLP and its index bookkeeping.

    Attributes
    ----------
    nlp, lbx, ubx, lbg, ubg, equality
        As for :class:`~sailnav.control.ocp.OCP` (``equality`` flags every equality row,
        non-anticipativity included).
    base
        The single-scenario problem each branch copies.
    m, weights, robust_horizon, risk
        Number of branches, their probabilities, the shared inputs, the cost.
    w_index, g_index
        (M, n_w of the base) and (M, n_g of the base): where each branch's variables and rows
        sit in ``w`` and ``g`` (branch ``b``'s primal in the base's layout is
        ``w[w_index[b]]``).
    z_idx, u_idx, s_idx
        Per branch, per stage, indices in ``w`` (as the base's, mapped).
    na_rows
        Rows of the non-anticipativity equalities.
    epigraph, epigraph_rows
        Index of ``t`` in ``w`` and its rows (``risk = "worst"``; else ``None`` and empty).
    hess_gn, hess_gn_triu, hess_euler, hess_euler_triu
        The base's Hessians assembled branch by branch (block diagonal; the
        non-anticipativity and epigraph rows are linear).
    p_layout
        Slices of ``p``: ``z_init``, ``ref``, ``wind`` (all branches: branch ``b`` is the
        ``b``-th block of ``2 N``, each column-major ``(2, N)``), ``sign``, ``gate``.
    n_w, n_g, n_p
        Sizes.
    branch_fn
        ``(w, p) -> (f, g)`` of the base problem: one branch's cost and rows.
    """

    nlp: dict
    lbx: np.ndarray
    ubx: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    equality: list[bool]
    base: OCP
    m: int
    weights: np.ndarray
    robust_horizon: int
    risk: str
    w_index: np.ndarray
    g_index: np.ndarray
    z_idx: list[list[np.ndarray]]
    u_idx: list[list[np.ndarray]]
    s_idx: list[list[np.ndarray]]
    na_rows: np.ndarray
    epigraph: int | None
    epigraph_rows: np.ndarray
    hess_gn: ca.Function
    hess_gn_triu: ca.Function
    hess_euler: ca.Function
    hess_euler_triu: ca.Function
    p_layout: dict[str, slice]
    n_w: int
    n_g: int
    n_p: int
    branch_fn: ca.Function

    @property
    def n_margins(self) -> int:
        """Margin rows per stage of one branch (the base problem's)."""
        return self.base.n_margins

    def parameters(self, z_init: np.ndarray, ref: np.ndarray, winds: np.ndarray,
                   sign: np.ndarray | None = None, gate: np.ndarray | None = None
                   ) -> np.ndarray:
        """The parameter vector.

        Parameters
        ----------
        z_init
            Augmented initial state (10,).
        ref
            Reference ``[x, y, angle, speed]`` at stages 0..N, (N + 1, 4).
        winds
            Each branch's wind ``[V_tw, alpha_tw]`` at the shooting nodes, (M, N, 2).
        sign, gate
            (2, N + 1) signs and (n_margins, N + 1) gates; default all ones.
        """
        n = len(self.base.u_idx)
        winds = np.asarray(winds, dtype=float).reshape(self.m, n, 2)
        sign = np.ones((2, n + 1)) if sign is None else np.asarray(sign, dtype=float)
        gate = (np.ones((self.base.n_margins, n + 1)) if gate is None
                else np.asarray(gate, dtype=float))
        return np.r_[np.asarray(z_init, dtype=float).ravel(),
                     np.asarray(ref, dtype=float).reshape(n + 1, 4).ravel(),
                     winds.ravel(), sign.T.ravel(), gate.T.ravel()]

    def branch_parameters(self, p: np.ndarray, b: int) -> np.ndarray:
        """Branch ``b``'s parameters in the base problem's layout (its single scenario)."""
        p = np.asarray(p, dtype=float)
        lay = self.p_layout
        nw = lay["wind"].stop - lay["wind"].start
        blk = nw // self.m
        o = lay["wind"].start + b * blk
        return np.r_[p[:lay["wind"].start], p[o:o + blk], p[lay["sign"].start:]]

    def lift(self, primals: Sequence[np.ndarray], epigraph: float = 0.0) -> np.ndarray:
        """A multistage primal from one base-layout primal per branch (a warm start)."""
        w = np.zeros(self.n_w)
        for b, wb in enumerate(primals):
            w[self.w_index[b]] = np.asarray(wb, dtype=float).ravel()
        if self.epigraph is not None:
            w[self.epigraph] = epigraph
        return w

    def branch_primal(self, w: np.ndarray, b: int) -> np.ndarray:
        """Branch ``b``'s primal in the base problem's layout."""
        return np.asarray(w, dtype=float).ravel()[self.w_index[b]]

    def branch_costs(self, w: np.ndarray, p: np.ndarray) -> np.ndarray:
        """The cost of every branch at the primal ``w`` and parameters ``p``, (M,)."""
        return np.array([float(self.branch_fn(self.branch_primal(w, b),
                                              self.branch_parameters(p, b))[0])
                         for b in range(self.m)])

    def initial_multipliers(self) -> np.ndarray:
        """Constraint multipliers to start a cold solve from (``lam_g0``).

        Zero except on the worst-branch epigraph rows, which get the branch weights: at a
        solution those multipliers sum to 1 and weight the branches' curvature in the
        Hessian, so a start at 0 gives the SQP a Hessian without the cost's curvature.
        """
        lam = np.zeros(self.n_g)
        if self.epigraph_rows.size:
            lam[self.epigraph_rows] = self.weights
        return lam

    def first_inputs(self, w: np.ndarray) -> np.ndarray:
        """The first input of every branch, (M, 2) (equal rows at a feasible point)."""
        w = np.asarray(w, dtype=float).ravel()
        return np.stack([w[self.u_idx[b][0]] for b in range(self.m)])


def _stage_rows(base: OCP) -> list[np.ndarray]:
    """The base problem's rows of each stage (``[gap_k; path_k]``, in order)."""
    n = len(base.u_idx)
    counts = [NZ + (NZ if k == 0 else 0) + base.s_idx[k].size for k in range(n)]
    if sum(counts) != base.n_g:  # the base layout is not the one documented in ocp.py
        raise RuntimeError(f"unexpected row layout of the OCP: {sum(counts)} != {base.n_g}")
    edges = np.r_[0, np.cumsum(counts)]
    return [np.arange(edges[k], edges[k + 1]) for k in range(n)]


def build_multistage_ocp(model: YachtModel, settings: NMPCSettings,
                         margin_fn: ca.Function | None, branches: object,
                         robust_horizon: int = 1,
                         risk: Literal["mean", "worst"] = "mean",
                         inline: bool = True) -> MultistageOCP:
    """Build the scenario-tree NLP.

    Parameters
    ----------
    model, settings, margin_fn
        As for :func:`~sailnav.control.ocp.build_ocp` (the margins hold in every branch).
    branches
        The tree's branches: anything with ``weights`` (M probabilities, e.g.
        :class:`~sailnav.control.branches.WindBranches`), or the weights themselves. Only M
        and the weights enter the build; the branch winds are parameters
        (:meth:`MultistageOCP.parameters`), so one build serves every drift and volatility.
    robust_horizon
        Inputs shared across branches, 1 .. N.
    risk
        ``"mean"`` (weighted branch mean) or ``"worst"`` (worst branch, epigraph).
    inline
        Write each branch as an inlined copy of the base problem's expression graph
        (default) rather than a call of its ``Function``: the same values, a Jacobian that
        costs M times the single problem's.

    Returns
    -------
    MultistageOCP
        The NLP and its bookkeeping.
    """
    weights = np.asarray(getattr(branches, "weights", branches), dtype=float).ravel()
    n = settings.horizon
    if weights.size < 1 or not np.all(np.isfinite(weights)) or np.any(weights < 0) \
            or abs(weights.sum() - 1.0) > 1e-9:
        raise ConfigError(f"build_multistage_ocp: parameter 'branches' has weights {weights!r}; "
                          "allowed: one or more finite weights >= 0 summing to 1",
                          key="branches")
    if isinstance(robust_horizon, bool) or not isinstance(robust_horizon, int | np.integer) \
            or not 1 <= robust_horizon <= n:
        raise ConfigError(f"build_multistage_ocp: parameter 'robust_horizon' = "
                          f"{robust_horizon!r} is not allowed; allowed range: an integer in "
                          f"[1, {n}] (the horizon)", key="robust_horizon")
    if risk not in RISKS:
        raise ConfigError(f"build_multistage_ocp: parameter 'risk' = {risk!r} is not allowed; "
                          f"allowed: one of {', '.join(map(repr, RISKS))}", key="risk")
    m = int(weights.size)
    rh = int(robust_horizon)
    base = build_ocp(model, settings, margin_fn)
    branch = ca.Function("branch_ocp", [base.nlp["x"], base.nlp["p"]],
                         [base.nlp["f"], base.nlp["g"]], ["w", "p"], ["f", "g"])

    # Parameters: the base layout with M wind blocks.
    lay = base.p_layout
    n_wind = lay["wind"].stop - lay["wind"].start
    z_init = ca.MX.sym("z_init", NZ)
    ref = ca.MX.sym("ref", lay["ref"].stop - lay["ref"].start)
    winds = [ca.MX.sym(f"wind_{b}", n_wind) for b in range(m)]
    sign = ca.MX.sym("sign", lay["sign"].stop - lay["sign"].start)
    gate = ca.MX.sym("gate", lay["gate"].stop - lay["gate"].start)
    p = ca.vertcat(z_init, ref, *winds, sign, gate)
    o_w = lay["wind"].start
    p_layout = {"z_init": lay["z_init"], "ref": lay["ref"],
                "wind": slice(o_w, o_w + m * n_wind),
                "sign": slice(o_w + m * n_wind, o_w + m * n_wind + sign.numel()),
                "gate": slice(o_w + m * n_wind + sign.numel(), int(p.numel()))}
    p_branch = [ca.vertcat(z_init, ref, winds[b], sign, gate) for b in range(m)]

    # Variables in stage order, branches stacked within a stage.
    blocks = [(base.z_idx[k], base.u_idx[k], base.s_idx[k]) for k in range(n)]
    blocks.append((base.z_idx[n], np.arange(0), np.arange(0)))
    syms: list[ca.MX] = []
    w_index = np.full((m, base.n_w), -1)
    lbx: list[np.ndarray] = []
    ubx: list[np.ndarray] = []
    pieces: list[list[ca.MX]] = [[] for _ in range(m)]  # each branch's w, in base order
    pos = 0
    for k, stage in enumerate(blocks):
        for part, idx in zip("zus", stage, strict=True):
            for b in range(m):
                if not idx.size:
                    continue
                v = ca.MX.sym(f"{part}_{k}_{b}", idx.size)
                syms.append(v)
                pieces[b].append((idx, v))
                w_index[b, idx] = np.arange(pos, pos + idx.size)
                lbx.append(base.lbx[idx])
                ubx.append(base.ubx[idx])
                pos += idx.size
    assert np.all(w_index >= 0)
    w_branch = []
    for b in range(m):
        order = sorted(pieces[b], key=lambda t: int(t[0][0]))
        w_branch.append(ca.vertcat(*[v for _, v in order]))
    eps_idx = None
    if risk == "worst":
        t_epi = ca.MX.sym("t_epigraph")
        syms.append(t_epi)
        eps_idx = pos
        lbx.append(np.array([-np.inf]))
        ubx.append(np.array([np.inf]))
        pos += 1
    w = ca.vertcat(*syms)

    # Each branch's cost and rows: the base problem's graph, inlined per branch (a call node
    # of the whole problem would make every directional derivative of the tree's Jacobian
    # evaluate every branch: measured 7x the single problem's Jacobian time at M = 3).
    f_b, g_b = [], []
    for b in range(m):
        if inline:
            f_i, g_i = branch.call([w_branch[b], p_branch[b]], True, False)
        else:
            f_i, g_i = branch(w_branch[b], p_branch[b])
        f_b.append(f_i)
        g_b.append(g_i)
    stage_rows = _stage_rows(base)
    g: list[ca.MX] = []
    lbg: list[np.ndarray] = []
    ubg: list[np.ndarray] = []
    eq: list[bool] = []
    g_index = np.full((m, base.n_g), -1)
    row = 0
    base_eq = np.asarray(base.equality, dtype=bool)
    na_rows: list[np.ndarray] = []

    def add(expr: ca.MX, lo: np.ndarray, hi: np.ndarray, is_eq: np.ndarray) -> np.ndarray:
        nonlocal row
        k = int(expr.numel())
        g.append(expr)
        lbg.append(np.broadcast_to(lo, (k,)))
        ubg.append(np.broadcast_to(hi, (k,)))
        eq.extend(np.broadcast_to(is_eq, (k,)).tolist())
        row += k
        return np.arange(row - k, row)

    for k in range(n):
        gap, path = stage_rows[k][:NZ], stage_rows[k][NZ:]
        for part in (gap, path):
            if not part.size:
                continue
            for b in range(m):
                g_index[b, part] = add(g_b[b][part.tolist()], base.lbg[part], base.ubg[part],
                                       base_eq[part])
        if k < rh and m > 1:
            u0 = w_branch[0][base.u_idx[k].tolist()]
            na = ca.vertcat(*[w_branch[b][base.u_idx[k].tolist()] - u0 for b in range(1, m)])
            na_rows.append(add(na, np.zeros(1), np.zeros(1), np.ones(1, dtype=bool)))
    assert np.all(g_index >= 0)
    wts = ca.DM(weights)
    epi_rows = np.arange(0)
    if risk == "worst":
        epi_rows = add(ca.vertcat(*f_b) - t_epi, np.array([-np.inf]), np.zeros(1),
                       np.zeros(1, dtype=bool))
        cost = t_epi
    else:
        cost = ca.dot(wts, ca.vertcat(*f_b))
    g_all = ca.vertcat(*g)
    nlp = {"x": w, "p": p, "f": cost, "g": g_all}
    n_w, n_g = int(w.numel()), int(g_all.numel())

    # Hessians: the base's, branch by branch, scattered into the stacked layout.
    lam_f = ca.MX.sym("lam_f")
    lam_g = ca.MX.sym("lam_g", n_g)
    select = []
    for b in range(m):
        s_b = ca.DM(ca.Sparsity.triplet(n_w, base.n_w, w_index[b].tolist(),
                                        list(range(base.n_w))), 1.0)
        select.append(s_b)

    def assembled(fn: ca.Function) -> ca.MX:
        h = ca.MX(n_w, n_w)
        for b in range(m):
            lf = lam_g[int(epi_rows[b])] if risk == "worst" else lam_f * weights[b]
            h_b = fn(w_branch[b], p_branch[b], lf, lam_g[g_index[b].tolist()])
            h += ca.mtimes([select[b], h_b, select[b].T])
        return h

    args = ([w, p, lam_f, lam_g], ["x", "p", "lam_f", "lam_g"])
    h_gn = assembled(base.hess_gn)
    h_eu = assembled(base.hess_euler)
    hess = {
        name: ca.Function(name, args[0], [h], args[1], ["hess_gamma_x_x"])
        for name, h in (("hess_gn", h_gn), ("hess_gn_triu", ca.triu(h_gn)),
                        ("hess_euler", h_eu), ("hess_euler_triu", ca.triu(h_eu)))
    }
    z_idx = [[w_index[b][i] for i in base.z_idx] for b in range(m)]
    u_idx = [[w_index[b][i] for i in base.u_idx] for b in range(m)]
    s_idx = [[w_index[b][i] for i in base.s_idx] for b in range(m)]
    return MultistageOCP(
        nlp=nlp, lbx=np.concatenate(lbx), ubx=np.concatenate(ubx),
        lbg=np.concatenate(lbg), ubg=np.concatenate(ubg), equality=eq, base=base, m=m,
        weights=weights, robust_horizon=rh, risk=risk, w_index=w_index, g_index=g_index,
        z_idx=z_idx, u_idx=u_idx, s_idx=s_idx,
        na_rows=np.concatenate(na_rows) if na_rows else np.arange(0),
        epigraph=eps_idx, epigraph_rows=epi_rows, p_layout=p_layout, n_w=n_w, n_g=n_g,
        n_p=int(p.numel()), branch_fn=branch, **hess)
