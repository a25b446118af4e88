"""Lie-algebraic controllability analysis and the NMPC constraint margins it yields."""
