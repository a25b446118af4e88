"""Surge feasibility: the net surge force, the hull-resistance cubic and ``k_x = kappa(.)``.

The paper's surge-feasibility condition (Section III-A) is ``tau_x > F_rh`` with

- ``tau_x = L_s sin(alpha_aw) - D_s cos(alpha_aw) - D_r``, built here from the model's own
  outputs ``sail_lift``, ``sail_drag``, ``aw_angle`` and ``rudder_drag`` (the rudder drag
  includes its induced part);
- ``F_rh = a_h v_ah^3 + b_h v_ah^2 + c_h v_ah + d_h``, a least-squares cubic through the
  model's hull-resistance table over a speed range (:func:`fit_hull_resistance`), evaluated
  at the model's hull speed ``v_ah`` (``hull_speed``); the model's own table
  (``hull_resistance``) is the alternative.

The effectiveness coefficient is ``k_x = kappa(tau_x - F_rh)`` with
``kappa(s) = s_+^2 / (s_+^2 + s0^2)``, ``s_+ = max(s, 0)``: exactly zero for ``s <= 0``,
positive for ``s > 0``, continuously differentiable (its derivative vanishes at 0 from both
sides), increasing, tending to 1; ``kappa(s0) = 1/2``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, TypeVar

import casadi as ca
import numpy as np
import sympy as sp

from sailnav.model.yacht import YachtModel

__all__ = [
    "DEFAULT_KAPPA_SCALE",
    "DEFAULT_SPEED_RANGE",
    "CubicFit",
    "ResistanceKind",
    "fit_hull_resistance",
    "hull_resistance",
    "kappa",
    "surge_force",
]

DEFAULT_SPEED_RANGE = (0.0, 4.0)
"""Hull speeds (m/s) of the cubic fit: the range the 12 m yacht covers in a 4 m/s wind."""
DEFAULT_KAPPA_SCALE = 100.0
"""Surge-force surplus (N) at which ``kappa`` reaches 1/2."""

ResistanceKind = Literal["cubic", "table"]
T = TypeVar("T")


def kappa(s: T, scale: float = DEFAULT_KAPPA_SCALE) -> T:
    """The effectiveness function ``kappa(s) = s_+^2 / (s_+^2 + scale^2)``.

    Parameters
    ----------
    s
        Surplus surge force ``tau_x - F_rh`` (N): a float, NumPy array, CasADi expression
        or SymPy expression.
    scale
        ``s0 > 0``, the surplus at which ``kappa = 1/2``.

    Returns
    -------
    same type as ``s``
        ``0`` for ``s <= 0``, in ``(0, 1)`` for ``s > 0``.
    """
    if not scale > 0:
        raise ValueError(f"kappa scale must be > 0, got {scale}")
    if isinstance(s, ca.SX | ca.MX | ca.DM):
        sp_ = ca.fmax(s, 0)
    elif isinstance(s, sp.Basic):
        sp_ = sp.Max(s, 0)
    else:
        sp_ = np.maximum(np.asarray(s, dtype=float), 0.0)
    return sp_**2 / (sp_**2 + scale**2)


@dataclass(frozen=True)
class CubicFit:
    """A least-squares cubic ``F_rh(v) = a_h v^3 + b_h v^2 + c_h v + d_h`` (N, v in m/s).

    Attributes
    ----------
    coefficients
        ``(a_h, b_h, c_h, d_h)``.
    speed_range
        ``(lo, hi)`` speeds of the table nodes used (m/s).
    speeds, values
        The table nodes used (m/s, N).
    rms, max_abs
        Root-mean-square and largest absolute residual at the nodes (N).
    max_deviation
        Largest ``|cubic - table interpolant|`` over ``speed_range`` on a dense grid (N),
        the interpolant being the model's own (``hull_resistance`` of the given model).
    """

    coefficients: tuple[float, float, float, float]
    speed_range: tuple[float, float]
    speeds: tuple[float, ...]
    values: tuple[float, ...]
    rms: float
    max_abs: float
    max_deviation: float

    def __call__(self, v: T) -> T:
        """Evaluate the cubic (float, array, CasADi or SymPy argument)."""
        a, b, c, d = self.coefficients
        return ((a * v + b) * v + c) * v + d

    def residuals(self) -> np.ndarray:
        """Cubic minus table at the nodes (N)."""
        return self(np.asarray(self.speeds)) - np.asarray(self.values)

    def as_sympy(self, v: sp.Symbol) -> sp.Expr:
        """The cubic with rational coefficients (their shortest decimal form)."""
        a, b, c, d = (sp.Rational(repr(float(q))) for q in self.coefficients)
        return a * v**3 + b * v**2 + c * v + d


def fit_hull_resistance(model: YachtModel | None = None,
                        speed_range: tuple[float, float] = DEFAULT_SPEED_RANGE,
                        n_dense: int = 401) -> CubicFit:
    """Fit ``F_rh`` by a cubic to the model's hull-resistance table.

    Parameters
    ----------
    model
        Yacht model whose boat file holds the table (``None``: the shipped yacht).
    speed_range
        ``(lo, hi)`` in m/s; the table nodes with ``lo <= speed <= hi`` are fitted (at least
        four are needed).
    n_dense
        Grid size for :attr:`CubicFit.max_deviation`.

    Returns
    -------
    CubicFit
        Coefficients and residuals.

    Raises
    ------
    ValueError
        For a reversed range or fewer than four nodes inside it.
    """
    model = model if model is not None else YachtModel()
    lo, hi = (float(s) for s in speed_range)
    if not hi > lo >= 0:
        raise ValueError(f"speed_range must satisfy 0 <= lo < hi, got {speed_range}")
    speeds = np.asarray(model.boat.hull.speeds, dtype=float)
    values = 1000.0 * np.asarray(model.boat.hull.resistance_kN, dtype=float)
    sel = (speeds >= lo - 1e-12) & (speeds <= hi + 1e-12)
    if sel.sum() < 4:
        raise ValueError(f"speed_range {speed_range} holds {int(sel.sum())} table nodes; a "
                         "cubic fit needs at least 4")
    vs, fs = speeds[sel], values[sel]
    vander = np.vander(vs, 4)
    coef, *_ = np.linalg.lstsq(vander, fs, rcond=None)
    res = vander @ coef - fs
    # The model's own interpolant of the table, read through its hull outputs.
    x = model.x
    table = ca.Function("f_rh", [x], [model.expr["hull_speed"], model.expr["hull_resistance"]])
    grid = np.linspace(lo, hi, n_dense)
    states = np.zeros((8, n_dense))
    states[4] = grid
    speed, f_table = (np.asarray(o).ravel() for o in table.map(n_dense)(states))
    fit = CubicFit(tuple(float(c) for c in coef), (lo, hi), tuple(vs.tolist()),
                   tuple(fs.tolist()), float(np.sqrt(np.mean(res**2))),
                   float(np.max(np.abs(res))), 0.0)
    dev = float(np.max(np.abs(fit(speed) - f_table)))
    return CubicFit(fit.coefficients, fit.speed_range, fit.speeds, fit.values, fit.rms,
                    fit.max_abs, dev)


def surge_force(model: YachtModel) -> ca.SX:
    """``tau_x = L_s sin(alpha_aw) - D_s cos(alpha_aw) - D_r`` from the model's outputs.

    Parameters
    ----------
    model
        Yacht model.

    Returns
    -------
    casadi.SX
        Expression of ``model.x``, ``model.u``, ``model.w`` (N).
    """
    e = model.expr
    return (e["sail_lift"] * ca.sin(e["aw_angle"]) - e["sail_drag"] * ca.cos(e["aw_angle"])
            - e["rudder_drag"])


def hull_resistance(model: YachtModel, kind: ResistanceKind = "cubic",
                    fit: CubicFit | None = None) -> ca.SX:
    """``F_rh`` at the model's hull speed: the cubic fit or the model's table.

    Parameters
    ----------
    model
        Yacht model.
    kind
        ``"cubic"`` (the paper's polynomial) or ``"table"`` (the model's own resistance).
    fit
        The cubic to use (``None``: :func:`fit_hull_resistance` of ``model`` with the default
        range).

    Returns
    -------
    casadi.SX
        Expression of ``model.x`` (N).
    """
    if kind == "table":
        return model.expr["hull_resistance"]
    if kind != "cubic":
        raise ValueError(f"resistance kind must be 'cubic' or 'table', got {kind!r}")
    fit = fit if fit is not None else fit_hull_resistance(model)
    return fit(model.expr["hull_speed"])
