"""The study file: scenarios x controllers x seeds, validated on load.

A study (TOML) names scenario files, the controllers to run on each and the number of
wind/wave seeds. Seeds come from ``numpy.random.SeedSequence(seed).spawn(n_seeds)``, each
child turned into an integer run seed (``generate_state(1)[0]``, the same derivation as
``sailnav reproduce``'s seed spread), and are shared by every scenario and controller: the
runs are *paired*, so controllers are compared on the same wind and wave realisations.

Example (the shipped ``sailnav/data/studies/comparison_200.toml``)::

    name = "comparison_200"
    seed = 1
    n_seeds = 200
    scenarios = ["../scenarios/comparison.toml"]
    pairs = [["aware", "baseline"], ["aware", "los"], ["baseline", "los"]]

    [[controllers]]
    kind = "baseline"

    [[controllers]]
    kind = "aware"

    [[controllers]]
    kind = "los"
    los = { corridor = 8.0 }

    [output]
    keep = ["x", "y", "psi", "aw_angle", "delta_r", "delta_s_bar"]

    [execution]
    run_timeout = 600.0     # s per run (default: 300 s + 10 x the scenario's duration)

Unknown keys, missing keys and values out of range raise
:class:`~sailnav.errors.ConfigError` naming the file, the key and the allowed values, before
any run starts; so do scenario files that do not load and overrides that do not validate.
A study may also give a factorial matrix of scenario variants (``[matrix]``): a base
scenario, overrides for every matrix cell, and axes of named levels, each level a set of
overrides (and optionally another scenario file); the cells are the product of the levels,
named by joining the level names with ``-``::

    [matrix]
    base = "../scenarios/comparison.toml"
    overrides = { duration = 90.0, goal = { on_arrival = "stop" } }

    [[matrix.axes]]
    name = "wind"
    levels = [{ name = "reconstruction" },
              { name = "sigma10", overrides = { wind = { sigma = 0.1745 } } },
              { name = "veer", path = "../scenarios/comparison_veer.toml" }]

    [[matrix.axes]]
    name = "sensing"
    levels = [{ name = "perfect" },
              { name = "realistic", overrides = { sensing = { preset = "realistic" } } }]

The ``scenarios`` entries, if any, are extra cells after the matrix cells.

See ``docs/studies.md``.
"""

from __future__ import annotations

import hashlib
import json
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any

import numpy as np
from pydantic import (
    BaseModel,
    Field,
    ValidationError,
    field_validator,
    model_validator,
)

from sailnav.errors import ConfigError, clean_key, format_validation_error, load_toml
from sailnav.model.yacht import STATE_NAMES
from sailnav.schema import Strict
from sailnav.study.scenario import ControllerKind, Scenario, load_scenario

__all__ = [
    "KEEPABLE",
    "MAX_ENSEMBLE_BYTES",
    "MAX_MATRIX_CELLS",
    "MAX_SEED",
    "RESERVED_AXIS_NAMES",
    "Cell",
    "ControllerEntry",
    "ExecutionSpec",
    "MatrixAxis",
    "MatrixLevel",
    "MatrixSpec",
    "OutputSpec",
    "RunTask",
    "ScenarioEntry",
    "StatsSpec",
    "Study",
    "StudySpec",
    "build_study",
    "config_hash",
    "load_study",
    "run_seeds",
    "same_study",
    "validate_study_mapping",
]

KEEPABLE = (*STATE_NAMES, "delta_r", "delta_s_bar", "wind_speed", "wind_direction_to",
            "wind_speed_measured", "wind_direction_measured", "ref_x", "ref_y", "ref_psi",
            "ref_speed", "aw_angle", "solve_time", "iterations", "fallback",
            "margin_sway", "margin_yaw_rate", "margin_roll", "margin_surge")
"""Per-step variables of a run that a study can keep in its ensemble (``output.keep``)."""

_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]{0,63}$")
_NAME_RULE = ("letters, digits, '.', '_' and '-', starting with a letter or digit, at most "
              "64 characters")

