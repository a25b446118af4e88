"""The 4-DOF yacht model of Xiao & Jouffroy (2014), written once, symbolically, in CasADi.

State ``x = [x, y, phi, psi, u, v, p, r]`` (NED position, roll, yaw; body surge, sway, roll
and yaw rates). Inputs ``u = [delta_r, delta_s_bar]`` (rudder angle, sheet = maximum sail
angle), plus ``y_w`` (moving mass, in [-1, 1]) when enabled. Wind ``w = [V_tw, alpha_tw]``
(true wind speed, direction it blows TO, clockwise from North). External generalized force
``d = [X, Y, K, N]`` (waves).

Every force group is returned as a generalized force ON the boat in (surge, sway, roll,
yaw), so that ``M nudot = sum of the groups``::

    M nudot = sail + rudder + keel + hull + damping + righting + coriolis
              + moving_mass + disturbance

(the paper's left-hand-side terms ``C(nu) nu``, ``D(nu)`` and ``G(eta)`` enter with their
sign flipped). Consumers (simulator, NMPC, controllability analysis, polar) use
:class:`YachtModel`; none of them re-types an equation.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, replace
from typing import Literal

import casadi as ca
import numpy as np

from sailnav.model.options import ModelOptions
from sailnav.model.params import BoatParams, load_boat
from sailnav.model.tables import coefficient_function, full_table

__all__ = [
    "FORCE_GROUPS",
    "INPUT_NAMES",
    "OUTPUT_NAMES",
    "STATE_NAMES",
    "ModelOptions",
    "YachtModel",
]

STATE_NAMES = ("x", "y", "phi", "psi", "u", "v", "p", "r")
INPUT_NAMES = ("delta_r", "delta_s_bar", "y_w")
FORCE_GROUPS = ("sail", "rudder", "keel", "hull", "damping", "righting", "coriolis",
                "moving_mass", "disturbance")
SCALAR_OUTPUTS = ("aw_angle", "aw_speed", "sail_angle", "sail_aoa", "sail_lift", "sail_drag",
                  "rudder_flow_angle", "rudder_aoa", "rudder_speed", "rudder_lift",
                  "rudder_drag", "keel_flow_angle", "keel_speed", "hull_flow_angle",
                  "hull_speed", "hull_resistance", "wind_profile")
OUTPUT_NAMES = ("xdot", *SCALAR_OUTPUTS, *FORCE_GROUPS)


def _clamp_smooth(x: ca.SX, lo: ca.SX, hi: ca.SX, eps: float) -> ca.SX:
    """Smooth clamp: smooth max with ``lo`` then smooth min with ``hi`` (width ``eps``)."""
    smax = 0.5 * (x + lo + ca.sqrt((x - lo) ** 2 + eps**2))
    return 0.5 * (smax + hi - ca.sqrt((smax - hi) ** 2 + eps**2))


@dataclass(frozen=True)
class _Foil:
    coef: ca.Function  # alpha -> [C_L, C_D], one table look-up for both
    area: float
    induced: float  # A / (2 pi zeta d^2), 0 for the sail


class YachtModel:
    """The symbolic 4-DOF yacht and the CasADi functions built from it.

    Parameters
    ----------
    boat
        Validated boat parameters; ``None`` loads the shipped 12 m yacht.
    options
        Model variant (tables, smoothing, hull inflow, moving mass, ...). ``None``: the
        boat file's options (its optional ``[model]`` table over the defaults, see
        :meth:`BoatParams.model_options`). An explicit :class:`ModelOptions` is used as
        given; :meth:`variant` changes some options and keeps the others.

    Attributes
    ----------
    x, u, w, d : casadi.SX
        Symbols of state (8), inputs (2 or 3), wind (2) and disturbance (4).
    expr : dict[str, casadi.SX]
        Every named output as an expression of ``(x, u, w, d)`` (see ``OUTPUT_NAMES``).
    M : numpy.ndarray
        Total mass matrix (4x4).
    f : casadi.Function
        ``f(x, u, w, d) -> xdot``.
    outputs : casadi.Function
        ``outputs(x, u, w, d)`` with one named output per entry of ``OUTPUT_NAMES``.
    """

    def __init__(self, boat: BoatParams | None = None, options: ModelOptions | None = None):
        self.boat = boat if boat is not None else load_boat()
        self.options = options if options is not None else self.boat.model_options()
        self.nx = 8
        self.nu = 3 if self.options.moving_mass else 2
        self.M = self.boat.mass_matrix()
        self.M_inv = np.linalg.inv(self.M)
        self._build()

    # ------------------------------------------------------------------ variants
    def variant(self, **changes: object) -> YachtModel:
        """The same boat with changed options, e.g. ``model.variant(smooth=True)``."""
        return YachtModel(self.boat, replace(self.options, **changes))

    @functools.cached_property
    def smooth_variant(self) -> YachtModel:
        """The NLP-friendly variant: B-spline tables and smooth saturations.

        Only ``tables`` and ``smooth`` change; every other option (hull inflow, smoothing
        widths, moving mass, ...) is this model's.
        """
        return self.variant(tables="bspline", smooth=True)

    # --------------------------------------------------------------- definition
    def _foil(self, name: str, kind: Literal["sail", "fin"]) -> _Foil:
        p = getattr(self.boat, name)
        nodes, cl, cd = full_table(p, kind)
        t = self.options.tables
        induced = 0.0 if kind == "sail" else p.area / (2 * np.pi * p.efficiency * p.span**2)
        return _Foil(coefficient_function(f"{name}_clcd", nodes, np.c_[cl, cd], t), p.area,
                     induced)

    def _abs_times(self, a: ca.SX) -> ca.SX:
        """``a |a|``, smoothed when requested."""
        if self.options.smooth:
            return a * ca.sqrt(a**2 + self.options.eps_rate**2)
        return a * ca.fabs(a)

    def _norm(self, a: ca.SX, b: ca.SX) -> ca.SX:
        if self.options.smooth:
            return ca.sqrt(a**2 + b**2 + self.options.eps_speed**2)
        return ca.sqrt(a**2 + b**2)

    def _build(self) -> None:
        bp, opt = self.boat, self.options
        env = bp.environment
        x = ca.SX.sym("x", 8)
        u = ca.SX.sym("u", self.nu)
        w = ca.SX.sym("w", 2)
        d = ca.SX.sym("d", 4)
        _, _, phi, psi, su, sv, sp, sr = (x[i] for i in range(8))
        delta_r, sheet = u[0], u[1]
        v_tw, alpha_tw = w[0], w[1]
        e: dict[str, ca.SX] = {}

        # Kinematics.
        cphi = ca.cos(phi)
        kin = ca.vertcat(su * ca.cos(psi) - sv * ca.sin(psi) * cphi,
                         su * ca.sin(psi) + sv * ca.cos(psi) * cphi,
                         sp,
                         sr * cphi)

        # Apparent wind at the sail (eq 17-20) with the log profile of the authors' code.
        xs, ys, zs = bp.sail.position
        use_log = env.log_profile if opt.log_profile is None else opt.log_profile
        if use_log:
            height = ca.fmax(abs(zs) * cphi, env.h0)
            k_prof = ca.log(height / env.h0) / np.log(env.h1 / env.h0)
        else:
            k_prof = ca.SX(1.0)
        wbu = k_prof * v_tw * ca.cos(alpha_tw - psi)
        wbv = k_prof * v_tw * ca.sin(alpha_tw - psi) * cphi
        v_awu = wbu - su + sr * ys
        v_awv = wbv - sv - sr * xs + sp * zs
        alpha_aw = ca.atan2(v_awv, -v_awu)
        v_aw2 = v_awu**2 + v_awv**2

        # Sail (eq 23, 30): luffing law delta_s = sat(alpha_aw, -sheet, sheet).
        sail = self._foil("sail", "sail")
        if opt.smooth:
            delta_s = _clamp_smooth(alpha_aw, -sheet, sheet, opt.eps_angle)
        else:
            delta_s = ca.fmin(ca.fmax(alpha_aw, -sheet), sheet)
        alpha_s = alpha_aw - delta_s
        q_s = 0.5 * env.rho_air * sail.area * v_aw2
        cl_s, cd_s = ca.vertsplit(sail.coef(alpha_s))
        lift_s = q_s * cl_s
        drag_s = q_s * cd_s
        fxs = lift_s * ca.sin(alpha_aw) - drag_s * ca.cos(alpha_aw)
        fys = lift_s * ca.cos(alpha_aw) + drag_s * ca.sin(alpha_aw)
        tau_sail = ca.vertcat(fxs, fys, -fys * zs,
                              -fxs * bp.sail.x_sm * ca.sin(delta_s)
                              + fys * (bp.sail.x_m - bp.sail.x_sm * ca.cos(delta_s)))

        # Rudder (eq 24-25).
        rud = self._foil("rudder", "fin")
        xr, yr, zr = bp.rudder.position
        v_aru = -su + sr * yr
        v_arv = -sv - sr * xr + sp * zr
        alpha_ar = ca.atan2(v_arv, -v_aru)
        alpha_r = alpha_ar - delta_r
        q_r = 0.5 * env.rho_water * rud.area * (v_aru**2 + v_arv**2)
        cl_r, cd_r = ca.vertsplit(rud.coef(alpha_r))
        lift_r = q_r * cl_r
        drag_r = q_r * (cd_r + cl_r**2 * rud.induced)
        fxr = lift_r * ca.sin(alpha_ar) - drag_r * ca.cos(alpha_ar)
        fyr = lift_r * ca.cos(alpha_ar) + drag_r * ca.sin(alpha_ar)
        tau_rudder = ca.vertcat(fxr, fyr, -fyr * zr, fyr * xr)

        # Keel (eq 26-27): the paper's D_k sits on the left-hand side; here its negative.
        keel = self._foil("keel", "fin")
        xk, yk, zk = bp.keel.position
        v_aku = -su + sr * yk
        v_akv = -sv - sr * xk + sp * zk
        alpha_ak = ca.atan2(v_akv, -v_aku)
        q_k = 0.5 * env.rho_water * keel.area * (v_aku**2 + v_akv**2)
        cl_k, cd_k = ca.vertsplit(keel.coef(alpha_ak))
        lift_k = q_k * cl_k
        drag_k = q_k * (cd_k + cl_k**2 * keel.induced)
        side_k = lift_k * ca.cos(alpha_ak) + drag_k * ca.sin(alpha_ak)
        tau_keel = ca.vertcat(lift_k * ca.sin(alpha_ak) - drag_k * ca.cos(alpha_ak),
                              side_k, side_k * abs(zk), side_k * xk)

        # Hull (eq 28-29): resistance only, along the hull's apparent flow. The table is fed
        # the keel's apparent speed (the authors' code) or the hull's own (eq 28).
        xh, yh, zh = bp.hull.position
        v_ahx = -su + sr * yh
        v_ahy = (-sv - sr * xh + sp * zh) / cphi
        alpha_ah = ca.atan2(v_ahy, -v_ahx)
        if opt.hull_inflow == "keel":
            v_ah = self._norm(v_aku, v_akv)
        else:
            v_ah = self._norm(v_ahx, v_ahy)
        hull_tab = coefficient_function(
            "hull_resistance", np.asarray(bp.hull.speeds),
            1000.0 * np.asarray(bp.hull.resistance_kN), opt.tables, periodic=False)
        f_rh = hull_tab(v_ah)
        sa = ca.sin(alpha_ah) * cphi
        tau_hull = -ca.vertcat(f_rh * ca.cos(alpha_ah), -f_rh * sa, f_rh * sa * zh,
                               -f_rh * sa * xh)

        # Roll and yaw damping (eq 14), righting moment (eq 13, phi in degrees).
        psidot = sr * cphi
        tau_damp = -ca.vertcat(0, 0, bp.damping.roll * self._abs_times(sp),
                               bp.damping.yaw * self._abs_times(psidot) * cphi)
        phi_deg = phi * (180.0 / np.pi)
        a_r = bp.righting.a if opt.righting_asymmetry else 0.0
        tau_right = -ca.vertcat(0, 0, a_r * phi_deg**2 + bp.righting.b * phi_deg, 0)

        # Coriolis and centripetal terms (rigid body + added mass).
        am = bp.added_mass
        a11, a22, a24, a26 = -am.X_udot, -am.Y_vdot, -am.Y_pdot, -am.Y_rdot
        m = bp.rigid_body.m
        s_term = a22 * sv + a24 * sp + a26 * sr
        tau_cor = -ca.vertcat(-m * sr * sv - s_term * sr, m * sr * su + a11 * su * sr, 0,
                              s_term * su - a11 * su * sv)

        # Moving mass (eq 31-33).
        if opt.moving_mass:
            mm = bp.moving_mass
            y_w = u[2]
            tau_mm = ca.vertcat(0, 0, y_w * mm.weight * mm.y_max * cphi,
                                y_w * mm.weight * mm.x * ca.fabs(ca.sin(phi)))
        else:
            tau_mm = ca.SX.zeros(4)

        tau_total = (tau_sail + tau_rudder + tau_keel + tau_hull + tau_damp + tau_right
                     + tau_cor + tau_mm + d)
        nudot = ca.mtimes(ca.DM(self.M_inv), tau_total)
        xdot = ca.vertcat(kin, nudot)

        e.update(xdot=xdot, aw_angle=alpha_aw, aw_speed=ca.sqrt(v_aw2), sail_angle=delta_s,
                 sail_aoa=alpha_s, sail_lift=lift_s, sail_drag=drag_s,
                 rudder_flow_angle=alpha_ar, rudder_aoa=alpha_r,
                 rudder_speed=ca.sqrt(v_aru**2 + v_arv**2), rudder_lift=lift_r,
                 rudder_drag=drag_r, keel_flow_angle=alpha_ak,
                 keel_speed=ca.sqrt(v_aku**2 + v_akv**2), hull_flow_angle=alpha_ah,
                 hull_speed=v_ah, hull_resistance=f_rh, wind_profile=k_prof,
                 sail=tau_sail, rudder=tau_rudder, keel=tau_keel, hull=tau_hull,
                 damping=tau_damp, righting=tau_right, coriolis=tau_cor,
                 moving_mass=tau_mm, disturbance=d)
        self.x, self.u, self.w, self.d = x, u, w, d
        self.expr = e
        args, names = [x, u, w, d], ["x", "u", "w", "d"]
        self.f = ca.Function("yacht_rhs", args, [xdot], names, ["xdot"])
        self.outputs = ca.Function("yacht_outputs", args, [e[k] for k in OUTPUT_NAMES],
                                   names, list(OUTPUT_NAMES))

    # ------------------------------------------------------------------ numeric
    def pad_inputs(self, u: np.ndarray) -> np.ndarray:
        """Accept a 2-input vector for a moving-mass model (``y_w = 0``)."""
        u = np.asarray(u, dtype=float).ravel()
        if u.size == self.nu:
            return u
        if u.size == 2 and self.nu == 3:
            return np.append(u, 0.0)
        raise ValueError(f"expected {self.nu} inputs, got {u.size}")

    def evaluate(self, x: np.ndarray, u: np.ndarray, w: np.ndarray,
                 d: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """All named outputs at one point, as NumPy arrays (scalars as floats)."""
        d = np.zeros(4) if d is None else d
        res = self.outputs(x=x, u=self.pad_inputs(u), w=w, d=d)
        out = {}
        for k in OUTPUT_NAMES:
            v = np.asarray(res[k]).ravel()
            out[k] = float(v[0]) if k in SCALAR_OUTPUTS else v
        return out

    @functools.cached_property
    def rk4(self) -> ca.Function:
        """One RK4 step ``rk4(x, u, w3, d3, h) -> x_next``.

        ``w3`` (2x3) and ``d3`` (4x3) hold wind and disturbance at the step's start, middle
        and end, so time-varying wind enters the stages exactly as sampled.
        """
        x, u = self.x, self.u
        w3 = ca.SX.sym("w3", 2, 3)
        d3 = ca.SX.sym("d3", 4, 3)
        h = ca.SX.sym("h")
        f = self.f
        k1 = f(x, u, w3[:, 0], d3[:, 0])
        k2 = f(x + 0.5 * h * k1, u, w3[:, 1], d3[:, 1])
        k3 = f(x + 0.5 * h * k2, u, w3[:, 1], d3[:, 1])
        k4 = f(x + h * k3, u, w3[:, 2], d3[:, 2])
        xn = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        return ca.Function("yacht_rk4", [x, u, w3, d3, h], [xn],
                           ["x", "u", "w3", "d3", "h"], ["x_next"])

    def describe(self) -> str:
        """One line naming the boat and the variant."""
        o = self.options
        return (f"{self.boat.name} (tables={o.tables}, smooth={o.smooth}, "
                f"hull_inflow={o.hull_inflow}, moving_mass={o.moving_mass})")

