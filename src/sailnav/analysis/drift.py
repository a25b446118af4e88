"""The two drifts of the controllability analysis, as control-affine SymPy systems.

(a) :func:`paper_system`: the drift ``f0`` exactly as printed in the paper (Section III-A),
    with ``m``, ``X_udot``, ``Y_vdot`` and the apparent keel and hull angles ``alpha_k``,
    ``alpha_h`` as symbols, and the input fields ``f_i = k_i e_{4+i}``.

(b) :func:`model_system`: the full drift of the yacht model, read from the one definition
    (:class:`sailnav.model.yacht.YachtModel`): ``f0 = [kinematics; M^-1 T(x)]`` with
    ``T`` the sum of the force groups that no actuator produces (Coriolis, keel, hull,
    damping, righting), converted from CasADi by walking the SX algorithm. The virtual inputs
    enter through the mass matrix: ``f_i = [0; M^-1 e_i k_i]``.

:func:`generic_system` is drift (b) with a symbolic mass matrix (the model's sparsity) and
undefined generalized forces ``T_u(x), ..., T_r(x)``: it shows which results hold for any
force model.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import sympy as sp

from sailnav.analysis.casadi_sympy import TableFunction, function_to_sympy
from sailnav.analysis.lie import ControlAffineSystem
from sailnav.model.yacht import STATE_NAMES, YachtModel

__all__ = [
    "GAIN_NAMES",
    "NON_ACTUATED_GROUPS",
    "gain_symbols",
    "generic_system",
    "mass_matrix_exact",
    "model_drift_parts",
    "model_flow_angles",
    "model_system",
    "paper_printed_brackets",
    "paper_system",
    "state_symbols",
    "symbolic_variant",
]

GAIN_NAMES = ("k_x", "k_y", "k_phi", "k_psi")
NON_ACTUATED_GROUPS = ("coriolis", "keel", "hull", "damping", "righting")
_VEL = ("u", "v", "p", "r")


def state_symbols() -> tuple[sp.Symbol, ...]:
    """Real SymPy symbols ``x, y, phi, psi, u, v, p, r``."""
    return tuple(sp.Symbol(n, real=True) for n in STATE_NAMES)


def gain_symbols() -> tuple[sp.Symbol, ...]:
    """Real SymPy symbols ``k_x, k_y, k_phi, k_psi``."""
    return tuple(sp.Symbol(n, real=True) for n in GAIN_NAMES)


def _unit_fields(gains: tuple[sp.Symbol, ...]) -> tuple[sp.Matrix, ...]:
    out = []
    for i, k in enumerate(gains):
        f = sp.zeros(8, 1)
        f[4 + i] = k
        out.append(f)
    return tuple(out)


# ----------------------------------------------------------------------- (a)
def paper_system() -> ControlAffineSystem:
    """Drift (a): the paper's printed ``f0`` with ``f_i = k_i e_{4+i}``.

    The printed ``f0`` writes the hydrodynamic terms schematically with the apparent keel and
    hull angles ``alpha_k`` and ``alpha_h``; they are kept as constant parameters, which is
    what the printed brackets ``f5 .. f8`` imply (see :func:`paper_printed_brackets`).

    Returns
    -------
    ControlAffineSystem
        Parameters ``m``, ``X_udot``, ``Y_vdot``, ``alpha_h``, ``alpha_k``.
    """
    _, _, phi, psi, u, v, p, r = xs = state_symbols()
    m, xu, yv = sp.symbols("m X_udot Y_vdot", real=True)
    ah, ak = sp.symbols("alpha_h alpha_k", real=True)
    f0 = sp.Matrix([
        u * sp.cos(psi) - v * sp.sin(psi) * sp.cos(phi),
        u * sp.sin(psi) + v * sp.cos(phi) * sp.cos(psi),
        p,
        r * sp.cos(phi),
        -yv * r * v + m * r * v + sp.sin(ak) - sp.cos(ah) - sp.cos(ak),
        xu * r * u - m * r * u + sp.sin(ah) * sp.cos(phi) + sp.sin(ak) - sp.cos(ak),
        -phi**2 - phi - sp.sin(ah) * sp.cos(phi) + sp.sin(ak) - sp.cos(ak),
        -xu * u * v + yv * u * v - sp.sin(ak - sp.sin(ah) * sp.cos(phi)) - sp.cos(ak),
    ])
    gains = gain_symbols()
    params = {"m": m, "X_udot": xu, "Y_vdot": yv, "alpha_h": ah, "alpha_k": ak}
    return ControlAffineSystem("paper", xs, f0, _unit_fields(gains), gains, params)


def paper_printed_brackets(system: ControlAffineSystem) -> tuple[sp.Matrix, ...]:
    """The columns ``f5 .. f8`` as printed in the paper, in the symbols of ``system``.

    Parameters
    ----------
    system
        The system of :func:`paper_system` (for its symbols).

    Returns
    -------
    tuple of sympy.Matrix
        The printed ``f5, f6, f7, f8``.
    """
    _, _, phi, psi, u, v, _, r = system.state
    kx, ky, kphi, kpsi = system.gains
    m, xu, yv = (system.parameters[n] for n in ("m", "X_udot", "Y_vdot"))
    c, s = sp.cos, sp.sin
    f5 = sp.Matrix([-kx * c(psi), -kx * s(psi), 0, 0, 0, kx * (m - xu) * r, 0,
                    kx * (xu - yv) * v])
    f6 = sp.Matrix([ky * s(psi) * c(phi), -ky * c(phi) * c(psi), 0, 0, ky * (yv - m) * r, 0,
                    0, ky * (xu - yv) * u])
    f7 = sp.Matrix([0, 0, -kphi, 0, 0, 0, 0, 0])
    f8 = sp.Matrix([0, 0, 0, -kpsi * c(phi), kpsi * (yv * v - m * v),
                    kpsi * (-xu * u + m * u), 0, 0])
    return f5, f6, f7, f8


# ----------------------------------------------------------------------- (b)
def symbolic_variant(model: YachtModel | None) -> YachtModel:
    """The variant of ``model`` the symbolic analysis reads.

    The tables must be differentiable call nodes, so a pchip model is replaced by the same
    boat with B-spline tables (their values at the table nodes are identical; the analysis
    keeps the tables as undefined functions anyway). Other options are kept.

    Parameters
    ----------
    model
        A yacht model, or ``None`` for the shipped 12 m yacht.

    Returns
    -------
    YachtModel
        A model with ``tables="bspline"``.
    """
    model = model if model is not None else YachtModel()
    if model.options.tables != "bspline":
        model = model.variant(tables="bspline")
    return model


def mass_matrix_exact(model: YachtModel) -> sp.Matrix:
    """The model's total mass matrix with exact rational entries."""
    return sp.Matrix(4, 4, lambda i, j: sp.Rational(repr(float(model.M[i, j]))))


