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
from sailnav.loop.environment import Environment
from sailnav.loop.run import Legs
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


@pytest.fixture(scope="module")
def scoped():
    """The LoS boat's go-around with a 5 m radius, the radius gating every replan or the first."""
    runs = {}
    for scope in ("every", "first"):
        sc = _scenario(70.0, at_end="go_around", replan_within=5.0, replan_within_scope=scope)
        runs[scope] = run(sc, 3)
    return runs


def _replans(res):
    """(time, true distance to the goal) of each replan; perfect sensing: truth = estimate."""
    d = np.hypot(res.data.x.values - 80.0, res.data.y.values)
    return [(e["t"], d[int(round(e["t"] / 0.2))]) for e in res.events if e["kind"] == "replan"]


def test_replan_within_gates_every_replan_by_default(scoped):
    rp = _replans(scoped["every"])
    assert rp, "the LoS boat misses the goal 3.5 m off, inside the 5 m radius"
    assert all(dist <= 5.0 for _, dist in rp)


def test_replan_within_scope_first_carries_the_go_around_past_the_radius(scoped):
    every, first = _replans(scoped["every"]), _replans(scoped["first"])
    assert first[0][1] <= 5.0  # the leg's first replan is gated as before
    assert first[0] == every[0]
    beyond = [t for t, dist in first[1:] if dist > 5.0]
    assert beyond, "the boat sails past the radius and the leg keeps re-planning"
    # the two runs are the same sample for sample up to the first replan the radius refused
    k = int(round(beyond[0] / 0.2))
    a, b = scoped["every"].data, scoped["first"].data
    np.testing.assert_array_equal(a.x.values[:k + 1], b.x.values[:k + 1])
    np.testing.assert_array_equal(a.ref_x.values[:k], b.ref_x.values[:k])
    # from there the new reference starts at the boat, the held one stays at the disc's edge
    assert b.ref_x.values[k] == pytest.approx(b.x.values[k], abs=1e-9)
    assert abs(a.ref_x.values[k] - a.x.values[k]) > 1.0


def test_bad_replan_within_scope_is_named():
    with pytest.raises(ConfigError, match="replan_within_scope"):
        _scenario(replan_within_scope="always")


@pytest.mark.parametrize("timing, replan_timing, expect", [
    ("time", None, "time"), ("time", "progress", "progress"),
    ("progress", None, "progress"), ("progress", "time", "time")])
def test_replan_timing_reads_only_the_replanned_reference(timing, replan_timing, expect):
    sc = _scenario(60.0, at_end="go_around", timing=timing, replan_timing=replan_timing)
    legs = Legs(sc, Environment.realise(sc, np.random.default_rng(0)), horizon=10)
    assert legs.provider.timing == timing  # the leg's own reference
    replanned = legs._plan(np.array([70.0, 0.0]), 0.0, 30.0, (4.0, np.pi), replan=True)
    assert replanned.timing == expect
    assert legs._plan(np.array([70.0, 0.0]), 0.0, 30.0, (4.0, np.pi)).timing == timing


def test_go_around_read_by_progress_is_the_clock_run_up_to_its_first_replan(held):
    res = run(_scenario(60.0, at_end="go_around", replan_timing="progress"), 3)
    clock = run(_scenario(60.0, at_end="go_around"), 3)
    t0 = next(e["t"] for e in res.events if e["kind"] == "replan")
    assert t0 == next(e["t"] for e in clock.events if e["kind"] == "replan")
    k = int(round(t0 / 0.2))
    np.testing.assert_array_equal(res.data.ref_x.values[:k + 1], clock.data.ref_x.values[:k + 1])
    np.testing.assert_array_equal(res.data.x.values[:k + 1], clock.data.x.values[:k + 1])
    # read by progress, the replanned reference runs no farther ahead of the boat than by the
    # clock
    gap = np.hypot(res.data.ref_x.values - res.data.x.values,
                   res.data.ref_y.values - res.data.y.values)[k:k + 15]
    gap_clock = np.hypot(clock.data.ref_x.values - clock.data.x.values,
                         clock.data.ref_y.values - clock.data.y.values)[k:k + 15]
    assert gap.max() <= gap_clock.max()


def test_replan_timing_with_an_online_planner_is_named():
    with pytest.raises(ConfigError, match="replan_timing"):
        _scenario(mode="online", replan_timing="progress")


def test_the_first_replan_gate_applies_again_on_each_leg():
    """A mission's next leg starts gated: the count of its replans starts from 0."""
    sc = load_scenario(scenario_path("triangle")).with_changes(
        controller=LOS, planner={"at_end": "go_around", "replan_within": 10.0,
                                 "replan_within_scope": "first", "replan_interval": 2.0})
    legs = Legs(sc, Environment.realise(sc, np.random.default_rng(0)), horizon=10)
    wind = np.array([4.0, np.pi])
    late = 10_000.0  # far past any plan's end: the reference has run out

    def replans_at(t, xy):
        n = len(legs.replans)
        legs.reference(t, np.array(xy, dtype=float), 0.0, wind)
        return len(legs.replans) - n

    goal = legs.goal  # the windward mark, (100, 0)
    assert replans_at(late, goal + [-4.0, 0.0]) == 0  # closing: the first sample
    assert replans_at(late + 0.2, goal + [-30.0, 0.0]) == 0  # receding, but 30 m off: gated
    assert replans_at(late + 0.4, goal + [-5.0, 5.0]) == 0  # closing again
    assert replans_at(late + 0.6, goal + [-6.0, 6.0]) == 1  # receding, 8.5 m off
    assert replans_at(late + 10.0, goal + [-40.0, 0.0]) == 1  # receding 40 m off: not gated
    # the windward mark reached: the wing mark's leg is gated again
    assert legs.arrive(late + 21.0, np.r_[goal, np.zeros(6)], lambda t: wind) == "next"
    goal, later = legs.goal, late + 1000.0  # the wing mark; its plan has run out too
    assert replans_at(later, goal + [-40.0, 0.0]) == 0
    assert replans_at(later + 2.0, goal + [-45.0, 0.0]) == 0  # receding 45 m off: gated
    assert replans_at(later + 4.0, goal + [-8.0, 0.0]) == 0  # closing
    assert replans_at(later + 6.0, goal + [-9.0, 0.0]) == 1  # receding inside 10 m
