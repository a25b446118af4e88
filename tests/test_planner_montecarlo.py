"""Point-mass Monte Carlo of the feedback policy against the value function."""

import dataclasses

import numpy as np
import pytest

from sailnav.errors import ConfigError
from sailnav.planner import PlannerProblem, monte_carlo, solve


@pytest.fixture(scope="module")
def plans():
    return {(s, a): solve(PlannerProblem.reference(g=4, volatility=s, drift=a))
            for s, a in [(0.0, 0.0), (0.1, 0.0), (0.05, 0.1), (0.05, -0.1)]}


@pytest.mark.parametrize(("sigma", "a", "start"), [
    (0.1, 0.0, (1.8, 0.0, 1)),
    (0.05, 0.1, (1.8, 0.0, 1)),     # a != 0: the drift sign must agree with the solver's
    (0.05, -0.1, (1.93, 0.39, 2)),
])
def test_sample_mean_agrees_with_value(plans, sigma, a, start):
    plan = plans[(sigma, a)]
    mc = monte_carlo(plan, start, 1000, np.random.default_rng(7), dt=0.01)
    assert mc.arrived.all()
    assert mc.value == pytest.approx(plan.value_at(*start))
    assert abs(mc.mean / mc.value - 1.0) < 0.01, (mc.mean, mc.value, mc.std_error)


def test_wrong_drift_sign_would_be_detected(plans):
    """Simulating the +a plan's policy in a -a world is far off: the check has teeth."""
    plus = plans[(0.05, 0.1)]
    minus = plans[(0.05, -0.1)]
    wrong = dataclasses.replace(plus, problem=minus.problem)
    mc = monte_carlo(wrong, (1.8, 0.0, 1), 300, np.random.default_rng(3), dt=0.01)
    assert abs(mc.mean / plus.value_at(1.8, 0.0, 1) - 1.0) > 0.05


def test_deterministic_path_matches_value(plans):
    plan = plans[(0.0, 0.0)]
    mc = monte_carlo(plan, (1.8, 0.0, 1), 3, np.random.default_rng(0), dt=0.01)
    assert np.ptp(mc.times) == 0.0 and mc.switches[0] == 1
    assert mc.times[0] == pytest.approx(plan.value_at(1.8, 0.0, 1), rel=0.01)


def test_seeded_reproducible_and_independent_of_threads(plans):
    plan = plans[(0.1, 0.0)]
    a = monte_carlo(plan, (1.0, 0.5, 2), 64, np.random.default_rng(11), dt=0.02, threads=1)
    b = monte_carlo(plan, (1.0, 0.5, 2), 64, np.random.default_rng(11), dt=0.02, threads=2)
    c = monte_carlo(plan, (1.0, 0.5, 2), 64, np.random.default_rng(12), dt=0.02)
    assert np.array_equal(a.times, b.times) and not np.array_equal(a.times, c.times)


def test_recorded_paths_ecdf_and_limits(plans):
    plan = plans[(0.1, 0.0)]
    mc = monte_carlo(plan, (1.8, 0.0, 1), 200, np.random.default_rng(5), dt=0.01, record=2)
    t, p = mc.ecdf()
    assert np.all(np.diff(t) >= 0) and p[-1] == 1.0
    assert mc.cdf(t[99]) == pytest.approx(0.5)
    path = mc.paths[0]
    assert path[0, 1] == 1.8 and path[-1, 1] == pytest.approx(plan.grid.r_min)
    assert path[-1, 0] == pytest.approx(mc.times[0])
    assert set(np.unique(path[:, 3])) <= {1.0, 2.0}
    short = monte_carlo(plan, (1.8, 0.0, 1), 4, np.random.default_rng(5), dt=0.01, t_max=5.0)
    assert not short.arrived.any() and np.isinf(short.mean)
    with pytest.raises(ConfigError, match="start"):
        monte_carlo(plan, (3.0, 0.0, 1), 4, np.random.default_rng(5), dt=0.01)
    with pytest.raises(ConfigError, match="rule"):
        monte_carlo(plan, (1.0, 0.0, 1), 4, np.random.default_rng(5), dt=0.01, rule="vote")
