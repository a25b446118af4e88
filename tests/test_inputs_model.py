"""Boat files and ``.pol`` files: every value bounded, every bad file a ConfigError naming it."""

import copy
import math
import re

import numpy as np
import pytest
import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sailnav.errors import ConfigError, load_toml
from sailnav.model.params import load_boat
from sailnav.model.polar import Polar

SHIPPED = load_boat().source
DATA = load_toml(SHIPPED)


def edited(tmp_path, old, new):
    text = open(SHIPPED).read()
    assert re.search(old, text, flags=re.M), old
    p = tmp_path / "boat.toml"
    p.write_text(re.sub(old, new, text, count=1, flags=re.M))
    return p


@pytest.mark.parametrize(("old", "new", "key", "hint"), [
    (r"^resistance_kN = \[0.0, 0.15", "resistance_kN = [0.0, inf", "hull.resistance_kN.1",
     "finite"),
    (r"^roll = 120000.0", "roll = inf", "damping.roll", "finite"),
    (r"^yaw = 50000.0", "yaw = 1e300", "damping.yaw", "less than or equal"),
    (r"^h1 = 11.58", "h1 = 0.0005", "environment.h1", "ln(h1 / h0)"),
    (r"^h1 = 11.58", "h1 = 0.0001", "environment.h1", "above the roughness height"),
    (r"^cl = \[0.0, 0.15", "cl = [0.0, 1e300", "sail.cl.1", "less than or equal to 5"),
    (r"^cd = \[0.10", "cd = [nan", "sail.cd.0", "finite"),
    (r"^m = 25900.0", "m = 1e300", "rigid_body.m", "less than or equal"),
    (r"^rho_water = 1025.0", "rho_water = 1.0", "environment.rho_water", "900"),
    (r"^Y_pdot = 13160.0", "Y_pdot = 1e9", "added_mass", "positive definite"),
    (r"^position = \[0.0, 0.0, -11.58\]", "position = [0.0, 0.0, -1e6]", "sail.position.2",
     "greater than or equal to -100"),
    (r"^name = .*$", 'name = ""', "name", "at least 1"),
])
def test_boat_values_outside_their_range_name_file_and_key(tmp_path, old, new, key, hint):
    p = edited(tmp_path, old, new)
    with pytest.raises(ConfigError) as exc:
        load_boat(p)
    msg = str(exc.value)
    assert str(p) in msg and f"key '{key}'" in msg and hint in msg


def test_tables_of_absurd_size_are_refused(tmp_path):
    data = copy.deepcopy(DATA)
    n = 5000
    data["hull"]["speeds"] = list(np.linspace(0, 6, n))
    data["hull"]["resistance_kN"] = list(np.linspace(0, 27, n))
    p = tmp_path / "boat.toml"
    p.write_text(tomli_w.dumps(data))
    with pytest.raises(ConfigError, match="hull.speeds.*at most 1000"):
        load_boat(p)


_mutations = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.just(1e300),
                       st.just(-1e300), st.integers(-10**30, 10**30), st.text(max_size=4),
                       st.booleans(), st.lists(st.floats(), max_size=4))


def _leaves(d, prefix=()):
    for k, v in d.items():
        if isinstance(v, dict):
            yield from _leaves(v, (*prefix, k))
        else:
            yield (*prefix, k)


LEAVES = sorted(_leaves(DATA))


@settings(max_examples=50, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                  HealthCheck.function_scoped_fixture])
@given(leaf=st.sampled_from(LEAVES), value=_mutations)
def test_fuzzed_boat_file_loads_or_names_file_and_key(tmp_path, leaf, value):
    data = copy.deepcopy(DATA)
    node = data
    for k in leaf[:-1]:
        node = node[k]
    node[leaf[-1]] = value
    p = tmp_path / "fuzz_boat.toml"
    p.write_text(tomli_w.dumps(data))
    try:
        boat = load_boat(p)
    except ConfigError as exc:
        assert str(p) in str(exc) and exc.key
        return
    assert np.all(np.isfinite(boat.mass_matrix()))
    assert np.linalg.eigvalsh(boat.mass_matrix()).min() > 0