_LEVEL = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._]{0,31}$")
_LEVEL_RULE = ("letters, digits, '.' and '_', starting with a letter or digit, at most 32 "
               "characters (no '-': it joins the level names of a cell)")

MAX_MATRIX_CELLS = 10000
"""Largest number of cells a study's matrix may have (the product of its axes' levels)."""

MAX_SEED = 2**63 - 1
"""Largest study or bootstrap seed (stored as a 64-bit integer in the outputs)."""

MAX_ENSEMBLE_BYTES = 4 * 2**30
"""Largest ensemble (runs x time grid x kept variables, float64) a study may build."""

DEFAULT_TIMEOUT_BASE = 300.0
DEFAULT_TIMEOUT_FACTOR = 10.0
"""Default per-run time limit: ``DEFAULT_TIMEOUT_BASE + DEFAULT_TIMEOUT_FACTOR * duration``
seconds (room for a first-run solver compile, and a run ten times slower than real time)."""

StrictCount = Annotated[int, Field(strict=True)]




class ScenarioEntry(Strict):
    """A scenario of the study: its file and optional changes.

    ``path`` is relative to the study file. ``name`` (default: the scenario's own) labels
    the results; ``overrides`` are applied with ``Scenario.with_changes`` (nested tables
    merge), after the study-wide ``[overrides]``.
    """

    path: str
    name: str | None = None
    overrides: dict[str, Any] = {}


class MatrixLevel(Strict):
    """One level of a matrix axis: a name and what it changes.

    ``overrides`` are merged into the cell's scenario (nested tables merge); ``path``
    (relative to the study file) replaces the matrix's base scenario file for the cells of
    this level (at most one level of a cell may set it).
    """

    name: str
    path: str | None = None
    overrides: dict[str, Any] = {}

    @field_validator("name")
    @classmethod
    def _name(cls, v: str) -> str:
        if not _LEVEL.match(v):
            raise ValueError(f"level name {v!r}: use {_LEVEL_RULE}")
        return v


RESERVED_AXIS_NAMES = ("cell", "controller", "scenario", "kind", "seed", "seed_index", "run",
                       "runs", "n", "arrived", "arrival_rate", "arrival_lo", "arrival_hi",
                       "arrival_time_median", "min_distance_median", "zone_time_median",
                       "zone_stalled_mean", "zone_sailing_mean", "fallbacks_mean", "failed",
                       "axis", "level", "metric", "factors", "paired", "rel", "rel_lo",
                       "rel_hi", "rel_median")
"""Names an axis may not take (they are columns of the report's tables)."""


class MatrixAxis(Strict):
    """A factor of the matrix: its name and its levels (names unique within the axis)."""

    name: str
    levels: Annotated[list[MatrixLevel], Field(min_length=1, max_length=1000)]

    @field_validator("name")
    @classmethod
    def _name(cls, v: str) -> str:
        if not _LEVEL.match(v):
            raise ValueError(f"axis name {v!r}: use {_LEVEL_RULE}")
        if v in RESERVED_AXIS_NAMES:
            raise ValueError(f"axis name {v!r} is reserved (a column of the report); not one "
                             f"of {', '.join(RESERVED_AXIS_NAMES)}")
        return v

    @model_validator(mode="after")
    def _unique(self) -> MatrixAxis:
        names = [lv.name for lv in self.levels]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"axis {self.name!r}: level names used twice: {dup}")
        return self


