"""Per-process caches of the deterministic, expensive pieces of a run.

The yacht model, its polar at a wind speed, the planner's value function and the controller
depend only on the scenario (never on the seed), so a process builds each once and reuses
it across runs. Controllers are reset at the start of every run. CasADi solvers are not
thread-safe: use one process per worker (the study executors do).
"""

from __future__ import annotations

import functools
import json
from collections.abc import Hashable, Mapping
from typing import Any

import numpy as np
from pydantic import BaseModel

from sailnav.control.los import LOSSettings
from sailnav.control.multistage_settings import MultistageSettings
from sailnav.control.settings import NMPCSettings
from sailnav.model.options import ModelOptions
from sailnav.model.params import BoatParams, load_boat
from sailnav.model.polar import Polar
from sailnav.model.yacht import YachtModel
from sailnav.study.scenario import Scenario

__all__ = ["boat", "controller", "deadline_plan", "leg_plan", "model", "nominal_model", "plan",
           "plant", "plant_model", "polar", "settings_key", "wind_statistics"]


@functools.lru_cache(maxsize=16)
def boat(path: str) -> BoatParams:
    """The validated boat of a boat file or shipped boat name."""
    return load_boat(path)


@functools.lru_cache(maxsize=32)
def model(path: str, options: ModelOptions | None = None) -> YachtModel:
    """The model of a boat with the given options (default: the boat file's own)."""
    return YachtModel(boat(path), options)


def plant_model(path: str) -> YachtModel:
    """The model of a boat file or shipped boat name with the file's own options."""
    return model(path, boat(path).model_options())


def model_options(sc: Scenario, path: str | None = None) -> ModelOptions:
    """The scenario's ``[model]`` table over the boat file's (``path``: default the boat)."""
    return sc.model.apply(boat(path or sc.boat).model_options())


def nominal_model(sc: Scenario) -> YachtModel:
    """The controller's and the planner's model: the scenario's boat and model options."""
    return model(sc.boat, model_options(sc))


@functools.lru_cache(maxsize=64)
def _perturbed(path: str, options: ModelOptions, factors: tuple[tuple[str, float], ...],
               source: str) -> YachtModel:
    from sailnav.model.perturb import apply_factors

    return YachtModel(apply_factors(boat(path), dict(factors), source), options)


def plant(sc: Scenario, rng: np.random.Generator) -> tuple[YachtModel, dict[str, Any]]:
    """The plant's model for one run, and what was drawn for it.

    The plant sails ``plant.boat`` (default the scenario's boat) with the scenario's model
    options, its parameters scaled by the ``[plant.perturb]`` factors drawn from ``rng`` (the
    run's plant generator, shared by paired controllers). Without a perturbation or another
    boat this is the nominal model itself.
    """
    path = sc.plant.boat or sc.boat
    opts = model_options(sc, path)
    factors = sc.plant.perturb.draw(rng)
    info = {"boat": path, "factors": factors}
    if all(f == 1.0 for f in factors.values()):
        return model(path, opts), info
    return _perturbed(path, opts, tuple(sorted(factors.items())), sc.source), info


@functools.lru_cache(maxsize=16)
def polar(path: str, options: ModelOptions | None, source: str, tws: float) -> Polar:
    """The planner's polar: the nominal model's own (``source = "model"``) or a ``.pol`` file."""
    if source == "model":
        from sailnav.model.vpp import compute_polar

        return compute_polar(model(path, options), tws)
    from sailnav.planner import load_polar

    return load_polar(source)


def planner_problem(sc: Scenario, leg: int = 0) -> dict:
    """The planner settings of a scenario's leg in the planner's own schema (physical units).

    The legs differ only in the target radius (the planner is relative to its goal): the
    leg's goal radius, or ``planner.aim_radius``.
    """
    import numpy as np

    from sailnav.planner.problem import GIVEN_POLAR

    p = sc.planner
    w = sc.wind
    sde = getattr(w, "kind", None) == "sde"
    drift = (w.drift if sde else 0.0) if p.drift == "wind" else p.drift
    vol = (w.sigma if sde else 0.0) if p.volatility == "wind" else p.volatility
    radius = sc.legs[leg].radius if p.aim_radius is None else p.aim_radius
    return {"target_radius": radius, "r_max": p.r_max, "tack_time": p.tack_time,
            "drift": float(drift), "volatility": float(vol),
            "polar": {"source": GIVEN_POLAR if p.polar == "model" else p.polar,
                      "wind_speed": float(w.speed), "tws_unit": "m/s",
                      "speed_unit": "m/s" if p.polar == "model" else "kn"},
            "grid": {"dr": p.dr, "dtheta": float(np.deg2rad(p.dtheta_deg)),
                     "controls": p.controls},
            "solver": {"max_memory_mb": p.max_memory_mb}}


@functools.lru_cache(maxsize=2)
def _deadline_plan(path: str, options: ModelOptions, problem_json: str,  # noqa: ANN202
                   polar_source: str, tws: float, horizon: float, source: str = "scenario"):
    from sailnav.planner import PlannerProblem, solve_deadline

    problem = PlannerProblem.from_mapping(json.loads(problem_json), f"{source} [planner]")
    pol = polar(path, options, polar_source, tws) if polar_source == "model" else None
    return solve_deadline(problem, horizon, pol)


