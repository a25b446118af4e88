"""Wind and wave tables: every value bounded, reported by file and `wind.`/`waves.` key."""

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sailnav.errors import ConfigError
from sailnav.wind.spec import parse_wave_spec, parse_wind_spec

TINY = Path(__file__).parent / "data" / "tiny_scenario.toml"


@pytest.mark.parametrize(("speed", "hint"), [(0.0, "greater than 0"),
                                             (1e9, "less than or equal to 40")])
def test_scenario_wind_speed_is_reported_by_file_and_wind_speed(tmp_path, speed, hint):
    from sailnav.study.scenario import load_scenario

    p = tmp_path / "case.toml"
    p.write_text(TINY.read_text().replace("speed = 4.0", f"speed = {speed!r}"))
    with pytest.raises(ConfigError) as err:
        load_scenario(p)
    assert err.value.key == "wind.speed"
    assert str(p) in str(err.value) and hint in str(err.value)


@pytest.mark.parametrize(("table", "key"), [
    ({"kind": "constant", "speed": 1e9, "from_deg": 0.0}, "wind.speed"),
    ({"kind": "constant", "speed": 4.0, "from_deg": 1e300}, "wind.from_deg"),
    ({"kind": "constant", "speed": 4.0, "from_deg": 0.0, "grid_dt": 1e-9}, "wind.grid_dt"),
    ({"kind": "sde", "speed": 4.0, "from_deg": 0.0, "drift": 1e300}, "wind.drift"),
    ({"kind": "sde", "speed": 4.0, "from_deg": 0.0, "sigma": 1e6}, "wind.sigma"),
    ({"kind": "constant", "speed": 4.0, "from_deg": 0.0,
      "gusts": {"intensity": 50.0, "correlation_time": 3.0}}, "wind.gusts.intensity"),
    ({"kind": "constant", "speed": 4.0, "from_deg": 0.0,
      "gusts": {"intensity": 0.1, "correlation_time": 1e300}}, "wind.gusts.correlation_time"),
    ({"kind": "shift", "speed": 4.0, "from_deg_start": 0.0, "from_deg_end": 10.0,
      "shift_duration": 1e300}, "wind.shift_duration"),
    ({"kind": "shift", "speed": 4.0, "from_deg_start": 0.0, "from_deg_end": 10.0,
      "shift_duration": 5.0, "t_start": 1e300}, "wind.t_start"),
    ({"kind": "shift", "speed": 4.0, "from_deg_start": 0.0, "from_deg_end": 10.0,
      "shift_duration": 5.0, "correlation_time": 1e300}, "wind.correlation_time"),
])
def test_huge_wind_values_name_the_key(table, key):
    with pytest.raises(ConfigError) as err:
        parse_wind_spec(table, "case.toml")
    assert err.value.key == key and "case.toml" in str(err.value)


@pytest.mark.parametrize(("table", "key", "hint"), [
    ({"fractions": [0.1, 0.1, 1e6, 1.0]}, "waves.fractions", "<= 10"),
    ({"nominal": [1e300, 1.0, 1.0, 1.0]}, "waves.nominal", "<= 1e+07"),
    ({"band_hz": [0.1, 1e6]}, "waves.band_hz.1", "less than or equal to 5"),
    ({"n_components": 10**9}, "waves.n_components", "less than or equal to 10000"),
    ({"sail": {"sail_area": 1e300}}, "waves.sail.sail_area", "less than or equal"),
    ({"sail": {"wind_speed": 1e9}}, "waves.sail.wind_speed", "less than or equal to 40"),
])
def test_wave_values_are_bounded(table, key, hint):
    with pytest.raises(ConfigError) as err:
        parse_wave_spec(table, "case.toml")
    assert err.value.key == key and hint in str(err.value)


_values = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**30, 10**30),
                    st.text(max_size=4), st.none(), st.booleans(),
                    st.lists(st.floats(), max_size=5))
_wind_keys = st.sampled_from(["speed", "from_deg", "drift", "sigma", "grid_dt", "gusts",
                              "kind", "from_deg_start", "from_deg_end", "t_start",
                              "shift_duration", "correlation_time", "shape"])


@settings(max_examples=50, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(kind=st.sampled_from(["constant", "sde", "shift"]), key=_wind_keys, value=_values)
def test_fuzzed_wind_table_builds_or_names_the_key(kind, key, value):
    table = {"kind": kind, "speed": 4.0}
    table.update({"constant": {"from_deg": 0.0}, "sde": {"from_deg": 0.0},
                  "shift": {"from_deg_start": 0.0, "from_deg_end": 20.0,
                            "shift_duration": 5.0}}[kind])
    table[key] = value
    try:
        spec = parse_wind_spec(table, "fuzz.toml")
    except ConfigError as exc:
        assert "fuzz.toml" in str(exc) and exc.key and exc.key.startswith("wind")
        return
    w = spec.build(np.random.default_rng(0), 10.0).at(np.linspace(0.0, 10.0, 11))
    assert np.all(np.isfinite(w.speed)) and np.all(np.isfinite(w.direction_to))
    assert math.isfinite(spec.speed) and 0 < spec.speed <= 40
