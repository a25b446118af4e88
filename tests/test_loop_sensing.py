"""Sensing in the closed loop: the controller gets the estimate, the plant keeps the truth."""

import numpy as np
import pytest

from sailnav.errors import ConfigError
from sailnav.study.closedloop import run
from sailnav.study.commands import scenario_path
from sailnav.study.scenario import load_scenario

SRC = scenario_path("side_wind_deterministic")


def _file(tmp_path, extra: str):
    p = tmp_path / "s.toml"
    p.write_text(SRC.read_text() + "\n" + extra)
    return p


def test_perfect_sensing_hands_the_controller_the_true_state():
    res = run(load_scenario(SRC).with_changes(duration=1.0, controller={"kind": "los"}))
    for name in ("x", "y", "psi", "u"):
        np.testing.assert_array_equal(res.data[f"est_{name}"].values[:-1],
                                      res.data[name].values[:-1])


def test_realistic_sensing_estimates_and_paired_runs_share_the_noise(tmp_path):
    sc = load_scenario(_file(tmp_path, '[sensing]\npreset = "realistic"\n')).with_changes(
        duration=4.0, controller={"kind": "los"})
    a, b = run(sc, 2), run(sc, 2)
    err = np.hypot(a.data.est_x.values[:-1] - a.data.x.values[:-1],
                   a.data.est_y.values[:-1] - a.data.y.values[:-1])
    assert err.max() > 0.0 and err.max() < 20.0  # GNSS-sized errors, not garbage
    np.testing.assert_array_equal(a.data.est_x.values, b.data.est_x.values)
    assert a.status == "completed"
    assert np.all(np.isfinite(a.data.wind_direction_measured.values[:-1]))


def test_wind_noise_on_the_true_wind_and_sensing_do_not_stack(tmp_path):
    with pytest.raises(ConfigError) as exc:
        load_scenario(_file(tmp_path, '[measurement]\nwind_speed_noise = 0.1\n'
                                      '[sensing]\npreset = "realistic"\n'))
    assert "measurement" in str(exc.value)


def test_bad_sensing_keys_name_the_key(tmp_path):
    with pytest.raises(ConfigError) as exc:
        load_scenario(_file(tmp_path, "[sensing.gnss]\nsd = -1.0\n"))
    assert "'sensing.gnss.sd'" in str(exc.value)
