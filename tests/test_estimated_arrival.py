"""The boat's own view of its approach: ``min_distance_estimated`` and ``arrived_estimated``.

Known answers: with perfect sensing the estimate is the truth, so both equal the true
closest approach and arrival; an estimate displaced by the constant vector that takes the
true closest point onto the goal passes through the goal (0 m, "arrived") while the truth
still misses by its own closest approach.
"""

import numpy as np
import pytest

from sailnav.study.closedloop import run
from sailnav.study.commands import scenario_path
from sailnav.study.scenario import load_scenario


@pytest.fixture(scope="module")
def missed():
    """The comparison case with LoS guidance, 60 s: it passes the goal about 3.5 m off."""
    sc = load_scenario(scenario_path("comparison")).with_changes(
        duration=60.0, goal={"on_arrival": "stop"}, controller={"kind": "los"})
    return run(sc, 3)


def test_perfect_sensing_estimate_is_the_truth(missed):
    m = missed.metrics
    assert m["arrived"] == 0.0
    assert m["min_distance_estimated"] == m["min_distance"]
    assert m["arrived_estimated"] == m["arrived"]


def test_a_displaced_estimate_through_the_goal_is_an_estimated_arrival(missed):
    ds = missed.data
    g = np.array([80.0, 0.0])
    d = np.hypot(ds.x.values - g[0], ds.y.values - g[1])
    k = int(np.nanargmin(d))
    shift = g - np.array([ds.x.values[k], ds.y.values[k]])
    missed.data = ds.assign(est_x=ds.x + shift[0], est_y=ds.y + shift[1])
    try:
        m = missed.compute_metrics()
    finally:
        missed.data = ds
    assert m["min_distance_estimated"] == pytest.approx(0.0, abs=1e-9)
    assert m["arrived_estimated"] == 1.0
    assert m["arrived"] == 0.0 and m["min_distance"] == pytest.approx(d[k])
    assert m["min_distance"] > 3.0


def test_an_estimate_displaced_away_from_the_goal_misses_it(missed):
    ds = missed.data
    missed.data = ds.assign(est_x=ds.x, est_y=ds.y + 50.0)  # 50 m East of the truth
    try:
        m = missed.compute_metrics()
    finally:
        missed.data = ds
    assert m["arrived_estimated"] == 0.0
    assert m["min_distance_estimated"] > 3.0