class MatrixSpec(Strict):
    """A factorial matrix of scenario variants (see the module docstring).

    ``base``: the scenario file (relative to the study file); ``overrides``: applied to
    every matrix cell (after the study-wide ``[overrides]``, before the levels'); ``axes``:
    the factors, in order (the first varies slowest in the cell order). The cells are the
    product of the levels, at most :data:`MAX_MATRIX_CELLS`.
    """

    base: str
    overrides: dict[str, Any] = {}
    axes: Annotated[list[MatrixAxis], Field(min_length=1, max_length=16)]

    @model_validator(mode="after")
    def _check(self) -> MatrixSpec:
        names = [a.name for a in self.axes]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"axis names used twice: {dup}")
        n = 1
        for a in self.axes:
            n *= len(a.levels)
        if n > MAX_MATRIX_CELLS:
            raise ValueError(f"the axes make {n} cells (the product of their levels); at "
                             f"most {MAX_MATRIX_CELLS}")
        return self

    def combinations(self) -> list[tuple[tuple[int, MatrixLevel], ...]]:
        """Every cell as ``((level index, level), ...)`` per axis; first axis slowest."""
        import itertools

        return list(itertools.product(*[list(enumerate(a.levels)) for a in self.axes]))


class ControllerEntry(Strict):
    """A controller of the study.

    ``kind`` is one of ``baseline``, ``aware``, ``los``, ``multistage``; ``label`` (default:
    the kind) names it in the results; ``nmpc``, ``los`` and ``multistage`` are merged into
    the scenario's ``[controller.nmpc]``, ``[controller.los]`` and
    ``[controller.multistage]`` tables.
    """

    kind: ControllerKind
    label: str | None = None
    nmpc: dict[str, Any] = {}
    los: dict[str, Any] = {}
    multistage: dict[str, Any] = {}

    @property
    def name(self) -> str:
        """The label, or the kind."""
        return self.label or self.kind


class OutputSpec(Strict):
    """What the study keeps.

    ``keep``: per-step variables stored in the ensemble (dims run x time) on a common grid of
    step ``time_step`` (s); ``full_runs``: also write each run's full NetCDF under
    ``runs/``; ``figures``: draw the study figures.
    """

    keep: list[str] = ["x", "y", "psi", "phi", "u", "aw_angle", "delta_r", "delta_s_bar",
                       "wind_direction_to"]
    time_step: Annotated[float, Field(gt=0, le=10)] = 0.2
    full_runs: bool = False
    figures: bool = True

    @field_validator("keep")
    @classmethod
    def _known(cls, v: list[str]) -> list[str]:
        bad = [k for k in v if k not in KEEPABLE]
        if bad:
            raise ValueError(f"unknown variable(s) {bad}; allowed: {', '.join(KEEPABLE)}")
        if len(set(v)) != len(v):
            raise ValueError("duplicate variables")
        return v


class StatsSpec(Strict):
    """Bootstrap settings: resamples, confidence level and the bootstrap's own seed."""

    bootstrap: Annotated[int, Field(strict=True, ge=100, le=100000)] = 2000
    confidence: Annotated[float, Field(gt=0.5, lt=1)] = 0.95
    seed: Annotated[int, Field(strict=True, ge=0, le=MAX_SEED)] = 0


class ExecutionSpec(Strict):
    """How the runs execute (not part of what a run computes).

    ``run_timeout``: seconds a run may take before it is stopped and recorded as
    ``timed_out`` (default: 300 s + 10 x the scenario's duration; at most a week).
    """

    run_timeout: Annotated[float, Field(gt=0, le=7 * 86400, allow_inf_nan=False)] | None = None


