"""The scenario and study files that ship with sailnav, found by name.

The paper's cases, the missions and the shipped studies are package data:
``sailnav/data/scenarios/<name>.toml`` and ``sailnav/data/studies/<name>.toml``, read through
:mod:`importlib.resources`, so they are found the same way in a source checkout and in an
installed wheel. A study file names its scenarios relative to itself
(``../scenarios/comparison.toml``), and a scenario names its boat by a shipped name or a path
relative to itself, so the shipped files keep their references wherever they are installed.

:func:`find` turns what a user types into a file: an existing path is used as it is; a bare
name (``tacking_deterministic``, or ``tacking_deterministic.toml``) is a shipped file; the
former checkout paths ``scenarios/<name>.toml`` and ``studies/<name>.toml`` name the shipped
file when no such file exists under the working directory.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Literal

__all__ = ["KINDS", "Kind", "find", "folder", "names", "shipped"]

Kind = Literal["scenarios", "studies"]
KINDS: tuple[str, ...] = ("scenarios", "studies")
"""The kinds of shipped files: the folder names under ``sailnav/data``."""


def folder(kind: Kind) -> Path:
    """The folder of the shipped files of one kind (a real folder of the installation)."""
    if kind not in KINDS:
        raise ValueError(f"kind must be one of {KINDS}, got {kind!r}")
    return Path(str(resources.files(__name__) / kind))


def names(kind: Kind) -> list[str]:
    """The names (file stems) of the shipped files of one kind, sorted."""
    return sorted(p.stem for p in folder(kind).glob("*.toml") if p.is_file())


def shipped(kind: Kind, name: str) -> Path | None:
    """The shipped file called ``name`` (with or without ``.toml``), or ``None``."""
    stem = name[:-5] if name.endswith(".toml") else name
    if not stem or any(c in stem for c in "/\\\x00") or stem in (".", ".."):
        return None
    p = folder(kind) / f"{stem}.toml"
    return p if p.is_file() else None


def find(kind: Kind, value: str | Path) -> Path:
    """The file ``value`` names: an existing path, else a shipped file, else ``value`` itself.

    A path that does not exist is returned unchanged, so that the loader reports it (with the
    file name the user typed) as bad input.
    """
    p = Path(value)
    if p.is_file():
        return p
    text = str(value)
    if len(p.parts) == 1:
        return shipped(kind, text) or p
    if len(p.parts) == 2 and p.parts[0] == kind and not p.is_absolute() \
            and p.suffix == ".toml":
        return shipped(kind, p.name) or p
    return p
