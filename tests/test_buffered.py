"""Buffered CasADi calls give what a plain call gives, bit for bit.

Known answers: a plain ``casadi.Function`` call on the same arguments (the same evaluation
on the same doubles, so equality is exact, not to a tolerance); a sparse Jacobian comes back
dense with zeros off its pattern; an ``nlpsol``'s per-call counters and status after a
normal end, an iteration cap, and a solve that fails in its derivatives.
"""

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sailnav.control.buffered import BufferedFunction, BufferedSolver, buffered
from sailnav.model.yacht import YachtModel


def _plain(fn, *args):
    out = fn(*args)
    out = out if isinstance(out, tuple) else (out,)
    return [np.asarray(ca.DM(o)) for o in out]


@pytest.fixture(scope="module")
def model():
    return YachtModel()


finite = st.floats(-3.0, 3.0, allow_nan=False)


@settings(max_examples=30, deadline=None)
@given(x=st.lists(finite, min_size=8, max_size=8), u=st.lists(finite, min_size=2, max_size=2),
       speed=st.floats(0.5, 10.0), direction=st.floats(-np.pi, np.pi))
def test_the_model_step_equals_the_plain_call_bit_for_bit(model, x, u, speed, direction):
    fn = model.rk4.mapaccum("interval", 4)
    w = np.tile([[speed], [direction]], (1, 12))
    d = np.zeros((4, 12))
    args = (np.array(x), np.tile(model.pad_inputs(np.array(u))[:, None], (1, 4)), w, d, 0.05)
    got = BufferedFunction(fn)(*args)
    want = _plain(fn, *args)[0]
    assert got.shape == want.shape == (8, 4)
    np.testing.assert_array_equal(got, want)


def test_sparse_outputs_come_back_dense_and_equal():
    x = ca.SX.sym("x", 3)
    y = ca.vertcat(x[0] * x[1], ca.sin(x[2]), x[0])
    fn = ca.Function("f", [x], [y, ca.jacobian(y, x)])
    assert not fn.sparsity_out(1).is_dense()
    v = np.array([0.3, -1.2, 2.0])
    val, jac = BufferedFunction(fn)(v)
    want = _plain(fn, v)
    np.testing.assert_array_equal(val, want[0])
    np.testing.assert_array_equal(jac, want[1])
    assert jac[1, 0] == 0.0 and jac.shape == (3, 3)


def test_results_are_new_arrays_and_scalars_broadcast():
    x = ca.SX.sym("x", 2)
    a = ca.SX.sym("a")
    fn = ca.Function("g", [x, a], [a * x])
    bf = BufferedFunction(fn)
    first = bf([1.0, 2.0], 3.0)
    second = bf([1.0, 2.0], -1.0)
    np.testing.assert_array_equal(first, [[3.0], [6.0]])  # not overwritten by the next call
    np.testing.assert_array_equal(second, [[-1.0], [-2.0]])
    mat = ca.Function("h", [ca.SX.sym("m", 2, 2)], [ca.SX.sym("m", 2, 2) * 0 + 1])
    np.testing.assert_array_equal(BufferedFunction(mat)(0.5), np.ones((2, 2)))


def test_bad_arguments_are_named():
    x = ca.SX.sym("x", 3)
    bf = BufferedFunction(ca.Function("f", [x], [2 * x], ["state"], ["y"]))
    with pytest.raises(ValueError, match="'state' has 3 entries, got an array of 2"):
        bf([1.0, 2.0])
    with pytest.raises(TypeError, match="takes 1 arguments, got 2"):
        bf([1.0, 2.0, 3.0], 1.0)


def test_a_sparse_input_is_refused_and_buffered_falls_back_to_the_function():
    sp = ca.Sparsity.diag(2)
    m = ca.SX.sym("m", sp)
    fn = ca.Function("s", [m], [ca.trace(m)])
    with pytest.raises(ValueError, match="not dense"):
        BufferedFunction(fn)
    assert buffered(fn) is fn
    assert isinstance(buffered(ca.Function("d", [ca.SX.sym("v", 2)], [1.0])),
                      BufferedFunction)


def _solver(max_iter: int) -> ca.Function:
    x, p = ca.SX.sym("x", 2), ca.SX.sym("p")
    f = (x[0] - 1) ** 2 + ca.sqrt(p) * x[1] ** 4 + x[0] * x[1]
    opts = {"qpsol": "qrqp", "max_iter": max_iter, "print_time": False,
            "print_header": False, "print_iteration": False, "print_status": False,
            "error_on_fail": False,
            "qpsol_options": {"print_iter": False, "print_header": False,
                              "error_on_fail": False}}
    return ca.nlpsol("s", "sqpmethod", {"x": x, "p": p, "f": f, "g": x[0] + x[1]}, opts)


@pytest.mark.parametrize("max_iter", [3, 50])
def test_a_buffered_solver_gives_the_plain_solution_and_per_call_counters(max_iter):
    plain, bs = _solver(max_iter), BufferedSolver(_solver(max_iter))
    for p in (1.0, 2.0, 1.0):
        kw = {"x0": [0.5, 0.5], "p": p, "lbg": -10.0, "ubg": 10.0}
        want, got = plain(**kw), bs(**kw)
        assert set(got) == set(want)
        for k in ("x", "f", "g", "lam_x", "lam_g"):
            np.testing.assert_array_equal(got[k], np.asarray(want[k]))
        ps, bst = plain.stats(), bs.stats()
        for k in ("return_status", "iter_count", "success", "n_call_nlp_hess_l",
                  "n_call_QP"):
            assert bst[k] == ps[k], k
        assert not any(k.startswith("t_wall_") for k in bst)


def test_a_failed_solve_does_not_raise_and_the_next_call_counts_alone():
    plain, bs = _solver(3), BufferedSolver(_solver(3))
    for p in (1.0, -1.0, 1.0):  # sqrt(-1): NaN derivatives, the solve fails
        kw = {"x0": [0.5, 0.5], "p": p, "lbg": -10.0, "ubg": 10.0}
        plain(**kw)
        bs(**kw)
        ps, bst = plain.stats(), bs.stats()
        assert bst["return_status"] == ps["return_status"]
        assert bst["n_call_nlp_hess_l"] == ps["n_call_nlp_hess_l"]
    with pytest.raises(TypeError, match="unknown arguments"):
        bs(x0=[0.0, 0.0], q=1.0)


def test_counters_after_a_call_whose_stats_raised_are_left_out():
    """A call whose stats raise (no status set yet) leaves the next call's totals unknown."""
    bs = BufferedSolver(_solver(3))
    kw = {"x0": [0.5, 0.5], "p": 1.0, "lbg": -10.0, "ubg": 10.0}
    real = bs._f.stats

    def no_status():
        raise RuntimeError("return_status not set")

    bs._f.stats = no_status
    bs(**kw)
    with pytest.raises(RuntimeError, match="return_status"):
        bs.stats()
    bs._f.stats = real
    bs(**kw)
    st = bs.stats()
    assert st["return_status"] == "Maximum_Iterations_Exceeded"
    assert not any(k.startswith("n_call_") for k in st)  # two calls' totals: left out
    bs(**kw)
    assert bs.stats()["n_call_nlp_hess_l"] == 3  # per call again
