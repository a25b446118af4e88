"""Construction-time checks shared by the wind and wave classes.

Each check raises :class:`sailnav.errors.ConfigError` naming the owner, the parameter and the
allowed range, so that a bad specification fails before any random number is drawn.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

from sailnav.errors import ConfigError

__all__ = ["check_choice", "check_finite", "check_nonnegative", "check_positive"]


def _fail(owner: str, name: str, value: object, allowed: str) -> ConfigError:
    return ConfigError(
        f"{owner}: parameter '{name}' = {value!r} is not allowed; allowed range: {allowed}",
        key=name,
    )


def check_finite(owner: str, name: str, value: float) -> float:
    """Return ``value`` as a float if it is a finite real number, else raise."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise _fail(owner, name, value, "a finite real number") from None
    if not math.isfinite(x):
        raise _fail(owner, name, value, "a finite real number")
    return x


def check_nonnegative(owner: str, name: str, value: float, unit: str = "") -> float:
    """Return ``value`` as a float if it is finite and ``>= 0``, else raise."""
    x = check_finite(owner, name, value)
    if x < 0.0:
        raise _fail(owner, name, value, f">= 0{' ' + unit if unit else ''}")
    return x


def check_positive(owner: str, name: str, value: float, unit: str = "") -> float:
    """Return ``value`` as a float if it is finite and ``> 0``, else raise."""
    x = check_finite(owner, name, value)
    if x <= 0.0:
        raise _fail(owner, name, value, f"> 0{' ' + unit if unit else ''}")
    return x


def check_choice(owner: str, name: str, value: object, choices: Iterable[str]) -> str:
    """Return ``value`` if it is one of ``choices``, else raise."""
    options = tuple(choices)
    if value not in options:
        raise _fail(owner, name, value, "one of " + ", ".join(repr(c) for c in options))
    return str(value)
