"""Versions of sailnav and its main dependencies, stored with every result."""

from __future__ import annotations

from importlib import metadata

__all__ = ["package_versions"]

_PACKAGES = ("sailnav", "casadi", "numpy", "scipy", "numba", "sympy", "xarray", "pydantic",
             "matplotlib", "netCDF4", "dask", "distributed")


def package_versions() -> dict[str, str]:
    """Versions of sailnav and its main dependencies, for result metadata."""
    out = {}
    for name in _PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out
