"""Scenarios as data: the TOML schema of a closed-loop case, validated on load.

A scenario names the boat, the start and the goal, the wind and the waves, the planner, the
controller, the simulation settings and the seeds. Unknown keys, missing keys and values out
of range are reported with the file, the dotted key and the allowed values. See
``sailnav/data/scenarios/*.toml`` (:mod:`sailnav.data`) for the shipped cases and
``docs/scenarios.md`` for the schema.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any, Literal, get_args

from pydantic import Field, field_validator, model_validator

from sailnav.cliargs import MAX_SEED
from sailnav.control.los import LOSSettings
from sailnav.control.multistage_settings import MultistageSettings
from sailnav.control.settings import NMPCSettings
from sailnav.errors import ConfigError, load_toml, validate_mapping
from sailnav.io.names import SafeName
from sailnav.model.options import ModelOptionsSpec
from sailnav.model.perturb import PerturbSpec
from sailnav.schema import NonNeg, Real, Strict, bounded
from sailnav.sensing import SensingSpec
from sailnav.wind.spec import WaveSpec, WindSpec

__all__ = [
    "CONTROLLER_KINDS",
    "MAX_SEED",
    "ControllerSpec",
    "ARRIVAL_ACTIONS",
    "GoalSpec",
    "MissionSpec",
    "LOSSettings",
    "MeasurementSpec",
    "PaperFigures",
    "PlannerSpec",
    "PlantSpec",
    "Scenario",
    "SimSpec",
    "StartSpec",
    "check_planner",
    "load_scenario",
    "resolve_files",
]


ControllerKind = Literal["baseline", "aware", "los", "multistage"]
CONTROLLER_KINDS: tuple[str, ...] = get_args(ControllerKind)
"""``baseline``: the paper's NMPC (eq 2); ``aware``: the controllability-aware NMPC (eq 20);
``los``: line-of-sight guidance (Jaulin & Le Bars); ``multistage``: the scenario-tree NMPC
under wind uncertainty (``[controller.multistage]``; controllability rows on unless
``multistage.aware = false``)."""
NMPCKind = Literal["baseline", "aware", "multistage"]
NMPC_KINDS: tuple[str, ...] = get_args(NMPCKind)
"""The kinds that are an NMPC (``controller.nmpc`` applies)."""

DOMAIN = 1.0e4
"""Half-width (m) of the square that holds start and goal: the plant's domain radius."""
Coord = bounded(-DOMAIN, DOMAIN)
Angle = bounded(-720.0, 720.0)




class StartSpec(Strict):
    """Initial state: NED position (m), heading (deg clockwise from North), surge (m/s).

    With ``steady = true`` the boat starts in the fastest steady sailing state of the model
    whose course over ground is ``heading_deg`` in the wind at t = 0 (heel, leeway, surge
    and heading from :func:`sailnav.model.vpp.steady_sailing_state`; ``speed`` is then
    ignored). Otherwise it starts upright with the heading and surge given, no sway, no
    rates.
    """

    x: Coord = 0.0
    y: Coord = 0.0
    heading_deg: Angle
    speed: Annotated[float, Field(ge=0, le=15)] = 2.0
    steady: bool = False


ARRIVAL_ACTIONS = ("stop", "continue", "next")
"""What a run does at the first control sample within a goal's radius: ``stop`` the run,
``continue`` sailing (the reference goes on past the goal: the paper's cases), or go on to
the ``next`` waypoint of a mission."""


class GoalSpec(Strict):
    """A goal or waypoint: NED position (m), arrival radius (m, also the planner's target).

    ``on_arrival``: see :data:`ARRIVAL_ACTIONS`. Default ``"stop"`` for a single goal and for
    a mission's last waypoint, ``"next"`` for the other waypoints.
    """

    x: Coord
    y: Coord
    radius: Annotated[float, Field(gt=0, le=100)] = 3.0
    on_arrival: Literal["stop", "continue", "next"] = "stop"


class MissionSpec(Strict):
    """A mission: waypoints taken in order, each leg planned for its own goal."""

    waypoints: Annotated[list[GoalSpec], Field(min_length=1, max_length=100)]


