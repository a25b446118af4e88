"""The yacht model against the numbers published by Xiao & Jouffroy (2014)."""

import numpy as np
import pytest

from sailnav.model.vpp import trim
from sailnav.model.yacht import YachtModel

WIND_FROM_NORTH = np.pi  # alpha_tw: the direction the wind blows to


@pytest.fixture(scope="module")
def model():
    return YachtModel()


def test_steady_heel_and_rudder_at_heading_90(model):
    s = trim(model, 10.0, WIND_FROM_NORTH, np.pi / 2, np.deg2rad(20))
    assert s["success"]
    assert np.rad2deg(s["phi"]) == pytest.approx(16.9194, abs=0.02)
    assert np.rad2deg(s["delta_r"]) == pytest.approx(0.1375, abs=0.005)


def test_course_60_heading_and_leeway(model):
    # Published: psi_d = 58.7454 deg, leeway 1.2547 deg. The model as specified gives a
    # leeway 0.04 deg smaller (see docs/model.md, "Published check numbers").
    s = trim(model, 10.0, WIND_FROM_NORTH, np.deg2rad(59), np.deg2rad(20), course=np.deg2rad(60))
    assert s["success"]
    assert np.rad2deg(s["psi"]) == pytest.approx(58.7454, abs=0.05)
    assert np.rad2deg(s["leeway"]) == pytest.approx(1.2547, abs=0.05)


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