class StudySpec(Strict):
    """The study file's top level (see the module docstring)."""

    name: str
    description: str = ""
    seed: Annotated[int, Field(strict=True, ge=0, le=MAX_SEED)] = 0
    n_seeds: Annotated[int, Field(strict=True, ge=1, le=100000)]
    scenarios: list[str | ScenarioEntry] = []
    matrix: MatrixSpec | None = None
    controllers: Annotated[list[ControllerEntry], Field(min_length=1)]
    pairs: list[tuple[str, str]] | None = None
    overrides: dict[str, Any] = {}
    output: OutputSpec = OutputSpec()
    statistics: StatsSpec = StatsSpec()
    execution: ExecutionSpec = ExecutionSpec()

    @field_validator("name")
    @classmethod
    def _name(cls, v: str) -> str:
        if not _NAME.match(v):
            raise ValueError(f"the name must use {_NAME_RULE}")
        return v

    @model_validator(mode="after")
    def _check(self) -> StudySpec:
        if not self.scenarios and self.matrix is None:
            raise ValueError("give 'scenarios' (a list of scenario files or entries) and/or a "
                             "'[matrix]': the study has no cell")
        labels = [c.name for c in self.controllers]
        if len(set(labels)) != len(labels):
            raise ValueError(f"controllers: labels must be unique, got {labels} (set "
                             "'label')")
        for lab in labels:
            if not _NAME.match(lab):
                raise ValueError(f"controllers: label {lab!r}: use {_NAME_RULE}")
        for a, b in self.pairs or []:
            if a not in labels or b not in labels or a == b:
                raise ValueError(f"pairs: ({a!r}, {b!r}): both must be distinct labels of "
                                 f"the [[controllers]], one of {labels}")
        return self

    def pair_list(self) -> list[tuple[str, str]]:
        """The paired comparisons ``(a, b)`` (``a - b``): as given, else every pair in order."""
        if self.pairs is not None:
            return [tuple(p) for p in self.pairs]
        labels = [c.name for c in self.controllers]
        return [(labels[i], labels[j]) for i in range(len(labels))
                for j in range(i + 1, len(labels))]


def run_seeds(seed: int, n: int) -> list[int]:
    """``n`` integer run seeds from ``SeedSequence(seed).spawn(n)`` (a prefix is stable)."""
    kids = np.random.SeedSequence(seed).spawn(n)
    seeds = [int(k.generate_state(1)[0]) for k in kids]
    if len(set(seeds)) != len(seeds):  # pragma: no cover - 32-bit collision
        raise ConfigError(f"study seed {seed}: two of the {n} derived run seeds coincide; "
                          "choose another seed", key="seed")
    return seeds


@dataclass(frozen=True)
class RunTask:
    """One run of a study: everything a worker needs (picklable).

    Attributes
    ----------
    run_id
        ``<scenario>_<controller>_<seed>``: the run's file stem.
    scenario_name, controller, kind
        Labels of the cell and the controller kind.
    seed_index, seed
        Position in the study's seed list and the integer seed of the run.
    scenario
        The resolved scenario (controller kind and overrides applied).
    keep, time_step
        Trajectory variables to return, on a grid of this step from 0 to the duration.
    full
        Also return the run's full dataset.
    config_hash
        Hash of everything that determines the run's record (resolved scenario, seed, kept
        variables, grid); a finished record is reused only when it matches.
    timeout
        Seconds the run may take (``execution.run_timeout`` or the default from the
        duration); not part of the hash.
    """

    run_id: str
    scenario_name: str
    controller: str
    kind: str
    seed_index: int
    seed: int
    scenario: Scenario
    keep: tuple[str, ...]
    time_step: float
    full: bool
    config_hash: str
    timeout: float | None = None


@dataclass(frozen=True)
class Cell:
    """A (scenario, controller) combination with its resolved scenario.

    ``factors``: for a matrix cell, ``((axis, level), ...)`` in axis order; empty otherwise.
    """

    scenario_name: str
    controller: str
    kind: str
    scenario: Scenario
    factors: tuple[tuple[str, str], ...] = ()


