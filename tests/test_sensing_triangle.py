"""The wind triangle: the model's apparent wind and the estimator's inverse round-trip."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from sailnav.model.yacht import YachtModel
from sailnav.sensing.triangle import WindTriangle, at_sensor


@pytest.fixture(scope="module")
def triangle() -> WindTriangle:
    return WindTriangle(YachtModel())


def _f(lo: float, hi: float) -> st.SearchStrategy[float]:
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


@given(phi=_f(-1.0, 1.0), psi=_f(-10.0, 10.0), u=_f(-1.0, 8.0), v=_f(-2.0, 2.0),
       p=_f(-0.5, 0.5), r=_f(-0.5, 0.5), speed=_f(0.2, 30.0), alpha=_f(-10.0, 10.0))
def test_true_wind_round_trips_through_the_models_apparent_wind(
        triangle, phi, psi, u, v, p, r, speed, alpha):
    x = np.array([3.0, -7.0, phi, psi, u, v, p, r])
    aw = triangle.apparent(x, np.array([speed, alpha]))
    back = triangle.true_wind_ned(x, aw)
    want = speed * np.array([math.cos(alpha), math.sin(alpha)])
    np.testing.assert_allclose(back, want, rtol=0, atol=1e-9)
    vb, ab = triangle.true_wind(x, aw)
    assert vb == pytest.approx(speed, abs=1e-9)
    assert math.remainder(ab - alpha, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)


def test_head_wind_on_an_upright_boat_reads_speed_plus_boat_speed(triangle):
    # Sail centre of effort at the profile's reference height: k = 1 upright. Heading North,
    # the wind blowing TO the South at 5 m/s, the boat at 2 m/s: a 7 m/s head wind, angle 0.
    x = np.array([0.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0])
    aw = triangle.apparent(x, np.array([5.0, math.pi]))
    assert aw[0] == pytest.approx(7.0, abs=1e-12)
    assert aw[1] == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(triangle.true_wind_ned(x, aw), [-5.0, 0.0], atol=1e-12)


def test_beam_wind_on_a_boat_at_rest_reads_the_true_wind(triangle):
    # Heading East, the wind blowing TO the North, i.e. from the South, over the starboard
    # beam: apparent = true wind, angle -90 deg (negative: from starboard).
    x = np.array([0.0, 0.0, 0.0, math.pi / 2, 0.0, 0.0, 0.0, 0.0])
    aw = triangle.apparent(x, np.array([4.0, 0.0]))
    assert aw[0] == pytest.approx(4.0, abs=1e-12)
    assert aw[1] == pytest.approx(-math.pi / 2, abs=1e-12)
    np.testing.assert_allclose(triangle.true_wind(x, aw), [4.0, 0.0], atol=1e-12)


@pytest.fixture(scope="module")
def masthead() -> WindTriangle:
    return WindTriangle(at_sensor(YachtModel(), 17.0))


def test_a_masthead_unit_on_a_boat_at_rest_reads_the_log_profile_at_its_height(masthead):
    # k = ln(h / h0) / ln(h1 / h0): h = 17 m, h0 = 0.0005 m, h1 = 11.58 m (the boat file).
    k = math.log(17.0 / 0.0005) / math.log(11.58 / 0.0005)
    x = np.zeros(8)
    aw = masthead.apparent(x, np.array([5.0, math.pi]))
    assert aw[0] == pytest.approx(5.0 * k, abs=1e-12)
    assert masthead.position == (0.3, 0.0, -17.0)  # at the mast, x_m = 0.3 m


def test_a_masthead_unit_reads_the_roll_rate_times_its_height(masthead):
    # Upright, at rest, no wind, rolling at p: the masthead moves sideways at -p z = 17 p,
    # so the air comes at it from that side at 17 p m/s.
    x = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.1, 0.0])
    aw = masthead.apparent(x, np.array([0.0, 0.0]))
    assert aw[0] == pytest.approx(1.7, abs=1e-12)


@given(phi=_f(-1.0, 1.0), psi=_f(-10.0, 10.0), u=_f(-1.0, 8.0), v=_f(-2.0, 2.0),
       p=_f(-0.5, 0.5), r=_f(-0.5, 0.5), speed=_f(0.2, 30.0), alpha=_f(-10.0, 10.0))
def test_the_triangle_round_trips_at_the_masthead(masthead, phi, psi, u, v, p, r, speed,
                                                  alpha):
    x = np.array([0.0, 0.0, phi, psi, u, v, p, r])
    back = masthead.true_wind_ned(x, masthead.apparent(x, np.array([speed, alpha])))
    want = speed * np.array([math.cos(alpha), math.sin(alpha)])
    np.testing.assert_allclose(back, want, rtol=0, atol=1e-9)
