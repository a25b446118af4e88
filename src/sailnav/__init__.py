"""sailnav: autonomous sailboat navigation under stochastic wind.

Subpackages, one role each:

- :mod:`sailnav.model`: the 4-DOF yacht model (one CasADi definition), its parameters and polar.
- :mod:`sailnav.wind`: true-wind processes and wave disturbances.
- :mod:`sailnav.planner`: the minimum-expected-time stochastic planner.
- :mod:`sailnav.analysis`: Lie-algebraic controllability analysis and constraint margins.
- :mod:`sailnav.control`: NMPC (baseline and controllability-aware) and guidance baselines.
- :mod:`sailnav.sim`: integrators and simulation with explicit termination status.
- :mod:`sailnav.study`: scenarios, closed-loop runs and Monte Carlo studies.
- :mod:`sailnav.viz`: figures.
"""

from sailnav.errors import ConfigError

__version__ = "0.1.0"
__all__ = ["ConfigError", "__version__"]
