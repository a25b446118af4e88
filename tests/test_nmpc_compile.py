"""Compiled solvers: cached on disk by a hash of the generated code, fallback without a compiler.

Tiny problems only (a full NMPC build takes 10-40 s; the benchmark exercises it).
"""

import casadi as ca
import numpy as np
import pytest
from nmpc_helpers import beam_leg, model

from sailnav.control import compile as cc
from sailnav.control.nmpc import NMPC

needs_cc = pytest.mark.skipif(cc.find_compiler() is None, reason="no C compiler")


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("SAILNAV_CACHE", str(tmp_path))
    return tmp_path / "casadi"


def rosenbrock() -> dict:
    x = ca.MX.sym("x", 2)
    p = ca.MX.sym("p")
    return {"x": x, "p": p, "f": (1 - x[0]) ** 2 + p * (x[1] - x[0] ** 2) ** 2,
            "g": x[0] + x[1]}


OPTS = {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes"}


@needs_cc
def test_compiled_function_is_built_once_and_cached(cache):
    x = ca.SX.sym("x", 2)
    f = ca.Function("tiny_f", [x], [ca.sin(x[0]) * x[1] + x[1] ** 3])
    g, mode = cc.compiled_function(f)
    assert mode == "compiled"
    libs = list(cache.glob("tiny_f_*.so"))
    assert len(libs) == 1
    g2, mode2 = cc.compiled_function(f)
    assert mode2 == "compiled (cached)"
    assert list(cache.glob("tiny_f_*.so")) == libs
    for arg in ([0.3, -1.2], [2.0, 0.5]):
        assert float(g(arg)) == pytest.approx(float(f(arg)), rel=1e-12)
        assert float(g2(arg)) == pytest.approx(float(f(arg)), rel=1e-12)


@needs_cc
def test_compiled_nlpsol_matches_the_interpreted_one(cache):
    nlp = rosenbrock()
    solver, mode = cc.compiled_nlpsol("tiny", "ipopt", nlp, OPTS)
    assert mode == "compiled"
    ref = ca.nlpsol("ref", "ipopt", nlp, OPTS)
    args = {"x0": [-1.0, 1.0], "p": 10.0, "lbg": -np.inf, "ubg": 1.0}
    np.testing.assert_allclose(np.asarray(solver(**args)["x"]).ravel(),
                               np.asarray(ref(**args)["x"]).ravel(), atol=1e-8)
    _, mode2 = cc.compiled_nlpsol("tiny", "ipopt", nlp, OPTS)
    assert mode2 == "compiled (cached)"
    # a different problem gets a different library
    nlp2 = rosenbrock()
    nlp2["f"] = nlp2["f"] + nlp2["x"][0] ** 4
    _, mode3 = cc.compiled_nlpsol("tiny", "ipopt", nlp2, OPTS)
    assert mode3 == "compiled"
    assert len(list(cache.glob("tiny_nlp_*.so"))) == 2


def test_without_a_compiler_the_interpreted_solver_is_used(cache, monkeypatch):
    monkeypatch.setattr(cc, "find_compiler", lambda: None)
    solver, mode = cc.compiled_nlpsol("tiny", "ipopt", rosenbrock(), OPTS)
    assert mode == "interpreted: no C compiler found"
    sol = solver(x0=[-1.0, 1.0], p=10.0, lbg=-np.inf, ubg=1.0)
    assert np.all(np.isfinite(np.asarray(sol["x"])))
    x = ca.SX.sym("x")
    f = ca.Function("tiny_g", [x], [x**2])
    g, mode = cc.compiled_function(f)
    assert g is f and mode.startswith("interpreted")
    assert not list(cache.glob("*.so"))


def test_nmpc_with_jit_falls_back_without_a_compiler(cache, monkeypatch):
    monkeypatch.setattr(cc, "find_compiler", lambda: None)
    ctrl = NMPC(model(), {"jit": True, "horizon": 3})
    assert ctrl.build_mode == "interpreted: no C compiler found"
    leg = beam_leg()
    u, info = ctrl.step(leg.x0, 0.0, leg.reference, leg.wind)
    assert info.success and np.all(np.isfinite(u))


def test_cache_dir_honours_the_environment(cache):
    assert cc.cache_dir() == cache and cache.is_dir()
