"""The deadline planner's result: ``w`` on ``(s, r, tack, theta)``, its policy on every layer.

``w(r, theta, q, s)`` is the largest probability of reaching the target within the remaining
time ``s``. The result keeps the policy (steering control and switch flag) on every ``s``
layer ``s_k = k ds`` and ``w`` (float32) on the layers ``value_layers`` (every one by
default). A policy for a remaining time ``s`` is the one of layer ``floor(s / ds)`` (clipped
to ``[1, n_layers]``: past the horizon, the horizon's policy; once the deadline has passed,
the first layer's). Saved as NetCDF with the settings in the attributes.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numba import njit

from sailnav.errors import ConfigError
from sailnav.io import package_versions
from sailnav.planner.controls import ControlSet
from sailnav.planner.grid import Grid
from sailnav.planner.lookup import policy_many, rule_code, value_at
from sailnav.planner.netcdf import (
    control_set_from,
    control_set_variables,
    label_grid,
    read_result,
    write_dataset,
)
from sailnav.planner.problem import PlannerProblem
from sailnav.planner.result import PolicyLookup, _tack_index

if TYPE_CHECKING:
    import xarray as xr
    from matplotlib.figure import Figure

    from sailnav.planner.deadline import DeadlineSettings

__all__ = ["FORMAT", "DeadlineResult", "DeadlineStats"]

FORMAT = "sailnav.planner.DeadlineResult/1"
"""Format tag written into saved files."""


@dataclass(frozen=True)
class DeadlineStats:
    """How the deadline solve went.

    Attributes
    ----------
    layers
        Number of ``s`` steps (``horizon / ds``).
    ds
        Step of the remaining time (s).
    wall_time
        Wall time of the march (s), foot points included.
    threads, threading_layer
        Threads and Numba threading layer.
    memory_mb
        Estimated memory of the solve (MB).
    """

    layers: int
    ds: float
    wall_time: float
    threads: int
    threading_layer: str
    memory_mb: float


@njit(cache=True)
def _w_many(value, layers, ds, r_min, dr, r, theta, q, s, out):
    """``w`` at states and remaining times: bilinear in ``(r, theta)``, linear in ``s``."""
    n_keep = layers.shape[0]
    s_max = layers[n_keep - 1] * ds
    for n in range(r.shape[0]):
        if r[n] <= r_min and s[n] >= 0.0:
            out[n] = 1.0
            continue
        if s[n] <= 0.0:
            out[n] = 0.0
            continue
        x = min(s[n], s_max) / ds
        m = np.searchsorted(layers, x, side="right") - 1
        if m >= n_keep - 1:
            out[n] = value_at(value[n_keep - 1], r_min, dr, r[n], theta[n], q[n])
            continue
        f = (x - layers[m]) / (layers[m + 1] - layers[m])
        v0 = value_at(value[m], r_min, dr, r[n], theta[n], q[n])
        v1 = value_at(value[m + 1], r_min, dr, r[n], theta[n], q[n])
        out[n] = v0 + f * (v1 - v0)


@dataclass(frozen=True, eq=False)
class DeadlineResult:
    """``w`` and the deadline-optimal policy on the grid, for every remaining time up to ``S``.

    Attributes
    ----------
    problem
        The planner problem solved.
    settings
        The deadline settings (horizon, step, storage).
    grid, controls
        As in :class:`~sailnav.planner.result.PlanResult`.
    value
        ``w`` on the kept layers, float32, shape ``(len(value_layers), n_r, 2, n_theta)``.
    value_layers
        Indices ``k`` (``s = k ds``) of the kept layers, increasing, first 0, last the horizon.
    control, switch
        Policy on every layer ``k = 0 .. layers``: steering control index and switch flag,
        shape ``(layers + 1, n_r, 2, n_theta)``.
    stats
        Solve statistics.
    metadata
        Creation time and package versions.
    """

    problem: PlannerProblem
    settings: DeadlineSettings
    grid: Grid
    controls: ControlSet
    value: np.ndarray
    value_layers: np.ndarray
    control: np.ndarray
    switch: np.ndarray
    stats: DeadlineStats
    metadata: dict[str, Any] = field(default_factory=lambda: {
        "created": datetime.now(UTC).isoformat(timespec="seconds"),
        "versions": package_versions()})

    # ------------------------------------------------------------------ axes
    @property
    def ds(self) -> float:
        """Step of the remaining time (s)."""
        return self.stats.ds

    @property
    def horizon(self) -> float:
        """The largest remaining time computed (s)."""
        return self.stats.layers * self.stats.ds

    @property
    def s(self) -> np.ndarray:
        """Remaining times of the kept ``w`` layers (s)."""
        return self.value_layers * self.ds

    def layer_for(self, remaining: Any) -> np.ndarray:
        """Policy layer of remaining times: ``floor(s / ds)`` clipped to ``[1, layers]``."""
        k = np.floor(np.asarray(remaining, float) / self.ds + 1e-9)
        return np.clip(np.nan_to_num(k, nan=1.0), 1, self.stats.layers).astype(np.int64)

    # ---------------------------------------------------------------- lookup
    def value_at(self, r: Any, theta: Any, tack: Any, s: Any) -> np.ndarray:
        """``w``: the largest probability of arriving within ``s`` from ``(r, theta, tack)``.

        Bilinear in ``(r, theta)`` and linear in ``s`` between kept layers; 1 inside the
        target, 0 for ``s <= 0`` outside it, the horizon's ``w`` for ``s`` beyond it (a lower
        bound). Arguments broadcast.
        """
        r, theta, tack, s = np.broadcast_arrays(np.asarray(r, float), np.asarray(theta, float),
                                                np.asarray(tack), np.asarray(s, float))
        shape = r.shape
        out = np.empty(r.size)
        _w_many(self.value, self.value_layers.astype(np.float64), self.ds, self.grid.r_min,
                self.grid.dr, np.ascontiguousarray(r.ravel()),
                np.ascontiguousarray(theta.ravel()), _tack_index(tack.ravel()),
                np.ascontiguousarray(s.ravel()), out)
        return out.reshape(shape)

    def cdf_at(self, start: tuple[float, float, int], s: Any) -> np.ndarray:
        """``w`` at one start for many remaining times: the best achievable arrival CDF."""
        r, th, q = start
        return self.value_at(r, th, q, np.asarray(s, float))

    def policy_at(self, r: Any, theta: Any, tack: Any, remaining: Any,
                  rule: str = "majority") -> PolicyLookup:
        """Deadline-optimal policy at continuous states with ``remaining`` time to the deadline.

        The layer is :meth:`layer_for`; within it the lookup of
        :mod:`sailnav.planner.lookup` (``rule``). Arguments broadcast.
        """
        r, theta, tack, rem = np.broadcast_arrays(np.asarray(r, float), np.asarray(theta, float),
                                                  np.asarray(tack), np.asarray(remaining, float))
        shape = r.shape
        q = _tack_index(tack.ravel())
        layer = self.layer_for(rem.ravel())
        sw = np.empty(r.size, dtype=np.int8)
        k = np.empty(r.size, dtype=np.int64)
        code = rule_code(rule)
        for m in np.unique(layer):
            sel = np.flatnonzero(layer == m)
            s1 = np.empty(sel.size, dtype=np.int8)
            k1 = np.empty(sel.size, dtype=np.int64)
            policy_many(self.control[m], self.switch[m], self.grid.r_min, self.grid.dr,
                        np.ascontiguousarray(r.ravel()[sel]),
                        np.ascontiguousarray(theta.ravel()[sel]), q[sel], code, s1, k1)
            sw[sel], k[sel] = s1, k1
        kk = np.maximum(k, 0)
        return PolicyLookup((sw != 0).reshape(shape), self.controls.angle[kk].reshape(shape),
                            self.controls.speed[kk].reshape(shape), k.reshape(shape))

    def closed_form_upwind(self, r: float) -> float:
        """Deterministic time with the target dead upwind: ``(r - R_B) / VMG* + C``."""
        vmg, _ = self.controls.best_vmg()
        return (r - self.problem.target_radius) / vmg + self.problem.tack_time

    # -------------------------------------------------------------------- I/O
    def to_dataset(self) -> xr.Dataset:
        """The result as an :class:`xarray.Dataset` (dims ``s, tack, r, theta``)."""
        import xarray as xr

        def srt(a: np.ndarray) -> np.ndarray:
            return np.ascontiguousarray(np.transpose(a, (0, 2, 1, 3)))

        d4 = ("s", "tack", "r", "theta")
        dl = ("layer", "tack", "r", "theta")
        ds = xr.Dataset(
            {
                "w": (d4, srt(self.value), {"long_name": "largest probability of arriving "
                                                         "within s"}),
                "value_layer": ("s", self.value_layers),
                "control_index": (dl, srt(self.control)),
                "switch": (dl, srt(self.switch)),
                **control_set_variables(self.controls),
            },
            coords={"s": self.s, "layer": np.arange(self.control.shape[0]) * self.ds,
                    "tack": [1, 2], "r": self.grid.r, "theta": self.grid.theta},
            attrs={
                "format": FORMAT,
                "problem": self.problem.model_dump_json(),
                "deadline": self.settings.model_dump_json(),
                "grid": json.dumps(asdict(self.grid)),
                "stats": json.dumps(asdict(self.stats)),
                "metadata": json.dumps(self.metadata),
            },
        )
        ds["s"].attrs["units"] = "s"
        ds["layer"].attrs.update(units="s", long_name="remaining time of the policy layer")
        return label_grid(ds)

    @classmethod
    def from_dataset(cls, ds: xr.Dataset) -> DeadlineResult:
        """Rebuild a result from :meth:`to_dataset`'s output."""
        from sailnav.planner.deadline import DeadlineSettings

        if ds.attrs.get("format") != FORMAT:
            raise ConfigError(f"not a deadline plan (format {ds.attrs.get('format')!r}, "
                              f"expected {FORMAT!r})", key="format")

        def back(name: str, dtype: Any) -> np.ndarray:
            return np.ascontiguousarray(np.transpose(ds[name].values, (0, 2, 1, 3))
                                        ).astype(dtype)

        ctrl = ds["control_index"].values
        return cls(
            problem=PlannerProblem.model_validate_json(ds.attrs["problem"]),
            settings=DeadlineSettings.model_validate_json(ds.attrs["deadline"]),
            grid=Grid(**json.loads(ds.attrs["grid"])),
            controls=control_set_from(ds),
            value=back("w", np.float32), value_layers=ds["value_layer"].values.astype(np.int64),
            control=back("control_index", ctrl.dtype), switch=back("switch", np.int8),
            stats=DeadlineStats(**json.loads(ds.attrs["stats"])),
            metadata=json.loads(ds.attrs["metadata"]),
        )

    def save(self, path: str | Path) -> Path:
        """Write the result to a NetCDF file atomically; returns the path."""
        return write_dataset(self.to_dataset(), path)

    @classmethod
    def load(cls, path: str | Path) -> DeadlineResult:
        """Read a result written by :meth:`save`."""
        return read_result(path, cls.from_dataset, "deadline.nc", "DeadlineResult.save")

    # ------------------------------------------------------------------ plots
    def plot_value(self, s: Any, tack: int = 1, **kwargs: Any) -> Figure:
        """Maps of ``w`` at remaining times ``s`` (see :mod:`sailnav.planner.deadline_plots`)."""
        from sailnav.planner.deadline_plots import plot_deadline_value

        return plot_deadline_value(self, s, tack=tack, **kwargs)

    def plot_policy(self, s: float, tack: int = 1, **kwargs: Any) -> Figure:
        """Steering angle and switch set of the policy at remaining time ``s``."""
        from sailnav.planner.deadline_plots import plot_deadline_policy

        return plot_deadline_policy(self, s, tack=tack, **kwargs)

    def plot_cdf(self, start: tuple[float, float, int], baseline: Any = None,
                 own: Any = None, **kwargs: Any) -> Figure:
        """``w`` at a start against ``s``, next to Monte Carlo CDFs (risk-neutral, own)."""
        from sailnav.planner.deadline_plots import plot_deadline_cdf

        return plot_deadline_cdf(self, start, baseline=baseline, own=own, **kwargs)
