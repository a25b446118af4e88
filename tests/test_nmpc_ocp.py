"""The parts of the optimal control problem (``control/ocp.py``), against closed forms.

Each part is evaluated on the built NLP at a random point and compared with the formula the
documentation gives (docs/nmpc.md): the cost's tracking, input, rate and slack terms, the
shooting gaps, the initial state, the gated margins, the terminal box and the bounds.
"""

from __future__ import annotations

import functools

import casadi as ca
import numpy as np
import pytest
from nmpc_helpers import model

from sailnav.control.constraints import controllability_margins, enabled_families
from sailnav.control.ocp import N_TERM, NU, NZ, build_ocp, stage_dynamics
from sailnav.control.settings import parse_nmpc_settings

N = 4


@functools.lru_cache
def problem(aware: bool):
    st = parse_nmpc_settings({"horizon": N, "angle_term": "heading",
                              **({"constraints": {}} if aware else {})})
    pm = model().smooth_variant
    mf = controllability_margins(pm, st.constraints) if aware else None
    ocp = build_ocp(pm, st, mf)
    fg = ca.Function("fg", [ocp.nlp["x"], ocp.nlp["p"]], [ocp.nlp["f"], ocp.nlp["g"]])
    return st, pm, mf, ocp, fg


def point(ocp, seed: int = 0):
    """A random primal point and parameters (gates 0 or 1, signs +-1)."""
    rng = np.random.default_rng(seed)
    w = rng.normal(size=ocp.n_w) * 0.3
    for zi in ocp.z_idx:
        w[zi[4]] = 2.0 + rng.uniform()  # a sailing boat
    p = rng.normal(size=ocp.n_p)
    p[ocp.p_layout["wind"]] = np.tile([4.0, np.pi], N)
    p[ocp.p_layout["sign"]] = rng.choice([-1.0, 1.0], 2 * (N + 1))
    p[ocp.p_layout["gate"]] = rng.choice([0.0, 1.0], ocp.n_margins * (N + 1))
    return w, p


@pytest.mark.parametrize("aware", [False, True])
def test_the_cost_is_tracking_inputs_rates_and_slack(aware):
    st, _, _, ocp, fg = problem(aware)
    w, p = point(ocp)
    wt = st.weights
    ref = p[ocp.p_layout["ref"]].reshape(N + 1, 4)
    q = np.array([wt.x, wt.y, wt.psi, wt.speed])
    c = st.constraints
    l1, l2 = (c.slack_l1, c.slack_l2) if c is not None else (100.0, 10.0)
    want = 0.0
    for k in range(1, N + 1):
        z = w[ocp.z_idx[k]]
        e = np.array([z[0], z[1], z[3], z[4]]) - ref[k]
        want += (wt.terminal if k == N else 1.0) * float(q @ e**2)
    for k in range(N):
        z, u, s = w[ocp.z_idx[k]], w[ocp.u_idx[k]], w[ocp.s_idx[k]]
        want += wt.delta_r * u[0] ** 2 + wt.delta_s_bar * u[1] ** 2
        want += wt.rate_delta_r * (u[0] - z[8]) ** 2 + wt.rate_delta_s_bar * (u[1] - z[9]) ** 2
        want += l1 * s.sum() + l2 * (s**2).sum()
    f, _ = fg(w, p)
    assert float(f) == pytest.approx(want, rel=1e-12)


