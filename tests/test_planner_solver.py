"""Known answers of the planner's value function (Miles & Vladimirsky's reference problem)."""

import os
import subprocess
import sys

import numpy as np
import pytest

from sailnav.model.polar import Polar
from sailnav.planner import PUBLISHED_SCHEME, PlannerProblem, solve
from sailnav.planner.solver import gauss_hermite_shifts


@pytest.fixture(scope="module")
def deterministic():
    return {(g, foot): solve(PlannerProblem.reference(g=g, foot=foot))
            for g in (1, 2, 4) for foot in ("exact", "linear")}


def test_closed_form_upwind_and_first_order_convergence(deterministic):
    plan = deterministic[(4, "exact")]
    exact = plan.closed_form_upwind(1.8)
    assert exact == pytest.approx(59.699, abs=1e-3)
    assert plan.closed_form_upwind(1.0) == pytest.approx(32.55, abs=5e-3)
    # the published (linearised) row-wise step: from below, first order
    errors = [exact - deterministic[(g, "linear")].value_at(1.8, 0.0, 1) for g in (1, 2, 4)]
    assert all(e > 0 for e in errors)
    assert errors[2] < 0.25
    ratios = [errors[0] / errors[1], errors[1] / errors[2]]
    assert all(1.6 < q < 2.5 for q in ratios), ratios  # the error roughly halves
    # the exact straight-line foot: also from below, several times smaller
    exact_err = [exact - deterministic[(g, "exact")].value_at(1.8, 0.0, 1) for g in (1, 2, 4)]
    assert all(0 < e < le / 4 for e, le in zip(exact_err, errors, strict=True)), exact_err
    assert exact_err[2] < exact_err[0]
    assert abs(plan.value_at(1.0, 0.0, 2) - plan.closed_form_upwind(1.0)) < 0.05
    # sigma = a = 0: both tacks alike at theta = 0
    assert plan.value_at(1.8, 0.0, 1) == pytest.approx(plan.value_at(1.8, 0.0, 2), abs=1e-9)


def test_deterministic_case_converges_and_stays_above_the_lower_bound(deterministic):
    for plan in deterministic.values():
        assert plan.stats.converged and plan.stats.sweeps <= 6
        r = plan.grid.r[:, None, None]
        assert np.all(plan.value >= (r - plan.grid.r_min) / plan.controls.max_speed - 1e-9)
        assert np.all(np.isfinite(plan.value))


def test_no_go_polar_keeps_the_closed_form():
    """A polar with a no-go zone (zero speed below 45 deg, best VMG at its edge, 55 deg)."""
    twa = np.array([0.0, 40.0, 45.0, 50.0, 55.0, 60.0, 70.0, 90.0, 120.0, 150.0, 180.0])
    kn = np.array([0.0, 0.0, 1.2, 2.1, 2.65, 2.9, 3.5, 3.9, 3.6, 2.2, 1.9])
    polar = Polar(twa, np.array([4.0]), kn[:, None])
    exact = solve(PlannerProblem.reference(g=2), polar=polar)
    linear = solve(PlannerProblem.reference(g=2, foot="linear"), polar=polar)
    closed = exact.closed_form_upwind(1.8)
    assert abs(exact.value_at(1.8, 0.0, 1) - closed) < 0.01 * closed
    # the linearised step sails around the target "for free" along tangents: far too low
    assert closed - linear.value_at(1.8, 0.0, 1) > 0.04 * closed


def _switch_bound(plan):
    """C + E_GH[V(r, theta', 3 - q)] at every node, by periodic linear interpolation."""
    p = plan.problem
    k, f, w = gauss_hermite_shifts(p.solver.gauss_hermite, p.drift, p.volatility, p.tack_time,
                                   plan.grid.dtheta)
    n = plan.grid.n_theta
    j = np.arange(n)
    other = plan.value[:, ::-1, :]
    e = sum(wm * ((1 - fm) * other[..., (j + km) % n] + fm * other[..., (j + km + 1) % n])
            for km, fm, wm in zip(k, f, w, strict=True))
    return p.tack_time + e


