"""The controllability report: a :class:`Derivation` rendered as a document.

:func:`build_report` turns the results of :func:`~sailnav.analysis.derivation.derive` into
a :class:`~sailnav.analysis.document.Document` (Markdown or LaTeX): expressions, ranks,
checks against the paper and conclusions.
"""

from __future__ import annotations

import re

import sympy as sp

from sailnav.analysis.degeneracy import DegenerateResult
from sailnav.analysis.derivation import Derivation
from sailnav.analysis.document import Document, latex
from sailnav.analysis.margins import FAMILIES

__all__ = ["build_report"]


def _yes(flag: bool) -> str:
    return "yes" if flag else "NO"


def _matrix_of(cols: tuple[sp.Matrix, ...]) -> sp.Matrix:
    return sp.Matrix.hstack(*cols)


def _display(expr: object, digits: int = 6, limit: int = 10**6) -> object:
    """Rationals with large numerator or denominator shown as floats."""
    if isinstance(expr, sp.MatrixBase):
        return expr.applyfunc(lambda e: _display(e, digits, limit))
    if not isinstance(expr, sp.Basic):
        return expr
    reps = {q: sp.Float(q, digits) for q in expr.atoms(sp.Rational)
            if abs(q.p) > limit or q.q > limit}
    return expr.xreplace(reps) if reps else expr


def _label(text: str) -> str:
    """``"[f4,f6]"`` -> ``"[f_4, f_6]"`` (LaTeX)."""
    return re.sub(r"f(\d+)", r"f_{\1}", text).replace(",", ", ")


def _degenerate_section(doc: Document, res: DegenerateResult, where: str) -> None:
    doc.table(["span", "rank"], [
        ["$[f_1 \\dots f_8]$ (inputs and first-order brackets)", res.rank_m1],
        ["$[f_0, f_1 \\dots f_8]$ (with the drift)", res.rank_m0],
        ["$[f_1 \\dots f_8]$ + all depth-two brackets", res.rank_second],
    ])
    doc.text(f"Lost directions {where}: the left null space of $M_1$ is spanned exactly by "
             "$e_u$ (surge velocity) and $h = (\\cos\\psi, \\sin\\psi, 0, \\dots, 0)$ "
             "(position along the heading): "
             f"{_yes(res.lost_verified)} ($w^\\top M_1 = 0$ for both, and "
             f"$8 - \\operatorname{{rank}} M_1 = {8 - res.rank_m1}$).")
    comps = ", ".join(f"${n}^\\top f_0 = {latex(c)}$" for n, c in
                      zip(res.lost, res.drift_components, strict=True))
    doc.text(f"The drift itself has the components {comps}.")
    rest = res.restoring()
    doc.table(["lost direction", "depth-two brackets with a component along it"],
              [[f"${n}$", ", ".join(f"${_label(b)}$" for b in rest[n]) or "none"]
               for n in res.lost])
    doc.text("A nonsingular selection of eight fields: "
             + ", ".join(f"${_label(c)}$" for c in res.certificate) + ", with determinant")
    doc.equation(_display(res.certificate_det))


