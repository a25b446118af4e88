"""Boat parameter files: the shipped one loads; bad ones give clear errors."""

import re

import pytest

from sailnav.errors import ConfigError
from sailnav.model.params import load_boat

SHIPPED = load_boat().source


def edited(tmp_path, old, new):
    text = open(SHIPPED).read()
    assert re.search(old, text, flags=re.M), old
    p = tmp_path / "boat.toml"
    p.write_text(re.sub(old, new, text, count=1, flags=re.M))
    return p


def test_shipped_boat_loads():
    boat = load_boat()
    assert boat.rigid_body.m == 25900.0
    assert boat.damping.yaw == 50000.0
    assert len(boat.sail.cl) == 37


def test_user_file_loads(tmp_path):
    p = edited(tmp_path, r"^m = 25900.0", "m = 30000.0")
    assert load_boat(p).rigid_body.m == 30000.0


@pytest.mark.parametrize(
    ("old", "new", "key", "hint"),
    [
        (r"^m = 25900.0", "m = -1.0", "rigid_body.m", "greater than 0"),
        (r"^m = 25900.0", 'm = "heavy"', "rigid_body.m", "number"),
        (r"^m = 25900.0.*$", "", "rigid_body.m", "missing"),
        (r"^Ixz = 2180.0", "Ixz = 2180.0\nIyy = 5.0", "rigid_body.Iyy", "unknown key"),
        (r"^area = 170.0", "area = 0.0", "sail.area", "greater than 0"),
        (r"^efficiency = 0.8", "efficiency = 3.0", "rudder.efficiency", "less than or equal"),
        (r"^X_udot = -970.0", "X_udot = 970.0", "added_mass.X_udot", "less than or equal"),
        (r"^max_angle_deg = 60.0", "max_angle_deg = 120.0", "rudder.max_angle_deg", "90"),
    ],
)
def test_bad_values_name_file_key_and_range(tmp_path, old, new, key, hint):
    p = edited(tmp_path, old, new)
    with pytest.raises(ConfigError) as exc:
        load_boat(p)
    msg = str(exc.value)
    assert str(p) in msg
    assert f"'{key}'" in msg
    assert hint in msg


def test_table_length_mismatch(tmp_path):
    p = edited(tmp_path, r"^cl = \[0.0, 0.15, ", "cl = [0.15, ")
    with pytest.raises(ConfigError, match="sail"):
        load_boat(p)


def test_missing_file_and_bad_toml(tmp_path):
    with pytest.raises(ConfigError, match="not found"):
        load_boat(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[rigid_body\nm = 1")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_boat(bad)
