"""Planner settings: the reference preset, validation of bad input, TOML files."""

from pathlib import Path

import numpy as np
import pytest

from sailnav.errors import ConfigError
from sailnav.model.polar import Polar
from sailnav.planner import ControlSet, Grid, PlannerProblem, load_polar, solve


def test_reference_preset_matches_the_authors_setting():
    p = PlannerProblem.reference(g=4)
    assert (p.target_radius, p.r_max, p.tack_time) == (0.1, 2.0, 2.0)
    assert p.polar.max_speed == 0.05 and p.grid.dr == pytest.approx(0.005)
    g = Grid.from_spacing(p.target_radius, p.r_max, p.grid.dr, p.grid.dtheta)
    assert g.n_r == 381 and g.n_theta == 503
    assert g.r[0] == pytest.approx(0.1) and g.r[-1] == pytest.approx(2.0)
    assert g.n_theta * g.dtheta == pytest.approx(2 * np.pi)
    c = ControlSet.from_polar(load_polar("sun_odyssey_40_8kn"), None, "table", 0.05)
    assert c.angle.size == 23 and c.max_speed == pytest.approx(0.05)  # 24 angles, TWA 0 dropped
    vmg, ang = c.best_vmg()
    assert vmg == pytest.approx(5.0 * 0.05 / 6.5 * np.cos(np.deg2rad(40.0)))
    assert np.rad2deg(ang) == pytest.approx(40.0)


def test_uniform_controls_interpolate_the_table():
    c = ControlSet.from_polar(load_polar("sun_odyssey_40_8kn"), None, 49, 0.05)
    assert c.angle.size == 48  # u = 0 has zero speed
    assert np.allclose(np.diff(c.angle), np.pi / 48)
    assert c.speed_at(np.deg2rad(85.0)) == pytest.approx(0.05)


@pytest.mark.parametrize(("changes", "key"), [
    ({"volatility": -0.1}, "volatility"),
    ({"target_radius": 2.0}, "target_radius"),
    ({"target_radius": 3.0}, "target_radius"),
    ({"grid": {"dr": 0.06}}, "grid.dr"),
    ({"tack_time": 0.0}, "tack_time"),
    ({"grid": {"dtheta": 1.0}}, "grid.dtheta"),
    ({"grid": {"controls": 2}}, "controls"),
    ({"solver": {"step": "fast"}}, "solver.step"),
    ({"solver": {"gauss_hermite": 0}}, "solver.gauss_hermite"),
    ({"solver": {"threads": 0}}, "threads"),
])
def test_bad_settings_raise_config_error_naming_the_key(changes, key):
    with pytest.raises(ConfigError) as err:
        PlannerProblem.reference(g=1).with_changes(**changes)
    assert key.split(".")[-1] in str(err.value)


def test_coarse_grid_error_names_the_allowed_range():
    with pytest.raises(ConfigError, match=r"too coarse to resolve the target.*\(0, 0\.05\]"):
        PlannerProblem.reference(g=1).with_changes(grid={"dr": 0.08})


def test_unknown_keys_are_rejected():
    data = PlannerProblem.reference(g=1).model_dump()
    data["grid"]["d_r"] = 0.01
    with pytest.raises(ConfigError, match="grid.d_r.*unknown key"):
        PlannerProblem.from_mapping(data)


def test_bad_polars_fail_before_any_computation(tmp_path):
    empty = tmp_path / "empty.pol"
    empty.write_text("# nothing\n")
    with pytest.raises(ConfigError, match="empty"):
        solve(PlannerProblem.reference(g=1).with_changes(polar={"source": str(empty)}))
    with pytest.raises(ConfigError, match="strictly increase"):
        Polar(np.array([0.0, 40.0, 30.0]), np.array([4.0]), np.array([0.0, 1.0, 1.0]))
    zero = Polar(np.array([0.0, 90.0, 180.0]), np.array([4.0]), np.zeros(3))
    with pytest.raises(ConfigError, match="no positive speed"):
        solve(PlannerProblem.reference(g=1), polar=zero)
    with pytest.raises(ConfigError, match="polar.source"):
        solve(PlannerProblem.reference(g=1).with_changes(polar={"source": "no_such_table"}))
    two = Polar(np.array([0.0, 90.0, 180.0]), np.array([2.0, 6.0]), np.ones((3, 2)))
    with pytest.raises(ConfigError, match="polar.wind_speed"):
        solve(PlannerProblem.reference(g=1).with_changes(polar={"max_speed": None}), polar=two)


def test_toml_file_with_relative_polar(tmp_path: Path):
    load_polar("sun_odyssey_40_8kn").write_pol(tmp_path / "boat.pol")
    f = tmp_path / "scenario.toml"
    f.write_text("""
[planner]
target_radius = 2.0
r_max = 40.0
tack_time = 5.0
volatility = 0.02
[planner.polar]
source = "boat.pol"
wind_speed = 4.0
[planner.grid]
dr = 0.5
dtheta = 0.05
""")
    p = PlannerProblem.from_toml(f)
    assert Path(p.polar.source) == tmp_path / "boat.pol"
    assert p.solver.step == "rowwise" and p.volatility == 0.02
    bad = tmp_path / "bad.toml"
    bad.write_text("[planner]\ntarget_radius = 2.0\nr_max = 40.0\ntack_time = 5.0\n"
                   "tack_tme = 3\n[planner.grid]\ndr = 0.5\ndtheta = 0.05\n")
    with pytest.raises(ConfigError, match=r"bad\.toml \[planner\]: key 'tack_tme': unknown key"):
        PlannerProblem.from_toml(bad)


def test_given_polar_source_needs_the_polar_passed():
    problem = PlannerProblem.reference(g=1).with_changes(polar={"source": "given"})
    with pytest.raises(ConfigError, match="polar.source"):
        solve(problem)