@dataclass(frozen=True)
class Study:
    """A loaded, validated study: the spec, its cells and its seeds.

    Attributes
    ----------
    spec
        The validated file.
    source
        The study file (or ``"<memory>"``).
    cells
        Scenario x controller combinations, in file order (scenario-major).
    seeds
        The integer run seeds (``n_seeds`` of them).
    """

    spec: StudySpec
    source: str
    cells: tuple[Cell, ...]
    seeds: tuple[int, ...]

    @property
    def name(self) -> str:
        """The study's name."""
        return self.spec.name

    @property
    def scenario_names(self) -> list[str]:
        """Scenario labels, in file order."""
        return list(dict.fromkeys(c.scenario_name for c in self.cells))

    @property
    def controller_names(self) -> list[str]:
        """Controller labels, in file order."""
        return [c.name for c in self.spec.controllers]

    def tasks(self, n_seeds: int | None = None) -> list[RunTask]:
        """The runs, seed-major (every cell of seed 0, then seed 1, ...).

        Parameters
        ----------
        n_seeds
            Use only the first ``n_seeds`` seeds (a prefix of the full study: the same runs).
        """
        n = len(self.seeds) if n_seeds is None else min(int(n_seeds), len(self.seeds))
        out = self.spec.output
        keep = tuple(out.keep)
        tasks: list[RunTask] = []
        limit = self.spec.execution.run_timeout
        for i, seed in enumerate(self.seeds[:n]):
            for c in self.cells:
                h = config_hash(c.scenario, seed, keep, out.time_step, out.full_runs)
                timeout = limit if limit is not None else (
                    DEFAULT_TIMEOUT_BASE + DEFAULT_TIMEOUT_FACTOR * float(c.scenario.duration))
                tasks.append(RunTask(timeout=timeout,
                    run_id=f"{c.scenario_name}_{c.controller}_{seed}",
                    scenario_name=c.scenario_name, controller=c.controller, kind=c.kind,
                    seed_index=i, seed=seed, scenario=c.scenario, keep=keep,
                    time_step=out.time_step, full=out.full_runs, config_hash=h))
        ids = [t.run_id for t in tasks]
        if len(set(ids)) != len(ids):
            raise ConfigError(f"{self.source}: two runs share a file name; rename a scenario "
                              "or a controller label", source=self.source, key="name")
        return tasks

    def identity(self) -> dict[str, Any]:
        """What makes two studies the same study.

        :meth:`resolved` without the file name, the execution settings and the seeds count.
        """
        return _identity(self.resolved())

    def resolved(self) -> dict[str, Any]:
        """The study with every default filled in, and the resolved scenario of each cell."""
        return {"study": self.spec.model_dump(mode="json"), "source": self.source,
                "seeds": list(self.seeds),
                "cells": [{"scenario": c.scenario_name, "controller": c.controller,
                           "kind": c.kind, "resolved": c.scenario.resolved(),
                           **({"factors": dict(c.factors)} if c.factors else {})}
                          for c in self.cells]}


def _identity(resolved: dict[str, Any]) -> dict[str, Any]:
    spec = {k: v for k, v in (resolved.get("study") or {}).items()
            if k not in ("execution", "n_seeds")}
    return {"study": spec, "cells": resolved.get("cells")}


def same_study(a: dict[str, Any], b: dict[str, Any]) -> bool:
    """Whether two resolved studies (:meth:`Study.resolved`) are the same study.

    Same identity, and the seeds of one a prefix of the other's: a study run with more or
    fewer seeds is the same study.
    """
    try:
        sa, sb = list(a.get("seeds") or []), list(b.get("seeds") or [])
    except TypeError:
        return False
    n = min(len(sa), len(sb))
    return _identity(a) == _identity(b) and sa[:n] == sb[:n]


def config_hash(scenario: Scenario, seed: int, keep: tuple[str, ...], time_step: float,
                full: bool) -> str:
    """SHA-256 of what determines a run's record."""
    blob = json.dumps({"scenario": scenario.resolved(), "seed": int(seed), "keep": list(keep),
                       "time_step": float(time_step), "full": bool(full)}, sort_keys=True,
                      default=str)
    return hashlib.sha256(blob.encode()).hexdigest()


def _apply(sc: Scenario, changes: dict[str, Any], where: str) -> Scenario:
    if not changes:
        return sc
    try:
        return sc.with_changes(**changes)
    except ConfigError as exc:
        raise ConfigError(f"{where}: the overrides do not validate:\n{exc}",
                          source=exc.source, key=where) from None


def _load_scenario(path: Path, source: str, key: str) -> Scenario:
    if not path.is_file():
        what = "is not a file" if path.exists() else "not found"
        raise ConfigError(f"{source}: key '{key}': scenario file {path} {what}",
                          source=source, key=key)
    try:
        return load_scenario(path)
    except ConfigError as exc:
        raise ConfigError(f"{source}: key '{key}': scenario file {path}:\n{exc}",
                          source=source, key=key) from None


