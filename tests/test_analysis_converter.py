"""The CasADi -> SymPy converter reproduces the model's expressions."""

import casadi as ca
import numpy as np
import pytest
import sympy as sp

from sailnav.analysis.casadi_sympy import (
    function_to_sympy,
    lambdify_tables,
    substitute_tables,
    sx_to_sympy,
    table_name,
)
from sailnav.analysis.drift import NON_ACTUATED_GROUPS, state_symbols
from sailnav.model.yacht import YachtModel


@pytest.fixture(scope="module")
def model():
    return YachtModel().variant(tables="bspline")


def test_elementary_operations_round_trip():
    x = ca.SX.sym("x", 2)
    e = ca.vertcat(ca.sin(x[0]) * x[1] ** 3 / (1 + x[0] ** 2), ca.atan2(x[1], x[0]),
                   ca.fmax(x[0], x[1]) - ca.fabs(x[1]), ca.sqrt(x[0] ** 2 + 1) * ca.exp(-x[1]),
                   ca.if_else(x[0] > x[1], x[0], 2 * x[1]), ca.tanh(x[0]) + ca.log(2 + x[1]))
    f = ca.Function("f", [x], [e])
    a, b = sp.symbols("a b", real=True)
    out = function_to_sympy(f, [[a, b]]).outputs[0]
    fn = sp.lambdify((a, b), out, "numpy")
    rng = np.random.default_rng(1)
    for _ in range(20):
        p = rng.uniform(-2, 2, 2)
        np.testing.assert_allclose(np.asarray(fn(*p), dtype=float).ravel(),
                                   np.asarray(f(p)).ravel(), rtol=1e-12, atol=1e-12)


def test_angle_wrap_and_constants():
    z = ca.SX.sym("z")
    f = ca.Function("f", [z], [ca.atan2(ca.sin(z), ca.cos(z)) * (180 / np.pi) + 0.1])
    s = sp.Symbol("s", real=True)
    out = function_to_sympy(f, [[s]]).outputs[0][0]
    assert sp.simplify(out - (180 * s / sp.pi + sp.Rational(1, 10))) == 0
    exact = function_to_sympy(f, [[s]], recognize_pi=False).outputs[0][0]
    assert all(isinstance(q, sp.Rational) for q in exact.atoms(sp.Number))


def test_table_names():
    assert table_name("keel_cl_bspline") == "C_L_keel"
    assert table_name("sail_cd_bspline") == "C_D_sail"
    assert table_name("hull_resistance_bspline") == "F_rh"
    assert table_name("sail_clcd_bspline[0]") == "C_L_sail"
    assert table_name("keel_clcd_coef[1]") == "C_D_keel"
    assert table_name("other[2]") == "other_2"


def test_model_force_groups_match_casadi(model):
    xs = state_symbols()
    total = sum((model.expr[g] for g in NON_ACTUATED_GROUPS), ca.SX.zeros(4))
    f = ca.Function("T", [model.x], [total, model.expr["xdot"][:4]])
    conv = function_to_sympy(f, [list(xs)])
    assert set(conv.tables) == {"C_L_keel", "C_D_keel", "F_rh"}
    num = lambdify_tables(xs, sp.Matrix.vstack(*conv.outputs), conv.tables)
    rng = np.random.default_rng(2)
    for _ in range(10):
        x = np.r_[rng.normal(size=2), rng.uniform(-0.5, 0.5), rng.uniform(-3, 3),
                  rng.uniform(0.3, 4), rng.normal(0, 0.3, 3)]
        ref = np.concatenate([np.asarray(o).ravel() for o in f(x)])
        np.testing.assert_allclose(np.asarray(num(*x), dtype=float).ravel(), ref,
                                   rtol=1e-10, atol=1e-9)


def test_table_derivatives_through_sympy(model):
    xs = state_symbols()
    m, tables = sx_to_sympy(model.expr["keel"][1], [model.x], [list(xs)])
    d = sp.diff(m[0], xs[5])  # d/dv of the keel's side force: table derivatives appear
    fd = lambdify_tables(xs, d, tables)
    jac = ca.Function("j", [model.x], [ca.jacobian(model.expr["keel"][1], model.x[5])])
    x = np.array([0, 0, 0.1, 0.3, 2.0, 0.2, 0.05, 0.02])
    assert float(fd(*x)) == pytest.approx(float(jac(x)), rel=1e-9)
    at = substitute_tables(d.xreplace({s: sp.nsimplify(v) for s, v in zip(xs, x,
                                                                            strict=True)}),
                           tables)
    assert not at.atoms(sp.Function) - at.atoms(sp.sin, sp.cos, sp.atan2, sp.Abs)
    assert float(at) == pytest.approx(float(jac(x)), rel=1e-9)
