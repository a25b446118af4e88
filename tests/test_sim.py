"""Simulation: explicit termination status, never silent NaNs; results save and load."""

import re

import numpy as np

from sailnav.model.yacht import YachtModel
from sailnav.sim.result import SimResult
from sailnav.sim.simulate import Limits, Plant, simulate

MODEL = YachtModel()
X0 = np.array([0, 0, 0, np.pi / 2, 3, 0, 0, 0.0])


def wind(speed, direction_to=np.pi):
    return lambda t: np.column_stack(
        [np.full(np.size(t), speed), np.full(np.size(t), direction_to)]
    )


def test_capsize_ends_with_status():
    plant = Plant(MODEL, wind(40.0), limits=Limits(max_heel_deg=45))
    res = simulate(plant, X0, lambda t, x: [0.0, np.deg2rad(10)], 30.0)
    assert res.status == "capsized"
    assert np.all(np.isfinite(res.x))
    # the final state is the last one within the limits; the message names the violation
    assert abs(np.rad2deg(res.x[-1, 2])) <= 45
    assert re.search(r"\|heel\| = 4[5-9]\.\d* deg > 45 deg at t = ", res.message)
    assert res.t[-1] < 30.0


def test_nonfinite_state_ends_with_status_and_keeps_last_good_state():
    def bad_waves(t):
        out = np.zeros((np.size(t), 4))
        out[np.asarray(t) > 2.0] = np.nan
        return out

    plant = Plant(MODEL, wind(4.0), disturbance=bad_waves)
    res = simulate(plant, X0, lambda t, x: [0.0, 0.5], 10.0)
    assert res.status == "nonfinite"
    assert np.all(np.isfinite(res.x))
    assert 1.9 < res.t[-1] <= 2.2


def test_leaving_domain_ends_with_status():
    plant = Plant(MODEL, wind(4.0), limits=Limits(max_radius=10.0))
    res = simulate(plant, X0, lambda t, x: [0.0, 0.5], 30.0)
    assert res.status == "left_domain"
    assert 9.5 < np.hypot(*res.x[-1, :2]) <= 10.0
    assert "distance from origin" in res.message


def test_result_roundtrip_and_csv(tmp_path):
    plant = Plant(MODEL, wind(4.0))
    res = simulate(plant, X0, lambda t, x: [0.05, 0.5], 4.0)
    res.meta = {"seed": 7}
    nc, csv = res.save(tmp_path / "run")
    back = SimResult.load(nc)
    np.testing.assert_array_equal(back.x, res.x)
    np.testing.assert_array_equal(back.u, res.u)
    assert back.meta == {"seed": 7}
    assert csv.read_text().splitlines()[0].startswith("time,x,y,phi")
    assert not list(tmp_path.glob(".*tmp"))


def test_substep_count_does_not_change_interval_ends():
    """A 0.2 s interval in 4 or 8 sub-steps: same end state to RK4 accuracy."""
    a = Plant(MODEL, wind(4.0), dt=0.05).advance(X0, [0.1, 0.5], 0.0, 0.2)[0]
    b = Plant(MODEL, wind(4.0), dt=0.025).advance(X0, [0.1, 0.5], 0.0, 0.2)[0]
    np.testing.assert_allclose(a, b, atol=2e-6)
