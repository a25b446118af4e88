"""planner.aim_radius: the planner's target disc inside the goal's acceptance disc.

Known answers: the rolled-out reference ends at the entry point of the target disc, so its
last point lies at the aim radius from the goal (the goal's radius by default); an aim
larger than a goal's radius, or too small for the planner's grid, is a ConfigError naming
the key.
"""

import numpy as np
import pytest

from sailnav.errors import ConfigError
from sailnav.loop.environment import Environment, reference_wind
from sailnav.loop.references import nominal_reference
from sailnav.study import cache
from sailnav.study.commands import scenario_path
from sailnav.study.scenario import load_scenario

SRC = scenario_path("side_wind_deterministic")  # beam reach East, goal radius 3 m


def _reference_end_distance(sc) -> float:
    env = Environment.realise(sc, np.random.default_rng(0))
    plan = cache.leg_plan(sc, 0)
    goal = np.array([sc.goal.x, sc.goal.y])
    ref = nominal_reference(plan, np.array([sc.start.x, sc.start.y]), goal,
                            reference_wind(sc, env.wind, env.w0, 0.0),
                            tack=1, t0=0.0, dt=0.2, t_max=4 * sc.duration)
    end = np.asarray(ref.values)[-1, :2]
    return float(np.hypot(*(end - goal)))


def test_default_plans_to_the_goal_radius_and_aim_radius_inside_it():
    sc = load_scenario(SRC)
    assert cache.planner_problem(sc)["target_radius"] == sc.goal.radius
    assert _reference_end_distance(sc) == pytest.approx(sc.goal.radius, abs=1e-6)
    aimed = sc.with_changes(planner={"aim_radius": 1.0})
    assert cache.planner_problem(aimed)["target_radius"] == 1.0
    assert _reference_end_distance(aimed) == pytest.approx(1.0, abs=1e-6)


@pytest.mark.parametrize("aim, words", [(3.5, "larger than goal.radius"),
                                        (0.6, "planner.aim_radius / 2"),
                                        (-1.0, "aim_radius")])
def test_bad_aim_radius_is_named(aim, words):
    sc = load_scenario(SRC)
    with pytest.raises(ConfigError, match=words):
        sc.with_changes(planner={"aim_radius": aim})
