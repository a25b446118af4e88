"""Scenarios, closed-loop runs and Monte Carlo studies."""
