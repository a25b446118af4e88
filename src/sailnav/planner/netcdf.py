"""NetCDF pieces shared by the planner's results (expected time and deadline).

Both results store their control set, their grid coordinates and their problem the same way,
are written atomically and refuse a file that is not theirs with a
:class:`~sailnav.errors.ConfigError`.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

from sailnav.errors import ConfigError
from sailnav.io import atomic_path
from sailnav.planner.controls import ControlSet

if TYPE_CHECKING:
    import xarray as xr

__all__ = ["control_set_from", "control_set_variables", "label_grid", "read_result",
           "write_dataset"]

R = TypeVar("R")


def control_set_variables(controls: ControlSet) -> dict[str, tuple]:
    """The control set as dataset variables (``control`` and ``table`` dims)."""
    return {
        "control_angle": ("control", controls.angle, {"units": "rad"}),
        "control_speed": ("control", controls.speed, {"units": "m/s"}),
        "table_angle": ("table", controls.table_angle, {"units": "rad"}),
        "table_speed": ("table", controls.table_speed, {"units": "m/s"}),
    }


def control_set_from(ds: xr.Dataset) -> ControlSet:
    """The control set stored by :func:`control_set_variables`."""
    return ControlSet(ds["control_angle"].values.copy(), ds["control_speed"].values.copy(),
                      ds["table_angle"].values.copy(), ds["table_speed"].values.copy())


def label_grid(ds: xr.Dataset) -> xr.Dataset:
    """Units and names of the grid coordinates ``r`` and ``theta`` (in place)."""
    ds["r"].attrs["units"] = "m"
    ds["theta"].attrs.update(units="rad", long_name="ccw angle from upwind to line of sight")
    return ds


def write_dataset(ds: xr.Dataset, path: str | Path) -> Path:
    """Write ``ds`` to a NetCDF file atomically; returns the path."""
    path = Path(path)
    with atomic_path(path) as tmp:
        ds.to_netcdf(tmp, engine="netcdf4")
    return path


def read_result(path: str | Path, from_dataset: Callable[[Any], R], expected: str,
                writer: str) -> R:
    """Open a result file and rebuild it with ``from_dataset``.

    Parameters
    ----------
    path
        The file.
    from_dataset
        The result class's ``from_dataset``.
    expected
        The file name expected, for the message when ``path`` is not a file.
    writer
        What writes such files (``"PlanResult.save"``), for the message when it is not one.

    Raises
    ------
    ConfigError
        When the file is missing, not a file, or not such a result.
    """
    import xarray as xr

    path = Path(path)
    if not path.exists():
        raise ConfigError(f"{path}: file not found (a {expected} is expected)",
                          source=str(path))
    if not path.is_file():
        raise ConfigError(f"{path}: not a file (a {expected} is expected)", source=str(path))
    try:
        with xr.open_dataset(path, engine="netcdf4") as ds:
            return from_dataset(ds.load())
    except ConfigError:
        raise
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ConfigError(f"{path}: not a {expected} written by {writer}: "
                          f"{type(exc).__name__}: {exc}", source=str(path)) from None
