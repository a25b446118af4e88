"""The deadline planner in the closed loop: scenario keys, references and the metric."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sailnav.errors import ConfigError
from sailnav.loop.references import nominal_reference, online_planner
from sailnav.planner import DeadlineResult, PlannerProblem, solve, solve_deadline
from sailnav.study import cache
from sailnav.study.closedloop import run
from sailnav.study.scenario import load_scenario
from sailnav.wind import SDEDirectionWind

TINY = Path(__file__).parent / "data" / "tiny_scenario.toml"


@pytest.fixture(scope="module")
def tiny():
    return load_scenario(TINY)


def test_scenario_deadline_keys_are_validated(tiny):
    with pytest.raises(ConfigError, match="needs deadline"):
        tiny.with_changes(planner={"objective": "deadline"})
    for bad in (0.0, -5.0, 1e9):
        with pytest.raises(ConfigError, match="planner.deadline"):
            tiny.with_changes(planner={"objective": "deadline", "deadline": bad})
    with pytest.raises(ConfigError, match="planner.objective"):
        tiny.with_changes(planner={"objective": "fastest"})
    wps = [{"x": 25.0, "y": 0.0, "on_arrival": "next"}, {"x": 10.0, "y": 10.0}]
    with pytest.raises(ConfigError, match="planner.objective"):
        tiny.with_changes(goal={"x": 10.0, "y": 10.0}, mission={"waypoints": wps},
                          planner={"objective": "deadline", "deadline": 30.0})
    ok = tiny.with_changes(planner={"objective": "deadline", "deadline": 30.0})
    assert ok.planner.deadline == 30.0


def test_deadline_scenario_runs_on_the_deadline_plan_and_reports_the_metric(tiny):
    sc = tiny.with_changes(planner={"objective": "deadline", "deadline": 30.0})
    assert isinstance(cache.leg_plan(sc), DeadlineResult)
    assert cache.leg_plan(sc).horizon == pytest.approx(30.0)
    res = run(sc)
    m = res.metrics
    assert m["arrived_by_deadline"] == float(np.isfinite(m["arrival_time"])
                                             and m["arrival_time"] <= 30.0)
    online = run(sc.with_changes(planner={"mode": "online"}))
    assert online.metrics["arrived_by_deadline"] in (0.0, 1.0)
    assert np.isnan(run(tiny).metrics["arrived_by_deadline"])      # no deadline: NaN


def test_arrived_by_deadline_counts_the_final_arrival():
    from sailnav.study.result import _by_deadline

    assert _by_deadline({"planner": {"deadline": 20.0}}, 19.5) == 1.0
    assert _by_deadline({"planner": {"deadline": 20.0}}, 20.5) == 0.0
    assert _by_deadline({"planner": {"deadline": 20.0}}, np.nan) == 0.0
    assert np.isnan(_by_deadline({"planner": {}}, 10.0))


def test_deadline_references_reach_the_goal_and_follow_the_time_left():
    problem = PlannerProblem.reference(g=1, volatility=0.05)
    risk, plan = solve_deadline(problem, 90.0), solve(problem)
    wind = SDEDirectionWind(4.0, np.pi, drift=0.0, sigma=0.05, rng=np.random.default_rng(4),
                            duration=300.0)
    ref = nominal_reference(risk, (0.0, 0.0), (1.8, 0.0), wind, deadline=80.0, dt=0.5)
    assert ref.arrived and ref.arrival_time < 90.0
    base = nominal_reference(plan, (0.0, 0.0), (1.8, 0.0), wind, dt=0.5)
    assert base.arrived
    with pytest.raises(ConfigError, match="deadline"):
        nominal_reference(risk, (0.0, 0.0), (1.8, 0.0), wind, dt=0.5)
    on = online_planner(risk, (1.8, 0.0), deadline=80.0, dt=0.5, horizon=8)
    window = on.step(0.0, (0.0, 0.0), 4.0, np.pi)           # the goal dead upwind: theta = 0
    assert len(window.t) == 9 and np.all(np.isfinite(window.values))
    # the policy of the time left: the first move equals the deadline policy's at 80 s to go
    r, th = 1.8, 0.0
    pol = risk.policy_at(r, th, on.tack, 80.0)
    assert np.isclose(window.speed[0], pol.speed) or on.switching