def _matrix_scenarios(spec: StudySpec, source: str, base: Path
                      ) -> list[tuple[str, Scenario, tuple[tuple[str, str], ...], str]]:
    """The matrix cells: ``(name, scenario, factors, key)`` in cell order."""
    m = spec.matrix
    if m is None:
        return []
    files: dict[Path, Scenario] = {}

    def scenario_at(p: str, key: str) -> Scenario:
        path = Path(p)
        path = path if path.is_absolute() else base / path
        if path not in files:
            files[path] = _load_scenario(path, source, key)
        return files[path]

    out = []
    for combo in m.combinations():
        file, file_key = m.base, "matrix.base"
        for ai, (li, lv) in enumerate(combo):
            if lv.path is None:
                continue
            if file_key != "matrix.base":
                raise ConfigError(
                    f"{source}: key 'matrix.axes.{ai}.levels.{li}.path': a cell takes its "
                    f"scenario file from one level at most, but this level and "
                    f"'{file_key}' both set 'path'", source=source,
                    key=f"matrix.axes.{ai}.levels.{li}.path")
            file, file_key = lv.path, f"matrix.axes.{ai}.levels.{li}.path"
        sc = scenario_at(file, file_key)
        sc = _apply(sc, spec.overrides, f"{source}: key 'overrides'")
        sc = _apply(sc, m.overrides, f"{source}: key 'matrix.overrides'")
        for ai, (li, lv) in enumerate(combo):
            sc = _apply(sc, lv.overrides,
                        f"{source}: key 'matrix.axes.{ai}.levels.{li}.overrides'")
        name = "-".join(lv.name for _, lv in combo)
        if not _NAME.match(name):
            raise ConfigError(f"{source}: key 'matrix.axes': the cell name {name!r} (its level "
                              f"names joined by '-') must use {_NAME_RULE}; shorten the "
                              "level names", source=source, key="matrix.axes")
        factors = tuple((a.name, lv.name) for a, (_, lv) in zip(m.axes, combo, strict=True))
        out.append((name, sc, factors, "matrix"))
    return out


def build_study(spec: StudySpec, source: str = "<memory>",
                base: Path | None = None) -> Study:
    """Resolve a validated spec: load the scenarios, apply kinds and overrides, derive seeds.

    The matrix cells (if any) come first, in the order of :meth:`MatrixSpec.combinations`,
    then the ``scenarios`` entries.

    Parameters
    ----------
    spec
        The validated study.
    source
        Name of the study file (for messages).
    base
        Folder that scenario paths are relative to (default: the current directory).
    """
    base = Path(".") if base is None else base
    entries = _matrix_scenarios(spec, source, base)
    for i, entry in enumerate(spec.scenarios):
        e = ScenarioEntry(path=entry) if isinstance(entry, str) else entry
        path = Path(e.path)
        path = path if path.is_absolute() else base / path
        sc = _load_scenario(path, source, f"scenarios.{i}")
        sc = _apply(sc, spec.overrides, f"{source}: key 'overrides'")
        sc = _apply(sc, e.overrides, f"{source}: key 'scenarios.{i}.overrides'")
        name = e.name or sc.name
        if not _NAME.match(name):
            raise ConfigError(f"{source}: key 'scenarios.{i}': scenario name {name!r} must use "
                              f"{_NAME_RULE} (set 'name')",
                              source=source, key=f"scenarios.{i}.name")
        entries.append((name, sc, (), f"scenarios.{i}"))
    cells = []
    names: list[str] = []
    for name, sc, factors, key in entries:
        if name in names:
            raise ConfigError(f"{source}: key '{key}': scenario name {name!r} used "
                              "twice (set 'name')", source=source,
                              key=f"{key}.name" if key != "matrix" else key)
        names.append(name)
        for j, c in enumerate(spec.controllers):
            ctl: dict[str, Any] = {"kind": c.kind}
            if c.nmpc:
                ctl["nmpc"] = c.nmpc
            if c.los:
                ctl["los"] = c.los
            if c.multistage:
                ctl["multistage"] = c.multistage
            s = _apply(sc, {"controller": ctl}, f"{source}: key 'controllers.{j}'")
            cells.append(Cell(name, c.name, c.kind, s, factors))
    _check_size(spec, cells, source)
    seeds = run_seeds(spec.seed, spec.n_seeds)
    study = Study(spec=spec, source=source, cells=tuple(cells), seeds=tuple(seeds))
    study.tasks(1)  # run ids unique
    return study


