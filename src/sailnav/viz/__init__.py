"""Figures of runs, plans, margins and studies."""
