"""Numeric margins against their symbolic expressions (values and derivatives)."""

import casadi as ca
import numpy as np
import pytest
import sympy as sp

from sailnav.analysis.casadi_sympy import function_to_sympy, lambdify_tables
from sailnav.analysis.drift import state_symbols
from sailnav.analysis.margins import FAMILIES, Margins, MarginSettings


@pytest.fixture(scope="module")
def margins():
    return Margins()


def _random_points(rng, n):
    for _ in range(n):
        x = np.r_[rng.normal(0, 10, 2), rng.uniform(-0.4, 0.4), rng.uniform(-3, 3),
                  rng.uniform(0.3, 3.5), rng.normal(0, 0.2, 3)]
        u = np.array([rng.uniform(-0.6, 0.6), rng.uniform(0.1, 1.4)])
        w = np.array([rng.uniform(2, 8), rng.uniform(-3, 3)])
        yield x, u, w


@pytest.fixture(scope="module")
def symbolic(margins):
    """The paper's expressions in SymPy, from the model's converted outputs."""
    m = margins.model
    xs = state_symbols()
    us = sp.symbols("delta_r delta_s_bar", real=True)
    ws = sp.symbols("V_tw alpha_tw", real=True)
    names = ("sail_lift", "sail_drag", "aw_angle", "rudder_drag", "hull_speed")
    f = ca.Function("outs", [m.x, m.u, m.w], [m.expr[n] for n in names])
    conv = function_to_sympy(f, [list(xs), list(us), list(ws)])
    lift, drag, awa, d_r, v_ah = (o[0] for o in conv.outputs)
    _, _, phi, _, u, v, p, r = xs
    s = margins.settings
    exprs = {
        "sway": sp.Abs(v) - s.eps_v,
        "yaw_rate": sp.Abs(r) - s.eps_r,
        "roll": u * (sp.cos(phi) + 1) - p,
        "surge": lift * sp.sin(awa) - drag * sp.cos(awa) - d_r - margins.fit(v_ah),
    }
    return (*xs, *us, *ws), exprs, conv.tables


@pytest.mark.parametrize("family", FAMILIES)
def test_values_and_derivatives_match_sympy(margins, symbolic, family):
    args, exprs, tables = symbolic
    e = exprs[family]
    fn = lambdify_tables(args, e, tables)
    grad = lambdify_tables(args, sp.Matrix([e]).jacobian(sp.Matrix(args)), tables)
    f = margins.function(family)
    m = margins.model
    z = ca.vertcat(m.x, m.u, m.w)
    jac = ca.Function("j", [m.x, m.u, m.w], [ca.jacobian(f(m.x, m.u, m.w), z)])
    rng = np.random.default_rng(5)
    for x, u, w in _random_points(rng, 8):
        vals = np.r_[x, u, w]
        assert float(f(x, u, w)) == pytest.approx(float(fn(*vals)), rel=1e-10, abs=1e-10)
        np.testing.assert_allclose(np.asarray(jac(x, u, w)).ravel(),
                                   np.asarray(grad(*vals), dtype=float).ravel(),
                                   rtol=1e-7, atol=1e-9)


def test_surge_table_form_against_finite_differences(margins):
    mt = margins.with_settings(resistance="table")
    f = mt.function("surge")
    m = mt.model
    jac = ca.Function("j", [m.x, m.u, m.w], [ca.jacobian(f(m.x, m.u, m.w), m.x)])
    rng = np.random.default_rng(6)
    for x, u, w in _random_points(rng, 4):
        g = np.asarray(jac(x, u, w)).ravel()
        for i in (2, 3, 4, 5, 7):
            h = 1e-6 * max(1.0, abs(x[i]))
            xp, xm = x.copy(), x.copy()
            xp[i] += h
            xm[i] -= h
            fd = (float(f(xp, u, w)) - float(f(xm, u, w))) / (2 * h)
            assert g[i] == pytest.approx(fd, rel=1e-4, abs=1e-3)


def test_forms_and_signs(margins):
    x = np.array([0, 0, 0.1, 0.0, 2.0, -0.03, 0.01, 0.004])
    u, w = [0.0, 0.5], [4.0, np.pi]
    s = margins.settings
    assert float(margins.function("sway", "squared")(x, u, w)) == pytest.approx(
        0.03**2 - s.eps_v**2)
    sign_fn = margins.function("sway", "signed")
    assert float(sign_fn(x, u, w, -1)) == pytest.approx(0.03 - s.eps_v)
    assert float(sign_fn(x, u, w, 1)) == pytest.approx(-0.03 - s.eps_v)
    assert margins.function("yaw_rate", "sign_locked").name() == "margin_yaw_rate_signed"
    locked = margins.with_settings(sway_form="sign_locked", yaw_form="signed")
    assert locked.needs_sign
    f = locked.all_function(["sway", "surge"])
    assert f.name_in() == ["x", "u", "w", "sign"] and f.size1_out(0) == 2
    uniform = margins.all_function(sign_input=True)
    np.testing.assert_allclose(np.asarray(uniform(x, u, w, [1, 1])).ravel(),
                               margins.all(x, u, w))
    with pytest.raises(ValueError):
        margins.function("heave")
    with pytest.raises(ValueError):
        margins.function("roll", "squared")
    with pytest.raises(ValueError):
        MarginSettings(eps_v=0.0)
    with pytest.raises(ValueError):
        MarginSettings(resistance="quadratic")


def test_vectorised_over_a_trajectory(margins):
    rng = np.random.default_rng(7)
    pts = list(_random_points(rng, 12))
    X, U, W = (np.array([p[i] for p in pts]) for i in range(3))
    G = margins.trajectory(X, U, W)
    assert G.shape == (12, 4)
    for k, (x, u, w) in enumerate(pts):
        np.testing.assert_allclose(G[k], margins.all(x, u, w), rtol=1e-12)
    mapped = margins.all_function().map(12)(X.T, U.T, W.T)
    np.testing.assert_allclose(np.asarray(mapped).T, G, rtol=1e-12)
    # Symbolic use inside an NLP (MX) with derivatives.
    xm, um, wm = ca.MX.sym("x", 8), ca.MX.sym("u", 2), ca.MX.sym("w", 2)
    g = margins.all_function(normalized=True)(xm, um, wm)
    jf = ca.Function("jg", [xm, um, wm], [ca.jacobian(g, ca.vertcat(xm, um))])
    assert np.all(np.isfinite(np.asarray(jf(X[0], U[0], W[0]))))