def _check_size(spec: StudySpec, cells: list[Cell], source: str) -> None:
    """Refuse an ensemble too big to hold, before anything runs."""
    if not cells:
        return
    t_max = max(float(c.scenario.duration) for c in cells)
    n_grid = int(t_max / spec.output.time_step) + 1
    n_runs = len(cells) * spec.n_seeds
    n_bytes = 8.0 * n_runs * n_grid * max(1, len(spec.output.keep))
    if n_bytes > MAX_ENSEMBLE_BYTES:
        raise ConfigError(
            f"{source}: key 'output.time_step': the ensemble would hold {n_runs} runs x "
            f"{n_grid} time steps x {len(spec.output.keep)} variables = "
            f"{n_bytes / 2**30:.1f} GiB (limit {MAX_ENSEMBLE_BYTES / 2**30:.0f} GiB); use a "
            "larger output.time_step, fewer output.keep variables or fewer seeds",
            source=source, key="output.time_step")


def _model_at(model: type[BaseModel], loc: tuple) -> type[BaseModel] | None:
    """The pydantic model that holds the key at ``loc`` (``None`` when not a model)."""
    cur: type[BaseModel] | None = model
    for part in loc[:-1]:
        if cur is None or not isinstance(part, str):
            continue
        field = cur.model_fields.get(part)
        if field is None:  # a union tag (e.g. 'ScenarioEntry') in the error location
            continue
        cur = _first_model(field.annotation)
    return cur


def _first_model(ann: Any) -> type[BaseModel] | None:
    if isinstance(ann, type) and issubclass(ann, BaseModel):
        return ann
    for arg in getattr(ann, "__args__", ()) or ():
        m = _first_model(arg)
        if m is not None:
            return m
    meta = getattr(ann, "__origin__", None)
    return _first_model(meta) if meta not in (None, ann) else None


def validate_study_mapping(data: dict[str, Any], source: str) -> StudySpec:
    """Validate a study mapping; unknown keys are reported with the allowed keys."""
    try:
        return StudySpec.model_validate(data)
    except ValidationError as exc:
        err = format_validation_error(exc, source, data)
        lines = str(err).split("\n")
        for e in exc.errors():
            if e["type"] != "extra_forbidden":
                continue
            m = _model_at(StudySpec, tuple(e["loc"]))
            tag = f"key '{clean_key(tuple(e['loc']), data)}':"
            for i, line in enumerate(lines):
                if m is not None and tag in line:
                    lines[i] = line.replace("allowed keys are the documented ones",
                                            "allowed keys: " + ", ".join(m.model_fields))
        raise ConfigError("\n".join(lines), source=source, key=err.key) from None


def load_study(path: str | Path) -> Study:
    """Load, validate and resolve a study file.

    Raises
    ------
    sailnav.errors.ConfigError
        Naming the file, the key and the allowed values (or the scenario file at fault).
    """
    path = Path(path)
    if path.exists() and not path.is_file():
        raise ConfigError(f"{path}: not a file (a study file is a TOML file)", source=str(path))
    try:
        data = load_toml(path)
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: cannot be read as TOML text: {exc}",
                          source=str(path)) from None
    if not isinstance(data, dict):  # pragma: no cover - tomllib always gives a table
        raise ConfigError(f"{path}: not a TOML table", source=str(path))
    spec = validate_study_mapping(data, str(path))
    return build_study(spec, str(path), path.parent)

