"""Scenario values that used to pass validation and then fail at run time are refused at load,
naming the file and the key."""

import tomllib

import pytest
import tomli_w

from sailnav.errors import ConfigError
from sailnav.study.commands import scenario_path
from sailnav.study.scenario import load_scenario

SRC = scenario_path("side_wind_deterministic")


@pytest.mark.parametrize(("old", "new", "key"), [
    ("[controller.nmpc]", "[controller.nmpc]\nweights = { x = 1e300 }",
     "controller.nmpc.weights.x"),
    ("[controller.nmpc]", "[controller.nmpc]\ntol = 1e9", "controller.nmpc.tol"),
    ("[controller.nmpc]", "[controller.nmpc]\nhorizon = 51", "controller.nmpc.horizon"),
    ("[controller.nmpc]", "[controller.nmpc]\ndt = inf", "controller.nmpc.dt"),
    ("[goal]", "[goal]\nx = 1e300", "goal.x"),
    ("[start]", "[start]\ny = -2e4", "start.y"),
    ("[start]", "[start]\nheading_deg = 1e300", "start.heading_deg"),
    ("[planner]", "[planner]\ndrift = 1e6", "planner.drift"),
    ("[planner]", "[planner]\nvolatility = inf", "planner.volatility"),
    ("[planner]", "[planner]\ntack_time = 1e300", "planner.tack_time"),
    ("seed = ", "seed = 18446744073709551616\nx_seed = ", "seed"),
])
def test_absurd_values_are_refused_at_load(tmp_path, old, new, key):
    text = SRC.read_text()
    assert old in text
    p = tmp_path / "s.toml"
    text = text.replace(old, new, 1)
    if key == "seed":
        text = text.replace("x_seed = ", "# ", 1)
    for dup in ("x = ", "y = ", "heading_deg = ", "drift = ", "volatility = ", "tack_time = ",
                "tol = ", "horizon = ", "dt = "):
        # drop the file's own value of a key the mutation sets again in the same table
        lines, seen_table, out = text.splitlines(), None, []
        for line in lines:
            if line.startswith("["):
                seen_table = line
            if (new.splitlines()[0] == seen_table and line.startswith(dup)
                    and line not in new.splitlines()):
                continue
            out.append(line)
        text = "\n".join(out) + "\n"
    p.write_text(text)
    with pytest.raises(ConfigError) as exc:
        load_scenario(p)
    assert str(p) in str(exc.value)
    assert f"'{key}'" in str(exc.value), str(exc.value)


def test_a_planner_grid_too_large_for_memory_is_refused_at_load(tmp_path):
    text = SRC.read_text().replace("[planner]", "[planner]\nr_max = 29000.0\ndr = 0.01", 1)
    text = "\n".join(line for line in text.splitlines()
                     if not line.startswith(("r_max = 16", "dr = ")) or "29000" in line
                     or "0.01" in line) + "\n"
    p = tmp_path / "big.toml"
    p.write_text(text)
    with pytest.raises(ConfigError) as exc:
        load_scenario(p)
    msg = str(exc.value)
    assert str(p) in msg and "[planner]" in msg and "max_memory_mb" in msg


@pytest.mark.parametrize("name, changes, named", [
    ("comparison", {"start": {"x": 79.0, "y": 0.0}}, ("goal.x", "start")),
    ("triangle", None, ("mission.waypoints.0", "start")),
])
def test_a_leg_that_starts_inside_its_goal_names_the_keys(tmp_path, name, changes, named):
    doc = tomllib.loads(scenario_path(name).read_text())
    if changes is None:  # the first mark moved onto the start
        doc["mission"]["waypoints"][0].update(x=doc["start"]["x"] - 1.0,
                                              y=doc["start"]["y"])
    else:
        for table, values in changes.items():
            doc[table].update(values)
    p = tmp_path / "inside.toml"
    p.write_text(tomli_w.dumps(doc))
    with pytest.raises(ConfigError) as exc:
        load_scenario(p)
    msg = str(exc.value)
    assert str(p) in msg and "inside the goal radius" in msg
    assert all(n in msg for n in named), msg
