"""Controllers: NMPC (baseline and controllability-aware) and guidance baselines."""

from __future__ import annotations

from sailnav._exports import lazy_exports

__all__ = [
    "ConstraintSettings",
    "Controller",
    "DirectionBranches",
    "LINE_MODES",
    "LOSController",
    "LOSParams",
    "LOSSettings",
    "MultistageNMPC",
    "MultistageOCP",
    "MultistageSettings",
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
    "parse_multistage_settings",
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
    "MultistageNMPC": "multistage",
    "MultistageSettings": "multistage_settings",
    "parse_multistage_settings": "multistage_settings",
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


__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, __all__)
