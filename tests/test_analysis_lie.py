"""Lie brackets, det M1 and ranks: the paper's results and the model's closed form."""

import numpy as np
import pytest
import sympy as sp

from sailnav.analysis.degeneracy import (
    degenerate_analysis,
    fifth_row,
    heading_direction,
    surge_direction,
)
from sailnav.analysis.drift import (
    generic_system,
    mass_matrix_exact,
    model_system,
    paper_printed_brackets,
    paper_system,
)
from sailnav.analysis.lie import block_determinant, exact_rank, lie_bracket
from sailnav.analysis.numeric import NumericBrackets, numeric_rank
from sailnav.model.yacht import YachtModel

R = sp.Rational


@pytest.fixture(scope="module")
def paper():
    return paper_system()


@pytest.fixture(scope="module")
def model_sys():
    return model_system()


@pytest.fixture(scope="module")
def numeric():
    return NumericBrackets()


def test_lie_bracket_of_linear_fields():
    x, y = sp.symbols("x y")
    f = sp.Matrix([y, 0])
    g = sp.Matrix([0, x])
    # [f, g] = Dg f - Df g for f = A x, g = B x: (B A - A B) x
    a, b = sp.Matrix([[0, 1], [0, 0]]), sp.Matrix([[0, 0], [1, 0]])
    assert lie_bracket(f, g, (x, y)) == (b * a - a * b) * sp.Matrix([x, y])


def test_paper_determinant_exact(paper):
    kx, ky, kphi, kpsi = paper.gains
    phi = paper.state[2]
    det_full = paper.m1().det(method="berkowitz")  # the full 8x8 determinant
    target = kx**2 * ky**2 * kphi**2 * kpsi**2 * sp.cos(phi) ** 2
    assert sp.simplify(det_full - target) == 0
    assert sp.simplify(block_determinant(paper.m1(), 4) - target) == 0


def test_paper_brackets_match_printed_columns(paper):
    for f, g in zip(paper.first_order, paper_printed_brackets(paper), strict=True):
        assert sp.simplify(f - g) == sp.zeros(8, 1)
    for b in paper.input_brackets().values():
        assert b == sp.zeros(8, 1)


def _paper_point(paper, gains):
    return paper.state_point({"u": R(3, 2), "v": R(1, 5), "p": R(-1, 7), "r": R(1, 11)},
                             {"phi": (R(12, 13), R(5, 13)), "psi": (R(3, 5), R(4, 5))},
                             gains=gains)


@pytest.mark.parametrize("zero", [None, 0, 1, 2, 3])
def test_paper_rank_loss_exactly_when_a_gain_vanishes(paper, zero):
    gains = [2, 3, 5, 7]
    if zero is not None:
        gains[zero] = 0
    m1 = paper.at(paper.m1(), _paper_point(paper, gains))
    assert exact_rank(m1) == (8 if zero is None else 6)


def test_paper_rank_loss_at_cos_phi_zero(paper):
    pt = _paper_point(paper, [2, 3, 5, 7])
    phi = paper.state[2]
    pt[sp.cos(phi)], pt[sp.sin(phi)] = 0, 1
    assert exact_rank(paper.at(paper.m1(), pt)) == 6


def test_model_determinant_closed_form(model_sys):
    kx, ky, kphi, kpsi = model_sys.gains
    phi = model_sys.state[2]
    det_m = mass_matrix_exact(YachtModel()).det()
    det = block_determinant(model_sys.m1(), 4)
    target = kx**2 * ky**2 * kphi**2 * kpsi**2 * sp.cos(phi) ** 2 / det_m**2
    assert sp.simplify(sp.trigsimp(det) - target) == 0


def test_generic_closed_form_any_forces():
    g = generic_system()
    kx, ky, kphi, kpsi = g.gains
    phi = g.state[2]
    mass = g.mass_inverse.inv()
    det = block_determinant(g.m1(), 4)
    target = kx**2 * ky**2 * kphi**2 * kpsi**2 * sp.cos(phi) ** 2 / mass.det() ** 2
    assert sp.trigsimp(sp.factor(det / target)) == 1


