"""The scenario-tree OCP: equal to today's OCP for one certain branch, non-anticipative,
and for three branches a first input between the extreme branches' own solutions."""

from __future__ import annotations

import math
from functools import lru_cache

import casadi as ca
import numpy as np
import pytest
from nmpc_helpers import beam_leg, model

from sailnav.control.branches import direction_branches, wind_branches
from sailnav.control.multistage_ocp import build_multistage_ocp
from sailnav.control.nmpc import solver_options
from sailnav.control.ocp import build_ocp, stage_dynamics
from sailnav.control.settings import parse_nmpc_settings
from sailnav.errors import ConfigError

TOL_U = 1e-5  # first inputs equal to solver tolerance (rad, sheet fraction)


@lru_cache(maxsize=4)
def settings(aware: bool = False, solver: str = "sqpmethod"):
    return parse_nmpc_settings({"constraints": {} if aware else None, "max_iter": 100,
                                "max_iter_cold": 200, "solver": solver})


def margin_fn(aware: bool):
    if not aware:
        return None
    from sailnav.control.constraints import controllability_margins

    st = settings(aware)
    return controllability_margins(model().smooth_variant, st.constraints)


def solver(ocp, st):
    plugin, opts = solver_options(st, ocp, full=True, cold=True)
    if "hess_lag" in opts:
        opts["hess_lag"] = opts["hess_lag"].expand()
    return ca.nlpsol("s", plugin, ocp.nlp, {**opts, "expand": True})


def problem_data(st):
    """The beam leg at t = 0: initial state, reference, measured wind, roll-out guess."""
    leg = beam_leg(offset=2.0)
    n = st.horizon
    ref = leg.reference.sample(st.dt * np.arange(n + 1))
    z0 = np.r_[leg.x0, leg.u0]
    return leg, z0, ref


def guess(ocp, st, z0, wind):
    """Roll the prediction model out with the previous input held (base layout)."""
    n = st.horizon
    phi = stage_dynamics(model().smooth_variant, st.dt, st.rk4_steps).mapaccum(n)
    u = np.tile(z0[8:10][:, None], (1, n))
    zs = np.asarray(phi(z0, u, np.asarray(wind).T))
    w = np.zeros(ocp.n_w)
    w[ocp.z_idx[0]] = z0
    for k in range(n):
        w[ocp.z_idx[k + 1]] = zs[:, k]
        w[ocp.u_idx[k]] = z0[8:10]
    return w


def solve(ocp, st, p, w0, lam_g0=None):
    s = solver(ocp, st)
    lam_g0 = np.zeros(ocp.n_g) if lam_g0 is None else lam_g0
    sol = s(x0=w0, p=p, lbx=ocp.lbx, ubx=ocp.ubx, lbg=ocp.lbg, ubg=ocp.ubg, lam_g0=lam_g0)
    assert s.stats()["success"], s.stats()["return_status"]
    return np.asarray(sol["x"]).ravel()


def single(st, mfn, z0, ref, wind, base=None):
    """Today's OCP with the wind path ``wind`` (N, 2); its first input."""
    ocp = base if base is not None else build_ocp(model().smooth_variant, st, mfn)
    n = st.horizon
    gate = np.ones((ocp.n_margins, n + 1))
    p = np.r_[z0, ref.ravel(), wind.ravel(), np.ones(2 * (n + 1)), gate.T.ravel()]
    w = solve(ocp, st, p, guess(ocp, st, z0, wind))
    return w[ocp.u_idx[0]]


def multistage(st, mfn, z0, ref, tree, robust_horizon=1, risk="mean"):
    ms = build_multistage_ocp(model().smooth_variant, st, mfn, tree, robust_horizon, risk)
    leg = beam_leg()
    winds = tree.winds(leg.wind[0], leg.wind[1], st.dt, st.horizon)
    p = ms.parameters(z0, ref, winds)
    w0 = ms.lift([guess(ms.base, st, z0, winds[b]) for b in range(ms.m)])
    if risk == "worst":
        w0 = ms.lift([ms.branch_primal(w0, b) for b in range(ms.m)],
                     epigraph=float(ms.branch_costs(w0, p).max()))
    return ms, winds, solve(ms, st, p, w0, ms.initial_multipliers())


