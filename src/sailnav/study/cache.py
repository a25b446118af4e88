"""Per-process caches of the deterministic, expensive pieces of a run.

The yacht model, its polar at a wind speed, the planner's value function and the controller
depend only on the scenario (never on the seed), so a process builds each once and reuses
it across runs. Controllers are reset at the start of every run. CasADi solvers are not
thread-safe: use one process per worker (the study executors do).
"""

from __future__ import annotations

import functools
import json

from sailnav.model.params import load_boat
from sailnav.model.polar import Polar
from sailnav.model.yacht import YachtModel
from sailnav.study.scenario import Scenario

__all__ = ["controller", "plan", "plant_model", "polar"]


@functools.lru_cache(maxsize=8)
def plant_model(boat: str) -> YachtModel:
    """The exact (pchip) model of a boat file or shipped boat name."""
    return YachtModel(load_boat(boat))


@functools.lru_cache(maxsize=16)
def polar(boat: str, source: str, tws: float) -> Polar:
    """The planner's polar: the model's own (``source = "model"``) or a ``.pol`` file."""
    if source == "model":
        from sailnav.model.vpp import compute_polar

        return compute_polar(plant_model(boat), tws)
    from sailnav.planner import load_polar

    return load_polar(source)


def planner_problem(sc: Scenario, leg: int = 0) -> dict:
    """The planner settings of a scenario's leg in the planner's own schema (physical units).

    The legs differ only in the target radius (the planner is relative to its goal).
    """
    import numpy as np

    from sailnav.planner.problem import GIVEN_POLAR

    p = sc.planner
    w = sc.wind
    sde = getattr(w, "kind", None) == "sde"
    drift = (w.drift if sde else 0.0) if p.drift == "wind" else p.drift
    vol = (w.sigma if sde else 0.0) if p.volatility == "wind" else p.volatility
    return {"target_radius": sc.legs[leg].radius, "r_max": p.r_max, "tack_time": p.tack_time,
            "drift": float(drift), "volatility": float(vol),
            "polar": {"source": GIVEN_POLAR if p.polar == "model" else p.polar,
                      "wind_speed": float(w.speed), "tws_unit": "m/s",
                      "speed_unit": "m/s" if p.polar == "model" else "kn"},
            "grid": {"dr": p.dr, "dtheta": float(np.deg2rad(p.dtheta_deg)),
                     "controls": p.controls},
            "solver": {"max_memory_mb": p.max_memory_mb}}


@functools.lru_cache(maxsize=16)
def _plan(boat: str, problem_json: str, polar_source: str, tws: float,  # noqa: ANN202
          source: str = "scenario"):
    from sailnav.planner import PlannerProblem, solve

    problem = PlannerProblem.from_mapping(json.loads(problem_json), f"{source} [planner]")
    pol = polar(boat, polar_source, tws) if polar_source == "model" else None
    return solve(problem, pol)


def plan(sc: Scenario, leg: int = 0):  # noqa: ANN201 - PlanResult
    """The solved plan of a scenario's leg (cached by its planner settings and polar)."""
    return _plan(sc.boat, json.dumps(planner_problem(sc, leg), sort_keys=True),
                 sc.planner.polar, float(sc.wind.speed), sc.source)


@functools.lru_cache(maxsize=16)
def _controller(boat: str, kind: str, spec_json: str):  # noqa: ANN202
    from sailnav.study.scenario import ControllerSpec

    spec = ControllerSpec.model_validate(json.loads(spec_json))
    model = plant_model(boat)
    if kind == "los":
        from sailnav.control.los import LOSController

        return LOSController(model, spec.los)
    from sailnav.control.nmpc import NMPC

    return NMPC(model, spec.nmpc_settings())


def controller(sc: Scenario):  # noqa: ANN201 - a Controller
    """The scenario's controller (cached by boat and controller settings; reset per run)."""
    spec = sc.controller
    return _controller(sc.boat, spec.kind, json.dumps(spec.model_dump(mode="json"),
                                                      sort_keys=True))
