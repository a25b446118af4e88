"""Arrival and missions: a run stops at the first sample inside the radius, waypoints are
taken in order, each leg planned for its own goal; bad [goal] / [mission] keys are named."""

import numpy as np
import pytest

from sailnav.errors import ConfigError
from sailnav.study.closedloop import run
from sailnav.study.commands import scenario_path
from sailnav.study.scenario import load_scenario

SRC = scenario_path("side_wind_deterministic")  # beam reach East at ~3.5-3.9 m/s
LOS = {"controller": {"kind": "los"}}


def _with(tmp_path, old: str, new: str):
    text = SRC.read_text()
    assert old in text
    p = tmp_path / "s.toml"
    p.write_text(text.replace(old, new, 1))
    return p


GOAL = 'y = 120.0\nradius = 3.0\non_arrival = "continue"'


def test_stop_ends_the_run_at_the_first_sample_inside_the_radius(tmp_path):
    sc = load_scenario(_with(tmp_path, GOAL, 'y = 20.0\nradius = 3.0\non_arrival = "stop"'))
    res = run(sc.with_changes(**LOS))
    d = np.hypot(res.data.x.values - 0.0, res.data.y.values - 20.0)
    assert res.status == "arrived"
    assert d[-1] <= 3.0 and np.all(d[:-1] > 3.0)  # the last sample is the first inside
    assert res.metrics["arrived"] == 1.0
    assert res.metrics["arrival_time"] == pytest.approx(res.data.time.values[-1])
    assert res.metrics["elapsed_time"] == res.metrics["arrival_time"]
    assert res.exit_code() == 0


def test_continue_sails_on_after_arrival(tmp_path):
    sc = load_scenario(_with(tmp_path, GOAL, 'y = 20.0\nradius = 3.0\non_arrival = "continue"'))
    res = run(sc.with_changes(duration=10.0, **LOS))
    assert res.status == "completed" and res.data.time.values[-1] == pytest.approx(10.0)
    assert res.metrics["arrived"] == 1.0 and res.metrics["arrival_time"] < 8.0


MISSION = '''[[mission.waypoints]]
x = 0.0
y = {a}
radius = 3.0
[[mission.waypoints]]
x = 0.0
y = {b}
radius = 3.0
on_arrival = "{last}"
'''


def _mission(tmp_path, a: float, b: float, last: str = "stop"):
    text = SRC.read_text()
    i, j = text.index("[goal]"), text.index("[wind]")
    p = tmp_path / "m.toml"
    p.write_text(text[:i] + MISSION.format(a=a, b=b, last=last) + "\n" + text[j:])
    return p


def test_waypoints_are_taken_in_order_and_each_leg_is_planned_for_its_goal(tmp_path):
    sc = load_scenario(_mission(tmp_path, 20.0, 40.0))
    assert [g.on_arrival for g in sc.legs] == ["next", "stop"]
    assert (sc.goal.x, sc.goal.y) == (0.0, 40.0)  # a mission's goal is its last waypoint
    res = run(sc.with_changes(**LOS))
    arrivals = [e for e in res.events if e["kind"] == "arrival"]
    assert [e["leg"] for e in arrivals] == [0, 1]
    assert arrivals[0]["t"] < arrivals[1]["t"]
    assert res.status == "arrived" and res.metrics["legs_completed"] == 2
    legs = res.legs
    assert legs[1]["start_time"] == pytest.approx(legs[0]["arrival_time"])
    leg = res.data.leg.values
    assert np.all(np.diff(leg) >= 0) and set(leg) == {0, 1}
    # leg 1's nominal path starts where the boat arrived at waypoint 0
    nom = res.nominal
    k = np.searchsorted(nom[:, 0], legs[1]["start_time"])
    i = int(np.argmin(np.abs(res.data.time.values - legs[1]["start_time"])))
    assert np.hypot(nom[k, 1] - res.data.x.values[i], nom[k, 2] - res.data.y.values[i]) < 1e-6


def test_a_later_waypoint_passed_first_does_not_count(tmp_path):
    sc = load_scenario(_mission(tmp_path, 40.0, 20.0, last="continue"))
    res = run(sc.with_changes(duration=14.0, **LOS))
    d_second = np.hypot(res.data.x.values, res.data.y.values - 20.0)
    first_pass = res.data.time.values[np.argmax(d_second <= 3.0)]
    assert d_second.min() <= 3.0  # sailed through waypoint 1 on the way to waypoint 0
    assert first_pass < res.legs[0]["arrival_time"]  # ... before reaching waypoint 0
    assert np.isnan(res.legs[1]["arrival_time"])  # that pass did not count
    assert res.metrics["legs_completed"] == 1 and res.metrics["arrived"] == 0.0


@pytest.mark.parametrize(("mission", "key"), [
    (MISSION.format(a=20.0, b=40.0, last="next"), "no next waypoint"),
    (MISSION.format(a=20.0, b=40.0, last="stop").replace('radius = 3.0\n[[', 'radius = 3.0\n'
                                                         'on_arrival = "stop"\n[[', 1),
     "mission.waypoints.0.on_arrival"),
    (MISSION.format(a=20.0, b=40.0, last="stop").replace("y = 20.0", "y = 20.0\nz = 1.0"),
     "mission.waypoints.0.z"),
    ("[mission]\nwaypoints = []\n", "mission.waypoints"),
])
def test_bad_missions_name_the_key(tmp_path, mission, key):
    text = SRC.read_text()
    i, j = text.index("[goal]"), text.index("[wind]")
    p = tmp_path / "bad.toml"
    p.write_text(text[:i] + mission + "\n" + text[j:])
    with pytest.raises(ConfigError) as exc:
        load_scenario(p)
    assert str(p) in str(exc.value) and key in str(exc.value)


def test_a_mission_with_a_different_goal_is_refused(tmp_path):
    text = _mission(tmp_path, 20.0, 40.0).read_text()
    p = tmp_path / "both.toml"
    p.write_text(text.replace("[wind]", "[goal]\nx = 0.0\ny = 90.0\n\n[wind]", 1))
    with pytest.raises(ConfigError, match="either \\[goal\\] or \\[mission\\]"):
        load_scenario(p)


@pytest.mark.parametrize("name", ["windward_leeward", "triangle"])
def test_shipped_missions_validate(name):
    sc = load_scenario(scenario_path(name))
    assert len(sc.legs) >= 2 and sc.legs[-1].on_arrival == "stop"
