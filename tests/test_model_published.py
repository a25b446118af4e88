"""The yacht model against the numbers published by Xiao & Jouffroy (2014)."""

import numpy as np
import pytest

from sailnav.model.vpp import trim
from sailnav.model.yacht import YachtModel

WIND_FROM_NORTH = np.pi  # alpha_tw: the direction the wind blows to


@pytest.fixture(scope="module")
def model():
    return YachtModel()


def test_default_hull_inflow_is_the_keels_speed(model):
    # The authors' code feeds the hull-resistance table the keel's apparent speed.
    assert model.options.hull_inflow == "keel"
    x = np.array([0, 0, 0.3, 0.2, 3.0, 0.4, 0.05, 0.1])
    out = model.evaluate(x, [0.1, 0.5], [6.0, np.pi])
    assert out["hull_speed"] == out["keel_speed"]
    eq28 = model.variant(hull_inflow="hull").evaluate(x, [0.1, 0.5], [6.0, np.pi])
    xh, yh, zh = model.boat.hull.position
    v_ahy = (-x[5] - x[7] * xh + x[6] * zh) / np.cos(x[2])
    assert eq28["hull_speed"] == pytest.approx(np.hypot(-x[4] + x[7] * yh, v_ahy), rel=1e-14)
    assert eq28["hull_flow_angle"] == out["hull_flow_angle"]


def test_steady_heel_and_rudder_at_heading_90(model):
    s = trim(model, 10.0, WIND_FROM_NORTH, np.pi / 2, np.deg2rad(20))
    assert s["success"]
    assert np.rad2deg(s["phi"]) == pytest.approx(16.9194, abs=0.01)
    assert np.rad2deg(s["delta_r"]) == pytest.approx(0.1375, abs=0.0025)


def test_course_60_heading_and_leeway(model):
    # Published: psi_d = 58.7454 deg, leeway 1.2547 deg, the leeway being the hull's flow
    # angle of eq 28 (see docs/model.md, "Published check numbers"): 58.74529 and 1.25471.
    s = trim(model, 10.0, WIND_FROM_NORTH, np.deg2rad(59), np.deg2rad(20), course=np.deg2rad(60),
             leeway="hull")
    assert s["success"]
    assert np.rad2deg(s["psi"]) == pytest.approx(58.7454, abs=0.01)
    assert np.rad2deg(s["leeway"]) == pytest.approx(1.2547, abs=0.01)
    assert np.rad2deg(s["psi"] + s["leeway"]) == pytest.approx(60.0, abs=1e-9)


@pytest.mark.parametrize(("leeway", "psi_deg"), [("body", 58.7860), ("ground", 58.8256)])
def test_course_60_with_the_other_leeway_definitions(model, leeway, psi_deg):
    # The same steady state family, held with a different leeway angle: 0.04-0.08 deg off the
    # published heading. This, not the hull inflow, was the published-course gap.
    s = trim(model, 10.0, WIND_FROM_NORTH, np.deg2rad(59), np.deg2rad(20), course=np.deg2rad(60),
             leeway=leeway)
    assert s["success"]
    assert np.rad2deg(s["psi"]) == pytest.approx(psi_deg, abs=1e-4)


def test_hull_reading_of_eq_28_stays_close(model):
    # Feeding the table the hull's own speed (1 / cos(phi) on its sway part) moves the
    # published figures by less than 3e-4 deg.
    hull = model.variant(hull_inflow="hull")
    a = trim(model, 10.0, WIND_FROM_NORTH, np.pi / 2, np.deg2rad(20))
    b = trim(hull, 10.0, WIND_FROM_NORTH, np.pi / 2, np.deg2rad(20))
    assert 0 < np.rad2deg(a["phi"] - b["phi"]) < 3e-4
    assert np.rad2deg(b["phi"]) == pytest.approx(16.9138, abs=1e-4)


def test_heel_with_sheet_60(model):
    s = trim(model, 10.0, WIND_FROM_NORTH, np.pi / 2, np.deg2rad(60))
    assert 3.0 <= np.rad2deg(s["phi"]) <= 4.0


def test_moving_mass_heel():
    mm = YachtModel(options=None).variant(moving_mass=True)
    s = trim(mm, 10.0, WIND_FROM_NORTH, np.pi / 2, np.deg2rad(20), y_w=-0.0379)
    assert np.rad2deg(s["phi"]) == pytest.approx(16.7991, abs=0.02)


def test_mass_matrix_matches_published_total(model):
    expected = np.array(
        [
            [26870, 0, 0, 0],
            [0, 43330, -13160, -6190],
            [0, -13160, 240190, 2550],
            [0, -6190, 2550, 126410],
        ],
        dtype=float,
    )
    np.testing.assert_allclose(model.M, expected)
