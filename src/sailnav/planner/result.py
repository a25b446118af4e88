"""The planner's result: value, feedback policy, grid, controls, settings, statistics.

Saved as NetCDF (xarray, written atomically) with the resolved settings, the solver
statistics and the package versions in the attributes; :meth:`PlanResult.load` restores an
equal object.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from sailnav.errors import ConfigError
from sailnav.io import package_versions
from sailnav.planner.controls import ControlSet
from sailnav.planner.grid import Grid
from sailnav.planner.lookup import policy_many, rule_code, value_many
from sailnav.planner.netcdf import (
    control_set_from,
    control_set_variables,
    label_grid,
    read_result,
    write_dataset,
)
from sailnav.planner.problem import PlannerProblem

if TYPE_CHECKING:
    import xarray as xr
    from matplotlib.figure import Figure

__all__ = ["FORMAT", "PlanResult", "PolicyLookup", "SolveStats"]

FORMAT = "sailnav.planner.PlanResult/1"
"""Format tag written into saved files."""


@dataclass(frozen=True)
class SolveStats:
    """How the solve went.

    Attributes
    ----------
    sweeps
        Number of Gauss-Seidel sweeps, the last one included.
    converged
        Whether the last sweep changed no value by more than the tolerance.
    changes
        Largest change of each sweep.
    row_updates
        Rows computed, in units of full sweeps (rows whose inputs changed by less than the
        tolerance since they were last computed are skipped).
    wall_time
        Wall time of the sweeps (s), without building the problem.
    threads
        Threads used by the sweeps.
    threading_layer
        Numba threading layer of the process.
    """

    sweeps: int
    converged: bool
    changes: tuple[float, ...]
    row_updates: float
    wall_time: float
    threads: int
    threading_layer: str


class PolicyLookup(NamedTuple):
    """Feedback policy at some states.

    Attributes
    ----------
    switch
        True where the policy switches tack now.
    angle
        Steering angle off the wind (rad) of the current tack (valid also where it switches).
    speed
        Boat speed of that control.
    index
        Index of the control in :attr:`PlanResult.controls`.
    """

    switch: np.ndarray
    angle: np.ndarray
    speed: np.ndarray
    index: np.ndarray


def _tack_index(tack: np.ndarray) -> np.ndarray:
    tack = np.asarray(tack)
    if not np.all((tack == 1) | (tack == 2)):
        raise ConfigError(f"key 'tack': must be 1 or 2, got {np.unique(tack).tolist()}",
                          key="tack")
    return (tack - 1).astype(np.int64)


@dataclass(frozen=True, eq=False)
class PlanResult:
    """Value function and policy on the grid ``(r, tack, theta)``.

    Attributes
    ----------
    problem
        The settings solved.
    grid
        The grid (row 0 is the target boundary).
    controls
        The control set (angles off the wind and speeds).
    value
        Expected time to the target ``V[i, q - 1, j]`` (s), shape ``grid.shape``.
    control
        Index of the best steering control of every node (-1 on row 0).
    switch
        True where switching tack is better than steering.
    stats
        Solver statistics.
    metadata
        Creation time and package versions.
    """

    problem: PlannerProblem
    grid: Grid
    controls: ControlSet
    value: np.ndarray
    control: np.ndarray
    switch: np.ndarray
    stats: SolveStats
    metadata: dict[str, Any] = field(default_factory=lambda: {
        "created": datetime.now(UTC).isoformat(timespec="seconds"),
        "versions": package_versions()})

    # ------------------------------------------------------------------ lookup
    def _states(self, r: Any, theta: Any, tack: Any) -> tuple[np.ndarray, ...]:
        r, theta, tack = np.broadcast_arrays(np.asarray(r, float), np.asarray(theta, float),
                                             np.asarray(tack))
        shape = r.shape
        return (shape, np.ascontiguousarray(r.ravel()), np.ascontiguousarray(theta.ravel()),
                _tack_index(tack.ravel()))

    def value_at(self, r: Any, theta: Any, tack: Any) -> np.ndarray:
        """Expected time to the target at continuous states (bilinear in ``r`` and ``theta``).

        Parameters
        ----------
        r
            Distance to the goal (m); 0 inside the target, the last row beyond ``r_max``.
        theta
            Counter-clockwise angle from the upwind direction to the line of sight (rad).
        tack
            1 or 2. Arguments broadcast against each other.
        """
        shape, r, th, q = self._states(r, theta, tack)
        out = np.empty(r.shape)
        value_many(self.value, self.grid.r_min, self.grid.dr, r, th, q, out)
        return out.reshape(shape)

    def policy_at(self, r: Any, theta: Any, tack: Any, rule: str = "majority"
                  ) -> PolicyLookup:
        """Feedback policy at continuous states (see :mod:`sailnav.planner.lookup`)."""
        shape, r, th, q = self._states(r, theta, tack)
        sw = np.empty(r.shape, dtype=np.int8)
        k = np.empty(r.shape, dtype=np.int64)
        policy_many(self.control, self.switch.view(np.int8), self.grid.r_min, self.grid.dr,
                    r, th, q, rule_code(rule), sw, k)
        kk = np.maximum(k, 0)
        return PolicyLookup((sw != 0).reshape(shape), self.controls.angle[kk].reshape(shape),
                            self.controls.speed[kk].reshape(shape), k.reshape(shape))

    def closed_form_upwind(self, r: float) -> float:
        """Deterministic value with the target dead upwind: ``(r - R_B) / VMG* + C``."""
        vmg, _ = self.controls.best_vmg()
        return (r - self.problem.target_radius) / vmg + self.problem.tack_time

    # -------------------------------------------------------------------- I/O
    def to_dataset(self) -> xr.Dataset:
        """The result as an :class:`xarray.Dataset` (dims ``tack, r, theta``)."""
        import xarray as xr

        def qrt(a: np.ndarray) -> np.ndarray:
            return np.ascontiguousarray(np.transpose(a, (1, 0, 2)))

        dims = ("tack", "r", "theta")
        ds = xr.Dataset(
            {
                "value": (dims, qrt(self.value), {"units": "s",
                                                  "long_name": "expected time to target"}),
                "control_index": (dims, qrt(self.control)),
                "switch": (dims, qrt(self.switch.astype(np.int8))),
                **control_set_variables(self.controls),
            },
            coords={"tack": [1, 2], "r": self.grid.r, "theta": self.grid.theta},
            attrs={
                "format": FORMAT,
                "problem": self.problem.model_dump_json(),
                "grid": json.dumps(asdict(self.grid)),
                "stats": json.dumps(asdict(self.stats)),
                "metadata": json.dumps(self.metadata),
            },
        )
        return label_grid(ds)

    @classmethod
    def from_dataset(cls, ds: xr.Dataset) -> PlanResult:
        """Rebuild a result from :meth:`to_dataset`'s output."""
        if ds.attrs.get("format") != FORMAT:
            raise ConfigError(f"not a planner result (format {ds.attrs.get('format')!r}, "
                              f"expected {FORMAT!r})", key="format")

        def rqt(name: str, dtype: Any) -> np.ndarray:
            return np.ascontiguousarray(np.transpose(ds[name].values, (1, 0, 2))).astype(dtype)

        st = json.loads(ds.attrs["stats"])
        st["changes"] = tuple(st["changes"])
        return cls(
            problem=PlannerProblem.model_validate_json(ds.attrs["problem"]),
            grid=Grid(**json.loads(ds.attrs["grid"])),
            controls=control_set_from(ds),
            value=rqt("value", float), control=rqt("control_index", np.int16),
            switch=rqt("switch", bool), stats=SolveStats(**st),
            metadata=json.loads(ds.attrs["metadata"]),
        )

    def save(self, path: str | Path) -> Path:
        """Write the result to a NetCDF file atomically; returns the path."""
        return write_dataset(self.to_dataset(), path)

    @classmethod
    def load(cls, path: str | Path) -> PlanResult:
        """Read a result written by :meth:`save`."""
        return read_result(path, cls.from_dataset, "plan.nc", "PlanResult.save")

    # ------------------------------------------------------------------ plots
    def plot(self, paths: Any = None, **kwargs: Any) -> Figure:
        """Value and switch maps of both tacks, with sample paths if given.

        See :func:`sailnav.viz.planner_plots.plot_plan`.
        """
        from sailnav.viz.planner_plots import plot_plan

        return plot_plan(self, paths=paths, **kwargs)

    def plot_value(self, tack: int = 1, **kwargs: Any) -> Any:
        """Value map of one tack (see :func:`sailnav.viz.planner_plots.plot_value`)."""
        from sailnav.viz.planner_plots import plot_value

        return plot_value(self, tack=tack, **kwargs)

    def plot_switch(self, tack: int = 1, **kwargs: Any) -> Any:
        """Switch map of one tack (see :func:`sailnav.viz.planner_plots.plot_switch`)."""
        from sailnav.viz.planner_plots import plot_switch

        return plot_switch(self, tack=tack, **kwargs)
