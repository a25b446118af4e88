"""Known answers of the deadline planner (largest probability of arriving within s)."""

from __future__ import annotations

import functools

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from sailnav.errors import ConfigError
from sailnav.planner import (
    DeadlineResult,
    DeadlineSettings,
    PlannerProblem,
    monte_carlo,
    monte_carlo_deadline,
    solve,
    solve_deadline,
)

START = (1.8, 0.0, 1)
V_DET = 59.70  # closed-form deterministic time at r = 1.8, theta = 0 (reference problem)


@functools.lru_cache(maxsize=8)
def _solved(g: int = 1, sigma: float = 0.1, drift: float = 0.0, horizon: float = 80.0
            ) -> DeadlineResult:
    return solve_deadline(PlannerProblem.reference(g=g, volatility=sigma, drift=drift), horizon)


@functools.lru_cache(maxsize=4)
def _plan(g: int = 1, sigma: float = 0.1):
    return solve(PlannerProblem.reference(g=g, volatility=sigma))


def test_w_is_a_probability_non_decreasing_in_s_one_in_target_zero_outside_the_cone():
    res = _solved(1, 0.1, 0.05)
    w = res.value
    assert w.min() >= 0.0 and w.max() <= 1.0
    assert np.all(np.diff(w, axis=0) >= 0.0)
    assert np.all(w[:, 0] == 1.0)                       # row 0: the target boundary
    assert res.value_at(0.05, 1.0, 2, 3.0) == 1.0       # inside the target
    s = res.s[:, None]
    far = (res.grid.r[None, :] - res.problem.target_radius) / res.controls.max_speed > s + 1e-9
    assert far.any() and np.all(w[far] == 0.0)
    assert np.all(w[0, 1:] == 0.0)                      # s = 0 outside the target


def _crossing(res: DeadlineResult) -> float:
    s = np.linspace(40.0, 80.0, 4001)
    return float(s[np.argmax(res.cdf_at(START, s) >= 0.5)])


def test_deterministic_w_is_the_indicator_of_the_closed_form_time_to_first_order():
    coarse, fine = _solved(1, 0.0), _solved(2, 0.0)
    assert coarse.closed_form_upwind(1.8) == pytest.approx(V_DET, abs=0.01)
    e1, e2 = abs(_crossing(coarse) - V_DET), abs(_crossing(fine) - V_DET)
    assert e2 < e1 < 2.0 and e2 < 1.0                   # the front converges to V_det
    for res, band in ((coarse, 8.0), (fine, 6.0)):
        assert res.value_at(*START, V_DET - band) < 0.02
        assert res.value_at(*START, V_DET + band) > 0.98


def test_deterministic_w_matches_the_expected_time_value_away_from_the_front():
    res = _solved(1, 0.0)
    v = _plan(1, 0.0).value
    for s in (20.0, 40.0, 70.0):
        w = res.value_at(res.grid.r[:, None, None], res.grid.theta[None, None, :],
                         np.array([1, 2])[None, :, None], s)
        clear = np.isfinite(v) & (np.abs(v - s) > 10.0)
        assert np.mean(np.abs(w[clear] - (v[clear] <= s))) < 0.01


def test_w_bounds_the_risk_neutral_policys_arrival_cdf():
    res, plan = _solved(1, 0.1), _plan(1, 0.1)
    mc = monte_carlo(plan, START, 2000, np.random.default_rng(3), dt=0.02)
    s = np.array([40.0, 48.0, 54.0, 60.0, 70.0])
    p = mc.cdf(s)
    se = np.sqrt(p * (1 - p) / mc.times.size)
    assert np.all(res.cdf_at(START, s) >= p - 3.0 * se)


def test_deadline_policys_own_monte_carlo_matches_w_and_beats_the_risk_neutral_policy():
    res, plan = _solved(1, 0.1), _plan(1, 0.1)
    neutral = monte_carlo(plan, START, 4000, np.random.default_rng(5), dt=0.02)
    deadline = float(np.median(neutral.times))
    own = monte_carlo_deadline(res, START, deadline, 4000, np.random.default_rng(6), dt=0.02)
    p, w = float(own.cdf(deadline)), float(res.value_at(*START, deadline))
    assert own.value == pytest.approx(w)
    se = np.sqrt(p * (1 - p) / own.times.size)
    # w exceeds the policy's own frequency by the scheme's first-order error (about 0.06 at
    # g = 1, half that at g = 2), beyond which only sampling error remains
    assert p - 3 * se <= w <= p + 0.07 + 3 * se
    assert p > float(neutral.cdf(deadline)) + 0.01


def test_mirror_symmetry():
    a, b = _solved(1, 0.1, 0.05), _solved(1, 0.1, -0.05)
    n = a.grid.n_theta
    mirror = (-np.arange(n)) % n
    np.testing.assert_allclose(a.value[:, :, 0, :], b.value[:, :, 1, mirror], atol=1e-5)
    sym = _solved(1, 0.1)
    np.testing.assert_allclose(sym.value[:, :, 0, :], sym.value[:, :, 1, mirror], atol=1e-5)