# ------------------------------------------------------------------------------ .pol files
GOOD = "TWA\\TWS\t6\t8\n0\t0\t0\n45\t5.1\t6.0\n90\t6.2\t7.1\n180\t4.0\t5.0\n"


def _pol(tmp_path, text, name="p.pol"):
    p = tmp_path / name
    if isinstance(text, bytes):
        p.write_bytes(text)
    else:
        p.write_text(text)
    return p


def test_good_pol_reads(tmp_path):
    pol = Polar.read_pol(_pol(tmp_path, GOOD))
    assert pol.speed.shape == (4, 2)


@pytest.mark.parametrize(("content", "hint"), [
    (b"\x89PNG\r\n\x1a\n\x00\x00\xff\xfe", "not a text file"),
    ("", "empty"),
    ("# only a comment\n", "empty"),
    ("TWA\\TWS\t6\t8\n", "no angle rows"),
    (GOOD.replace("5.1", "nan"), "line 3, column 2"),
    (GOOD.replace("5.1", "inf"), "line 3, column 2"),
    (GOOD.replace("5.1", "-1"), "line 3, column 2"),
    (GOOD.replace("6.2\t7.1", "6.2"), "line 4 has 1 speeds"),
    (GOOD.replace("90\t", "30\t"), "line 4: angles must strictly increase"),
    (GOOD.replace("90\t", "45\t"), "line 4: angles must strictly increase"),
    (GOOD.replace("TWA\\TWS\t6\t8", "TWA\\TWS\t8\t6"), "wind speeds"),
    (GOOD.replace("TWA\\TWS\t6\t8", "TWA\\TWS\tnan\t8"), "line 1, column 2"),
    (GOOD.replace("45\t", "nan\t"), "line 3, column 1"),
    (GOOD.replace("45\t", "abc\t"), "line 3, column 1"),
    (GOOD.replace("180\t", "270\t"), "[0, 180]"),
    (GOOD.replace("5.1", "1e300"), "line 3, column 2"),
    ("TWA\\TWS\t" + "\t".join(str(k + 1) for k in range(2000)) + "\n0" + "\t1" * 2000 + "\n",
     "at most"),
])
def test_bad_pol_files_name_the_file(tmp_path, content, hint):
    p = _pol(tmp_path, content)
    with pytest.raises(ConfigError) as exc:
        Polar.read_pol(p)
    assert str(p) in str(exc.value) and hint in str(exc.value)


def test_pol_directory_is_a_config_error(tmp_path):
    d = tmp_path / "dir.pol"
    d.mkdir()
    with pytest.raises(ConfigError, match="not a file"):
        Polar.read_pol(d)


def test_polar_container_refuses_non_finite_axes():
    with pytest.raises(ConfigError, match="TWA"):
        Polar(np.array([0.0, np.nan, 90.0]), np.array([4.0]), np.ones(3))
    with pytest.raises(ConfigError, match="TWS"):
        Polar(np.array([0.0, 90.0]), np.array([np.nan]), np.ones(2))


@settings(max_examples=50, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(text=st.one_of(st.text(max_size=200), st.binary(max_size=100).map(bytes)),
       cut=st.integers(0, len(GOOD)))
def test_fuzzed_pol_reads_or_names_the_file(tmp_path, text, cut):
    content = text if isinstance(text, bytes) else GOOD[:cut] + text
    p = _pol(tmp_path, content, "fuzz.pol")
    try:
        pol = Polar.read_pol(p)
    except ConfigError as exc:
        assert str(p) in str(exc)
        return
    assert np.all(np.isfinite(pol.speed)) and np.all(pol.speed >= 0)
    assert math.isfinite(pol.tws.max()) and np.all(np.diff(pol.twa_deg) > 0)


def test_boat_path_with_nul_is_a_config_error():
    with pytest.raises(ConfigError, match="key 'boat'"):
        load_boat("bad\x00.toml")


def test_polar_container_refuses_non_numbers():
    with pytest.raises(ConfigError, match="must be numbers"):
        Polar(["a", "b"], [4.0], [1.0, 2.0])


def test_a_boat_name_longer_than_the_file_system_allows_is_bad_input():
    from sailnav.errors import ConfigError
    from sailnav.model.params import load_boat

    with pytest.raises(ConfigError, match="cannot be read"):
        load_boat("9" * 400)