class PlannerSpec(Strict):
    """The planner in physical units (see ``docs/planner.md``).

    ``drift`` and ``volatility`` default to the scenario wind's (``"wind"``) when it is a
    stochastic-direction (``kind = "sde"``) wind, and to 0 otherwise.

    ``timing`` (``mode = "rollout"``): how the controller's reference is read off the
    rolled-out plan. ``"time"``: at the clock time (the plan's point-mass schedule, which a
    boat that accelerates, tacks or luffs more slowly than its polar falls behind);
    ``"progress"``: from the point of the path nearest the boat onwards, at the plan's
    speed (path following: the reference neither runs away from a slow boat nor waits
    behind a fast one).

    ``reference_wind`` (``mode = "rollout"``): the wind the plan is rolled out in.
    ``"realised"``: the wind that will blow (the reference then always respects the true
    wind's no-go zone); ``"forecast"``: the wind expected at t = 0 (the planner's drift or
    the scripted shift, no random part), i.e. a reference trajectory fixed before the run,
    which the random part of the wind can turn into the no-go zone; ``"planner"``: the wind
    the planner's model expects (the direction at t = 0 turning at the planner's
    ``drift``), which differs from the true wind's when the two drifts differ.

    ``objective``: ``"expected_time"`` (the minimum-expected-time planner) or ``"deadline"``
    (the largest probability of arriving within ``deadline`` seconds of the start; the plan
    is computed for every remaining time up to ``deadline`` and the boat steers with the
    policy of the time left). ``deadline`` (s, in (0, 86400]) is required with
    ``"deadline"``; with ``"expected_time"`` it is optional and only sets the
    ``arrived_by_deadline`` metric.

    ``aim_radius`` (m): the radius of the disc the planner plans to reach (its target set),
    at most every leg's goal radius. Default (``None``): the goal's own radius (the paper's
    cases), so the reference ends on the edge of the goal disc: a boat that tracks it
    perfectly grazes the disc, and an error of its position estimate or of its tracking
    turns about half of its arrivals into near misses. A smaller disc makes the reference
    lead into the goal.

    ``at_end`` (``mode = "rollout"``): what the controller tracks when the rolled-out
    reference runs out before the boat has arrived (its end is inside the controller's
    horizon: the boat has fallen behind the plan's schedule, or passed the goal disc).
    ``"hold"`` (the paper's cases): its last point, at its last speed; ``"replan"``: the
    plan rolled out again from the boat's estimated position, on the tack it is on, in the
    measured wind (the wind ``reference_wind`` names thereafter), at most once every
    ``replan_interval`` seconds, and only while the boat is within ``replan_within`` metres
    of the goal (default ``None``: anywhere; a radius keeps a boat that left the plan on
    purpose, a controller's own beat, on its way); ``"go_around"``: as ``"replan"``, but
    only once the boat no longer closes on the goal (its estimated distance grew over the
    last control step): a missed approach, while an approach that is still closing keeps
    its reference. A replan is reported as a ``replan`` event.

    ``replan_within_scope``: which replans of a leg ``replan_within`` gates. ``"every"``
    (default): each of them, so a boat that leaves the radius after a replan is left with
    the held end of that reference; ``"first"``: only the leg's first, after which the leg
    keeps re-planning (on the same conditions otherwise) wherever the boat is until it is
    arrived: a missed approach detected inside the radius is carried through.

    ``replan_timing``: how a replanned reference is read, as ``timing`` (default ``None``:
    ``timing`` itself). ``"progress"`` reads a go-around's reference, whose turns the
    planner's point mass makes at once, from the path point nearest the boat, so it runs
    less far ahead of a boat that turns slower (no gain on the robustness matrix:
    docs/tuning.md, "Carrying a go-around through").
    """

    mode: Literal["rollout", "online"] = "rollout"
    timing: Literal["time", "progress"] = "time"
    reference_wind: Literal["realised", "forecast", "planner"] = "realised"
    r_max: Annotated[float, Field(gt=0, le=3 * DOMAIN, allow_inf_nan=False)] = 160.0
    tack_time: Annotated[float, Field(gt=0, le=600, allow_inf_nan=False)] = 6.0
    drift: Literal["wind"] | Annotated[float, Field(ge=-1.0, le=1.0,
                                                    allow_inf_nan=False)] = "wind"
    volatility: Literal["wind"] | Annotated[float, Field(ge=0, le=2.0,
                                                         allow_inf_nan=False)] = "wind"
    dr: Annotated[float, Field(gt=0, le=50, allow_inf_nan=False)] = 0.5
    dtheta_deg: Annotated[float, Field(gt=0, le=22.5)] = 0.72
    controls: Literal["table"] | Annotated[int, Field(ge=3, le=721)] = 72
    polar: Annotated[str, Field(min_length=1, max_length=4096)] = "model"
    rule: Literal["nearest", "majority"] = "majority"
    switch_motion: Literal["hold", "coast"] = "coast"
    max_memory_mb: Annotated[float, Field(gt=0, le=1.0e7, allow_inf_nan=False)] = 2000.0
    objective: Literal["expected_time", "deadline"] = "expected_time"
    deadline: Annotated[float, Field(gt=0, le=86400.0, allow_inf_nan=False)] | None = None
    aim_radius: Annotated[float, Field(gt=0, le=1000.0, allow_inf_nan=False)] | None = None
    at_end: Literal["hold", "replan", "go_around"] = "hold"
    replan_interval: Annotated[float, Field(gt=0, le=3600.0, allow_inf_nan=False)] = 2.0
    replan_within: Annotated[float, Field(gt=0, le=3 * DOMAIN, allow_inf_nan=False)] | None = None
    replan_within_scope: Literal["every", "first"] = "every"
    replan_timing: Literal["time", "progress"] | None = None

    @model_validator(mode="after")
    def _deadline_given(self) -> PlannerSpec:
        if self.objective == "deadline" and self.deadline is None:
            raise ValueError("objective = 'deadline' needs deadline = S: the time (s) from the "
                             "start by which to arrive, in (0, 86400]")
        return self

    @model_validator(mode="after")
    def _rollout_only(self) -> PlannerSpec:
        if self.mode == "online":
            bad = [f"{k} = {getattr(self, k)!r}" for k, default in
                   (("timing", "time"), ("reference_wind", "realised"),
                    ("at_end", "hold"), ("replan_timing", None))
                   if getattr(self, k) != default]
            if bad:
                raise ValueError(f"{', '.join(bad)} applies to mode = 'rollout' only (an online "
                                 "plan starts at the boat in the measured wind); remove it "
                                 "or set mode = 'rollout'")
        return self