def build_report(d: Derivation) -> Document:
    """Render a derivation.

    Parameters
    ----------
    d
        The results of :func:`~sailnav.analysis.derivation.derive`.

    Returns
    -------
    Document
        Call ``.to_markdown()`` or ``.to_latex()``.
    """
    doc = Document(f"Controllability analysis: {d.model_name}")
    pa, mo = d.paper, d.model
    a = pa["system"]
    kx, ky, kphi, kpsi = a.gains
    doc.text("Section III-A of the paper, reproduced symbolically. The state is "
             "$x = (x, y, \\phi, \\psi, u, v, p, r)$; the generalized forces are virtual "
             "inputs, $\\dot x = f_0(x) + \\sum_i f_i \\tau_i$, with constant input fields "
             "scaled by the effectiveness coefficients $k_x, k_y, k_\\phi, k_\\psi$. "
             "Brackets: $[f, g] = \\nabla g\\, f - \\nabla f\\, g$, so "
             "$f_{4+i} = [f_0, f_i] = -\\nabla f_0\\, f_i$; $M_1 = [f_1 \\dots f_8]$, "
             "$M_0 = [f_0, f_1 \\dots f_8]$. Two drifts: (a) as printed in the paper, (b) the "
             "full drift of the yacht model, converted from its CasADi definition.")

    # ---------------------------------------------------------------- (a)
    doc.heading("1. Drift (a): the paper's printed drift")
    doc.text("$m$, $X_{\\dot u}$, $Y_{\\dot v}$ are symbols; the apparent keel and hull "
             "angles $\\alpha_k$, $\\alpha_h$ are held constant. Input fields "
             "$f_i = k_i e_{4+i}$.")
    doc.equation(a.drift, "f_0")
    doc.text("First-order brackets (computed):")
    doc.equation(_matrix_of(pa["first_order"]), "[f_5, f_6, f_7, f_8]")
    doc.table(["column", "equals the paper's printed column"],
              [[f"$f_{5 + i}$", _yes(m)] for i, m in enumerate(pa["printed_match"])])
    rows = pa["angle_variant_rows"]
    doc.text("The printed columns treat $\\alpha_k$, $\\alpha_h$ as constants. With the "
             "model's flow angles $\\alpha_k(u, v, p, r)$, $\\alpha_h(\\phi, u, v, p, r)$ in "
             "their place the columns change in rows "
             + "; ".join(f"${_label(k)}$: {', '.join(map(str, v)) or 'none'}"
                         for k, v in rows.items())
             + " (only the dynamic rows 5-8; the kinematic rows 1-4 never change), and "
             f"$\\det M_1$ is unchanged: {_yes(pa['angle_variant_det_same'])}.")
    doc.text(f"Brackets among the input fields vanish, $[f_i, f_j] = 0$: "
             f"{_yes(pa['input_brackets_zero'])}.")
    doc.equation(pa["det"], "\\det M_1")
    doc.text(f"Equal to the paper's $k_x^2 k_y^2 k_\\phi^2 k_\\psi^2 \\cos^2\\phi$ "
             f"(difference simplifies to zero): {_yes(pa['det_matches'])}. $M_1$ is block "
             "triangular, $[[0, A], [K, B]]$ with $K = \\operatorname{diag}(k)$ and "
             "$A$ the kinematic rows of $f_5 \\dots f_8$, so $\\det M_1 = \\det A \\det K$ "
             "whatever the force terms in $f_0$ are.")

    # ---------------------------------------------------------------- (b)
    doc.heading("2. Drift (b): the full drift of the yacht model")
    doc.text("$f_0 = [\\,J(\\eta)\\nu;\\ M^{-1} T(x)\\,]$ with $T$ the sum of the force "
             "groups no actuator produces (" + ", ".join(mo["groups_names"]) + "), read "
             "from the model's SX graph (tables as undefined functions), and "
             "$f_i = [0; M^{-1} e_i k_i]$. The groups:")
    for name, g in mo["groups"].items():
        doc.equation(_display(g), f"T_{{\\mathrm{{{name}}}}}")
    doc.text("The kinematics are linear in $\\nu = (u, v, p, r)$ with "
             f"$J = \\partial \\dot\\eta / \\partial \\nu$ independent of $\\nu$: "
             f"{_yes(mo['kinematics_linear'])};")
    doc.equation(mo["kinematic_jacobian"], "J(\\eta)")
    doc.equation(mo["kinematic_det"], "\\det J")
    doc.text("Mass matrix (rigid body + added mass, exact):")
    doc.equation(mo["mass"], "M")
    doc.equation(mo["det_mass"], "\\det M")
    doc.text("Closed form, derived with a symbolic mass matrix of this sparsity and "
             "undefined forces $T_u(x) \\dots T_r(x)$: the kinematic rows of the brackets "
             "are $[f_5 \\dots f_8]_{1:4} = -J M^{-1} K$ "
             f"({_yes(mo['generic_top_ok'])}), hence "
             "$\\det M_1 = \\det(-J M^{-1} K)\\det(M^{-1} K) = \\det J\\,(\\det K)^2 / "
             f"(\\det M)^2$ ({_yes(mo['generic_det_ok'])}):")
    doc.equation(mo["generic_closed_form"], "\\det M_1")
    doc.text("For this boat, computed on the converted drift (b):")
    doc.equation(mo["det"], "\\det M_1")
    doc.text(f"Equal to $k_x^2 k_y^2 k_\\phi^2 k_\\psi^2 \\cos^2\\phi / (\\det M)^2$: "
             f"{_yes(mo['det_matches'])}; input brackets vanish: "
             f"{_yes(mo['input_brackets_zero'])}; numeric check on the CasADi definition at "
             f"{mo['numeric_samples']} random states: largest relative error "
             f"{mo['numeric_det_max_rel_error']:.1e}. $M$ is positive definite, so "
             "$\\det M_1$ vanishes exactly when one effectiveness coefficient vanishes or "
             "$\\cos\\phi = 0$ (where the model's hull flow, divided by $\\cos\\phi$, is "
             "itself undefined). The hydrodynamic terms do not enter the determinant.")

    doc.heading("3. Ranks of $M_1$", 3)
    names = list(d.ranks["paper"])
    doc.table(["point", "(a) exact", "(b) numeric"],
              [[n, d.ranks["paper"][n], d.ranks["model"].get(n, "undefined")]
               for n in names])
    doc.text("(a): exact rank at a rational state ($\\cos\\phi = 12/13$, $\\cos\\psi = 3/5$, "
             "$u = 3/2$, $v = 1/5$, $p = -1/7$, $r = 1/11$, $k = (2, 3, 5, 7)$ with the "
             "listed one set to zero; $\\alpha_k, \\alpha_h$ generic). (b): smallest "
             "numeric rank over random states (column-scaled SVD). One vanishing $k_i$ "
             "removes two columns ($f_i$ and $f_{4+i}$): rank 6.")

    # ------------------------------------------------------------ degenerate
    doc.heading("4. The surge-degenerate configuration")
    doc.text("(a) at $k_x = 0$, $v = r = 0$, all other quantities symbolic:")
    _degenerate_section(doc, d.degenerate["paper"], "for (a)")
    doc.text("(b) at $k_x = 0$, $u = 2$, $v = p = r = 0$, $\\cos\\phi = 12/13$, "
             "$\\cos\\psi = 3/5$, $k_y, k_\\phi, k_\\psi$ symbolic (table values inserted "
             "as exact rationals of their floating-point values; those below $10^{-9}$, "
             "the rounding noise of odd or even tables at zero flow angle, as zero):")
    _degenerate_section(doc, d.degenerate["model"], "for (b)")
    doc.text("So, as the paper states, the inputs and first-order brackets span six "
             "dimensions and depth-two brackets restore rank eight. With the drift included "
             "($M_0$) the rank is seven: $f_0$ moves the position along the heading at "
             "speed $u$. The surge direction $e_u$ returns through brackets of an input with "
             "a first-order bracket ($[f_j, f_{4+i}]$, second derivatives of the surge force "
             "in the lateral velocities); the heading direction $h$ through brackets of two "
             "first-order brackets, e.g. $[f_6, f_8]$.")

    # ------------------------------------------------------------ fifth row
    fr = d.fifth_row
    doc.heading("5. The fifth row of $M_0$ and the degradation conditions")
    doc.text("(a): the surge row $[f_{0,u}, f_{1,u}, \\dots, f_{8,u}]$:")
    doc.equation(fr["paper_row"])
    doc.text("It vanishes if and only if each nonzero entry does: $k_x = 0$, the drift's "
             "surge component, $k_y (Y_{\\dot v} - m) r$ and $k_\\psi (Y_{\\dot v} - m) v$; "
             f"these are the paper's four conditions: {_yes(fr['paper_matches'])}. With "
             "$k_y, k_\\psi \\ne 0$ and $Y_{\\dot v} \\ne m$ they force $v = r = 0$.")
    doc.text("(b), generic form (symbolic $M$, undefined $T$):")
    doc.equation(fr["generic_row"])
    doc.text("The row vanishes if and only if $k_x = 0$, $T_u = 0$ and "
             "$\\partial T_u / \\partial (v, p, r) = 0$ (the lateral block of $M^{-1}$ is "
             "invertible). For the model, the Coriolis part of $T_u$ is")
    doc.equation(fr["coriolis_surge"], "T_{u,\\mathrm{coriolis}}")
    doc.equation(fr["coriolis_gradient"],
                 "\\partial T_{u,\\mathrm{coriolis}} / \\partial (v, p, r)")
    doc.bullets([f"{k}: {_yes(v)}" for k, v in fr["coriolis_identification"].items()])
    doc.text("These are the paper's conditions generalised by the added-mass couplings "
             "$Y_{\\dot p}$ and $Y_{\\dot r}$: at $v = r = 0$ the term $-Y_{\\dot p} p$ "
             "remains, and the keel and hull terms are nonzero whenever the lateral flow "
             "$-v - r x + p z$ is. For (b) the degenerate set therefore also needs $p = 0$. "
             "On $v = p = r = 0$, $u > 0$ the row of (b) reduces to")
    doc.equation(fr["model_row_lateral_rest"])
    doc.text("which vanishes only for $k_x = 0$ and $F_{rh}(u) = 0$, i.e. at $u = 0$. With "
             "roll rate $p = 1/10$ (and $u = 2$, $v = r = 0$, $k_x = 0$) the entries are "
             "(numerically) ")
    doc.equation(sp.Matrix(fr["model_row_roll"]).applyfunc(lambda e: sp.N(e, 4)))
    doc.text("so the surge channel keeps first-order authority through the brackets there.")

    # ------------------------------------------------------------ region
    rg = d.region
    doc.heading("6. The degraded region")
    doc.text("The paper states that condition (p) at $v = r = 0$, with the apparent angles "
             "expressed in the state, delimits the region $p \\ge u(\\cos\\phi + 1)$. "
             "The printed inequality follows from "
             "$\\sin\\alpha_k - \\cos\\alpha_h - \\cos\\alpha_k \\ge 0$ with "
             "$\\sin\\alpha_k \\approx p / u$, $\\cos\\alpha_k \\approx 1$ and "
             "$\\cos\\alpha_h \\approx \\cos\\phi$; the NMPC constraint "
             "$p < u(\\cos\\phi + 1)$ is implemented as printed (the roll margin).")
    bnd = "; ".join(f"$\\phi = {h:g}^\\circ$: $p/u = $ "
                    + (", ".join(f"{q:.4g}" for q in roots) if roots else "no root")
                    for h, roots in rg["boundary"].items())
    doc.text("Checks against the model: (i) the same schematic condition with the model's "
             "flow angles ($\\alpha_k = \\operatorname{atan2}(p z_k, u)$, "
             "$\\alpha_h = \\operatorname{atan2}(p z_h / \\cos\\phi, u)$ at $v = r = 0$) "
             f"equals $-2$ at $p = 0$ and vanishes at {bnd} (rad/m), i.e. only at roll "
             "rates of several rad/s per m/s of surge, on the negative side of $p$ "
             "($z < 0$). (ii) The full drift's surge component "
             "$f_{0,u} = T_u / M_{uu}$ at $v = r = 0$ (grid $u \\in [-1, 4]$, "
             "$|p| \\le 0.5$, $|\\phi| \\le 30^\\circ$): largest value for $u > 0$ "
             f"{rg['model_extremes']['max_forward']:.3g}, smallest for $u < 0$ "
             f"{rg['model_extremes']['min_backward']:.3g}, at $u = 0$ at most "
             f"{rg['model_extremes']['max_abs_at_rest']:.1e} (m/s$^2$): it is nonnegative "
             "exactly for $u \\le 0$, which agrees with the paper's region on the line "
             "$p = 0$ only.")

    # ------------------------------------------------------------ surge
    sg = d.surge
    fit = sg["fit"]
    st = d.settings
    doc.heading("7. Surge feasibility")
    doc.text("$\\tau_x = L_s \\sin\\alpha_{aw} - D_s \\cos\\alpha_{aw} - D_r$ from the model's "
             "outputs sail_lift, sail_drag, aw_angle and rudder_drag (the rudder drag with "
             "its induced part; the rudder's lift component along the surge axis is left "
             "out, as in the paper). For example the converted rudder drag:")
    doc.equation(_display(sg["rudder_drag"]), "D_r")
    a_h, b_h, c_h, d_h = fit.coefficients
    doc.text(f"Hull resistance: least-squares cubic through the model's table over "
             f"{fit.speed_range[0]:g}-{fit.speed_range[1]:g} m/s ({len(fit.speeds)} nodes), "
             f"$F_{{rh}}(v_{{ah}}) = a_h v_{{ah}}^3 + b_h v_{{ah}}^2 + c_h v_{{ah}} + d_h$ with "
             f"$a_h = {a_h:.6g}$, $b_h = {b_h:.6g}$, $c_h = {c_h:.6g}$, $d_h = {d_h:.6g}$ "
             f"(N, m/s). Residual at the nodes: rms {fit.rms:.3g} N, largest "
             f"{fit.max_abs:.3g} N; largest deviation from the model's interpolant over the "
             f"range {fit.max_deviation:.3g} N.")
    doc.table(["speed (m/s)", "table (N)", "cubic (N)", "residual (N)"],
              [[f"{v:g}", f"{f:.1f}", f"{f + r:.1f}", f"{r:+.1f}"]
               for v, f, r in zip(fit.speeds, fit.values, fit.residuals(), strict=True)])
    doc.text("$k_x = \\kappa(\\tau_x - F_{rh})$ with $\\kappa(s) = s_+^2 / (s_+^2 + s_0^2)$, "
             f"$s_+ = \\max(s, 0)$, $s_0 = {st.kappa_scale:g}$ N: zero for $s \\le 0$, "
             "positive for $s > 0$, $C^1$, increasing to 1, $\\kappa(s_0) = 1/2$.")
    doc.text("Margins at steady states of the model (4 m/s true wind from the North, "
             f"rudder trimmed; $\\varepsilon_v = {st.eps_v:g}$ m/s, "
             f"$\\varepsilon_r = {st.eps_r:g}$ rad/s; surge with the cubic, and with the "
             "table):")
    rows = []
    for ex in sg["examples"]:
        g = ex["margins"]
        rows.append([ex["case"], f"{ex['heading_deg']:g}", f"{ex['sheet_deg']:g}",
                     f"{ex['u']:.3f}", f"{ex['v']:.4f}", f"{ex['awa_deg']:.1f}",
                     f"{ex['tau_x']:.1f}", f"{ex['F_rh_cubic']:.1f}",
                     f"{g['surge']:.1f}", f"{ex['surge_table']:.1f}", f"{ex['k_x']:.3f}",
                     f"{g['sway']:+.4f}", f"{g['yaw_rate']:+.4f}", f"{g['roll']:.3f}"])
    doc.table(["case", "heading", "sheet", "u", "v", "AWA", "tau_x", "F_rh", "g_surge",
               "g_surge (table)", "k_x", "g_sway", "g_yaw", "g_roll"], rows)
    doc.text("At steady sailing $\\tau_x - F_{rh}$ is what the keel (and the hull's lateral "
             "drag) take: tens of newtons, comparable to the cubic's residual. Steady "
             "straight sailing has $r = 0$ and so violates "
             "$\\lvert r \\rvert \\ge \\varepsilon_r$.")
    doc.text("Surge authority is lost where $k_x = 0$, i.e. where $\\tau_x \\le F_{rh}$ at "
             "the applied input. Asking $\\tau_x(u) - F_{rh} \\ge 0$ at every stage is "
             "stronger than keeping authority: it also forbids easing the sheet to slow "
             "down. The input can restore $k_x > 0$ as long as some sheet gives "
             "$\\tau_x > F_{rh}$, so the weaker form asks for the thrust available at the "
             "best sheet: $g_{\\mathrm{avail}} = \\max_{\\bar\\delta_s} "
             "\\tau_x(x, \\delta_r, \\bar\\delta_s, w) - F_{rh}(x) \\ge 0$. By the "
             "luffing law $\\delta_s = \\mathrm{sat}(\\alpha_{aw}, \\pm\\bar\\delta_s)$ "
             "the sheet sets the sail's angle of attack $\\alpha_{aw} - \\bar\\delta_s$, "
             "so the maximum is taken over the applied sheet and sheets "
             "$\\lvert\\alpha_{aw}\\rvert - a_k$ at angles of attack $a_k$ spread over "
             f"{st.attack_range_deg[0]:g}-{st.attack_range_deg[1]:g} deg "
             f"({st.n_sheets} of them), with a smooth pairwise maximum. At the same steady "
             "states (table resistance; `surge_form = \"available\"` of the NMPC's "
             "constraints), at the trimmed sheet and with the sheet eased fully "
             "($\\bar\\delta_s = \\pi/2$, which spills the wind):")
    doc.table(["case", "g_surge (table)", "available", "available, sheet eased",
               "applied, sheet eased"],
              [[ex["case"], f"{ex['surge_table']:.1f}", f"{ex['surge_available']:.1f}",
                f"{ex['surge_available_eased']:.1f}", f"{ex['surge_table_eased']:.1f}"]
               for ex in sg["examples"] if "surge_available" in ex])
    doc.text("The available form does not depend on the applied sheet where the applied "
             "sheet is not the best: easing the sheet to slow down keeps the margin.")

    # ------------------------------------------------------------ margins
    doc.heading("8. Numeric margins (eq 20)")
    doc.table(["family", "margin $g \\ge 0$"], [
        ["sway", "$\\lvert v \\rvert - \\varepsilon_v$, or $s v - \\varepsilon_v$, or "
                 "$v^2 - \\varepsilon_v^2$"],
        ["yaw_rate", "$\\lvert r \\rvert - \\varepsilon_r$, or $s r - \\varepsilon_r$, or "
                     "$r^2 - \\varepsilon_r^2$"],
        ["roll", "$u(\\cos\\phi + 1) - p$"],
        ["surge", f"$\\tau_x - F_{{rh}}$ ({st.resistance}), or "
                  "$\\max_{\\bar\\delta_s} \\tau_x - F_{rh}$ (available)"],
    ])
    doc.text("CasADi functions of $(x, u, w)$ built on the model (default its smooth "
             "variant), see `sailnav.analysis.margins.Margins`; families: "
             + ", ".join(FAMILIES) + ".")

    # ------------------------------------------------------------ conclusions
    doc.heading("Conclusions")
    doc.bullets([
        "(a) reproduces the paper: the printed $f_5 \\dots f_8$ (with constant apparent "
        "angles), $[f_i, f_j] = 0$ and $\\det M_1 = k_x^2 k_y^2 k_\\phi^2 k_\\psi^2 "
        "\\cos^2\\phi$.",
        "(b) $\\det M_1 = k_x^2 k_y^2 k_\\phi^2 k_\\psi^2 \\cos^2\\phi / (\\det M)^2$ for "
        "any force model: first-order rank is lost exactly when one $k_i = 0$ or "
        "$\\cos\\phi = 0$.",
        "At the surge-degenerate configuration the first-order span is six-dimensional "
        "(lost: surge velocity and position along the heading), seven with the drift, and "
        "depth-two brackets restore rank eight, in both drifts.",
        "For (b) the fifth-row conditions carry the added-mass couplings: the degenerate "
        "set needs $p = 0$ as well as $v = r = 0$.",
        "The region $p \\ge u(\\cos\\phi + 1)$ is the paper's statement; the model's drift "
        "does not reproduce it beyond the line $p = 0$.",
        f"The cubic fit of $F_{{rh}}$ has an rms residual of {fit.rms:.3g} N, of the order "
        "of the surge margin of steady sailing.",
    ])
    doc.text("Timings (s): " + ", ".join(f"{k} {v:.2f}" for k, v in d.timings.items())
             + ".")
    return doc
