"""A run's files: identity, a lock against concurrent writers, and a manifest written last.

A run writes several files (NetCDF, CSV, JSON, figures) named by its identity,
``<scenario>_<controller>_seed<seed>_<hash>``, where the hash is taken over the resolved
configuration; another controller, boat or setting therefore never shares a file name. The
files of a run are complete only when ``<run_id>.manifest.json`` exists and lists each of
them with its size and SHA-256: the manifest is written last, and removed first when a set is
replaced, so a kill at any moment leaves either a complete set or one a reader can tell is
partial (:func:`verify_manifest`). While a process writes a set it holds
``.<run_id>.lock`` (its process id inside); a second writer of the same identity is refused
while that process lives.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import hashlib
import json
import os
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from sailnav.errors import OutputError
from sailnav.io.atomic import atomic_write_text, ensure_writable, pid_alive
from sailnav.io.jsonsafe import dumps_json
from sailnav.io.versions import package_versions

__all__ = ["MANIFEST_SUFFIX", "RunFiles", "config_hash", "read_manifest", "verify_manifest"]

MANIFEST_SUFFIX = ".manifest.json"
_HASH_LEN = 10


def config_hash(config: Mapping[str, Any]) -> str:
    """Short SHA-256 (10 hex digits) of a configuration's canonical JSON."""
    text = dumps_json(config, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:_HASH_LEN]


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with path.open("rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def read_manifest(path: str | Path) -> dict[str, Any]:
    """Read a manifest (``<run_id>.manifest.json``)."""
    return json.loads(Path(path).read_text())


def verify_manifest(path: str | Path) -> list[str]:
    """Problems of the set a manifest describes (an empty list: the set is complete).

    Checks that the manifest exists and that every file it lists exists with the recorded
    size and SHA-256.
    """
    path = Path(path)
    try:
        man = read_manifest(path)
    except FileNotFoundError:
        return [f"{path.name}: no manifest (the set is partial or was never completed)"]
    except (OSError, ValueError) as exc:
        return [f"{path.name}: unreadable manifest ({exc})"]
    problems = []
    for name, meta in man.get("files", {}).items():
        f = path.parent / name
        if not f.is_file():
            problems.append(f"{name}: missing")
        elif f.stat().st_size != meta.get("bytes") or _sha256(f) != meta.get("sha256"):
            problems.append(f"{name}: differs from the manifest (replaced or truncated)")
    return problems


@dataclass
class RunFiles:
    """The files of one run inside an output folder.

    Parameters
    ----------
    folder
        The output folder; nothing is written outside it.
    run_id
        The run's identity (a safe file stem, see :mod:`sailnav.io.names`).
    overwrite
        Replace a complete set of the same identity (otherwise refused).
    identity
        What the identity stands for (scenario, controller, seed, hash), stored in the
        manifest.
    """

    folder: Path
    run_id: str
    overwrite: bool = False
    identity: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.folder = Path(self.folder)

    # ----------------------------------------------------------------- paths
    def path(self, suffix: str) -> Path:
        """``<folder>/<run_id><suffix>``."""
        return self.folder / f"{self.run_id}{suffix}"

    @property
    def manifest(self) -> Path:
        """The manifest's path."""
        return self.path(MANIFEST_SUFFIX)

    @property
    def lock(self) -> Path:
        """The lock file's path."""
        return self.folder / f".{self.run_id}.lock"

    def existing(self) -> list[Path]:
        """Files of this run already in the folder (manifest included)."""
        if not self.folder.is_dir():
            return []
        stem = f"{self.run_id}"
        return sorted(p for p in self.folder.iterdir()
                      if p.name.startswith(stem) and p.name[len(stem):len(stem) + 1] in "._")

    def is_complete(self) -> bool:
        """Whether a complete set of this run is in the folder."""
        return self.manifest.exists() and not verify_manifest(self.manifest)

    # ------------------------------------------------------------- lifecycle
    def check(self) -> None:
        """Before computing: the folder is writable and no complete set would be replaced.

        Raises
        ------
        sailnav.errors.OutputError
            The folder cannot be written, or a complete set of this run exists and
            ``overwrite`` is off.
        """
        ensure_writable(self.folder)
        if self.is_complete() and not self.overwrite:
            raise OutputError(
                f"{self.folder}: run {self.run_id} already has a complete set of results "
                f"({self.manifest.name}); pass --overwrite to replace it, or choose another "
                "output folder", path=self.manifest)

    @contextlib.contextmanager
    def claimed(self) -> Iterator[RunFiles]:
        """Hold the run's lock (after :meth:`check`) for the ``with`` block."""
        self.check()
        self._acquire()
        try:
            yield self
        finally:
            with contextlib.suppress(OSError):
                if self.lock.read_text().strip() == str(os.getpid()):
                    self.lock.unlink()

    def _acquire(self) -> None:
        for _ in range(2):
            try:
                fd = os.open(self.lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                try:
                    pid = int(self.lock.read_text().strip() or 0)
                except (OSError, ValueError):
                    pid = 0
                if pid == os.getpid():
                    return
                if pid and pid_alive(pid):
                    raise OutputError(
                        f"{self.folder}: run {self.run_id} is being written by another "
                        f"process (pid {pid}); wait for it or choose another output folder",
                        path=self.lock) from None
                with contextlib.suppress(OSError):
                    self.lock.unlink()
                continue
            except OSError as exc:
                raise OutputError(f"{self.folder}: cannot create the lock file ({exc})",
                                  path=self.lock) from exc
            with os.fdopen(fd, "w") as fh:
                fh.write(f"{os.getpid()}\n")
            return
        raise OutputError(f"{self.folder}: cannot take the lock of run {self.run_id}",
                          path=self.lock)

    def begin(self) -> None:
        """Before the first file is written: mark any previous set of this run as partial."""
        self.manifest.unlink(missing_ok=True)

    def finish(self, files: Mapping[str, Path], status: str, **extra: Any) -> Path:
        """Write the manifest (last) listing ``files`` with sizes and SHA-256."""
        listing = {}
        for p in files.values():
            p = Path(p)
            listing[p.name] = {"bytes": p.stat().st_size, "sha256": _sha256(p)}
        man = {"run_id": self.run_id, "identity": self.identity, "status": status,
               "written": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
               "versions": package_versions(), "files": listing, **extra}
        return atomic_write_text(self.manifest, dumps_json(man, indent=1))
