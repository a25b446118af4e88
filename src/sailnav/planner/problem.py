"""Validated settings of a planner problem (pydantic; unknown keys are rejected).

Physical units throughout: distances in metres, speeds in m/s, times in seconds, the drift
``a`` in rad/s and the volatility ``sigma`` in rad/sqrt(s). The non-dimensional reference
problem of Miles & Vladimirsky is :meth:`PlannerProblem.reference` (same numbers, read as
non-dimensional units). A scenario file embeds the settings as a TOML table, e.g.::

    [planner]
    target_radius = 2.0      # m
    r_max = 100.0            # m
    tack_time = 5.0          # s
    drift = 0.0              # rad/s
    volatility = 0.05        # rad/sqrt(s)
    [planner.polar]
    source = "sun_odyssey_40_8kn"
    wind_speed = 4.0         # m/s
    [planner.grid]
    dr = 0.25                # m
    dtheta = 0.0125          # rad
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, Field, ValidationInfo, field_validator, model_validator

from sailnav.errors import ConfigError, load_toml, validate_mapping
from sailnav.schema import Strict

__all__ = ["BYTES_PER_NODE", "DEFAULT_MAX_MEMORY_MB", "GIVEN_POLAR", "MAX_CONTROLS",
           "MAX_DRIFT", "MAX_LENGTH", "MAX_TIME", "MAX_VOLATILITY", "PUBLISHED_SCHEME",
           "GridSettings", "PlannerProblem", "PolarSettings", "SolverSettings", "estimate_grid"]

MAX_DRIFT = 10.0
"""Largest accepted ``|drift|`` (rad/s): the wind direction turning more than a full circle in
a second is no sailing problem. The solver also bounds the turn during one move (see
:data:`sailnav.planner.solver.MAX_TURN_PER_MOVE`)."""

MAX_VOLATILITY = 10.0
"""Largest accepted ``volatility`` (rad/sqrt(s)); beyond, the wind direction is uniform on the
circle after a hundredth of a second."""

MAX_LENGTH = 1.0e7
"""Largest accepted distance (m): target radius, ``r_max`` and the grid's ``dr``."""

MAX_TIME = 1.0e6
"""Largest accepted time (s): ``tack_time`` and ``tol``."""

MAX_CONTROLS = 3600
"""Largest number of uniform control angles (0.05 deg apart)."""

DEFAULT_MAX_MEMORY_MB = 2000.0
"""Default of ``solver.max_memory_mb``: the largest grid the solver allocates."""

BYTES_PER_NODE = 16
"""Bytes per node (row x angle x tack) of the solver and its result: the value (float64), the
control (int16), the switch flag (int8), the result's copies and masks."""

PUBLISHED_SCHEME = {"foot": "linear", "sweep_order": "forward", "switch_iterations": 1}
"""Solver settings of the scheme as published: the linearised row-wise step and node-by-node
Gauss-Seidel sweeps from the target outward, e.g.
``PlannerProblem.reference(g=4, **PUBLISHED_SCHEME)``."""


GIVEN_POLAR = "given"
"""``polar.source`` of a problem whose polar is passed to ``solve(polar=...)``."""




def estimate_grid(target_radius: float, r_max: float, dr: float, dtheta: float
                  ) -> tuple[int | float, int | float, float]:
    """Rows, angles and memory (MB) of the grid the solver would allocate.

    Uses the rounding of :meth:`sailnav.planner.grid.Grid.from_spacing` without allocating.
    A spacing so fine that a count overflows a float (a subnormal ``dr``) gives the count
    as ``math.inf`` (and infinite memory) instead of raising.
    """
    rows, angles = (r_max - target_radius) / dr, 2.0 * math.pi / dtheta
    n_r = max(1, round(rows)) + 1 if math.isfinite(rows) else math.inf
    n_theta = max(4, round(angles)) if math.isfinite(angles) else math.inf
    return n_r, n_theta, n_r * n_theta * 2 * BYTES_PER_NODE / 1.0e6


class PolarSettings(Strict):
    """Where the boat speeds come from."""

    source: str = Field("sun_odyssey_40_8kn", description="path of a .pol file, the name "
                        "of a table packaged in sailnav/model/data, or 'given': the polar "
                        "is passed to solve() (e.g. the yacht model's own)")
    speed_unit: Literal["kn", "m/s"] = Field("kn", description="unit of the file's speeds")
    tws_unit: Literal["kn", "m/s"] = Field("kn", description="unit of the file's wind speeds")
    wind_speed: float | None = Field(None, gt=0.0, le=100.0, description="true wind speed "
                                     "(m/s) at which the polar is read, in (0, 100]; None for "
                                     "a one-column polar")
    max_speed: float | None = Field(None, gt=0.0, le=1000.0, description="scale all speeds "
                                    "so that the largest equals this, in (0, 1000] (the "
                                    "reference problem uses 0.05)")