def test_numeric_determinant_and_ranks(numeric):
    rng = np.random.default_rng(3)
    det_m = float(np.linalg.det(numeric.model.M))
    for _ in range(10):
        x = np.r_[rng.normal(size=2), rng.uniform(-0.6, 0.6), rng.uniform(-3, 3),
                  rng.uniform(0.3, 4), rng.normal(0, 0.3, 3)]
        k = rng.uniform(0.3, 2, 4)
        ref = np.prod(k) ** 2 * np.cos(x[2]) ** 2 / det_m**2
        assert numeric.determinant(x, k) == pytest.approx(ref, rel=1e-9)
        assert numeric.rank(x, k) == 8
        for i in range(4):
            kz = k.copy()
            kz[i] = 0
            assert numeric.rank(x, kz) == 6


def test_sympy_drift_agrees_with_casadi(model_sys, numeric):
    pt = model_sys.state_point({"u": R(9, 5), "v": R(1, 10), "p": R(-1, 20), "r": R(1, 30)},
                               {"phi": (R(12, 13), R(5, 13)), "psi": (R(3, 5), R(4, 5))},
                               gains=(1, 2, 3, 4))
    m1 = np.array(model_sys.at(model_sys.m1(), pt).evalf(), dtype=float)
    x = np.array([0, 0, np.arctan2(5, 12), np.arctan2(4, 3), 1.8, 0.1, -0.05, 1 / 30])
    ref = np.asarray(numeric.m1(x, [1, 2, 3, 4]))
    np.testing.assert_allclose(m1, ref, rtol=1e-9, atol=1e-14)


def test_paper_degenerate_configuration(paper):
    _, _, _, psi, _, v, _, r = paper.state
    res = degenerate_analysis(paper, {v: 0, r: 0, paper.gains[0]: 0},
                              {"e_u": surge_direction(), "h": heading_direction(psi)},
                              simplify=True)
    assert (res.rank_m1, res.rank_m0, res.rank_second) == (6, 7, 8)
    assert res.lost_verified
    rest = res.restoring()
    assert "[f2,f8]" in rest["e_u"] and "[f6,f8]" in rest["h"]
    assert res.certificate_det != 0


def test_model_degenerate_configuration(model_sys):
    psi = model_sys.state[3]
    pt = model_sys.state_point({"u": 2, "v": 0, "p": 0, "r": 0},
                               {"phi": (R(12, 13), R(5, 13)), "psi": (R(3, 5), R(4, 5))},
                               gains=(0, 1, 2, 3))
    res = degenerate_analysis(model_sys, pt,
                              {"e_u": surge_direction(), "h": heading_direction(psi)})
    assert (res.rank_m1, res.rank_m0, res.rank_second) == (6, 7, 8)
    assert res.lost_verified
    assert res.certificate_det != 0


def test_model_fifth_row_needs_zero_roll_rate(model_sys):
    base = {"u": 2, "v": 0, "r": 0}
    angles = {"phi": (R(12, 13), R(5, 13)), "psi": (R(3, 5), R(4, 5))}
    at_rest = fifth_row(model_sys, model_sys.state_point({**base, "p": 0}, angles,
                                                         gains=(0, 1, 1, 1)))
    assert all(e == 0 for e in at_rest[1:])
    rolling = fifth_row(model_sys, model_sys.state_point({**base, "p": R(1, 10)}, angles,
                                                         gains=(0, 1, 1, 1)))
    assert any(abs(float(e)) > 1e-9 for e in rolling[5:])


def test_numeric_rank_scaling():
    a = np.diag([1e-8, 1.0, 1e6])
    assert numeric_rank(a) == 3
    a[:, 2] = a[:, 1]
    assert numeric_rank(a) == 2
