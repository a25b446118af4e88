"""Integrators and plant simulation with an explicit termination status."""

from __future__ import annotations

from sailnav._exports import lazy_exports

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


__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, __all__)
