"""Registration of the environment's ids with Gymnasium (on import of :mod:`sailnav.env`)."""

from __future__ import annotations

import gymnasium as gym

__all__ = ["DISCRETE_ID", "ENV_ID", "register"]

ENV_ID = "sailnav/Yacht-v0"
"""The continuous-action environment (``action="discrete"`` for the grid)."""
DISCRETE_ID = "sailnav/YachtDiscrete-v0"
"""The same environment with ``action="discrete"`` by default."""

_ENTRY_POINT = "sailnav.env.yacht_env:YachtEnv"
_VECTOR_ENTRY_POINT = "sailnav.env.vector:YachtVectorEnv"


def register() -> None:
    """Register both ids (once per process; a second call does nothing).

    Each id has a vector entry point, :class:`sailnav.env.vector.YachtVectorEnv`, which
    ``gymnasium.make_vec`` uses unless ``vectorization_mode`` says ``"sync"`` or
    ``"async"``.
    """
    if ENV_ID not in gym.registry:
        gym.register(id=ENV_ID, entry_point=_ENTRY_POINT,
                     vector_entry_point=_VECTOR_ENTRY_POINT)
    if DISCRETE_ID not in gym.registry:
        gym.register(id=DISCRETE_ID, entry_point=_ENTRY_POINT,
                     vector_entry_point=_VECTOR_ENTRY_POINT, kwargs={"action": "discrete"})
