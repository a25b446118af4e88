"""Lift/drag coefficient tables as CasADi functions of the angle of attack.

The tables of a boat file cover half a revolution (sail: [0, 180] deg; rudder and keel:
[0, 90] deg, mirrored about 90 deg). :func:`full_table` expands them to [-180, 180] deg with
their symmetries (C_L odd, C_D even). Two interpolants are offered over the full range:

``"pchip"``
    The exact shape-preserving piecewise cubic Hermite interpolant (as MATLAB's ``pchip``,
    which the model's authors use). C1 only; used by the plant.
``"bspline"``
    CasADi's cubic B-spline interpolant through the same nodes: C2, so that Newton-type NLP
    solvers get continuous second derivatives; used inside the NMPC.

Both pass through every table node exactly; between nodes they differ by the amounts
reported by :func:`interpolant_difference` (for the shipped yacht at most about 0.03 in the
coefficients; see ``docs/model.md``). Angles are wrapped to [-pi, pi) before the look-up.
"""

from __future__ import annotations

from typing import Literal

import casadi as ca
import numpy as np
from scipy.interpolate import CubicSpline, PchipInterpolator

from sailnav.model.options import TableKind
from sailnav.model.params import FoilTable

__all__ = ["TableKind", "coefficient_function", "full_table", "interpolant_difference"]


def full_table(table: FoilTable, kind: Literal["sail", "fin"]) -> tuple[np.ndarray, ...]:
    """Expand a half table to [-180, 180] degrees.

    Parameters
    ----------
    table
        The boat file's table.
    kind
        ``"sail"`` for a [0, 180] table, ``"fin"`` for a [0, 90] table mirrored about 90 deg.

    Returns
    -------
    angles_rad, cl, cd
        Node angles in radians (strictly increasing from -pi to pi) and coefficients.
    """
    a = np.asarray(table.angles_deg, dtype=float)
    cl = np.asarray(table.cl, dtype=float)
    cd = np.asarray(table.cd, dtype=float)
    if kind == "fin":
        a = np.concatenate([a, 180.0 - a[-2::-1]])
        cl = np.concatenate([cl, -cl[-2::-1]])
        cd = np.concatenate([cd, cd[-2::-1]])
    ang = np.concatenate([-a[:0:-1], a])
    cl_full = np.concatenate([-cl[:0:-1], cl])
    cd_full = np.concatenate([cd[:0:-1], cd])
    return np.deg2rad(ang), cl_full, cd_full


def _wrap(x: ca.SX) -> ca.SX:
    return ca.atan2(ca.sin(x), ca.cos(x))


def _columns(values: np.ndarray) -> np.ndarray:
    """The table values as an (n_nodes, n_outputs) array."""
    v = np.asarray(values, dtype=float)
    return v[:, None] if v.ndim == 1 else v


def _pchip_function(name: str, nodes: np.ndarray, values: np.ndarray,
                    periodic: bool) -> ca.Function:
    """Exact pchip as a CasADi function: interval index, then a cubic in the local offset."""
    cols = _columns(values)
    pp = PchipInterpolator(nodes, cols, axis=0)
    coef = pp.c  # (4, n-1, m): c0 t^3 + c1 t^2 + c2 t + c3
    n_int, m = coef.shape[1], coef.shape[2]
    x = ca.SX.sym("alpha")
    xw = _wrap(x) if periodic else x
    h = np.diff(nodes)
    uniform = np.allclose(h, h[0], rtol=0, atol=1e-12)
    if uniform:
        k = ca.floor((xw - nodes[0]) / h[0])
    else:
        k = sum(ca.if_else(xw >= b, 1, 0) for b in nodes[1:-1])
    k = ca.fmin(ca.fmax(k, 0), n_int - 1)
    # Exact coefficient look-up at an integer index through a linear interpolant: per
    # interval the 4 coefficients of every output, then the interval's left node.
    table = np.vstack([coef.transpose(0, 2, 1).reshape(4 * m, n_int), nodes[:-1]])
    lookup = ca.interpolant(f"{name}_coef", "linear", [np.arange(n_int, dtype=float)],
                            table.T.ravel().tolist())
    c = lookup(k)
    t = xw - c[4 * m]
    val = ca.vertcat(*[((c[j] * t + c[m + j]) * t + c[2 * m + j]) * t + c[3 * m + j]
                       for j in range(m)])
    return ca.Function(name, [x], [val], ["alpha"], ["c"])


def _bspline_function(name: str, nodes: np.ndarray, values: np.ndarray,
                      periodic: bool) -> ca.Function:
    x = ca.SX.sym("alpha")
    spl = ca.interpolant(f"{name}_bspline", "bspline", [nodes.tolist()],
                         _columns(values).ravel().tolist())
    return ca.Function(name, [x], [spl(_wrap(x) if periodic else x)], ["alpha"], ["c"])


def coefficient_function(name: str, nodes: np.ndarray, values: np.ndarray,
                         kind: TableKind, periodic: bool = True) -> ca.Function:
    """A CasADi function ``c(alpha)`` of a table.

    Parameters
    ----------
    name
        Function name (appears in generated code and in the SymPy export).
    nodes, values
        Table nodes and values, e.g. a full-range table from :func:`full_table`. ``values``
        of shape ``(n_nodes, m)`` gives one function of ``m`` outputs (e.g. a foil's
        ``C_L`` and ``C_D``): one look-up for all of them, each output the same interpolant
        as its own table would give.
    kind
        ``"pchip"`` (exact, C1) or ``"bspline"`` (smooth, C2).
    periodic
        Angle tables (``True``): the argument, in radians, is wrapped to [-pi, pi) first.
        Other tables (``False``, e.g. hull resistance over speed) extrapolate the end pieces.
    """
    if kind == "pchip":
        return _pchip_function(name, nodes, values, periodic)
    if kind == "bspline":
        return _bspline_function(name, nodes, values, periodic)
    raise ValueError(f"unknown table kind {kind!r}; allowed: 'pchip', 'bspline'")


def interpolant_difference(nodes: np.ndarray, values: np.ndarray,
                           n_fine: int = 20001) -> dict[str, float]:
    """Largest |pchip - bspline| at the nodes and between them (for the docs and tests).

    The CasADi B-spline is compared against the SciPy pchip on a fine grid; at the nodes both
    interpolate the data. A not-a-knot cubic spline is reported too as a C2 yardstick.
    """
    f_p = coefficient_function("p", nodes, values, "pchip")
    f_b = coefficient_function("b", nodes, values, "bspline")
    xs = np.linspace(nodes[0], nodes[-1] - 1e-9, n_fine)
    fp = np.asarray(f_p.map(n_fine)(xs)).ravel()
    fb = np.asarray(f_b.map(n_fine)(xs)).ravel()
    at_nodes_p = np.asarray(f_p.map(nodes.size - 1)(nodes[:-1])).ravel()
    at_nodes_b = np.asarray(f_b.map(nodes.size - 1)(nodes[:-1])).ravel()
    cs = CubicSpline(nodes, values)(xs)
    return {
        "nodes_pchip": float(np.max(np.abs(at_nodes_p - values[:-1]))),
        "nodes_bspline": float(np.max(np.abs(at_nodes_b - values[:-1]))),
        "between": float(np.max(np.abs(fp - fb))),
        "between_cubic_spline": float(np.max(np.abs(fp - cs))),
    }