@pytest.mark.parametrize("aware", [False, True])
def test_one_certain_branch_equals_todays_ocp(aware):
    st = settings(aware)
    mfn = margin_fn(aware)
    leg, z0, ref = problem_data(st)
    a = 0.02
    tree = wind_branches(direction_branches(a, 0.0, st.dt, 1))
    ms, winds, w = multistage(st, mfn, z0, ref, tree)
    assert ms.m == 1 and ms.na_rows.size == 0
    # the drift forecast d0 + a t_k, as today's OCP would be given it
    wind = np.c_[np.full(st.horizon, leg.wind[0]), leg.wind[1] + a * st.dt * np.arange(
        st.horizon)]
    np.testing.assert_allclose(winds[0], wind, atol=1e-15)
    u_single = single(st, mfn, z0, ref, wind, base=ms.base)
    np.testing.assert_allclose(ms.first_inputs(w)[0], u_single, atol=TOL_U)


def test_three_certain_branches_equal_todays_ocp():
    """sigma = 0 collapses the tree: every branch, and its first input, is today's."""
    st = settings()
    leg, z0, ref = problem_data(st)
    tree = wind_branches(direction_branches(0.0, 0.0, st.dt * st.horizon, 3))
    ms, winds, w = multistage(st, None, z0, ref, tree)
    u_single = single(st, None, z0, ref, winds[0], base=ms.base)
    np.testing.assert_allclose(ms.first_inputs(w), np.tile(u_single, (3, 1)), atol=TOL_U)


@pytest.fixture(scope="module")
def three_branches():
    """Three direction branches spread +-sqrt(3) x 14 deg over the 2 s horizon."""
    st = settings()
    leg, z0, ref = problem_data(st)
    tau = st.dt * st.horizon
    tree = wind_branches(direction_branches(0.0, math.radians(10.0), tau, 3))
    ms, winds, w = multistage(st, None, z0, ref, tree, robust_horizon=1)
    return st, z0, ref, tree, ms, winds, w


def test_the_first_input_is_shared_and_the_later_ones_adapt(three_branches):
    st, z0, ref, tree, ms, winds, w = three_branches
    u0 = ms.first_inputs(w)
    assert np.max(np.abs(u0 - u0[0])) <= TOL_U
    # the branches see different winds and answer with different later inputs
    assert np.ptp(winds[:, -1, 1]) > math.radians(40)
    u1 = np.stack([w[ms.u_idx[b][1]] for b in range(3)])
    assert np.max(np.abs(u1 - u1[0])) > 100 * TOL_U
    assert ms.na_rows.size == 2 * 2 and all(ms.equality[r] for r in ms.na_rows)


def test_the_first_input_lies_between_the_extreme_branches(three_branches):
    st, z0, ref, tree, ms, winds, w = three_branches
    lo = single(st, None, z0, ref, winds[0], base=ms.base)
    hi = single(st, None, z0, ref, winds[-1], base=ms.base)
    u = ms.first_inputs(w)[0]
    assert np.all(np.abs(hi - lo) > 1e-4), (lo, hi)  # the extremes do differ
    between = (np.minimum(lo, hi) - TOL_U <= u) & (u <= np.maximum(lo, hi) + TOL_U)
    assert np.all(between), (lo, u, hi)


def test_robust_horizon_two_shares_two_inputs():
    st = settings()
    leg, z0, ref = problem_data(st)
    tree = wind_branches(direction_branches(0.0, math.radians(10.0), 2 * st.dt, 3))
    ms, winds, w = multistage(st, None, z0, ref, tree, robust_horizon=2)
    for k in (0, 1):
        u = np.stack([w[ms.u_idx[b][k]] for b in range(3)])
        assert np.max(np.abs(u - u[0])) <= TOL_U


