"""Controllers: NMPC (baseline and controllability-aware) and guidance baselines."""

from __future__ import annotations

import importlib
from typing import Any

__all__ = [
    "ConstraintSettings",
    "Controller",
    "DirectionBranches",
    "LINE_MODES",
    "LOSController",
    "LOSParams",
    "LOSSettings",
    "MultistageOCP",
    "NMPC",
    "NMPCSettings",
    "ReferenceWindow",
    "SignSchedule",
    "SolveResult",
    "SpeedBranches",
    "StepInfo",
    "TackEvent",
    "TackPilot",
    "TackSettings",
    "Weights",
    "WindBranches",
    "build_multistage_ocp",
    "direction_branches",
    "los_law",
    "parse_nmpc_settings",
    "speed_branches",
    "wind_branches",
]

# Each public name and the module that defines it, imported on first use: ``import sailnav.control``
# stays cheap and free of import cycles between the subpackages.
_EXPORTS = {
    "build_multistage_ocp": "multistage_ocp",
    "ConstraintSettings": "settings",
    "DirectionBranches": "branches",
    "direction_branches": "branches",
    "MultistageOCP": "multistage_ocp",
    "speed_branches": "branches",
    "SpeedBranches": "branches",
    "wind_branches": "branches",
    "WindBranches": "branches",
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
    "SignSchedule": "signs",
    "SolveResult": "nmpc",
    "StepInfo": "base",
    "TackEvent": "tacking",
    "TackPilot": "tacking",
    "TackSettings": "settings",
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
