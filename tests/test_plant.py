"""A plant different from the controller's model: another boat or perturbed parameters, drawn
per seed from the run's seed so that paired controllers meet the same boat."""

import numpy as np
import pytest

from sailnav.errors import ConfigError
from sailnav.study.closedloop import run
from sailnav.study.commands import scenario_path
from sailnav.study.scenario import load_scenario

SRC = scenario_path("side_wind_deterministic")
FAST = {"duration": 2.0, "controller": {"kind": "los"}}


def _file(tmp_path, extra: str):
    p = tmp_path / "s.toml"
    p.write_text(SRC.read_text() + "\n" + extra)
    return p


@pytest.fixture(scope="module")
def nominal():
    return run(load_scenario(SRC).with_changes(**FAST))


def test_factor_one_is_bit_identical_to_the_nominal_run(tmp_path, nominal):
    sc = load_scenario(_file(tmp_path, "[plant.perturb]\nmass = 1.0\nsail_lift = 1.0\n"))
    res = run(sc.with_changes(**FAST))
    for v in ("x", "y", "phi", "psi", "u", "delta_r"):
        np.testing.assert_array_equal(res.data[v].values, nominal.data[v].values)
    assert res.plant["factors"]["mass"] == 1.0


def test_drawn_factors_reproduce_are_shared_by_controllers_and_change_the_plant(tmp_path,
                                                                               nominal):
    sc = load_scenario(_file(tmp_path, '[plant.perturb]\nhull_resistance = { dist = "uniform",'
                                       ' half_width = 0.2 }\n')).with_changes(**FAST)
    a, b = run(sc, 3), run(sc, 3)
    other = run(sc.with_changes(controller={"kind": "baseline", "nmpc": {"jit": False}}), 3)
    c = run(sc, 4)
    fa = a.plant["factors"]["hull_resistance"]
    assert fa == b.plant["factors"]["hull_resistance"] == \
        other.plant["factors"]["hull_resistance"]
    assert fa != c.plant["factors"]["hull_resistance"]
    assert 0.8 <= fa <= 1.2 and a.metrics["plant_hull_resistance"] == fa
    np.testing.assert_array_equal(a.data.u.values, b.data.u.values)
    # the controller keeps the nominal boat, the plant does not: same inputs at t = 0, other
    # speeds after
    same = sc.with_changes(plant={"perturb": {"hull_resistance": 1.0}})
    assert not np.array_equal(a.data.u.values, run(same, 3).data.u.values)


def test_a_non_physical_perturbation_is_refused_at_load_naming_the_key(tmp_path):
    with pytest.raises(ConfigError) as exc:
        load_scenario(_file(tmp_path, "[plant.perturb]\nmass = 0.0\n"))
    assert "'plant.perturb.mass'" in str(exc.value)


def test_plant_boat_is_read_from_the_scenario_folder_and_checked(tmp_path):
    with pytest.raises(ConfigError) as exc:
        load_scenario(_file(tmp_path, '[plant]\nboat = "other.toml"\n'))
    assert "'plant.boat'" in str(exc.value) and str(tmp_path / "other.toml") in str(exc.value)


def test_scenario_model_options_reach_plant_and_controller(tmp_path):
    sc = load_scenario(_file(tmp_path, '[model]\nhull_inflow = "hull"\n'))
    from sailnav.study import cache

    assert cache.nominal_model(sc).options.hull_inflow == "hull"
    model, _ = cache.plant(sc, np.random.default_rng(0))
    assert model.options.hull_inflow == "hull"
    assert cache.nominal_model(load_scenario(SRC)).options.hull_inflow == "keel"