class ControllerSpec(Strict):
    """Which controller, and its settings.

    ``multistage`` (:class:`~sailnav.control.multistage_settings.MultistageSettings`) applies
    to ``kind = "multistage"``; its ``robust_horizon`` must not exceed ``nmpc.horizon``.
    """

    kind: ControllerKind = "aware"
    nmpc: NMPCSettings = Field(default_factory=dict, validate_default=True)
    los: LOSSettings = LOSSettings()
    multistage: MultistageSettings | None = None

    @model_validator(mode="before")
    @classmethod
    def _multistage_default(cls, data: Any) -> Any:
        # The table is filled in for the multistage kind only, so the resolved scenarios
        # (and the run identities) of the other kinds do not change.
        if isinstance(data, dict) and data.get("kind") == "multistage" \
                and data.get("multistage") is None:
            return {**data, "multistage": {}}
        return data

    @model_validator(mode="after")
    def _robust_horizon(self) -> ControllerSpec:
        if self.kind != "multistage" or self.multistage is None:
            return self
        rh, n = self.multistage.robust_horizon, self.nmpc.horizon
        if rh > n:
            raise ValueError(f"multistage.robust_horizon = {rh} exceeds nmpc.horizon = {n}; "
                             f"allowed range: 1 to {n}")
        return self

    def nmpc_settings(self) -> NMPCSettings:
        """The NMPC settings for this kind: constraints on for ``aware`` (and ``multistage``).

        ``multistage`` with ``multistage.aware = false`` and the other kinds: constraints off.

        The reference of a scenario is the planner's point-mass path, whose angle is a
        course over ground: ``nmpc.angle_term`` is ``"course"`` unless the file sets it.
        """
        from sailnav.control.settings import ConstraintSettings

        ms = self.multistage
        if self.kind == "aware" or (self.kind == "multistage" and (ms is None or ms.aware)):
            c = self.nmpc.constraints or ConstraintSettings()
            return self.nmpc.model_copy(update={"constraints": c})
        return self.nmpc.model_copy(update={"constraints": None})

    @field_validator("nmpc", mode="before")
    @classmethod
    def _course_by_default(cls, v: Any) -> Any:
        if isinstance(v, dict) and "angle_term" not in v:
            return {**v, "angle_term": "course"}
        return v


