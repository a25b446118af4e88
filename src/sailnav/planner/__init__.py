"""The stochastic sailing planners: minimum expected time, and the best chance of a deadline.

The expected-time planner follows Miles and Vladimirsky; the deadline planner computes the
largest probability of arriving within a time ``s``, for every ``s`` (Wang et al.).

Typical use::

    from sailnav.planner import PlannerProblem, solve, monte_carlo, rollout, OnlinePlanner

    plan = solve(PlannerProblem.reference(g=4, volatility=0.1))
    plan.value_at(1.8, 0.0, 1)                       # expected time from (r, theta, tack)
    mc = monte_carlo(plan, (1.8, 0.0, 1), 2000, np.random.default_rng(1), dt=0.01)
    ref = rollout(plan, start, goal, wind)           # open-loop X_d(t) in the NED frame
    online = OnlinePlanner(plan, goal)               # re-planned reference every step
    online.step(t, position, wind_speed, wind_direction_to)

    risk = solve_deadline(problem, 90.0)             # P(arrive within s) for all s <= 90
    risk.value_at(1.8, 0.0, 1, 60.0)                 # best probability of arriving by s = 60
    mc = monte_carlo_deadline(risk, (1.8, 0.0, 1), 60.0, 2000, rng, dt=0.01)
    ref = rollout_deadline(risk, start, goal, wind, deadline=60.0)

See ``docs/planner.md`` for the model, the scheme, the conventions and the decisions.
"""

from sailnav.planner.controls import REFERENCE_POLAR, ControlSet, load_polar
from sailnav.planner.deadline import DeadlineSettings, solve_deadline
from sailnav.planner.deadline_montecarlo import monte_carlo_deadline
from sailnav.planner.deadline_reference import OnlineDeadlinePlanner, rollout_deadline
from sailnav.planner.deadline_result import DeadlineResult, DeadlineStats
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
    "DeadlineResult",
    "DeadlineSettings",
    "DeadlineStats",
    "Grid",
    "GridSettings",
    "MonteCarloResult",
    "OnlineDeadlinePlanner",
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
    "monte_carlo_deadline",
    "relative_state",
    "rollout",
    "rollout_deadline",
    "solve",
    "solve_deadline",
    "tack_from_heading",
    "tack_side",
]
