"""The result of a plant simulation: arrays, status, and saving/plotting itself."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from sailnav.errors import ConfigError
from sailnav.io import atomic_path, jsonable, package_versions
from sailnav.model.yacht import INPUT_NAMES, STATE_NAMES

__all__ = ["SimResult"]


@dataclass
class SimResult:
    """Times, states, inputs and wind of one simulation, and how it ended.

    Attributes
    ----------
    t
        Times (s), shape (n + 1,). The last entry is the stop time (it may fall inside an
        interval when a limit was hit).
    x
        States at ``t``, shape (n + 1, 8), ordered as ``STATE_NAMES``.
    u
        Inputs held on ``[t[k], t[k+1])``, shape (n, nu).
    wind
        True wind ``[V_tw, alpha_tw]`` at ``t``, shape (n + 1, 2).
    status
        ``"completed"``, ``"capsized"``, ``"nonfinite"``, ``"left_domain"``, ...
    message
        Detail of the status.
    meta
        Free metadata (scenario, seed, ...) stored with the files.
    """

    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    wind: np.ndarray
    status: str
    message: str = ""
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        """Whether the run ended without violating a limit."""
        return self.status in ("completed", "arrived")

    def to_dataset(self) -> xr.Dataset:
        """The result as an xarray Dataset (dims ``time`` and ``interval``)."""
        nu = self.u.shape[1]
        data = {name: ("time", self.x[:, i]) for i, name in enumerate(STATE_NAMES)}
        u_pad = np.vstack([self.u, np.full((1, nu), np.nan)]) if len(self.u) else \
            np.full((len(self.t), nu), np.nan)
        for i in range(nu):
            data[INPUT_NAMES[i]] = ("time", u_pad[: len(self.t), i])
        data["wind_speed"] = ("time", self.wind[:, 0])
        data["wind_direction_to"] = ("time", self.wind[:, 1])
        ds = xr.Dataset(data, coords={"time": self.t})
        ds["time"].attrs["units"] = "s"
        for n in ("x", "y", "u", "v", "wind_speed"):
            ds[n].attrs["units"] = "m" if n in ("x", "y") else "m/s"
        for n in ("phi", "psi", "delta_r", "delta_s_bar", "wind_direction_to"):
            if n in ds:
                ds[n].attrs["units"] = "rad"
        ds.attrs.update(status=self.status, message=self.message,
                        meta=json.dumps(jsonable(self.meta), default=str, allow_nan=False),
                        versions=json.dumps(package_versions()))
        return ds

    def save(self, stem: str | Path) -> tuple[Path, Path]:
        """Write ``<stem>.nc`` (NetCDF) and ``<stem>.csv`` (per-step table), atomically."""
        stem = Path(stem)
        ds = self.to_dataset()
        nc, csv = stem.with_suffix(".nc"), stem.with_suffix(".csv")
        with atomic_path(nc) as tmp:
            ds.to_netcdf(tmp)
        with atomic_path(csv) as tmp:
            ds.to_dataframe().to_csv(tmp)
        return nc, csv

    @classmethod
    def load(cls, path: str | Path) -> SimResult:
        """Read a result written by :meth:`save` (the ``.nc`` file)."""
        path = Path(path)
        if not path.is_file():
            raise ConfigError(f"{path}: no such file (a simulation .nc is expected)",
                              source=str(path))
        try:
            with xr.open_dataset(path) as ds:
                ds = ds.load()
            x = np.column_stack([ds[n].values for n in STATE_NAMES])
            names = [n for n in INPUT_NAMES if n in ds]
            u = np.column_stack([ds[n].values for n in names])[:-1]
            wind = np.column_stack([ds.wind_speed.values, ds.wind_direction_to.values])
            return cls(t=ds.time.values, x=x, u=u, wind=wind, status=ds.attrs["status"],
                       message=ds.attrs.get("message", ""), meta=json.loads(ds.attrs["meta"]))
        except (OSError, ValueError, KeyError, TypeError, AttributeError) as exc:
            raise ConfigError(f"{path}: not a simulation written by SimResult.save: "
                              f"{type(exc).__name__}: {exc}", source=str(path)) from None

    def plot(self, path: str | Path | None = None):  # noqa: ANN201 - matplotlib Figure
        """Trajectory, attitude, speeds and inputs; saved to ``path`` when given."""
        from sailnav.viz.sim_plots import plot_simulation

        return plot_simulation(self, path)
