"""Surge feasibility: the hull-resistance cubic, kappa and tau_x."""

import casadi as ca
import numpy as np
import pytest
import sympy as sp

from sailnav.analysis.surge import fit_hull_resistance, kappa, surge_force
from sailnav.model.yacht import YachtModel


@pytest.fixture(scope="module")
def model():
    return YachtModel()


def test_cubic_reproduces_table_within_reported_residual(model):
    fit = fit_hull_resistance(model, (0.0, 4.0))
    speeds = np.asarray(model.boat.hull.speeds)
    table = 1000 * np.asarray(model.boat.hull.resistance_kN)
    sel = speeds <= 4.0
    res = fit(speeds[sel]) - table[sel]
    assert fit.speeds == tuple(speeds[sel])
    assert np.max(np.abs(res)) <= fit.max_abs + 1e-9
    assert np.sqrt(np.mean(res**2)) == pytest.approx(fit.rms, rel=1e-12)
    # Least squares: the residual is orthogonal to the cubic's basis.
    np.testing.assert_allclose(np.vander(speeds[sel], 4).T @ res, 0, atol=1e-6)
    # Between the nodes, the cubic stays within the reported deviation of the interpolant.
    assert fit.max_deviation >= fit.max_abs
    assert fit.max_deviation < 0.1 * table[sel].max()


def test_cubic_fit_errors_and_types(model):
    with pytest.raises(ValueError, match="at least 4"):
        fit_hull_resistance(model, (0.0, 1.0))
    with pytest.raises(ValueError, match="lo < hi"):
        fit_hull_resistance(model, (3.0, 1.0))
    fit = fit_hull_resistance(model, (0.0, 6.0))
    v = sp.Symbol("v")
    assert sp.Poly(fit.as_sympy(v), v).degree() == 3
    assert float(fit(ca.DM(2.0))) == pytest.approx(fit(2.0))


def test_kappa_zero_for_nonpositive_and_positive_otherwise():
    s = np.array([-1e3, -1.0, -1e-12, 0.0])
    assert np.all(kappa(s) == 0)
    p = np.array([1e-6, 1.0, 100.0, 1e5])
    assert np.all(kappa(p) > 0) and np.all(kappa(p) < 1)
    assert kappa(100.0, 100.0) == pytest.approx(0.5)
    assert np.all(np.diff(kappa(np.linspace(0, 1e3, 50))) >= 0)
    # C1 at zero: the derivative vanishes from both sides.
    x = ca.SX.sym("x")
    dk = ca.Function("dk", [x], [ca.jacobian(kappa(x), x)])
    assert float(dk(0.0)) == 0.0 and abs(float(dk(1e-6))) < 1e-9 and float(dk(-1.0)) == 0
    sym = sp.Symbol("s", real=True)
    assert kappa(sym).subs(sym, -2) == 0 and kappa(sym).subs(sym, 3) > 0
    with pytest.raises(ValueError):
        kappa(1.0, 0.0)


def test_surge_force_is_sail_thrust_minus_rudder_drag(model):
    f = ca.Function("t", [model.x, model.u, model.w],
                    [surge_force(model), model.expr["sail"][0] - model.expr["rudder_drag"]])
    rng = np.random.default_rng(4)
    for _ in range(10):
        x = np.r_[0, 0, rng.uniform(-0.3, 0.3), rng.uniform(-3, 3), rng.uniform(0.5, 3),
                  rng.normal(0, 0.1, 3)]
        u = [rng.uniform(-0.5, 0.5), rng.uniform(0.1, 1.4)]
        w = [rng.uniform(2, 8), rng.uniform(-3, 3)]
        a, b = (float(q) for q in f(x, u, w))
        assert a == pytest.approx(b, rel=1e-12, abs=1e-9)