def test_worst_branch_epigraph():
    """The epigraph variable is the largest branch cost, and the first input is shared.

    The minimax problem is solved to tolerance with ipopt: this is a test of the
    formulation. The SQP's full solve of it is fragile near the optimum (docs/multistage.md).
    """
    st = settings()
    leg, z0, ref = problem_data(st)
    tree = wind_branches(direction_branches(0.0, math.radians(10.0), st.dt * st.horizon, 3))
    ms, winds, w = multistage(settings(solver="ipopt"), None, z0, ref, tree, risk="worst")
    costs = ms.branch_costs(w, ms.parameters(z0, ref, winds))
    assert w[ms.epigraph] == pytest.approx(costs.max(), rel=1e-5)
    # the minimax equalises the branches it can: the worst cost is below the mean tree's
    ms_mean, _, w_mean = multistage(st, None, z0, ref, tree)
    assert costs.max() <= ms_mean.branch_costs(w_mean, ms.parameters(z0, ref, winds)).max()
    u0 = ms.first_inputs(w)
    assert np.max(np.abs(u0 - u0[0])) <= TOL_U


def test_rows_depend_on_one_stage():
    """The stacked layout keeps the stage structure (every row on one stage or one gap)."""
    st = settings(True)
    tree = wind_branches(direction_branches(0.0, 0.1, 1.0, 3))
    ms = build_multistage_ocp(model().smooth_variant, st, margin_fn(True), tree, 2)
    n = st.horizon
    stage_of = np.full(ms.n_w, -1)
    for b in range(ms.m):
        for k in range(n + 1):
            stage_of[ms.z_idx[b][k]] = k
            if k < n:
                stage_of[ms.u_idx[b][k]] = k
                stage_of[ms.s_idx[b][k]] = k
    assert np.all(stage_of >= 0) and np.all(np.diff(stage_of) >= 0)
    jac = ca.jacobian(ms.nlp["g"], ms.nlp["x"]).sparsity()
    rows, cols = (np.asarray(a) for a in jac.get_triplet())
    row_stage = []
    for r in range(ms.n_g):
        stages = np.unique(stage_of[cols[rows == r]])
        if ms.equality[r] and stages.size == 2:
            assert stages[1] == stages[0] + 1
        else:
            assert stages.size == 1
        row_stage.append(stages[0])
    assert np.all(np.diff(row_stage) >= 0)  # rows in stage order too


@pytest.mark.parametrize("kw, key", [({"robust_horizon": 0}, "robust_horizon"),
                                     ({"robust_horizon": 11}, "robust_horizon"),
                                     ({"risk": "cvar"}, "risk"),
                                     ({"branches": np.array([0.5, 0.6])}, "branches")])
def test_bad_arguments_are_config_errors(kw, key):
    args = {"branches": np.array([0.25, 0.5, 0.25]), "robust_horizon": 1, "risk": "mean", **kw}
    with pytest.raises(ConfigError) as e:
        build_multistage_ocp(model().smooth_variant, settings(), None, args["branches"],
                             args["robust_horizon"], args["risk"])
    assert e.value.key == key


def test_aware_tree_keeps_the_margins_in_every_branch_and_solves_with_fatrop():
    """The controllability margins hold in each branch; fatrop accepts the stacked layout."""
    st = parse_nmpc_settings({"constraints": {}, "solver": "fatrop", "max_iter_cold": 200})
    leg, z0, ref = problem_data(st)
    tree = wind_branches(direction_branches(0.0, math.radians(10.0), st.dt * st.horizon, 3))
    ms, winds, w = multistage(st, margin_fn(True), z0, ref, tree)
    base = ms.base
    assert base.n_margins > 0
    u0 = ms.first_inputs(w)
    assert np.max(np.abs(u0 - u0[0])) <= TOL_U
    g = np.asarray(ca.Function("g", [ms.nlp["x"], ms.nlp["p"]], [ms.nlp["g"]])(
        w, ms.parameters(z0, ref, winds))).ravel()
    for b in range(ms.m):
        rows = ms.g_index[b][np.concatenate(base.margin_rows)]
        assert rows.size == base.n_margins * (st.horizon + 1)
        assert np.all(g[rows] >= ms.lbg[rows] - 1e-6)  # margin + slack >= 0, branch b
        # and the branch's rows are its own scenario's: the same as the base at its primal
        gb = np.asarray(ms.branch_fn(ms.branch_primal(w, b), ms.branch_parameters(
            ms.parameters(z0, ref, winds), b))[1]).ravel()
        np.testing.assert_allclose(g[ms.g_index[b]], gb, atol=1e-12)