@pytest.mark.parametrize("aware", [False, True])
def test_the_rows_are_gaps_initial_state_margins_and_terminal_box(aware):
    st, pm, mf, ocp, fg = problem(aware)
    w, p = point(ocp, 1)
    _, g = fg(w, p)
    g = np.asarray(g).ravel()
    phi = stage_dynamics(pm, st.dt, st.rk4_steps)
    wind = p[ocp.p_layout["wind"]].reshape(N, 2)
    sign = p[ocp.p_layout["sign"]].reshape(N + 1, 2)
    gate = p[ocp.p_layout["gate"]].reshape(N + 1, ocp.n_margins)
    ref_end = p[ocp.p_layout["ref"]].reshape(N + 1, 4)[N]
    n_m = ocp.n_margins
    expected = []
    for k in range(N):
        z, u, s = w[ocp.z_idx[k]], w[ocp.u_idx[k]], w[ocp.s_idx[k]]
        z_next = np.asarray(phi(z, u, wind[k])).ravel()
        expected.append(w[ocp.z_idx[k + 1]] - z_next)  # the shooting gap
        if k == 0:
            expected.append(z - p[ocp.p_layout["z_init"]])  # the initial state
        ineq = []
        if n_m:
            m = np.asarray(mf(z[:8], u, wind[k], sign[k])).ravel()
            ineq.append(gate[k] * m + (1 - gate[k]))  # a gated row reads 1
        if k == N - 1:
            if n_m:
                m = np.asarray(mf(z_next[:8], u, wind[k], sign[N])).ravel()
                ineq.append(gate[N] * m + (1 - gate[N]))
            ex, ey = z_next[0] - ref_end[0], z_next[1] - ref_end[1]
            r = st.terminal_radius
            ineq.append([r - ex, r + ex, r - ey, r + ey])
        if ineq:
            expected.append(np.concatenate(ineq) + s)
    np.testing.assert_allclose(g, np.concatenate(expected), rtol=1e-12, atol=1e-12)
    # equality rows: the gaps and the initial state; the rest are ">= 0"
    eq = np.asarray(ocp.equality)
    assert eq.sum() == NZ * (N + 1)
    np.testing.assert_array_equal(ocp.lbg, 0.0)
    np.testing.assert_array_equal(ocp.ubg[eq], 0.0)
    assert np.all(np.isinf(ocp.ubg[~eq]))
    assert len(ocp.terminal_rows) == N_TERM
    if aware:
        assert n_m == len(enabled_families(st.constraints))
        # one block per node 0..N; the node-N slacks sit in s_{N-1} after its own
        assert len(ocp.margin_rows) == len(ocp.margin_slack) == N + 1
        np.testing.assert_array_equal(np.r_[ocp.margin_slack[-2], ocp.margin_slack[-1]],
                                      ocp.s_idx[-1][:2 * n_m])


@pytest.mark.parametrize("soft", [True, False])
def test_the_bounds(soft):
    st = parse_nmpc_settings({"horizon": N, "constraints": {"soft": soft}})
    pm = model().smooth_variant
    ocp = build_ocp(pm, st, controllability_margins(pm, st.constraints))
    u_lo, u_hi = [-st.delta_r_max, st.delta_s_bar_min], [st.delta_r_max, st.delta_s_bar_max]
    for k in range(N):
        np.testing.assert_array_equal(ocp.lbx[ocp.u_idx[k]], u_lo)
        np.testing.assert_array_equal(ocp.ubx[ocp.u_idx[k]], u_hi)
        np.testing.assert_array_equal(ocp.lbx[ocp.s_idx[k]], 0.0)
        np.testing.assert_array_equal(ocp.ubx[ocp.s_idx[k]], np.inf if soft else 0.0)
    for zi in ocp.z_idx:
        np.testing.assert_allclose(ocp.ubx[zi][2], np.deg2rad(80.0))  # heel
        np.testing.assert_allclose(ocp.lbx[zi][2], -np.deg2rad(80.0))
        np.testing.assert_array_equal(ocp.lbx[zi][8:], u_lo)  # the previous input
        assert np.all(np.isinf(np.delete(ocp.ubx[zi], [2, 8, 9])))
    # the last stage's slacks: margins at N - 1 and N, then the terminal box
    assert len(ocp.s_idx[-1]) == 2 * ocp.n_margins + N_TERM
    np.testing.assert_array_equal(ocp.terminal_slack, ocp.s_idx[-1][-N_TERM:])


def test_the_parameter_layout():
    _, _, _, ocp, _ = problem(True)
    sizes = {"z_init": NZ, "ref": 4 * (N + 1), "wind": 2 * N, "sign": 2 * (N + 1),
             "gate": ocp.n_margins * (N + 1)}
    start = 0
    for name in ("z_init", "ref", "wind", "sign", "gate"):
        sl = ocp.p_layout[name]
        assert (sl.start, sl.stop) == (start, start + sizes[name])
        start = sl.stop
    assert start == ocp.n_p
    assert ocp.n_w == N * (NZ + NU) + NZ + sum(len(s) for s in ocp.s_idx)
