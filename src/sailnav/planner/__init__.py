"""The minimum-expected-time stochastic sailing planner (Miles and Vladimirsky).

Typical use::

    from sailnav.planner import PlannerProblem, solve, monte_carlo, rollout, OnlinePlanner

    plan = solve(PlannerProblem.reference(g=4, volatility=0.1))
    plan.value_at(1.8, 0.0, 1)                       # expected time from (r, theta, tack)
    mc = monte_carlo(plan, (1.8, 0.0, 1), 2000, np.random.default_rng(1), dt=0.01)
    ref = rollout(plan, start, goal, wind)           # open-loop X_d(t) in the NED frame
    online = OnlinePlanner(plan, goal)               # re-planned reference every step
    online.step(t, position, wind_speed, wind_direction_to)

See ``docs/planner.md`` for the model, the scheme, the conventions and the decisions.
"""

from sailnav.planner.controls import REFERENCE_POLAR, ControlSet, load_polar
from sailnav.planner.grid import Grid
from sailnav.planner.lookup import RULES
from sailnav.planner.montecarlo import MonteCarloResult, monte_carlo
from sailnav.planner.problem import (
    PUBLISHED_SCHEME,
    GridSettings,
    PlannerProblem,
    PolarSettings,
    SolverSettings,
)
from sailnav.planner.reference import (
    OnlinePlanner,
    Reference,
    heading_of,
    relative_state,
    rollout,
    tack_from_heading,
    tack_side,
)
from sailnav.planner.result import PlanResult, PolicyLookup, SolveStats
from sailnav.planner.solver import compile_kernels, solve

__all__ = [
    "PUBLISHED_SCHEME",
    "REFERENCE_POLAR",
    "RULES",
    "ControlSet",
    "Grid",
    "GridSettings",
    "MonteCarloResult",
    "OnlinePlanner",
    "PlanResult",
    "PlannerProblem",
    "PolarSettings",
    "PolicyLookup",
    "Reference",
    "SolveStats",
    "SolverSettings",
    "compile_kernels",
    "heading_of",
    "load_polar",
    "monte_carlo",
    "relative_state",
    "rollout",
    "solve",
    "tack_from_heading",
    "tack_side",
]
