"""The 4-DOF yacht model: parameters, one CasADi definition, coefficient tables, polar."""

from __future__ import annotations

from sailnav._exports import lazy_exports

__all__ = [
    "BoatParams",
    "DEFAULT_BOAT",
    "FORCE_GROUPS",
    "INPUT_NAMES",
    "ModelOptions",
    "ModelOptionsSpec",
    "OUTPUT_NAMES",
    "PerturbSpec",
    "Polar",
    "STATE_NAMES",
    "SteadyState",
    "YachtModel",
    "apply_factors",
    "compute_polar",
    "load_boat",
    "perturbed_boat",
    "steady_sailing_state",
    "steady_state",
    "trim",
]

# Each public name and the module that defines it, imported on first use: ``import sailnav.model``
# stays cheap and free of import cycles between the subpackages.
_EXPORTS = {
    "apply_factors": "perturb",
    "BoatParams": "params",
    "compute_polar": "vpp",
    "DEFAULT_BOAT": "params",
    "FORCE_GROUPS": "yacht",
    "INPUT_NAMES": "yacht",
    "load_boat": "params",
    "ModelOptions": "options",
    "ModelOptionsSpec": "options",
    "OUTPUT_NAMES": "yacht",
    "perturbed_boat": "perturb",
    "PerturbSpec": "perturb",
    "Polar": "polar",
    "STATE_NAMES": "yacht",
    "steady_sailing_state": "vpp",
    "steady_state": "vpp",
    "SteadyState": "vpp",
    "trim": "vpp",
    "YachtModel": "yacht",
}


__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, __all__)