def model_drift_parts(model: YachtModel | None = None, *, recognize_pi: bool = True
                      ) -> tuple[sp.Matrix, dict[str, sp.Matrix], dict[str, TableFunction]]:
    """The kinematics and the non-actuated force groups of a model, in SymPy.

    Parameters
    ----------
    model
        Yacht model (``None``: the shipped yacht); see :func:`symbolic_variant`.
    recognize_pi
        Passed to :func:`~sailnav.analysis.casadi_sympy.function_to_sympy`.

    Returns
    -------
    kinematics, groups, tables
        ``[xdot, ydot, phidot, psidot]`` (4x1), group name -> generalized force (4x1) for
        :data:`NON_ACTUATED_GROUPS`, and the table registry.

    Raises
    ------
    RuntimeError
        If a non-actuated group depends on the inputs, the wind or the disturbance.
    """
    model = symbolic_variant(model)
    xs = state_symbols()
    outs = [model.expr["xdot"][:4]] + [model.expr[g] for g in NON_ACTUATED_GROUPS]
    try:
        f = ca.Function("drift_parts", [model.x], outs)
    except RuntimeError as err:  # free symbols: a group depends on u, w or d
        raise RuntimeError("a non-actuated force group depends on more than the state") \
            from err
    conv = function_to_sympy(f, [list(xs)], recognize_pi=recognize_pi)
    kin, *groups = conv.outputs
    return kin, dict(zip(NON_ACTUATED_GROUPS, groups, strict=True)), conv.tables


