"""Scenario values that used to pass validation and then fail at run time are refused at load,
naming the file and the key."""

import pytest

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