class SimSpec(Strict):
    """Plant simulation: internal RK4 step, control interval, limits."""

    dt: Annotated[float, Field(gt=0, le=0.2)] = 0.05
    dt_control: Annotated[float, Field(gt=0, le=2.0)] = 0.2
    max_heel_deg: Annotated[float, Field(gt=0, le=90)] = 60.0


class MeasurementSpec(Strict):
    """The wind the controller measures: the true wind at the boat plus optional noise."""

    wind_speed_noise: Annotated[float, Field(ge=0, le=10, allow_inf_nan=False)] = 0.0
    wind_direction_noise_deg: Annotated[float, Field(ge=0, le=180, allow_inf_nan=False)] = 0.0


class PaperFigures(Strict):
    """The paper's published figures for this case (for the reproduce table)."""

    rmse: NonNeg | None = None
    final_distance: NonNeg | None = None
    final_distance_baseline: NonNeg | None = None
    final_point: tuple[Real, Real] | None = None
    note: str = ""


class PlantSpec(Strict):
    """The plant, when it differs from the controller's model (``[plant]``).

    ``boat``: another boat file for the plant (relative paths: to the scenario file);
    ``perturb``: factors on the plant boat's parameters, fixed or drawn per seed (see
    :class:`sailnav.model.perturb.PerturbSpec`). The controller and the planner keep the
    scenario's boat.
    """

    boat: Annotated[str, Field(min_length=1, max_length=4096)] | None = None
    perturb: PerturbSpec = PerturbSpec()


