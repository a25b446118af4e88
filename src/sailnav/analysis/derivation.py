"""The whole controllability derivation, computed once into a result object.

:func:`derive` runs every step of the analysis of issue 4 / Section III-A of the paper on a
yacht model and returns a :class:`Derivation` (SymPy expressions, ranks, numbers). The
Markdown / LaTeX report (:mod:`sailnav.analysis.report`) only renders it.

Sample points of the exact rank computations use rational states and rational points on
the unit circle for ``(cos, sin)`` of ``phi`` and ``psi``; a bare angle left in an entry (the
righting moment is polynomial in ``phi``) stays a symbol, which makes the rank exact at that
transcendental angle.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import sympy as sp

from sailnav.analysis.degeneracy import (
    DegenerateResult,
    degenerate_analysis,
    fifth_row,
    heading_direction,
    model_surge_drift_extremes,
    surge_direction,
    surge_drift_boundary,
)
from sailnav.analysis.drift import (
    NON_ACTUATED_GROUPS,
    generic_system,
    mass_matrix_exact,
    model_drift_parts,
    model_flow_angles,
    model_system,
    paper_printed_brackets,
    paper_system,
    symbolic_variant,
)
from sailnav.analysis.lie import ControlAffineSystem, block_determinant, exact_rank
from sailnav.analysis.margins import Margins, MarginSettings
from sailnav.analysis.numeric import NumericBrackets, numeric_rank
from sailnav.analysis.surge import CubicFit, fit_hull_resistance
from sailnav.model.yacht import YachtModel

__all__ = ["Derivation", "derive"]

R = sp.Rational
CIRCLE_PHI = (R(12, 13), R(5, 13))
CIRCLE_PSI = (R(3, 5), R(4, 5))


def _is_zero(e: sp.Expr) -> bool:
    return sp.simplify(sp.trigsimp(sp.expand(e))) == 0


def _nonzero_somewhere(e: sp.Expr, n: int = 3) -> bool:
    """Whether ``e`` is nonzero at one of ``n`` fixed random real points (a numeric test)."""
    syms = sorted(e.free_symbols, key=lambda s: s.name)
    if not syms:
        return abs(complex(sp.N(e))) > 1e-12
    f = sp.lambdify(syms, e, "numpy")
    gen = np.random.default_rng(12345)
    for _ in range(n):
        val = complex(f(*gen.uniform(0.2, 1.3, len(syms))))
        if abs(val) > 1e-12:
            return True
    return False


def _proportional(e: sp.Expr, c: sp.Expr) -> bool:
    q = sp.simplify(e / c)
    return bool(q.is_number and q != 0)


def _all_zero(m: sp.Matrix) -> bool:
    return all(_is_zero(e) for e in m)


@dataclass
class Derivation:
    """Every result of the analysis (see :func:`derive` for the steps).

    Attributes
    ----------
    model_name
        Boat and variant read.
    paper
        Drift (a) results (key -> value).
    model
        Drift (b) results.
    ranks
        Ranks of ``M1`` at generic and special points, per system.
    degenerate
        ``"paper"`` / ``"model"`` -> :class:`DegenerateResult` at the surge-degenerate
        configuration.
    fifth_row
        The surge row of ``M0`` and the degradation conditions.
    region
        The degraded region: the paper's form and the checks against the model.
    surge
        Surge feasibility: ``tau_x``, the cubic fit, examples.
    settings
        The margin settings used for the examples.
    timings
        Wall time of each step (s).
    """

    model_name: str
    paper: dict[str, Any] = field(default_factory=dict)
    model: dict[str, Any] = field(default_factory=dict)
    ranks: dict[str, dict[str, int]] = field(default_factory=dict)
    degenerate: dict[str, DegenerateResult] = field(default_factory=dict)
    fifth_row: dict[str, Any] = field(default_factory=dict)
    region: dict[str, Any] = field(default_factory=dict)
    surge: dict[str, Any] = field(default_factory=dict)
    settings: MarginSettings = field(default_factory=MarginSettings)
    timings: dict[str, float] = field(default_factory=dict)


# ------------------------------------------------------------------------- steps
def _paper_step(out: Derivation, model: YachtModel) -> ControlAffineSystem:
    a = paper_system()
    kx, ky, kphi, kpsi = a.gains
    phi = a.state[2]
    printed = paper_printed_brackets(a)
    match = tuple(_all_zero(f - g) for f, g in zip(a.first_order, printed, strict=True))
    det = sp.factor(sp.trigsimp(block_determinant(a.m1(), 4)))
    paper_det = kx**2 * ky**2 * kphi**2 * kpsi**2 * sp.cos(phi) ** 2
    # The printed columns hold the apparent angles constant; with the model's flow angles
    # in their place, list the entries that change.
    ak, ah = model_flow_angles(model)
    subs = {a.parameters["alpha_k"]: ak, a.parameters["alpha_h"]: ah}
    a_var = ControlAffineSystem("paper, state-dependent angles", a.state,
                                a.drift.xreplace(subs), a.fields, a.gains, a.parameters)
    differ = {}
    for i, (f, g) in enumerate(zip(a_var.first_order, printed, strict=True)):
        rows = [j + 1 for j in range(8) if _nonzero_somewhere(f[j] - g[j])]
        differ[f"f{5 + i}"] = rows
    det_var = sp.factor(sp.trigsimp(block_determinant(a_var.m1(), 4)))
    out.paper.update(system=a, first_order=a.first_order, printed=printed,
                     printed_match=match,
                     input_brackets_zero=all(_all_zero(b) for b in a.input_brackets().values()),
                     det=det, paper_det=paper_det, det_matches=_is_zero(det - paper_det),
                     angle_variant_rows=differ,
                     angle_variant_det_same=_is_zero(det_var - paper_det))
    return a


def _model_step(out: Derivation, model: YachtModel, rng: np.random.Generator
                ) -> ControlAffineSystem:
    b = model_system(model)
    xs = sp.Matrix(b.state)
    kx, ky, kphi, kpsi = b.gains
    phi = b.state[2]
    kin, groups, _ = model_drift_parts(model, recognize_pi=True)
    jac = kin.jacobian(xs[4:, :])
    linear = _all_zero(kin - jac * xs[4:, :]) and not (jac.free_symbols & set(xs[4:]))
    mass = mass_matrix_exact(model)
    det_mass = mass.det()
    det = sp.factor(sp.trigsimp(block_determinant(b.m1(), 4)))
    closed = kx**2 * ky**2 * kphi**2 * kpsi**2 * sp.cos(phi) ** 2 / det_mass**2
    # Generic: symbolic mass matrix (the model's sparsity), undefined forces.
    g = generic_system(model)
    k_mat = sp.diag(*g.gains)
    m_inv = g.mass_inverse
    top = sp.Matrix.hstack(*[f[:4, :] for f in g.first_order])
    top_ok = _all_zero(top + jac * m_inv * k_mat)
    mass_sym = m_inv.inv()
    det_generic = block_determinant(g.m1(), 4)
    det_j = sp.factor(sp.trigsimp(jac.det()))
    closed_generic = kx**2 * ky**2 * kphi**2 * kpsi**2 * det_j / mass_sym.det() ** 2
    generic_ok = sp.trigsimp(sp.factor(det_generic / closed_generic)) == 1
    # Numeric cross-check of the closed form on the CasADi definition.
    nb = NumericBrackets(symbolic_variant(model))
    errs = []
    dm = float(det_mass)
    for _ in range(20):
        x = np.r_[rng.normal(0, 10, 2), rng.uniform(-0.6, 0.6), rng.uniform(-np.pi, np.pi),
                  rng.uniform(0.2, 4.0), rng.normal(0, 0.3, 3)]
        k = rng.uniform(0.2, 2.0, 4) * rng.choice([-1, 1], 4)
        ref = np.prod(k) ** 2 * np.cos(x[2]) ** 2 / dm**2
        errs.append(abs(nb.determinant(x, k) - ref) / abs(ref))
    out.model.update(system=b, groups=groups, kinematics=kin, kinematic_jacobian=jac,
                     kinematics_linear=linear, mass=mass, det_mass=det_mass, det=det,
                     closed_form=closed, det_matches=_is_zero(det - closed),
                     generic_top_ok=top_ok, generic_det_ok=generic_ok,
                     generic_closed_form=closed_generic, generic_mass=mass_sym,
                     kinematic_det=det_j,
                     input_brackets_zero=all(_all_zero(q) for q in b.input_brackets().values()),
                     numeric_det_max_rel_error=float(max(errs)), numeric_samples=len(errs),
                     groups_names=NON_ACTUATED_GROUPS)
    return b


def _rank_step(out: Derivation, a: ControlAffineSystem, model: YachtModel,
               rng: np.random.Generator) -> None:
    names = ("all k != 0", "k_x = 0", "k_y = 0", "k_phi = 0", "k_psi = 0", "cos(phi) = 0")
    pa = a.state_point({"u": R(3, 2), "v": R(1, 5), "p": R(-1, 7), "r": R(1, 11)},
                       {"phi": CIRCLE_PHI, "psi": CIRCLE_PSI}, gains=(2, 3, 5, 7))
    ranks_a = {}
    for i, name in enumerate(names):
        pt = dict(pa)
        if 1 <= i <= 4:
            pt[a.gains[i - 1]] = 0
        if i == 5:
            pt[sp.cos(a.state[2])], pt[sp.sin(a.state[2])] = 0, 1
        ranks_a[name] = exact_rank(a.at(a.m1(), pt))
    nb = NumericBrackets(symbolic_variant(model))
    ranks_b: dict[str, int] = {}
    for i, name in enumerate(names[:5]):
        worst = 8
        for _ in range(5):
            x = np.r_[0, 0, rng.uniform(-0.5, 0.5), rng.uniform(-np.pi, np.pi),
                      rng.uniform(0.5, 3.0), rng.normal(0, 0.2, 3)]
            k = rng.uniform(0.5, 2.0, 4)
            if i >= 1:
                k[i - 1] = 0.0
            worst = min(worst, numeric_rank(np.asarray(nb.m1(x, k))))
        ranks_b[name] = worst
    out.ranks = {"paper": ranks_a, "model": ranks_b}


def _degenerate_step(out: Derivation, a: ControlAffineSystem, b: ControlAffineSystem) -> None:
    _, _, _, psi, _, v, _, r = a.state
    cands = {"e_u": surge_direction(), "h": heading_direction(psi)}
    out.degenerate["paper"] = degenerate_analysis(a, {v: 0, r: 0, a.gains[0]: 0}, cands,
                                                  simplify=True)
    pt = b.state_point({"u": 2, "v": 0, "p": 0, "r": 0},
                       {"phi": CIRCLE_PHI, "psi": CIRCLE_PSI})
    pt[b.gains[0]] = 0
    out.degenerate["model"] = degenerate_analysis(b, pt, cands)


def _fifth_row_step(out: Derivation, a: ControlAffineSystem, b: ControlAffineSystem,
                    model: YachtModel) -> None:
    _, _, phi, psi, u, v, p, r = a.state
    row_a = fifth_row(a).applyfunc(sp.factor)
    m, xu, yv = (a.parameters[n] for n in ("m", "X_udot", "Y_vdot"))
    kx, ky, _, kpsi = a.gains
    ak, ah = a.parameters["alpha_k"], a.parameters["alpha_h"]
    paper_conditions = [kx, -yv * r * v + m * r * v + sp.sin(ak) - sp.cos(ah) - sp.cos(ak),
                        ky * (yv * r - m * r), kpsi * (yv * v - m * v)]
    nonzero = [e for e in row_a if not _is_zero(e)]
    matched = (len(nonzero) == len(paper_conditions)
               and all(any(_proportional(e, c) for e in nonzero) for c in paper_conditions))
    g = generic_system(model)
    row_generic = fifth_row(g).applyfunc(sp.simplify)
    # Coriolis part of the lateral gradient of the model's surge force.
    _, groups, _ = model_drift_parts(model, recognize_pi=True)
    cor = groups["coriolis"][0]
    grad_cor = sp.Matrix([[sp.expand(sp.diff(cor, s)) for s in (v, p, r)]])
    boat = model.boat
    mm, am = boat.rigid_body.m, boat.added_mass
    ident = {
        "d/dv = (m - Y_vdot) r": _is_zero(grad_cor[0] - sp.nsimplify(mm - am.Y_vdot) * r),
        "d/dp = -Y_pdot r": _is_zero(grad_cor[1] + sp.nsimplify(am.Y_pdot) * r),
        "d/dr = (m - Y_vdot) v - Y_pdot p - 2 Y_rdot r": _is_zero(
            grad_cor[2] - (sp.nsimplify(mm - am.Y_vdot) * v - sp.nsimplify(am.Y_pdot) * p
                           - 2 * sp.nsimplify(am.Y_rdot) * r)),
    }
    upos = sp.Symbol("u", positive=True)
    rest = {b.state[4]: upos, b.state[5]: 0, b.state[6]: 0, b.state[7]: 0}
    row_b_rest = fifth_row(b, rest).applyfunc(lambda e: sp.factor(sp.simplify(e)))
    roll = b.state_point({"u": 2, "v": 0, "p": R(1, 10), "r": 0},
                         {"phi": CIRCLE_PHI, "psi": CIRCLE_PSI}, gains=(0, 1, 1, 1))
    row_b_roll = fifth_row(b, roll)
    out.fifth_row.update(paper_row=row_a, paper_conditions=paper_conditions,
                         paper_nonzero=nonzero, paper_matches=matched,
                         generic_row=row_generic, coriolis_surge=sp.expand(cor),
                         coriolis_gradient=grad_cor, coriolis_identification=ident,
                         model_row_lateral_rest=row_b_rest, u_positive=upos,
                         model_row_roll=row_b_roll)


def _region_step(out: Derivation, model: YachtModel) -> None:
    out.region.update(boundary=surge_drift_boundary(model),
                      model_extremes=model_surge_drift_extremes(symbolic_variant(model)))


def _surge_step(out: Derivation, model: YachtModel, fit: CubicFit,
                settings: MarginSettings) -> None:
    from sailnav.analysis.casadi_sympy import sx_to_sympy
    from sailnav.analysis.drift import state_symbols
    from sailnav.model.vpp import trim

    sym = symbolic_variant(model)
    xs = list(state_symbols())
    us = [sp.Symbol(n, real=True) for n in ("delta_r", "delta_s_bar", "y_w")[: sym.nu]]
    ws = [sp.Symbol("V_tw", positive=True), sp.Symbol("alpha_tw", real=True)]
    d_r, _ = sx_to_sympy(sym.expr["rudder_drag"], [sym.x, sym.u, sym.w], [xs, us, ws])
    margins = Margins(model.smooth_variant, settings, fit)
    table = margins.with_settings(resistance="table")
    available = margins.with_settings(resistance="table", surge_form="available")
    f_available = available.function("surge")
    examples = []
    for name, psi_deg, sheet_deg in (("beam reach", 90.0, 45.0), ("close reach", 60.0, 25.0),
                                     ("close-hauled", 45.0, 20.0),
                                     ("broad reach", 135.0, 60.0)):
        st = trim(model, 4.0, np.pi, np.deg2rad(psi_deg), np.deg2rad(sheet_deg))
        if not st["success"]:
            continue
        x = np.array([0, 0, st["phi"], st["psi"], st["u"], st["v"], 0, 0])
        uu = np.array([st["delta_r"], np.deg2rad(sheet_deg)])
        w = np.array([4.0, np.pi])
        tau, frh, kx, awa = (float(q) for q in margins.auxiliary_function(x, uu, w))
        g = margins.all(x, uu, w, [1.0, 1.0])
        examples.append({"case": name, "heading_deg": psi_deg, "sheet_deg": sheet_deg,
                         "u": float(st["u"]), "v": float(st["v"]),
                         "heel_deg": float(np.rad2deg(st["phi"])),
                         "awa_deg": float(np.rad2deg(awa)), "tau_x": tau, "F_rh_cubic": frh,
                         "k_x": kx, "margins": dict(zip(margins.names, g.tolist(),
                                                        strict=True)),
                         "surge_table": float(table.all(x, uu, w, [1.0, 1.0])[3]),
                         "surge_available": float(f_available(x, uu, w)),
                         "surge_available_eased": float(
                             f_available(x, [uu[0], np.pi / 2], w)),
                         "surge_table_eased": float(
                             table.all(x, [uu[0], np.pi / 2], w, [1.0, 1.0])[3])})
    out.surge.update(fit=fit, rudder_drag=d_r[0], examples=examples)


def derive(model: YachtModel | None = None, *, settings: MarginSettings | None = None,
           seed: int = 0) -> Derivation:
    """Run the whole analysis.

    Steps: (1) drift (a), its brackets against the printed ones and ``det M1``; (2) drift
    (b) from the model, the closed form of ``det M1`` (symbolic mass matrix, any forces) and
    its check on the model and numerically; (3) ranks at generic and special points;
    (4) the surge-degenerate configuration (``k_x = 0``, ``v = r = 0``, and ``p = 0`` for
    (b)); (5) the fifth row of ``M0``; (6) the degraded region; (7) surge feasibility.

    Parameters
    ----------
    model
        The yacht (``None``: the shipped 12 m yacht). The symbolic steps read its B-spline
        variant; the steady-state examples use it as given.
    settings
        Margin settings (speed range of the cubic, ``eps_v``, ...).
    seed
        Seed of the random sample states of the numeric checks.

    Returns
    -------
    Derivation
        All results.
    """
    model = model if model is not None else YachtModel()
    settings = settings if settings is not None else MarginSettings()
    fit = fit_hull_resistance(model, settings.speed_range)  # validates the range first
    rng = np.random.default_rng(seed)
    out = Derivation(symbolic_variant(model).describe(), settings=settings)
    t = time.perf_counter()

    def lap(name: str) -> None:
        nonlocal t
        now = time.perf_counter()
        out.timings[name] = now - t
        t = now

    a = _paper_step(out, model)
    lap("paper drift")
    b = _model_step(out, model, rng)
    lap("model drift")
    _rank_step(out, a, model, rng)
    lap("ranks")
    _degenerate_step(out, a, b)
    lap("degenerate configuration")
    _fifth_row_step(out, a, b, model)
    lap("fifth row")
    _region_step(out, model)
    lap("degraded region")
    _surge_step(out, model, fit, settings)
    lap("surge feasibility")
    return out
