"""planner.at_end: what the controller tracks when the rolled-out reference runs out.

Known answers: with ``"hold"`` (the default) nothing is re-planned; with ``"replan"`` the
first replan happens at the first control step whose horizon reaches past the reference's
end, the new reference starts at the boat (perfect sensing: its true position), replans are
at least ``replan_interval`` apart and none happens after arrival; ``at_end`` with an online
planner, or a non-positive interval, is a ConfigError naming the key.
"""

import numpy as np
import pytest

from sailnav.errors import ConfigError
from sailnav.study import cache
from sailnav.study.closedloop import run
from sailnav.study.commands import scenario_path
from sailnav.study.scenario import load_scenario

# The comparison case: the rolled-out plan reaches the goal's disc about 25 s in, the boat
# (slower than the plan's polar in the turning wind) about 40 s in.
SRC = scenario_path("comparison")
LOS = {"kind": "los"}  # a cheap controller: the rule is the loop's, not the controller's


def _scenario(duration=40.0, **planner):
    return load_scenario(SRC).with_changes(duration=duration, goal={"on_arrival": "stop"},
                                           controller=LOS, planner=planner)


@pytest.fixture(scope="module")
def held():
    """The case with the reference held, 60 s (the LoS boat passes the goal 55 s in)."""
    return run(_scenario(60.0), 3)


@pytest.fixture(scope="module")
def replanned():
    sc = _scenario(at_end="replan", replan_interval=2.0)
    return sc, run(sc, 3)


def test_hold_never_replans(held):
    assert held.metrics["n_replans"] == 0
    assert not any(e["kind"] == "replan" for e in held.events)


def test_first_replan_is_where_the_horizon_passes_the_reference_end(replanned, held):
    sc, res = replanned
    times = [e["t"] for e in res.events if e["kind"] == "replan"]
    assert res.metrics["n_replans"] == len(times) >= 1
    ref_t = held.data.time.values
    ended = np.isclose(held.data.ref_x.values, held.data.ref_x.values[-2]) & \
        np.isclose(held.data.ref_y.values, held.data.ref_y.values[-2])
    t_end = ref_t[np.argmax(ended)]  # the first step that samples the held last point
    dtc = sc.sim.dt_control
    lead = cache.controller(sc).horizon * dtc  # what the controller looks ahead
    # the runs are the same up to the first replan, which comes at the first step whose
    # horizon reaches the reference's end (within one step of the held point's first sample)
    assert t_end - lead - dtc - 1e-9 <= times[0] <= t_end - lead + dtc + 1e-9


def test_replanned_reference_starts_at_the_boat(replanned):
    _, res = replanned
    d = res.data
    for e in (e for e in res.events if e["kind"] == "replan"):
        k = int(round(e["t"] / 0.2))
        assert d.ref_x.values[k] == pytest.approx(d.x.values[k], abs=1e-9)
        assert d.ref_y.values[k] == pytest.approx(d.y.values[k], abs=1e-9)


def test_replans_are_spaced_and_stop_at_arrival(replanned):
    sc, res = replanned
    times = np.array([e["t"] for e in res.events if e["kind"] == "replan"])
    assert np.all(np.diff(times) >= sc.planner.replan_interval - 1e-9)
    if res.metrics["arrived"]:
        assert np.all(times < res.metrics["arrival_time"])


@pytest.mark.parametrize("planner, key", [
    ({"mode": "online", "at_end": "replan"}, "at_end"),
    ({"mode": "online", "at_end": "go_around"}, "at_end"),
    ({"replan_interval": 0.0}, "replan_interval"),
    ({"at_end": "again"}, "at_end"),
])
def test_bad_at_end_is_named(planner, key):
    with pytest.raises(ConfigError, match=key):
        _scenario(**planner)


def test_go_around_replans_only_a_boat_that_recedes_and_leaves_closing_runs_alone(held):
    res = run(_scenario(60.0, at_end="go_around"), 3)
    times = [e["t"] for e in res.events if e["kind"] == "replan"]
    assert times, "the LoS boat passes the goal about 3.5 m off, 55 s in"
    d = np.hypot(res.data.x.values - 80.0, res.data.y.values)
    for t in times:
        k = int(round(t / 0.2))
        assert d[k] > d[k - 1]  # perfect sensing: the estimate is the truth
    # before the first replan the run is the held one, sample for sample
    k0 = int(round(times[0] / 0.2))
    np.testing.assert_array_equal(res.data.x.values[:k0], held.data.x.values[:k0])
    np.testing.assert_array_equal(res.data.delta_r.values[:k0], held.data.delta_r.values[:k0])
