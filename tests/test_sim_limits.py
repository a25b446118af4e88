"""A diverging simulation stops where the divergence starts, at the last valid state."""

import numpy as np
import pytest

from sailnav.model.yacht import YachtModel
from sailnav.sim.simulate import Limits, Plant, Status, simulate
from sailnav.wind.waves import Waves

MODEL = YachtModel()
X0 = np.array([0, 0, 0, np.pi / 2, 3, 0, 0, 0.0])


def wind(t):
    return np.column_stack([np.full(np.size(t), 4.0), np.full(np.size(t), np.pi)])


@pytest.mark.parametrize("amplitude", [1e7, 1e9])
def test_huge_waves_stop_at_the_last_physically_valid_state(amplitude):
    waves = Waves([amplitude] * 4, (10, 10, 10, 10), rng=np.random.default_rng(0))
    res = simulate(Plant(MODEL, wind, disturbance=waves), X0, lambda t, x: [0.0, 0.5], 20.0)
    assert res.status != "completed"
    assert "diverged" in res.message and "at t = " in res.message
    xe = res.x[-1]
    assert np.all(np.isfinite(res.x))
    assert np.hypot(*xe[:2]) < 10.0                    # not 1.7e7 m
    assert abs(np.rad2deg(xe[2])) <= 60.0              # not 8e8 deg
    assert np.hypot(xe[4], xe[5]) <= 25.0
    assert len(res.t) == len(res.x) == len(res.u) + 1
    assert np.all(np.diff(res.t) > 0)


def test_every_accepted_state_is_within_the_limits():
    waves = Waves([1e5] * 4, (10, 10, 10, 10), rng=np.random.default_rng(0))
    lim = Limits()
    res = simulate(Plant(MODEL, wind, disturbance=waves, limits=lim), X0,
                   lambda t, x: [0.0, 0.5], 20.0)
    assert res.status == "left_domain" and "speed" in res.message
    assert all(lim.check(x)[0] is None for x in res.x)


def test_limits_refuse_non_finite_bounds():
    for bad in ({"max_radius": np.inf}, {"max_speed": np.nan}, {"max_rate_deg_s": 0.0}):
        with pytest.raises(ValueError):
            Limits(**bad)


def test_rate_bound_reports_divergence():
    x = X0.copy()
    x[6] = np.deg2rad(1000.0)
    status, msg = Limits().check(x)
    assert status is Status.LEFT_DOMAIN and "diverged" in msg


def test_loading_something_that_is_not_a_simulation_is_a_config_error(tmp_path):
    from sailnav.errors import ConfigError
    from sailnav.sim.result import SimResult

    bad = tmp_path / "simulation.nc"
    bad.write_bytes(b"not netcdf at all")
    for path in (bad, tmp_path, tmp_path / "missing.nc"):
        with pytest.raises(ConfigError, match=str(path)):
            SimResult.load(path)
