"""Errors raised on bad input, and the TOML-plus-pydantic loader that produces them."""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any, TypeVar

from pydantic import BaseModel, ValidationError

__all__ = ["ConfigError", "format_validation_error", "load_toml", "validate_mapping"]

M = TypeVar("M", bound=BaseModel)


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


def format_validation_error(err: ValidationError, source: str) -> ConfigError:
    """Turn a pydantic ``ValidationError`` into a :class:`ConfigError` listing every problem.

    Each line reads ``<source>: key '<a.b.c>': <what is wrong> (got <value>)``.
    """
    lines = []
    first_key = None
    for e in err.errors():
        key = ".".join(str(p) for p in e["loc"]) or "<root>"
        first_key = first_key or key
        msg = e["msg"]
        if e["type"] == "extra_forbidden":
            msg = "unknown key (check the spelling; allowed keys are the documented ones)"
        elif e["type"] == "missing":
            msg = "missing required key"
        got = e.get("input")
        got_s = "" if e["type"] in ("missing", "extra_forbidden") else f" (got {got!r})"
        if len(got_s) > 80:
            got_s = got_s[:77] + "...)"
        lines.append(f"{source}: key '{key}': {msg}{got_s}")
    return ConfigError("\n".join(lines), source=source, key=first_key)


def load_toml(path: str | Path) -> dict[str, Any]:
    """Read a TOML file, turning a syntax error into a :class:`ConfigError` naming the file."""
    path = Path(path)
    try:
        with path.open("rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError as exc:
        raise ConfigError(f"{path}: file not found", source=str(path)) from exc
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML: {exc}", source=str(path)) from exc


def validate_mapping(model: type[M], data: dict[str, Any], source: str) -> M:
    """Validate ``data`` against a pydantic ``model``; errors name ``source`` and the key."""
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise format_validation_error(exc, source) from None