class Scenario(Strict):
    """One closed-loop case. A run is a pure function of (scenario, seed)."""

    name: SafeName
    description: str = ""
    boat: Annotated[str, Field(min_length=1, max_length=4096)] = "xiao_jouffroy_12m"
    model: ModelOptionsSpec = ModelOptionsSpec()
    plant: PlantSpec = PlantSpec()
    duration: Annotated[float, Field(gt=0, le=3600)]
    seed: Annotated[int, Field(ge=0, le=MAX_SEED)] = 0
    seeds: Annotated[int, Field(ge=1, le=100000)] = 10
    start: StartSpec
    goal: GoalSpec
    mission: MissionSpec | None = None
    wind: WindSpec
    waves: WaveSpec | None = None
    planner: PlannerSpec = PlannerSpec()
    controller: ControllerSpec = ControllerSpec()
    sim: SimSpec = SimSpec()
    measurement: MeasurementSpec = MeasurementSpec()
    sensing: SensingSpec = SensingSpec()
    paper: PaperFigures = PaperFigures()
    source: str = Field(default="<memory>", exclude=True)

    @model_validator(mode="before")
    @classmethod
    def _mission_defaults(cls, data: Any) -> Any:
        """Waypoints default to ``next`` but the last; a mission's goal is its last waypoint."""
        if isinstance(data, dict) and "goal" not in data and "mission" not in data:
            raise ValueError("no goal: give a [goal] table or a [mission] with waypoints")
        if not isinstance(data, dict) or not isinstance(data.get("mission"), dict):
            return data
        wps = data["mission"].get("waypoints")
        if not isinstance(wps, list) or not wps or not all(isinstance(w, dict) for w in wps):
            return data
        wps = [dict(w) for w in wps]
        for w in wps[:-1]:
            w.setdefault("on_arrival", "next")
        mission = {**data["mission"], "waypoints": wps}
        out = {**data, "mission": mission}
        if "goal" not in data:
            out["goal"] = dict(wps[-1])
        return out

    @property
    def legs(self) -> list[GoalSpec]:
        """The goals in order: the mission's waypoints, or the one goal."""
        return list(self.mission.waypoints) if self.mission is not None else [self.goal]

    def _check_legs(self) -> None:
        legs = self.legs
        if self.mission is not None:
            last = legs[-1]
            if (self.goal.x, self.goal.y, self.goal.radius, self.goal.on_arrival) != (
                    last.x, last.y, last.radius, last.on_arrival):
                raise ValueError("give either [goal] or [mission] (a mission's goal is its last "
                                 "waypoint)")
        aim = self.planner.aim_radius
        for i, g in enumerate(legs):
            where = f"mission.waypoints.{i}" if self.mission is not None else "goal"
            if aim is not None and aim > g.radius:
                raise ValueError(f"planner.aim_radius = {aim} m is larger than {where}.radius "
                                 f"= {g.radius} m; give at most the smallest goal radius")
            if g.on_arrival == "next" and i == len(legs) - 1:
                raise ValueError(f"{where}.on_arrival = 'next' but there is no next waypoint; "
                                 "use 'stop' or 'continue'")
            if g.on_arrival != "next" and i < len(legs) - 1:
                raise ValueError(f"{where}.on_arrival = {g.on_arrival!r}: a waypoint before the "
                                 "last goes on to the 'next'")
            a = (self.start.x, self.start.y) if i == 0 else (legs[i - 1].x, legs[i - 1].y)
            dist = math.hypot(g.x - a[0], g.y - a[1])
            if dist <= g.radius:
                prev = f"mission.waypoints.{i - 1}" if i else "start"
                raise ValueError(f"{where}: the leg starts inside the goal radius: {prev} is "
                                 f"{dist:.2f} m from {where}.x, {where}.y, within "
                                 f"{where}.radius = {g.radius} m; move one of them")
            if dist >= self.planner.r_max:
                raise ValueError(f"planner.r_max ({self.planner.r_max} m) must exceed the "
                                 f"distance of every leg ({where}: {dist:.1f} m)")
            target = g.radius if aim is None else aim
            if self.planner.dr > target / 2:
                name = f"{where}.radius" if aim is None else "planner.aim_radius"
                raise ValueError(f"planner.dr ({self.planner.dr} m) must be at most "
                                 f"{name} / 2 ({target / 2} m) to resolve the target")

    @model_validator(mode="after")
    def _check(self) -> Scenario:
        self._check_legs()
        m = self.measurement
        if (m.wind_speed_noise or m.wind_direction_noise_deg) and not self.sensing.is_perfect:
            raise ValueError("measurement: wind noise on the true wind applies with perfect "
                             "sensing only; with [sensing] the anemometer's noise is set in "
                             "sensing.anemometer")
        ratio = self.sim.dt_control / self.sim.dt
        if abs(ratio - round(ratio)) > 1e-9:
            raise ValueError(f"sim.dt_control ({self.sim.dt_control}) must be a whole multiple "
                             f"of sim.dt ({self.sim.dt})")
        if self.controller.kind != "los" and abs(self.controller.nmpc.dt
                                                 - self.sim.dt_control) > 1e-12:
            raise ValueError(f"controller.nmpc.dt ({self.controller.nmpc.dt}) must equal "
                             f"sim.dt_control ({self.sim.dt_control})")
        return self

    # ---------------------------------------------------------------- helpers
    def with_changes(self, **changes: Any) -> Scenario:
        """A validated copy with (nested) fields replaced, e.g. ``controller={"kind": "los"}``."""
        data = self.model_dump(exclude_none=True)
        for key, val in changes.items():
            if isinstance(val, dict) and isinstance(data.get(key), dict):
                data[key] = _merge(data[key], val)
            else:
                data[key] = val
        out = validate_mapping(Scenario, data, f"{self.source} (modified)")
        return check_planner(out.model_copy(update={"source": self.source}))

    def resolved(self) -> dict[str, Any]:
        """The scenario with every default filled in (stored next to results)."""
        return self.model_dump(mode="json", exclude_none=True)


