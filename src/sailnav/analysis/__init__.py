"""Lie-algebraic controllability analysis (SymPy) and the NMPC constraint margins (CasADi).

Symbolic side: :mod:`~sailnav.analysis.casadi_sympy` (CasADi SX -> SymPy),
:mod:`~sailnav.analysis.lie` (brackets, ``M1``, exact ranks),
:mod:`~sailnav.analysis.drift` (the paper's drift and the model's full drift),
:mod:`~sailnav.analysis.degeneracy` (degenerate configuration, fifth row, degraded region),
:mod:`~sailnav.analysis.derivation` and :mod:`~sailnav.analysis.report` (the whole
derivation and its Markdown / LaTeX report, ``sailnav analyze``).

Numeric side: :mod:`~sailnav.analysis.surge` (``tau_x``, the ``F_rh`` cubic, ``kappa``),
:mod:`~sailnav.analysis.margins` (:class:`Margins`, the eq-20 families as CasADi
functions), :mod:`~sailnav.analysis.monitor` (margins along a trajectory).
"""

from sailnav.analysis.margins import FAMILIES, Margins, MarginSettings
from sailnav.analysis.monitor import MarginTrace, monitor_margins
from sailnav.analysis.surge import CubicFit, fit_hull_resistance, kappa, surge_force

__all__ = [
    "FAMILIES",
    "CubicFit",
    "MarginSettings",
    "MarginTrace",
    "Margins",
    "fit_hull_resistance",
    "kappa",
    "monitor_margins",
    "surge_force",
]