def test_policy_for_a_remaining_time_and_layers():
    res = _solved(1, 0.1)
    assert res.layer_for(-5.0) == 1 and res.layer_for(1e9) == res.stats.layers
    assert res.layer_for(10 * res.ds + 1e-12) == 10
    pol = res.policy_at([1.8, 1.0], [0.0, 2.0], [1, 2], [60.0, 30.0])
    assert pol.angle.shape == (2,) and np.all(pol.index >= 0)
    assert np.all((pol.angle > 0) & (pol.angle <= np.pi))


def test_save_and_load_round_trip(tmp_path):
    res = solve_deadline(PlannerProblem.reference(g=1, volatility=0.1).with_changes(r_max=0.6),
                         DeadlineSettings(horizon=15.0, store_every=4))
    assert res.value.shape[0] == len(res.value_layers) < res.control.shape[0]
    back = DeadlineResult.load(res.save(tmp_path / "deadline.nc"))
    np.testing.assert_array_equal(back.value, res.value)
    np.testing.assert_array_equal(back.control, res.control)
    np.testing.assert_array_equal(back.switch, res.switch)
    assert back.settings == res.settings and back.problem == res.problem
    assert back.value_at(0.4, 0.3, 2, 9.0) == res.value_at(0.4, 0.3, 2, 9.0)
    with pytest.raises(ConfigError, match="deadline.nc"):
        DeadlineResult.load(tmp_path / "missing.nc")


def test_figures():
    import matplotlib

    matplotlib.use("Agg")
    res = _solved(1, 0.1)
    mc = monte_carlo(_plan(1, 0.1), START, 50, np.random.default_rng(0), dt=0.05)
    own = monte_carlo_deadline(res, START, 55.0, 50, np.random.default_rng(0), dt=0.05)
    for fig in (res.plot_value([30.0, 55.0]), res.plot_policy(55.0, tack=2),
                res.plot_cdf(START, baseline=mc, own={55.0: own})):
        assert fig.axes


def test_bad_settings_are_refused_before_computing():
    p = PlannerProblem.reference(g=1)
    with pytest.raises(ConfigError, match="ds"):
        solve_deadline(p, DeadlineSettings(horizon=10.0, ds=3.0))    # ds > tack_time
    with pytest.raises(ConfigError, match="horizon"):
        DeadlineSettings.from_mapping({"horizon": -1.0})
    with pytest.raises(ConfigError, match="max_memory_mb"):
        solve_deadline(PlannerProblem.reference(g=1, max_memory_mb=1.0), 80.0)
    with pytest.raises(ConfigError, match="deadline"):
        monte_carlo_deadline(_solved(1, 0.1), START, 500.0, 10, np.random.default_rng(0), 0.1)


@pytest.mark.slow
def test_at_g4_the_deadline_policys_own_frequency_matches_w_within_sampling_error():
    problem = PlannerProblem.reference(g=4, volatility=0.1)
    plan = solve(problem)
    neutral = monte_carlo(plan, START, 4000, np.random.default_rng(2024), dt=0.01)
    deadline = float(np.median(neutral.times))
    res = solve_deadline(problem, deadline)
    own = monte_carlo_deadline(res, START, deadline, 4000, np.random.default_rng(2024), dt=0.01)
    p, w = float(own.cdf(deadline)), float(res.value_at(*START, deadline))
    se = np.sqrt(p * (1 - p) / own.times.size)
    assert abs(p - w) <= 3 * se
    d = (own.times <= deadline).astype(float) - (neutral.times <= deadline)
    assert d.mean() - 1.96 * d.std(ddof=1) / np.sqrt(d.size) > 0.0


@settings(max_examples=6, deadline=None)
@given(sigma=st.floats(0.0, 0.3), drift=st.floats(-0.05, 0.05), tack_time=st.floats(0.5, 4.0))
@example(sigma=0.0078125, drift=0.0, tack_time=3.0)  # one float32 ulp below at a layer
def test_w_stays_a_non_decreasing_probability_for_any_wind_and_tack_time(sigma, drift,
                                                                          tack_time):
    p = PlannerProblem.reference(g=1, volatility=sigma, drift=drift).with_changes(
        r_max=0.6, tack_time=tack_time)
    w = solve_deadline(p, 25.0).value
    assert np.all((w >= 0.0) & (w <= 1.0))
    # Monotone in exact arithmetic; w is stored in float32, so a layer may fall below the
    # previous one by the rounding of its sum of positive-weighted terms (seen: 2.9e-11 on
    # 3.5e-4, about 0.7 ulp). Allowed: 8 float32 ulps of the value.
    tol = 8 * np.finfo(np.float32).eps * np.maximum(w[1:], w[:-1])
    assert np.all(np.diff(w, axis=0) >= -tol)
    assert np.all(w[-1, 1:] > 0.0)          # everything is reachable within 25 s here


def test_hull_controls_of_the_reference_polar():
    from sailnav.planner.deadline import hull_controls
    from sailnav.planner.solver import _controls

    full = _controls(PlannerProblem.reference(g=1), None)
    hull = hull_controls(full)
    assert np.rad2deg(hull.angle).round().tolist() == [40, 45, 52, 60, 70, 80, 90, 100, 110,
                                                       120, 130, 140, 150]
    assert hull.best_vmg() == full.best_vmg()          # close-hauled VMG kept
    res = solve_deadline(PlannerProblem.reference(g=1).with_changes(r_max=0.6),
                         DeadlineSettings(horizon=20.0, hull=False))
    assert res.controls.speed.size == full.speed.size
