"""Integrators and plant simulation with an explicit termination status."""

from __future__ import annotations

import importlib
from typing import Any

__all__ = [
    "Disturbance",
    "Limits",
    "MAX_SIM_DURATION",
    "MAX_SIM_STEPS",
    "Plant",
    "RK4Integrator",
    "SimResult",
    "Status",
    "WindSampler",
    "integrate_adaptive",
    "wind_sampler",
]

# Each public name and the module that defines it, imported on first use: ``import sailnav.sim``
# stays cheap and free of import cycles between the subpackages.
_EXPORTS = {
    "Disturbance": "integrators",
    "integrate_adaptive": "integrators",
    "Limits": "simulate",
    "MAX_SIM_DURATION": "bounds",
    "MAX_SIM_STEPS": "bounds",
    "Plant": "simulate",
    "RK4Integrator": "integrators",
    "SimResult": "result",
    "Status": "simulate",
    "wind_sampler": "simulate",
    "WindSampler": "integrators",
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
