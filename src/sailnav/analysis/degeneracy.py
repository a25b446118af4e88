"""Rank loss at degenerate configurations, the fifth row of ``M0`` and the degraded region.

- :func:`degenerate_analysis`: at a configuration (e.g. the surge-degenerate one,
  ``k_x = 0``, ``v = r = 0``) the rank of ``M1``, of ``M0`` and of ``M1`` extended by the
  depth-two brackets, the lost directions (checked against given candidates) and which
  brackets restore each of them, with an explicit 8-column certificate of full rank.
- :func:`fifth_row`: the surge row of ``M0 = [f0, f1 .. f8]``, whose vanishing the paper
  reads as loss of first-order surge authority.
- :func:`surge_drift_boundary` and :func:`model_surge_drift_extremes`: the degraded-region
  condition (the drift's surge component at ``v = r = 0``) with the model's flow angles,
  for comparison with the paper's printed region ``p >= u (cos(phi) + 1)``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import sympy as sp
from scipy.optimize import brentq
from sympy.polys.matrices import DomainMatrix

from sailnav.analysis.drift import model_flow_angles, state_symbols
from sailnav.analysis.lie import ControlAffineSystem, exact_rank
from sailnav.analysis.numeric import NumericBrackets
from sailnav.model.yacht import YachtModel

__all__ = [
    "DegenerateResult",
    "degenerate_analysis",
    "fifth_row",
    "heading_direction",
    "model_surge_drift_extremes",
    "surge_direction",
    "surge_drift_boundary",
]


def surge_direction() -> sp.Matrix:
    """``e_u``: the surge-velocity direction of the state space."""
    e = sp.zeros(8, 1)
    e[4] = 1
    return e


def heading_direction(psi: sp.Expr) -> sp.Matrix:
    """``h = (cos psi, sin psi, 0, ..., 0)``: motion of the position along the heading."""
    return sp.Matrix([sp.cos(psi), sp.sin(psi), 0, 0, 0, 0, 0, 0])


def _det(matrix: sp.Matrix) -> sp.Expr:
    """Exact determinant through a polynomial-domain matrix, factored."""
    dm = DomainMatrix.from_Matrix(matrix)
    return sp.factor(dm.domain.to_sympy(dm.det()))


def _simp(e: sp.Expr) -> sp.Expr:
    """Trigonometric simplification that keeps the original form when it is as short."""
    t = sp.factor(sp.trigsimp(e))
    if t == 0:
        return t
    f = sp.factor(e)
    if t.has(sp.pi) and not f.has(sp.pi):
        return f
    return t if sp.count_ops(t) < sp.count_ops(f) else f


@dataclass
class DegenerateResult:
    """Ranks and directions at one configuration.

    Attributes
    ----------
    system
        Name of the system.
    point
        The substitution used (for display).
    rank_m1, rank_m0
        Ranks of ``[f1 .. f8]`` and ``[f0, f1 .. f8]``.
    rank_second
        Rank of ``[f1 .. f8]`` plus all depth-two brackets.
    lost
        Names of the candidate lost directions.
    lost_verified
        Whether the candidates span the left null space of ``M1`` exactly
        (``w^T M1 = 0`` for each, and their number equals ``8 - rank_m1``).
    drift_components
        Component of ``f0`` along each lost direction (``w^T f0``).
    contributions
        Bracket label -> components along each lost direction (``w^T b``).
    certificate
        Labels of 8 fields whose matrix is nonsingular.
    certificate_det
        Its determinant.
    """

    system: str
    point: dict[str, str]
    rank_m1: int
    rank_m0: int
    rank_second: int
    lost: tuple[str, ...]
    lost_verified: bool
    drift_components: tuple[sp.Expr, ...]
    contributions: dict[str, tuple[sp.Expr, ...]]
    certificate: tuple[str, ...]
    certificate_det: sp.Expr

    def restoring(self) -> dict[str, list[str]]:
        """Lost direction -> labels of the brackets with a nonzero component along it."""
        out: dict[str, list[str]] = {name: [] for name in self.lost}
        for label, comps in self.contributions.items():
            for name, c in zip(self.lost, comps, strict=True):
                if c != 0:
                    out[name].append(label)
        return out


def degenerate_analysis(system: ControlAffineSystem, point: Mapping[sp.Basic, sp.Expr],
                        candidates: Mapping[str, sp.Matrix], *, zero_tol: float = 1e-9,
                        simplify: bool = False) -> DegenerateResult:
    """Ranks, lost directions and restoring brackets at a configuration.

    Parameters
    ----------
    system
        The control-affine system.
    point
        Substitution (see :meth:`ControlAffineSystem.at`); symbols not given stay symbolic
        (generic).
    candidates
        Named candidate lost directions (8x1, may depend on the remaining symbols), e.g.
        ``{"e_u": surge_direction(), "h": heading_direction(psi)}``.
    zero_tol
        See :meth:`ControlAffineSystem.at`.
    simplify
        Simplify symbolic entries (needed when trigonometric symbols remain).

    Returns
    -------
    DegenerateResult
        The ranks and directions.
    """
    clean = _simp if simplify else (lambda e: e)

    def ev(e: sp.Basic) -> sp.Matrix:
        return sp.Matrix(system.at(e, point, zero_tol=zero_tol)).applyfunc(clean)

    fields = [ev(f) for f in system.all_fields]
    labels = [f"f{i + 1}" for i in range(len(fields))]
    f0 = ev(system.drift)
    m1 = sp.Matrix.hstack(*fields)
    rank_m1 = exact_rank(m1)
    rank_m0 = exact_rank(sp.Matrix.hstack(f0, m1))
    second = {k: v.applyfunc(clean) for k, v in
              system.second_order(point, zero_tol=zero_tol).items()}
    rank_second = exact_rank(sp.Matrix.hstack(m1, *second.values()))

    names = tuple(candidates)
    cands = [sp.Matrix(candidates[n]).xreplace(dict(point)) for n in names]
    annihilates = all(clean(e) == 0 for w in cands for e in (w.T * m1))
    independent = exact_rank(sp.Matrix.hstack(*cands)) == len(cands) if cands else True
    lost_verified = bool(annihilates and independent and len(cands) == 8 - rank_m1)
    drift_comp = tuple(clean((w.T * f0)[0]) for w in cands)
    contributions = {k: tuple(clean((w.T * v)[0]) for w in cands) for k, v in second.items()}

    # Greedy certificate: the nonzero first-order fields, then brackets that add rank.
    chosen: list[tuple[str, sp.Matrix]] = []
    rank = 0
    for label, col in [*zip(labels, fields, strict=True), *second.items()]:
        if all(e == 0 for e in col):
            continue
        trial = sp.Matrix.hstack(*[c for _, c in chosen], col)
        r = exact_rank(trial)
        if r > rank:
            chosen.append((label, col))
            rank = r
        if rank == 8:
            break
    cert = tuple(label for label, _ in chosen)
    cert_det = (clean(_det(sp.Matrix.hstack(*[c for _, c in chosen]))) if rank == 8
                else sp.Integer(0))
    shown = {str(k): str(v) for k, v in point.items()}
    return DegenerateResult(system.name, shown, rank_m1, rank_m0, rank_second, names,
                            lost_verified, drift_comp, contributions, cert, cert_det)


def fifth_row(system: ControlAffineSystem,
              point: Mapping[sp.Basic, sp.Expr] | None = None, *,
              zero_tol: float = 1e-9) -> sp.Matrix:
    """The surge row of ``M0 = [f0, f1 .. f8]`` (1 x 9), optionally at a point.

    Parameters
    ----------
    system
        The control-affine system.
    point
        Substitution, or ``None`` for the symbolic row.
    zero_tol
        See :meth:`ControlAffineSystem.at`.

    Returns
    -------
    sympy.Matrix
        ``[f0_u, f1_u, ..., f8_u]``.
    """
    row = system.m0()[4, :]
    return row if point is None else sp.Matrix(system.at(row, point, zero_tol=zero_tol))


# ---------------------------------------------------------------- degraded region
def surge_drift_boundary(model: YachtModel | None = None,
                         heel_deg: Sequence[float] = (0.0, 20.0),
                         bound: float = 50.0) -> dict[float, list[float]]:
    """Zero set of the paper's schematic surge drift at ``v = r = 0``.

    The fifth entry of the printed drift, ``sin(alpha_k) - cos(alpha_h) - cos(alpha_k)``, is
    evaluated with the model's keel and hull flow angles (``keel_flow_angle``,
    ``hull_flow_angle``) at ``v = r = 0``, ``u > 0``; it then depends on ``p / u`` and
    ``phi`` only, and equals ``-2`` at ``p = 0``.

    Parameters
    ----------
    model
        Yacht model (``None``: the shipped yacht).
    heel_deg
        Heel angles (degrees).
    bound
        Roots are searched in ``|p / u| <= bound`` (rad/m).

    Returns
    -------
    dict
        Heel (deg) -> the roots ``p / u`` (rad/m), increasing.
    """
    ak, ah = model_flow_angles(model)
    _, _, phi, _, u, v, p, r = state_symbols()
    cond = sp.sin(ak) - sp.cos(ah) - sp.cos(ak)
    ratio = sp.Symbol("q", real=True)
    expr = cond.xreplace({v: 0, r: 0}).subs({p: ratio * u}).subs(u, 1)
    f = sp.lambdify((ratio, phi), expr, "numpy")
    out: dict[float, list[float]] = {}
    grid = np.linspace(-bound, bound, 20001)
    for h in heel_deg:
        ph = float(np.deg2rad(h))
        vals = f(grid, ph)
        idx = np.flatnonzero(np.sign(vals[:-1]) * np.sign(vals[1:]) < 0)
        out[float(h)] = [float(brentq(lambda q, _p=ph: f(q, _p), grid[i], grid[i + 1]))
                         for i in idx]
    return out


def model_surge_drift_extremes(model: YachtModel | None = None, n: int = 21
                               ) -> dict[str, float]:
    """Sign of the full drift's surge component ``f0_u = M_uu^-1 T_u`` at ``v = r = 0``.

    Sampled on a grid of ``u`` in ``[-1, 4]`` m/s, ``p`` in ``[-0.5, 0.5]`` rad/s, ``phi`` in
    ``[-30, 30]`` deg (``n`` points each).

    Parameters
    ----------
    model
        Yacht model (``None``: the shipped yacht, B-spline tables).
    n
        Grid points per axis.

    Returns
    -------
    dict
        ``max_forward``: largest ``f0_u`` with ``u >= 0.05``; ``min_backward``: smallest with
        ``u <= -0.05``; ``max_abs_at_rest``: largest ``|f0_u|`` at ``u = 0`` (m/s^2).
    """
    nb = NumericBrackets(model)
    us = np.concatenate([np.linspace(-1, 4, n), [0.0]])
    ps = np.linspace(-0.5, 0.5, n)
    phis = np.deg2rad(np.linspace(-30, 30, n))
    uu, pp, ff = (a.ravel() for a in np.meshgrid(us, ps, phis, indexing="ij"))
    states = np.zeros((8, uu.size))
    states[2], states[4], states[6] = ff, uu, pp
    f0u = np.asarray(nb.drift.map(uu.size)(states))[4]
    fwd, back, rest = uu >= 0.05, uu <= -0.05, uu == 0.0
    return {"max_forward": float(f0u[fwd].max()), "min_backward": float(f0u[back].min()),
            "max_abs_at_rest": float(np.abs(f0u[rest]).max())}