class GridSettings(Strict):
    """Discretisation of the state and of the controls."""

    dr: float = Field(gt=0.0, le=MAX_LENGTH, description="row spacing (m); at most "
                      "target_radius / 2")
    dtheta: float = Field(gt=0.0, le=2.0 * math.pi / 16, description="angle spacing (rad); "
                          "rounded so that 2 pi is a whole number of cells")
    controls: Literal["table"] | int = Field("table", description="'table' (the polar's "
                                             "angles) or a number in [3, 3600] of "
                                             "uniform angles")

    @model_validator(mode="after")
    def _check_controls(self) -> GridSettings:
        if not isinstance(self.controls, str) and not 3 <= self.controls <= MAX_CONTROLS:
            raise ValueError(f"controls: a number of uniform angles must be in [3, "
                             f"{MAX_CONTROLS}], got {self.controls}")
        return self


class SolverSettings(Strict):
    """Iteration of the discrete dynamic programming equations."""

    step: Literal["rowwise", "standard"] = Field("rowwise", description="semi-Lagrangian "
                                                 "step: row-wise (nearly causal) or standard")
    foot: Literal["exact", "linear"] = Field("exact", description="row-wise foot point: "
                                             "on the exact straight line of the move, or "
                                             "from the linearised step of the reference "
                                             "scheme")
    sweep_order: Literal["alternate", "forward"] = Field("alternate", description="row "
                                                         "order of the sweeps: alternately "
                                                         "outward and inward, or always "
                                                         "outward from the target")
    switch_iterations: int = Field(50, ge=1, le=1000, description="fixed-point iterations of "
                                   "the switch coupling within a row (row-wise step); 1 is "
                                   "the plain node-by-node Gauss-Seidel order")
    gauss_hermite: int = Field(3, ge=1, le=21, description="Gauss-Hermite points of the "
                               "wind change during a switch")
    tol: float = Field(1e-8, gt=0.0, le=MAX_TIME, description="stop when the largest change "
                       "of a sweep is below this (s), in (0, 1e6]")
    max_sweeps: int = Field(1000, ge=1, le=1_000_000, description="give up after this many "
                            "sweeps, in [1, 1e6]")
    max_memory_mb: float = Field(DEFAULT_MAX_MEMORY_MB, gt=0.0, le=1.0e7, description="refuse "
                                 "a grid whose estimated memory exceeds this (MB)")
    threads: Literal["auto"] | int = Field("auto", description="threads of the row-wise "
                                           "sweep: 'auto' or a number >= 1")

    @model_validator(mode="after")
    def _check_threads(self) -> SolverSettings:
        if not isinstance(self.threads, str) and self.threads < 1:
            raise ValueError(f"threads must be 'auto' or >= 1, got {self.threads}")
        return self


