"""Bounds of ``sailnav simulate`` (kept free of heavy imports for the parser)."""

__all__ = ["MAX_SIM_DURATION", "MAX_SIM_STEPS"]

MAX_SIM_DURATION = 86_400.0
"""Longest simulated time of ``sailnav simulate`` (s): one day."""

MAX_SIM_STEPS = 2_000_000
"""Most integration steps of ``sailnav simulate`` (one day at the default 0.05 s step)."""
