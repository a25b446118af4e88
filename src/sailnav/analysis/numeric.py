"""Numeric bracket matrices of the model's drift (CasADi), for fast rank checks.

The same construction as drift (b) of :mod:`sailnav.analysis.drift`, built directly on the
model's SX graph: ``f0 = [xdot[0:4]; M^-1 T(x)]`` with ``T`` the non-actuated force groups,
``f_i = [0; M^-1 e_i k_i]``, ``f_{4+i} = -jacobian(f0) f_i``. Used to cross-check the SymPy
conversion and to sample ranks over many states.
"""

from __future__ import annotations

import functools

import casadi as ca
import numpy as np

from sailnav.analysis.drift import NON_ACTUATED_GROUPS
from sailnav.model.yacht import YachtModel

__all__ = ["NumericBrackets", "numeric_rank"]


def numeric_rank(matrix: np.ndarray, rtol: float = 1e-9) -> int:
    """Rank of a matrix after scaling every nonzero column to unit norm.

    Parameters
    ----------
    matrix
        A real matrix.
    rtol
        Singular values below ``rtol`` times the largest count as zero.

    Returns
    -------
    int
        The numeric rank.
    """
    a = np.asarray(matrix, dtype=float)
    norms = np.linalg.norm(a, axis=0)
    keep = norms > 0
    if not keep.any():
        return 0
    s = np.linalg.svd(a[:, keep] / norms[keep], compute_uv=False)
    return int(np.sum(s > rtol * s[0]))


class NumericBrackets:
    """``M1(x, k)`` and ``M0(x, k)`` of a yacht model as CasADi functions.

    Parameters
    ----------
    model
        Yacht model; ``None``: the shipped yacht with B-spline tables (the variant the
        symbolic analysis reads).
    """

    def __init__(self, model: YachtModel | None = None):
        self.model = model if model is not None else YachtModel().variant(tables="bspline")

    @functools.cached_property
    def _fields(self) -> tuple[ca.SX, ca.SX, ca.SX, list[ca.SX], list[ca.SX]]:
        m = self.model
        x = m.x
        k = ca.SX.sym("k", 4)
        total = sum((m.expr[g] for g in NON_ACTUATED_GROUPS), ca.SX.zeros(4))
        m_inv = ca.DM(m.M_inv)
        f0 = ca.vertcat(m.expr["xdot"][:4], ca.mtimes(m_inv, total))
        fields = [ca.vertcat(ca.SX.zeros(4), m_inv[:, i] * k[i]) for i in range(4)]
        jac = ca.jacobian(f0, x)
        first = [-ca.mtimes(jac, f) for f in fields]
        return x, k, f0, fields, first

    @functools.cached_property
    def drift(self) -> ca.Function:
        """``f0(x)`` (8x1)."""
        x, _, f0, _, _ = self._fields
        return ca.Function("f0", [x], [f0], ["x"], ["f0"])

    @functools.cached_property
    def m1(self) -> ca.Function:
        """``M1(x, k) = [f1 .. f8]`` (8x8)."""
        x, k, _, fields, first = self._fields
        return ca.Function("M1", [x, k], [ca.horzcat(*fields, *first)], ["x", "k"], ["M1"])

    @functools.cached_property
    def m0(self) -> ca.Function:
        """``M0(x, k) = [f0, f1 .. f8]`` (8x9)."""
        x, k, f0, fields, first = self._fields
        return ca.Function("M0", [x, k], [ca.horzcat(f0, *fields, *first)], ["x", "k"],
                           ["M0"])

    def rank(self, x: np.ndarray, k: np.ndarray, rtol: float = 1e-9) -> int:
        """Numeric rank of ``M1`` at a state and gains (see :func:`numeric_rank`)."""
        return numeric_rank(np.asarray(self.m1(x, k)), rtol)

    def determinant(self, x: np.ndarray, k: np.ndarray) -> float:
        """``det M1`` at a state and gains."""
        return float(np.linalg.det(np.asarray(self.m1(x, k))))
