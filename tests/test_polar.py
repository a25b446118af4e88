"""Polars: the .pol format, validation, and the model's own steady-state polar."""

import numpy as np
import pytest

from sailnav.errors import ConfigError
from sailnav.model.polar import KNOT, Polar
from sailnav.model.vpp import compute_polar
from sailnav.model.yacht import YachtModel

MODEL = YachtModel()


@pytest.fixture(scope="module")
def model_polar():
    return compute_polar(MODEL, 4.0)


def test_pol_roundtrip_tab_and_semicolon(tmp_path):
    p = Polar([0, 45, 90, 180], [4.0, 6.0], np.array([[0, 0], [1, 1.5], [2, 2.5], [1.5, 2.0]]))
    for sep in ("\t", ";"):
        path = p.write_pol(tmp_path / "a.pol", sep=sep)
        q = Polar.read_pol(path)
        np.testing.assert_allclose(q.speed, p.speed, atol=1e-4 * KNOT)
        np.testing.assert_allclose(q.tws, p.tws, rtol=1e-5)
    assert path.read_text().startswith("TWA\\TWS")


def test_read_measured_style_pol(tmp_path):
    path = tmp_path / "boat.pol"
    path.write_text("TWA\\TWS;6;8\n0;0;0\n52;5.1;6.0\n90;6.0;7.0\n150;5.0;6.5\n")
    q = Polar.read_pol(path)
    assert q.speed[1, 1] == pytest.approx(6.0 * KNOT)
    assert q.tws[1] == pytest.approx(8 * KNOT)
    twa, spd = q.at_tws(7 * KNOT)
    assert spd[2] == pytest.approx(6.5 * KNOT)


@pytest.mark.parametrize(
    ("content", "match"),
    [
        ("", "empty"),
        ("TWA\\TWS\t6\n90\t5\n45\t4\n", "strictly increase"),
        ("TWA\\TWS\t6\n0\t0\n90\t-1\n", ">= 0"),
        ("foo\t6\n0\t0\n90\t1\n", "first cell"),
        ("TWA\\TWS\t6\t8\n0\t0\n90\t1\t2\n", "line 2"),
    ],
)
def test_bad_pol_files(tmp_path, content, match):
    path = tmp_path / "bad.pol"
    path.write_text(content)
    with pytest.raises(ConfigError, match=match) as exc:
        Polar.read_pol(path)
    assert str(path) in str(exc.value)


def test_model_polar_shape(model_polar):
    twa, spd = model_polar.at_tws(4.0)
    assert np.all(spd[twa < 30] == 0.0)  # no steady forward motion head to wind
    assert spd[twa == 90][0] > 3.0  # beam reach at 4 m/s wind
    assert np.all(spd <= 4.0)  # never faster than the true wind in this model
    vmg, ang = model_polar.best_vmg(4.0)
    assert 40 <= ang <= 65 and vmg > 1.0


def test_model_polar_states_are_steady(model_polar):
    """Plug a polar point back into the model: accelerations vanish, course is the TWA."""
    from sailnav.model.vpp import steady_state

    st = steady_state(MODEL, 4.0, 90.0)
    x = np.array([0, 0, st["phi"], st["psi"], st["u"], st["v"], 0, 0])
    xdot = np.asarray(MODEL.f(x, [st["delta_r"], st["sheet"]], [4.0, np.pi], np.zeros(4)))
    assert np.max(np.abs(xdot.ravel()[4:])) < 1e-8
    course = np.arctan2(xdot[1, 0], xdot[0, 0])
    assert np.rad2deg(course) == pytest.approx(90.0, abs=1e-6)
    assert st["speed"] == pytest.approx(model_polar.speed_at(90.0, 4.0), rel=1e-6)


@pytest.mark.parametrize("tws", [2.5, 3.0, 5.0])
def test_model_polar_has_no_hole_where_its_neighbours_sail(tws):
    """A steady state exists on both sides of every reaching angle: the polar has no isolated
    0 there (a warm start that fails is solved again from the cold guess). At 2.5 m/s the
    warm-started continuation alone failed at 60 deg, at 3.0 m/s at 65 and 90 deg."""
    pol = compute_polar(MODEL, tws)
    spd = pol.speed[:, 0]
    inner = spd[1:-1]
    assert not np.any((inner == 0.0) & (spd[:-2] > 0.0) & (spd[2:] > 0.0))
    # the points themselves are steady states, found again from a cold start
    from sailnav.model.vpp import steady_state

    for ang in (60.0, 65.0, 90.0):
        st = steady_state(MODEL, tws, ang)
        if st["success"]:
            assert pol.speed_at(ang, tws) >= st["speed"] - 1e-6


def test_model_polar_is_never_slower_than_a_cold_solve_at_light_air():
    """The polar keeps the faster of the continuation's and a cold start's steady state: at
    2 m/s the continuation settles on a slow branch (0.17-0.33 m/s at 55-75 deg) that a cold
    start beats wherever it converges."""
    from sailnav.model.vpp import steady_state

    pol = compute_polar(MODEL, 2.0)
    for ang in (55.0, 70.0, 75.0, 85.0):
        st = steady_state(MODEL, 2.0, ang)
        assert st["success"]
        assert pol.speed_at(ang, 2.0) == pytest.approx(st["speed"], abs=1e-6)
