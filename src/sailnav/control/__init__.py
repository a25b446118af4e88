"""Controllers: NMPC (baseline and controllability-aware) and guidance baselines."""

from __future__ import annotations

import importlib
from typing import Any

__all__ = [
    "ConstraintSettings",
    "Controller",
    "LINE_MODES",
    "LOSController",
    "LOSParams",
    "LOSSettings",
    "NMPC",
    "NMPCSettings",
    "ReferenceWindow",
    "StepInfo",
    "Weights",
    "los_law",
    "parse_nmpc_settings",
]

# Each public name and the module that defines it, imported on first use: ``import sailnav.control``
# stays cheap and free of import cycles between the subpackages.
_EXPORTS = {
    "ConstraintSettings": "settings",
    "Controller": "base",
    "LINE_MODES": "los",
    "los_law": "los",
    "LOSController": "los",
    "LOSParams": "los",
    "LOSSettings": "los",
    "NMPC": "nmpc",
    "NMPCSettings": "settings",
    "parse_nmpc_settings": "settings",
    "ReferenceWindow": "base",
    "StepInfo": "base",
    "Weights": "settings",
}


def __getattr__(name: str) -> Any:
    """A public name of the package, imported from its module on first access."""
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{module}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
