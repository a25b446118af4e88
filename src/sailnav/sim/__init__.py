"""Integrators and plant simulation with an explicit termination status."""
