"""Atomic file output and run metadata shared by every result object.

Nothing computed is lost to a crash half-way through a write: every file goes to a temporary
name in the same folder first and is renamed into place only when complete.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from importlib import metadata
from pathlib import Path

__all__ = ["atomic_path", "atomic_write_text", "package_versions"]

_PACKAGES = ("sailnav", "casadi", "numpy", "scipy", "numba", "sympy", "xarray", "pydantic",
             "matplotlib", "netCDF4", "dask", "distributed")


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def atomic_path(path: str | Path, keep_suffix: bool = False) -> Iterator[Path]:
    """Yield a temporary path next to ``path``; rename it onto ``path`` on success.

    On an exception (or interrupt) the temporary file is removed and ``path`` is untouched.
    With ``keep_suffix`` the temporary name ends in ``path``'s suffix (for writers that pick
    the format from it). The file gets the usual permissions (``0o666`` less the umask).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    suffix = f".tmp{path.suffix}" if keep_suffix else ".tmp"
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=suffix)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        if tmp_path.exists():
            os.chmod(tmp_path, 0o666 & ~_umask())
        os.replace(tmp_path, path)
    finally:
        tmp_path.unlink(missing_ok=True)


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` to ``path`` atomically and return the path."""
    with atomic_path(path) as tmp:
        tmp.write_text(text)
    return Path(path)


def package_versions() -> dict[str, str]:
    """Versions of sailnav and its main dependencies, for result metadata."""
    out = {}
    for name in _PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out
