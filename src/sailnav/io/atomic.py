"""Atomic file output, and the check that an output folder can be written.

Every file goes to a temporary name in the same folder first and is renamed into place only
when complete, so nothing computed is lost to a crash half-way through a write and a reader
never sees half a file. A temporary file carries the writer's process id
(``.<stem>.<pid>.<random>.tmp``); those left by a process that no longer runs (killed with
SIGKILL, say) are removed the next time anything is written into that folder.
"""

from __future__ import annotations

import contextlib
import errno
import os
import re
import tempfile
from collections.abc import Iterator
from pathlib import Path

from sailnav.errors import OutputError

__all__ = ["atomic_path", "atomic_write_text", "ensure_writable", "sweep_stale_temporaries"]

_TMP = re.compile(r"^\..+\.(\d+)\.[A-Za-z0-9_]+\.tmp(\.[A-Za-z0-9]+)?$")


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def pid_alive(pid: int) -> bool:
    """Whether a process with this id runs on this machine."""
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def sweep_stale_temporaries(folder: str | Path) -> list[Path]:
    """Remove the temporary files of dead writers in ``folder``; return what was removed."""
    removed = []
    try:
        entries = list(Path(folder).iterdir())
    except OSError:
        return removed
    for p in entries:
        m = _TMP.match(p.name)
        if m and not pid_alive(int(m.group(1))):
            with contextlib.suppress(OSError):
                p.unlink()
                removed.append(p)
    return removed


@contextlib.contextmanager
def atomic_path(path: str | Path, keep_suffix: bool = False) -> Iterator[Path]:
    """Yield a temporary path next to ``path``; rename it onto ``path`` on success.

    On an exception (or interrupt) the temporary file is removed and ``path`` is untouched.
    With ``keep_suffix`` the temporary name ends in ``path``'s suffix (for writers that pick
    the format from it). The file gets the usual permissions (``0o666`` less the umask).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    sweep_stale_temporaries(path.parent)
    suffix = f".tmp{path.suffix}" if keep_suffix else ".tmp"
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.{os.getpid()}.",
                               suffix=suffix)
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


def ensure_writable(folder: str | Path, what: str = "--out") -> Path:
    """Create ``folder`` if needed and check that files can be written in it.

    Called before any computation, so that a bad output path costs nothing.

    Raises
    ------
    sailnav.errors.OutputError
        Naming the folder, the option it came from and the operating system's reason.
    """
    if not str(folder).strip():
        raise OutputError(f"{what}: the output folder is empty; name a folder", path=folder)
    folder = Path(folder)
    if "\x00" in str(folder):
        raise OutputError(f"{what} {str(folder)!r}: a path cannot hold a NUL character",
                          path=None)
    if folder.exists() and not folder.is_dir():
        raise OutputError(f"{what} {folder}: exists and is not a folder", path=folder)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(dir=folder, prefix=f".write-check.{os.getpid()}.",
                                     suffix=".tmp")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        reason = exc.strerror or str(exc)
        if exc.errno == errno.ENOSPC:
            reason = "no space left on the device"
        raise OutputError(f"{what} {folder}: cannot write there ({reason})",
                          path=folder) from exc
    return folder
