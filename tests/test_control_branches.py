"""Scenario-tree branches of the wind: Gauss-Hermite nodes of the direction increment.

Known answers: the moments of ``N(mu, s^2)``, ``E[X^k] = sum_j C(k, j) mu^(k-j) s^j (j-1)!!``
over even ``j``, integrated exactly by M nodes up to order 2M - 1 (and not at 2M).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from sailnav.control.branches import (
    MAX_BRANCHES,
    WindBranches,
    direction_branches,
    speed_branches,
    wind_branches,
)
from sailnav.errors import ConfigError


def normal_moment(k: int, mu: float, s: float) -> float:
    """``E[X^k]`` for ``X ~ N(mu, s^2)`` (closed form)."""
    total = 0.0
    for j in range(0, k + 1, 2):
        dfact = math.prod(range(j - 1, 0, -2)) if j else 1
        total += math.comb(k, j) * mu ** (k - j) * s**j * dfact
    return total


@pytest.mark.parametrize("m", [1, 2, 3, 4, 5, 7])
@pytest.mark.parametrize("a, sigma, tau", [(0.0, math.radians(5), 0.2),
                                           (0.03, math.radians(10), 2.0),
                                           (-0.1, 0.3, 1.5)])
def test_nodes_integrate_the_increment_moments_to_order_2m_minus_1(m, a, sigma, tau):
    br = direction_branches(a, sigma, tau, m)
    mu, s = a * tau, sigma * math.sqrt(tau)
    assert br.weights.shape == br.increments.shape == (m,)
    assert np.all(br.weights > 0)
    for k in range(2 * m):
        exact = normal_moment(k, mu, s)
        quad = float(br.weights @ br.increments**k)
        assert quad == pytest.approx(exact, rel=1e-10, abs=1e-13 * max(1.0, s) ** k), k
    # order 2M is not exact (the rule's stated order is sharp)
    k = 2 * m
    assert abs(float(br.weights @ br.increments**k) - normal_moment(k, mu, s)) > 1e-6 * s**k


def test_one_branch_is_the_mean():
    br = direction_branches(0.02, 0.1, 3.0, 1)
    np.testing.assert_allclose(br.increments, [0.06], rtol=1e-12)
    np.testing.assert_allclose(br.weights, [1.0], rtol=1e-12)


def test_three_nodes_are_the_mean_and_plus_minus_sqrt3_sigma():
    a, sigma, tau = 0.01, 0.2, 0.5
    br = direction_branches(a, sigma, tau, 3)
    s = sigma * math.sqrt(tau)
    np.testing.assert_allclose(br.increments, a * tau + s * np.array([-math.sqrt(3), 0,
                                                                     math.sqrt(3)]))
    np.testing.assert_allclose(br.weights, [1 / 6, 2 / 3, 1 / 6])


@pytest.mark.parametrize("m", [1, 3, 5])
def test_sigma_zero_collapses_every_node_onto_the_drift(m):
    br = direction_branches(0.04, 0.0, 2.5, m)
    np.testing.assert_allclose(br.increments, np.full(m, 0.1), rtol=0, atol=1e-15)
    assert br.weights.sum() == pytest.approx(1.0, rel=1e-14)


def test_the_path_grows_over_tau_then_drifts():
    """Bridge mean ``node t / tau`` up to tau, then ``node + a (t - tau)``."""
    a, sigma, tau = 0.05, 0.2, 0.4
    br = direction_branches(a, sigma, tau, 3)
    t = np.array([0.0, 0.2, 0.4, 0.6, 1.0])
    p = br.path(t)
    assert p.shape == (3, 5)
    np.testing.assert_allclose(p[:, 0], 0.0)
    np.testing.assert_allclose(p[:, 1], br.increments / 2)
    np.testing.assert_allclose(p[:, 2], br.increments)
    np.testing.assert_allclose(p[:, 4], br.increments + a * 0.6)
    # the weighted mean path is the forecast d0 + a t at every time
    np.testing.assert_allclose(br.weights @ p, a * t, atol=1e-15)


def test_speed_branches_and_the_product_tree():
    d = direction_branches(0.0, 0.1, 1.0, 3)
    v = speed_branches(0.5, 2)
    np.testing.assert_allclose(v.offsets, [-0.5, 0.5])
    tree = wind_branches(d, v)
    assert isinstance(tree, WindBranches) and tree.m == 6
    assert tree.weights.sum() == pytest.approx(1.0)
    # the marginals are the factors' rules
    np.testing.assert_allclose(tree.weights @ tree.direction_increments, 0.0, atol=1e-15)
    np.testing.assert_allclose(tree.weights @ tree.direction_increments**2, 0.1**2)
    np.testing.assert_allclose(tree.weights @ tree.speed_offsets**2, 0.25)


def test_winds_over_the_horizon():
    a, sigma, dt, n = 0.05, 0.2, 0.2, 4
    d = direction_branches(a, sigma, dt, 3)
    tree = wind_branches(d, speed_branches(1.0, 3))
    w = tree.winds(speed=4.0, direction_to=np.pi, dt=dt, n=n)
    assert w.shape == (9, n, 2)
    # stage 0 holds the measured wind in every branch (the tree branches after it)
    np.testing.assert_allclose(w[:, 0], np.tile([4.0, np.pi], (9, 1)))
    k = np.arange(n)
    for b in range(9):
        np.testing.assert_allclose(w[b, :, 1], np.pi + d.path(k * dt)[b // 3])
    assert np.all(w[:, :, 0] >= 0.0)
    # a speed below its offset is clipped at zero
    assert tree.winds(speed=0.5, direction_to=0.0, dt=dt, n=n)[:, :, 0].min() == 0.0
    # without speed branches the measured speed is held
    w1 = wind_branches(d).winds(speed=4.0, direction_to=0.0, dt=dt, n=n)
    np.testing.assert_allclose(w1[:, :, 0], 4.0)


@pytest.mark.parametrize("args, key", [((0.0, -0.1, 1.0, 3), "sigma"),
                                       ((0.0, 0.1, 0.0, 3), "tau"),
                                       ((0.0, 0.1, 1.0, 0), "m"),
                                       ((0.0, 0.1, 1.0, MAX_BRANCHES + 1), "m"),
                                       ((float("nan"), 0.1, 1.0, 3), "drift")])
def test_bad_branch_settings_are_config_errors(args, key):
    with pytest.raises(ConfigError) as e:
        direction_branches(*args)
    assert e.value.key == key
