"""Coefficient tables: exact pchip, smooth B-spline, symmetries, the difference between them."""

import casadi as ca
import numpy as np
import pytest
from scipy.interpolate import PchipInterpolator

from sailnav.model.params import load_boat
from sailnav.model.tables import coefficient_function, full_table, interpolant_difference

BOAT = load_boat()
TABLES = [("sail", BOAT.sail, "sail"), ("rudder", BOAT.rudder, "fin"), ("keel", BOAT.keel, "fin")]


@pytest.mark.parametrize(("name", "table", "kind"), TABLES)
def test_full_table_symmetries(name, table, kind):
    a, cl, cd = full_table(table, kind)
    assert a[0] == pytest.approx(-np.pi) and a[-1] == pytest.approx(np.pi)
    np.testing.assert_allclose(cl, -cl[::-1], atol=0)
    np.testing.assert_allclose(cd, cd[::-1], atol=0)
    if kind == "fin":  # mirrored about 90 deg
        i90 = np.argmin(np.abs(a - np.pi / 2))
        np.testing.assert_allclose(cl[i90:], -cl[i90::-1][: len(cl) - i90], atol=0)


@pytest.mark.parametrize(("name", "table", "kind"), TABLES)
def test_pchip_is_exactly_scipy_pchip_and_wraps(name, table, kind):
    a, cl, _ = full_table(table, kind)
    f = coefficient_function("c", a, cl, "pchip")
    x = np.random.default_rng(0).uniform(-3 * np.pi, 3 * np.pi, 500)
    ref = PchipInterpolator(a, cl)((x + np.pi) % (2 * np.pi) - np.pi)
    np.testing.assert_allclose(np.asarray(f.map(500)(x)).ravel(), ref, atol=1e-12)


@pytest.mark.parametrize(("name", "table", "kind"), TABLES)
def test_bspline_interpolates_nodes_and_stays_close(name, table, kind):
    a, cl, cd = full_table(table, kind)
    for vals in (cl, cd):
        diff = interpolant_difference(a, vals)
        assert diff["nodes_pchip"] < 1e-12
        assert diff["nodes_bspline"] < 1e-9
        assert diff["between"] < 0.02  # documented bound (docs/model.md)


@pytest.mark.parametrize("kind", ["pchip", "bspline"])
@pytest.mark.parametrize(("name", "table", "fin"), TABLES)
def test_pair_of_coefficients_is_each_table_exactly(name, table, fin, kind):
    """One look-up for C_L and C_D gives each table's own interpolant, derivatives included."""
    a, cl, cd = full_table(table, fin)
    x = ca.SX.sym("x")
    pair = coefficient_function("p", a, np.c_[cl, cd], kind)(x)
    single = ca.vertcat(coefficient_function("l", a, cl, kind)(x),
                        coefficient_function("d", a, cd, kind)(x))
    outs = [lambda e: e, lambda e: ca.jacobian(e, x),
            lambda e: ca.vertcat(*[ca.hessian(e[i], x)[0] for i in range(2)])]
    f = ca.Function("f", [x], [o(pair) for o in outs] + [o(single) for o in outs])
    xs = np.random.default_rng(1).uniform(-3 * np.pi, 3 * np.pi, 400)
    res = [np.asarray(r) for r in f.map(xs.size)(xs)]
    for got, want in zip(res[:3], res[3:], strict=True):
        np.testing.assert_array_equal(got, want)


def second_derivative_jump(kind, a, vals, node):
    x = ca.SX.sym("x")
    f = coefficient_function("c", a, vals, kind)
    h = ca.Function("h", [x], [ca.hessian(f(x), x)[0]])
    eps = 1e-7
    return abs(float(h(node + eps)) - float(h(node - eps)))


def test_bspline_is_c2_where_pchip_is_not():
    a, cl, _ = full_table(BOAT.sail, "sail")
    node = a[40]  # an interior node (+25 deg)
    assert second_derivative_jump("pchip", a, cl, node) > 1e-2
    assert second_derivative_jump("bspline", a, cl, node) < 1e-4


def test_hull_table_is_not_wrapped():
    s = np.asarray(BOAT.hull.speeds)
    f = 1000 * np.asarray(BOAT.hull.resistance_kN)
    fn = coefficient_function("h", s, f, "pchip", periodic=False)
    assert float(fn(5.0)) == pytest.approx(9850.0)
    assert float(fn(2.75)) == pytest.approx(float(PchipInterpolator(s, f)(2.75)))