@pytest.mark.parametrize(("sigma", "a"), [(0.1, 0.0), (0.05, 0.1)])
def test_switch_inequality_and_lower_bound(sigma, a):
    plan = solve(PlannerProblem.reference(g=2, volatility=sigma, drift=a))
    v = plan.value[1:]
    assert np.all(v <= _switch_bound(plan)[1:] + 1e-9)
    sw = plan.switch[1:]
    assert sw.any()
    assert np.allclose(v[sw], _switch_bound(plan)[1:][sw], atol=1e-9)
    r = plan.grid.r[1:, None, None]
    assert np.all(v >= (r - plan.grid.r_min) / plan.controls.max_speed - 1e-9)


@pytest.mark.parametrize("sigma", [0.0, 0.1])
def test_mirror_symmetry(sigma):
    a = 0.1
    plus = solve(PlannerProblem.reference(g=2, volatility=sigma, drift=a))
    minus = solve(PlannerProblem.reference(g=2, volatility=sigma, drift=-a))
    n = plus.grid.n_theta
    mirror = (-np.arange(n)) % n  # theta_j -> -theta_j on the periodic grid
    assert np.allclose(plus.value[:, 0, :], minus.value[:, 1, mirror], atol=1e-7, rtol=0)
    assert np.allclose(plus.value[:, 1, :], minus.value[:, 0, mirror], atol=1e-7, rtol=0)
    # a = 0: the symmetry holds within one problem for any sigma
    zero = solve(PlannerProblem.reference(g=2, volatility=sigma))
    assert np.allclose(zero.value[:, 0, :], zero.value[:, 1, mirror], atol=1e-7, rtol=0)


def test_rowwise_sweep_count_does_not_grow_with_g_but_standard_does():
    gauss_seidel = [solve(PlannerProblem.reference(g=g, volatility=0.1, **PUBLISHED_SCHEME))
                    for g in (1, 2, 4)]
    counts = [p.stats.sweeps for p in gauss_seidel]
    assert all(3 <= c <= 7 for c in counts) and max(counts) - min(counts) <= 1, counts
    exact_rows = [solve(PlannerProblem.reference(g=g, volatility=0.1)).stats.sweeps
                  for g in (1, 4)]
    assert max(exact_rows) <= 3
    # both orders converge to the same fixed point
    ref = solve(PlannerProblem.reference(g=4, volatility=0.1, foot="linear"))
    assert np.allclose(ref.value, gauss_seidel[2].value, atol=1e-6)
    standard = [solve(PlannerProblem.reference(g=g, step="standard",
                                                sweep_order="forward")).stats.sweeps
                for g in (1, 2)]
    assert standard[0] >= 10 and standard[1] > 1.5 * standard[0], standard


def test_more_gauss_hermite_points_change_little():
    three = solve(PlannerProblem.reference(g=2, volatility=0.1, drift=0.05))
    five = solve(PlannerProblem.reference(g=2, volatility=0.1, drift=0.05, gauss_hermite=5))
    assert abs(three.value_at(1.8, 0.0, 1) - five.value_at(1.8, 0.0, 1)) < 0.05


def test_threads_do_not_change_the_result():
    one = solve(PlannerProblem.reference(g=2, volatility=0.1, threads=1))
    two = solve(PlannerProblem.reference(g=2, volatility=0.1, threads=2))
    assert np.array_equal(one.value, two.value) and np.array_equal(one.control, two.control)
    assert one.stats.threads == 1


_LOADED = """
import subprocess, sys, os, numpy as np
from sailnav.model.polar import Polar
from sailnav.planner import PUBLISHED_SCHEME, PlannerProblem, solve
p = PlannerProblem.reference(g=2, volatility=0.1)
idle = solve(p)
busy = subprocess.Popen([sys.executable, "-c", "while True: pass"])
try:
    loaded = solve(p)
finally:
    busy.kill()
assert np.array_equal(idle.value, loaded.value)
print(loaded.stats.threading_layer, os.environ.get("OMP_WAIT_POLICY"))
"""


def test_threading_layer_is_passive_and_results_hold_under_load():
    env = {k: v for k, v in os.environ.items()
           if k not in ("NUMBA_THREADING_LAYER", "OMP_WAIT_POLICY")}
    out = subprocess.run([sys.executable, "-c", _LOADED], capture_output=True, text=True,
                         env=env, timeout=300, check=True).stdout.split()
    assert out[0] in ("omp", "workqueue")
    if out[0] == "omp":
        assert out[1] == "PASSIVE"