def _merge(a: dict, b: dict) -> dict:
    out = dict(a)
    for k, v in b.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def _is_shipped_name(value: str) -> bool:
    return "/" not in value and "\\" not in value and not value.endswith((".toml", ".pol"))


def _resolve_file(value: str, base: Path, source: str, key: str, kind: str) -> str:
    """``value`` (a shipped name, or a path relative to the scenario file) as a checked path."""
    if _is_shipped_name(value):
        return value
    p = Path(value).expanduser()
    if not p.is_absolute():
        p = base / p
    if not p.is_file():
        what = "is a folder" if p.is_dir() else "does not exist"
        raise ConfigError(f"{source}: key '{key}': {kind} {p} {what} (a relative path is read "
                          "from the scenario file's folder)", source=source, key=key)
    return str(p)


def resolve_files(sc: Scenario, base: Path) -> Scenario:
    """The scenario with ``boat`` and ``planner.polar`` checked and made absolute.

    A shipped name stays as it is; a path is read relative to ``base`` (the folder of the
    file that names it) and must be a file that loads. The boat file and the polar are
    validated here, so a bad one is reported at load, naming the scenario and the key.
    """
    from sailnav.model.params import load_boat

    src = sc.source
    boat = _resolve_file(sc.boat, base, src, "boat", "boat file")
    try:
        load_boat(boat)
    except ConfigError as exc:
        raise ConfigError(f"{src}: key 'boat':\n{exc}", source=src, key="boat") from None
    updates: dict[str, Any] = {"boat": boat}
    plant = sc.plant
    if plant.boat is not None:
        pb = _resolve_file(plant.boat, base, src, "plant.boat", "boat file")
        try:
            load_boat(pb)
        except ConfigError as exc:
            raise ConfigError(f"{src}: key 'plant.boat':\n{exc}", source=src,
                              key="plant.boat") from None
        plant = plant.model_copy(update={"boat": pb})
        updates["plant"] = plant
    if plant.perturb.entries():
        plant.perturb.check(load_boat(plant.boat or boat), src)
    if sc.planner.polar != "model":
        from sailnav.planner import load_polar

        pol = _resolve_file(sc.planner.polar, base, src, "planner.polar", "polar file")
        try:
            load_polar(pol)
        except ConfigError as exc:
            raise ConfigError(f"{src}: key 'planner.polar':\n{exc}", source=src,
                              key="planner.polar") from None
        updates["planner"] = sc.planner.model_copy(update={"polar": pol})
    return sc.model_copy(update=updates)


def check_planner(sc: Scenario) -> Scenario:
    """Validate the planner problem a scenario implies (ranges, grid memory) before any run.

    Raises
    ------
    sailnav.errors.ConfigError
        Naming the scenario file, its ``[planner]`` table and the planner's own key.
    """
    from sailnav.planner import PlannerProblem
    from sailnav.study.cache import planner_problem

    for leg in range(len(sc.legs)):
        PlannerProblem.from_mapping(planner_problem(sc, leg), f"{sc.source} [planner]")
    if sc.planner.objective == "deadline" and len(sc.legs) > 1:
        raise ConfigError(f"{sc.source}: key 'planner.objective': 'deadline' plans one leg "
                          f"(the deadline counts from the start), this scenario has "
                          f"{len(sc.legs)}; use one goal or objective = 'expected_time'",
                          source=sc.source, key="planner.objective")
    return sc


def load_scenario(path: str | Path) -> Scenario:
    """Load and validate a scenario file.

    Relative ``boat`` and ``planner.polar`` paths are read from the scenario file's folder;
    both files are checked here (:func:`resolve_files`).

    Raises
    ------
    sailnav.errors.ConfigError
        Naming the file, the key and the allowed values.
    """
    path = Path(path)
    data = load_toml(path)
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: not a TOML table", source=str(path))
    sc = validate_mapping(Scenario, data, str(path))
    sc = sc.model_copy(update={"source": str(path)})
    return check_planner(resolve_files(sc, path.resolve().parent))