def model_flow_angles(model: YachtModel | None = None) -> tuple[sp.Expr, sp.Expr]:
    """The model's apparent keel and hull flow angles as SymPy expressions of the state.

    Parameters
    ----------
    model
        Yacht model (``None``: the shipped yacht).

    Returns
    -------
    alpha_k, alpha_h
        ``keel_flow_angle`` and ``hull_flow_angle`` of the model.
    """
    model = symbolic_variant(model)
    f = ca.Function("angles", [model.x], [ca.vertcat(model.expr["keel_flow_angle"],
                                                     model.expr["hull_flow_angle"])])
    out = function_to_sympy(f, [list(state_symbols())]).outputs[0]
    return out[0], out[1]


def model_system(model: YachtModel | None = None, *, recognize_pi: bool = False
                 ) -> ControlAffineSystem:
    """Drift (b): the full drift of the yacht model with virtual inputs through ``M^-1``.

    Parameters
    ----------
    model
        Yacht model (``None``: the shipped yacht).
    recognize_pi
        ``False`` (default) keeps every constant an exact rational of its floating-point
        value, so that exact ranks at rational points are possible.

    Returns
    -------
    ControlAffineSystem
        ``f0 = [kinematics; M^-1 T(x)]``, ``f_i = [0; M^-1 e_i k_i]``.
    """
    model = symbolic_variant(model)
    kin, groups, tables = model_drift_parts(model, recognize_pi=recognize_pi)
    total = sp.zeros(4, 1)
    for g in groups.values():
        total += g
    m_inv = mass_matrix_exact(model).inv()
    f0 = sp.Matrix.vstack(kin, m_inv * total)
    gains = gain_symbols()
    fields = tuple(sp.Matrix.vstack(sp.zeros(4, 1), m_inv[:, i] * gains[i])
                   for i in range(4))
    return ControlAffineSystem("model", state_symbols(), f0, fields, gains, {}, tables,
                               mass_inverse=m_inv, forces=total)


def _mass_symbols(model: YachtModel) -> sp.Matrix:
    pattern = np.abs(model.M) > 0
    if not np.allclose(model.M, model.M.T):
        raise ValueError("the mass matrix is not symmetric")

    def entry(i: int, j: int) -> sp.Expr:
        if not pattern[i, j]:
            return sp.Integer(0)
        a, b = sorted((i, j))
        return sp.Symbol(f"M_{_VEL[a]}{_VEL[b]}", real=True)

    return sp.Matrix(4, 4, entry)


def generic_system(model: YachtModel | None = None) -> ControlAffineSystem:
    """Drift (b) with a symbolic mass matrix and undefined generalized forces.

    The kinematics are read from the model; the mass matrix has the model's sparsity with
    symbols ``M_uu, M_vv, M_vp, ...``; the non-actuated force is
    ``T(x) = [T_u(x), T_v(x), T_p(x), T_r(x)]`` with undefined functions.

    Parameters
    ----------
    model
        Yacht model (``None``: the shipped yacht).

    Returns
    -------
    ControlAffineSystem
        With ``parameters`` holding the mass symbols.
    """
    model = symbolic_variant(model)
    kin, _, _ = model_drift_parts(model)
    xs = state_symbols()
    mass = _mass_symbols(model)
    forces = sp.Matrix([sp.Function(f"T_{n}", real=True)(*xs) for n in _VEL])
    m_inv = mass.inv()
    f0 = sp.Matrix.vstack(kin, m_inv * forces)
    gains = gain_symbols()
    fields = tuple(sp.Matrix.vstack(sp.zeros(4, 1), m_inv[:, i] * gains[i])
                   for i in range(4))
    params = {s.name: s for s in mass.free_symbols}
    return ControlAffineSystem("generic", xs, f0, fields, gains, params,
                               mass_inverse=m_inv, forces=forces)