class PlannerProblem(Strict):
    """A minimum-expected-time sailing problem in relative coordinates ``(r, theta, tack)``.

    The target is the disc ``r <= target_radius``; the domain ends at ``r_max`` (a move that
    would leave it is forbidden). The wind direction drifts at ``drift`` and diffuses with
    ``volatility``; a tack switch costs ``tack_time`` during which the boat stays in place
    while the wind keeps changing.
    """

    target_radius: float = Field(gt=0.0, le=MAX_LENGTH, description="R_B: radius of the "
                                 "target disc (m), in (0, 1e7]")
    r_max: float = Field(gt=0.0, le=MAX_LENGTH, description="outer radius of the domain (m), "
                         "in (0, 1e7]")
    tack_time: float = Field(gt=0.0, le=MAX_TIME, description="C: time lost per tack switch "
                             "(s), in (0, 1e6]")
    drift: float = Field(0.0, ge=-MAX_DRIFT, le=MAX_DRIFT, description="a: mean rate of "
                         "change of theta (rad/s), in [-10, 10]; a > 0 means the wind-from "
                         "bearing veers clockwise")
    volatility: float = Field(0.0, ge=0.0, le=MAX_VOLATILITY, description="sigma: volatility "
                              "of the wind direction (rad/sqrt(s)), in [0, 10]")
    polar: PolarSettings = Field(default_factory=PolarSettings)
    grid: GridSettings
    solver: SolverSettings = Field(default_factory=SolverSettings, validate_default=True)

    @model_validator(mode="after")
    def _check_geometry(self) -> PlannerProblem:
        rb, rmax, dr = self.target_radius, self.r_max, self.grid.dr
        if rb >= rmax:
            raise ValueError(f"target_radius must be < r_max = {rmax:g}, got {rb:g}")
        if dr > rb / 2.0:
            raise ValueError(f"grid.dr = {dr:g} is too coarse to resolve the target: allowed "
                             f"(0, target_radius / 2] = (0, {rb / 2.0:g}]")
        if (rmax - rb) / dr < 4.0:
            raise ValueError(f"grid.dr = {dr:g} leaves fewer than 4 rows between "
                             f"target_radius and r_max: allowed (0, {(rmax - rb) / 4.0:g}]")
        return self

    @field_validator("solver")
    @classmethod
    def _check_memory(cls, solver: SolverSettings, info: ValidationInfo) -> SolverSettings:
        # Runs after the other fields (declared before 'solver'); skipped if one was invalid.
        rb, rmax, grid = (info.data.get(k) for k in ("target_radius", "r_max", "grid"))
        if rb is None or rmax is None or grid is None or rb >= rmax:
            return solver
        n_r, n_theta, mb = estimate_grid(rb, rmax, grid.dr, grid.dtheta)
        limit = solver.max_memory_mb
        if mb > limit:
            raise ValueError(
                f"the grid of {n_r} rows x {n_theta} angles x 2 tacks would need about "
                f"{mb:.0f} MB (and roughly {n_r * n_theta * 2 * 1e-6:.0f} s per sweep), "
                f"above max_memory_mb = {limit:g} MB; coarsen grid.dr or "
                "grid.dtheta, reduce r_max, or raise solver.max_memory_mb (sailnav plan "
                "--max-memory MB)")
        return solver

    # ---------------------------------------------------------------- builders
    @classmethod
    def from_mapping(cls, data: dict[str, Any], source: str = "<planner settings>"
                     ) -> PlannerProblem:
        """Validate a mapping; errors are :class:`~sailnav.errors.ConfigError` naming keys."""
        return validate_mapping(cls, data, source)

    @classmethod
    def from_toml(cls, path: str | Path, table: str | None = "planner",
                  solver: dict[str, Any] | None = None) -> PlannerProblem:
        """Read the settings from a TOML file (its ``[planner]`` table, or the whole file).

        A relative ``polar.source`` path is taken relative to the file's folder. ``solver``
        overrides keys of the ``[solver]`` table before validation (e.g. ``max_memory_mb``).
        """
        path = Path(path)
        data = load_toml(path)
        whole = table is None or table not in data
        if table is not None and table in data:
            data = data[table]
        elif table is not None and not set(data) & set(cls.model_fields):
            raise ConfigError(f"{path}: no [{table}] table (nor planner keys at the top level)",
                              source=str(path), key=table)
        if not isinstance(data, dict):
            raise ConfigError(f"{path}: key '{table}': must be a table", source=str(path),
                              key=table)
        polar = data.get("polar")
        src = polar.get("source") if isinstance(polar, dict) else None
        if isinstance(src, str) and "\x00" not in src and (path.parent / src).exists():
            data = {**data, "polar": {**polar, "source": str(path.parent / src)}}
        if solver:
            base = data.get("solver")
            data = {**data, "solver": {**(base if isinstance(base, dict) else {}), **solver}}
        return validate_mapping(cls, data, str(path) if whole else f"{path} [{table}]")

    @classmethod
    def reference(cls, g: int = 4, volatility: float = 0.0, drift: float = 0.0,
                  controls: Literal["table"] | int = "table",
                  step: Literal["rowwise", "standard"] = "rowwise",
                  **solver: Any) -> PlannerProblem:
        """The authors' non-dimensional reference problem at granularity ``g``.

        ``R_B = 0.1``, ``r_max = 2``, ``C = 2``, the Sun Odyssey 40 table (TWS 8 kn) scaled to a
        maximum speed of 0.05, ``dr = 0.02 / g`` and ``dtheta = 0.05 / g`` (rounded to an exactly
        periodic grid: 503 angles at ``g = 4``).

        Parameters
        ----------
        g
            Granularity (>= 1).
        volatility, drift
            ``sigma`` and ``a``.
        controls, step
            Control set and semi-Lagrangian step.
        **solver
            Further :class:`SolverSettings` fields.
        """
        if isinstance(g, bool) or not isinstance(g, int | np.integer) or not 1 <= g <= 1000:
            raise ConfigError(f"key 'g': granularity must be an integer in [1, 1000], got {g!r}",
                              key="g")
        return cls.from_mapping({
            "target_radius": 0.1, "r_max": 2.0, "tack_time": 2.0,
            "drift": drift, "volatility": volatility,
            "polar": {"source": "sun_odyssey_40_8kn", "max_speed": 0.05},
            "grid": {"dr": 0.02 / g, "dtheta": 0.05 / g, "controls": controls},
            "solver": {"step": step, **solver},
        }, source="PlannerProblem.reference")

    def with_changes(self, **changes: Any) -> PlannerProblem:
        """A validated copy with top-level fields replaced (nested ones as mappings)."""
        data = self.model_dump()
        for key, val in changes.items():
            if isinstance(val, dict) and isinstance(data.get(key), dict):
                data[key] = {**data[key], **val}
            elif isinstance(val, BaseModel):
                data[key] = val.model_dump()
            else:
                data[key] = val
        return self.from_mapping(data, source="PlannerProblem.with_changes")