def deadline_plan(sc: Scenario, leg: int = 0):  # noqa: ANN201 - DeadlineResult
    """The deadline plan of a scenario's leg, up to ``planner.deadline`` (cached, 2 kept)."""
    return _deadline_plan(sc.boat, model_options(sc), json.dumps(planner_problem(sc, leg),
                                                                 sort_keys=True),
                          sc.planner.polar, float(sc.wind.speed), float(sc.planner.deadline),
                          sc.source)


def leg_plan(sc: Scenario, leg: int = 0):  # noqa: ANN201 - PlanResult or DeadlineResult
    """The plan a leg steers by: the deadline plan or the expected-time plan (``objective``)."""
    return deadline_plan(sc, leg) if sc.planner.objective == "deadline" else plan(sc, leg)


@functools.lru_cache(maxsize=16)
def _plan(path: str, options: ModelOptions, problem_json: str,  # noqa: ANN202
          polar_source: str, tws: float, source: str = "scenario"):
    from sailnav.planner import PlannerProblem, solve

    problem = PlannerProblem.from_mapping(json.loads(problem_json), f"{source} [planner]")
    pol = polar(path, options, polar_source, tws) if polar_source == "model" else None
    return solve(problem, pol)


def plan(sc: Scenario, leg: int = 0):  # noqa: ANN201 - PlanResult
    """The solved plan of a scenario's leg (cached by its planner settings and polar)."""
    return _plan(sc.boat, model_options(sc), json.dumps(planner_problem(sc, leg),
                                                        sort_keys=True),
                 sc.planner.polar, float(sc.wind.speed), sc.source)


def settings_key(value: Any) -> Hashable:
    """A hashable key equal for equal settings: a typed table's class and its field values.

    Tables (pydantic models) become ``(class, ((field, key), ...))``, mappings sorted
    ``(key, value)`` tuples, sequences tuples; other values are used as they are. The
    settings are read in place, never serialised.
    """
    if isinstance(value, BaseModel):
        return (type(value).__qualname__,
                tuple((name, settings_key(getattr(value, name)))
                      for name in type(value).model_fields))
    if isinstance(value, Mapping):
        return tuple(sorted((str(k), settings_key(v)) for k, v in value.items()))
    if isinstance(value, list | tuple):
        return tuple(settings_key(v) for v in value)
    return value


_CONTROLLERS: dict[Hashable, Any] = {}
_MAX_CONTROLLERS = 16


def _build_controller(path: str, options: ModelOptions,  # noqa: ANN202 - a Controller
                      settings: LOSSettings | NMPCSettings,
                      multistage: MultistageSettings | None = None):
    nominal = model(path, options)
    if isinstance(settings, LOSSettings):
        from sailnav.control.los import LOSController

        return LOSController(nominal, settings)
    if multistage is not None:
        from sailnav.control.multistage import MultistageNMPC

        return MultistageNMPC(nominal, settings, multistage)
    from sailnav.control.nmpc import NMPC

    return NMPC(nominal, settings)


def wind_statistics(sc: Scenario) -> tuple[float, float, float]:
    """The wind statistics a multi-stage controller is given: what the planner is given.

    Drift and volatility as in :func:`planner_problem` (the planner's ``drift`` and
    ``volatility``, by default the scenario wind's); the speed spread: ``multistage.speed_std``
    in m/s, or with ``"gusts"`` the gust intensity times the mean speed (0 without gusts).
    """
    problem = planner_problem(sc)
    ms = sc.controller.multistage
    if ms.speed_std == "gusts":
        g = sc.wind.gusts
        v_std = float(g.intensity * sc.wind.speed) if g is not None else 0.0
    else:
        v_std = float(ms.speed_std)
    return float(problem["drift"]), float(problem["volatility"]), v_std


def controller(sc: Scenario):  # noqa: ANN201 - a Controller
    """The scenario's controller on the nominal model (cached; reset per run).

    Cached by boat, model options and the controller's own typed settings
    (:func:`settings_key`): ``controller.los`` for LoS guidance, the NMPC settings of the
    kind (:meth:`~sailnav.study.scenario.ControllerSpec.nmpc_settings`) otherwise. At most
    16 controllers are kept (the oldest goes first).
    """
    spec = sc.controller
    settings = spec.los if spec.kind == "los" else spec.nmpc_settings()
    multistage = spec.multistage if spec.kind == "multistage" else None
    options = model_options(sc)
    key = (sc.boat, options, settings_key(settings), settings_key(multistage))
    ctrl = _CONTROLLERS.get(key)
    if ctrl is None:
        ctrl = _build_controller(sc.boat, options, settings, multistage)
        while len(_CONTROLLERS) >= _MAX_CONTROLLERS:
            _CONTROLLERS.pop(next(iter(_CONTROLLERS)))
        _CONTROLLERS[key] = ctrl
    if getattr(ctrl, "pilot", None) is not None:
        # The beat's speed comes from the polar the planner is given, at this wind speed.
        ctrl.use_polar(polar(sc.boat, options, sc.planner.polar, float(sc.wind.speed)),
                       float(sc.wind.speed))
    if multistage is not None:
        # The build does not depend on the statistics: they are set per scenario.
        ctrl.use_wind_statistics(*wind_statistics(sc))
    return ctrl
