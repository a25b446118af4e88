"""Errors raised on bad input, and the TOML-plus-pydantic loader that produces them."""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any, TypeVar

from pydantic import BaseModel, ValidationError

__all__ = ["ConfigError", "OutputError", "clean_key", "format_validation_error", "load_toml",
           "validate_mapping"]

M = TypeVar("M", bound=BaseModel)

MAX_TOML_BYTES = 4_000_000
"""Largest TOML input file read (scenario, boat, study and planner files are a few kB)."""


class ConfigError(ValueError):
    """Invalid user input: names the source (file), the key and what is allowed.

    Parameters
    ----------
    message
        Human-readable description, already naming source, key and allowed range.
    source
        The file (or other origin) of the bad value, if known.
    key
        Dotted key of the bad value, if known.
    """

    def __init__(self, message: str, *, source: str | None = None, key: str | None = None):
        super().__init__(message)
        self.source = source
        self.key = key


class OutputError(RuntimeError):
    """Results could not be written: names the path and the reason.

    Parameters
    ----------
    message
        Human-readable description naming the path and what went wrong.
    path
        The file or folder concerned.
    kept
        Files that were written completely before the failure.
    """

    def __init__(self, message: str, *, path: str | Path | None = None,
                 kept: list[Path] | None = None):
        super().__init__(message)
        self.path = None if path is None else Path(path)
        self.kept = list(kept or [])


_TYPE_LABELS = {"str", "int", "float", "bool", "none", "dict", "list", "tuple", "is-instance"}


def _is_member_label(part: object) -> bool:
    """Whether a location part names a union member (``literal['wind']``, ``float``, ...)."""
    if not isinstance(part, str):
        return False
    return part in _TYPE_LABELS or any(c in part for c in "[]-'\" ")


def clean_key(loc: tuple, data: Any = None) -> str:
    """The dotted key of an error location: the input's own keys, without union labels.

    A part that is a key (or index) of the input at that level is always kept, whatever it
    looks like; a part absent from the input is dropped when it is a pydantic member label.
    """
    parts, cur = [], data
    for p in loc:
        if isinstance(cur, dict) and p in cur:
            parts.append(p)
            cur = cur[p]
        elif isinstance(cur, list) and isinstance(p, int) and 0 <= p < len(cur):
            parts.append(p)
            cur = cur[p]
        elif not _is_member_label(p):
            parts.append(p)
            cur = None
    return ".".join(str(p) for p in parts) or "<root>"


def format_validation_error(err: ValidationError, source: str,
                            data: Any = None) -> ConfigError:
    """Turn a pydantic ``ValidationError`` into a :class:`ConfigError` listing every problem.

    Each line reads ``<source>: key '<a.b.c>': <what is wrong> (got <value>)``. The
    alternatives of a union (``"wind"`` or a number) are reported on one line for the key,
    without pydantic's member labels.
    """
    grouped: dict[str, list[str]] = {}
    got_of: dict[str, str] = {}
    for e in err.errors():
        key = clean_key(tuple(e["loc"]), data)
        msg = e["msg"]
        if e["type"] == "extra_forbidden":
            msg = "unknown key (check the spelling; allowed keys are the documented ones)"
        elif e["type"] == "missing":
            msg = "missing required key"
        msgs = grouped.setdefault(key, [])
        if msg not in msgs:
            msgs.append(msg)
        if e["type"] not in ("missing", "extra_forbidden") and key not in got_of:
            got_s = f" (got {e.get('input')!r})"
            got_of[key] = got_s if len(got_s) <= 80 else got_s[:77] + "...)"
    lines = [f"{source}: key '{key}': {' or '.join(msgs)}{got_of.get(key, '')}"
             for key, msgs in grouped.items()]
    first_key = next(iter(grouped), None)
    return ConfigError("\n".join(lines), source=source, key=first_key)


def load_toml(path: str | Path) -> dict[str, Any]:
    """Read a TOML file, turning a syntax error into a :class:`ConfigError` naming the file."""
    path = Path(path)
    src = str(path)
    try:
        is_dir = path.is_dir()
    except OSError as exc:  # e.g. a name longer than the file system allows
        raise ConfigError(f"{str(path)[:120]}: cannot be read ({exc.strerror or exc})",
                          source=src) from exc
    if is_dir:
        raise ConfigError(f"{path}: is a folder, not a TOML file", source=src)
    try:
        raw = path.read_bytes()
    except FileNotFoundError as exc:
        raise ConfigError(f"{path}: file not found", source=src) from exc
    except OSError as exc:
        raise ConfigError(f"{path}: cannot be read ({exc.strerror or exc})", source=src) from exc
    if len(raw) > MAX_TOML_BYTES:
        raise ConfigError(f"{path}: {len(raw)} bytes; a TOML input file is at most "
                          f"{MAX_TOML_BYTES} bytes", source=src)
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{path}: not a text file (invalid UTF-8 at byte {exc.start}); "
                          "expected TOML", source=src) from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML: {exc}", source=src) from None
    except RecursionError:
        raise ConfigError(f"{path}: not valid TOML: nested too deeply", source=src) from None


def validate_mapping(model: type[M], data: dict[str, Any], source: str) -> M:
    """Validate ``data`` against a pydantic ``model``; errors name ``source`` and the key."""
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise format_validation_error(exc, source, data) from None
    except (ArithmeticError, TypeError, RecursionError) as exc:
        # A validator computing with an absurd value (an integer too large for a float, a
        # nesting too deep): still the input's fault, reported as such.
        raise ConfigError(f"{source}: a value is out of any usable range ({exc})",
                          source=source) from None
