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


def with_model_table(tmp_path, body):
    text = open(SHIPPED).read()
    p = tmp_path / "boat.toml"
    p.write_text(text[:text.index("\n[model]")] + "\n[model]\n" + body + "\n")
    return p


def test_shipped_boat_has_default_model_options():
    from sailnav.model.options import ModelOptions

    assert load_boat().model_options() == ModelOptions()


def test_model_table_sets_the_options_of_every_consumer(tmp_path):
    from sailnav.model.yacht import YachtModel

    p = with_model_table(tmp_path, 'hull_inflow = "hull"\neps_speed = 0.1\ntables = "bspline"')
    boat = load_boat(p)
    model = YachtModel(boat)
    assert model.options.hull_inflow == "hull"
    assert model.options.tables == "bspline"
    assert model.options.smooth is False
    # the NMPC's variant keeps the file's inflow and widths; tables and smoothing are its own
    nmpc = model.smooth_variant.options
    assert (nmpc.hull_inflow, nmpc.eps_speed, nmpc.tables, nmpc.smooth) == \
        ("hull", 0.1, "bspline", True)
    p2 = with_model_table(tmp_path, 'tables = "pchip"\nsmooth = false')
    assert YachtModel(load_boat(p2)).smooth_variant.options.tables == "bspline"


@pytest.mark.parametrize(("body", "key", "hint"), [
    ('hull_inflow = "deck"', "model.hull_inflow", "'keel' or 'hull'"),
    ('hullinflow = "keel"', "model.hullinflow", "unknown key"),
    ("eps_angle = 0.0", "model.eps_angle", "greater than 0"),
    ("eps_rate = 5.0", "model.eps_rate", "less than or equal to 1"),
    ("eps_speed = nan", "model.eps_speed", "finite"),
    ('tables = "linear"', "model.tables", "'pchip' or 'bspline'"),
    ("smooth = 1.5", "model.smooth", "boolean"),
    ("log_profile = false", "model", "environment.log_profile"),
])
def test_bad_model_table_names_the_key(tmp_path, body, key, hint):
    p = with_model_table(tmp_path, body)
    with pytest.raises(ConfigError) as exc:
        load_boat(p)
    msg = str(exc.value)
    assert str(p) in msg and f"'{key}'" in msg and hint in msg


def test_model_options_spec_layers_over_the_boat_file(tmp_path):
    from sailnav.errors import validate_mapping
    from sailnav.model.options import ModelOptionsSpec

    boat = load_boat(with_model_table(tmp_path, 'hull_inflow = "hull"\nmoving_mass = true'))
    spec = validate_mapping(ModelOptionsSpec, {"moving_mass": False, "log_profile": False},
                            "scenario.toml [model]")
    opts = spec.apply(boat.model_options())
    assert (opts.hull_inflow, opts.moving_mass, opts.log_profile) == ("hull", False, False)
    assert spec.overrides() == {"moving_mass": False, "log_profile": False}
    with pytest.raises(ConfigError, match="'hull_inflow'"):
        validate_mapping(ModelOptionsSpec, {"hull_inflow": 1}, "scenario.toml [model]")
