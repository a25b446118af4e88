"""Controllability margins: the constraint families of the paper's eq 20 as CasADi functions.

Every family is a margin ``g(x, u, w) >= 0`` built from one :class:`YachtModel` (by default
its smooth variant, the one the NMPC predicts with):

========== ========================================= =========================================
family     forms                                     margin ``g``
========== ========================================= =========================================
sway       ``abs`` | ``signed`` | ``squared``        ``|v| - eps_v`` | ``s v - eps_v`` |
                                                     ``v^2 - eps_v^2``
yaw_rate   ``abs`` | ``signed`` | ``squared``        ``|r| - eps_r`` | ``s r - eps_r`` |
                                                     ``r^2 - eps_r^2``
roll       ``default``                               ``u (cos(phi) + 1) - p``
surge      ``default`` | ``available``               ``tau_x - F_rh`` (cubic fit or table) |
                                                     ``max_k tau_x(sheet_k) - F_rh``
========== ========================================= =========================================

The surge family's ``default`` form is the paper's: the thrust of the applied input exceeds
the resistance, which also forbids easing the sheet to slow down. ``available`` asks only
that the thrust at the best sheet exceeds the resistance: the boat keeps the ability to
accelerate (``k_x > 0`` is reachable by the input), whatever sheet it applies now. The best
sheet is a smooth maximum over ``n_sheets`` sheet settings and the applied one (pairwise
``(a + b)/2 + sqrt(((a - b)/2)^2 + delta^2)``, ``delta = 1`` N); the settings are chosen by
the sail's angle of attack (``attack_range_deg``), where the thrust maximum lies.

``s`` is a sign parameter (``+1`` or ``-1``) that locks the side of the sway and yaw-rate
constraints (convex in ``v`` and ``r``); ``abs`` and ``squared`` allow either side (the
paper's non-convex form). The paper's strict inequalities become ``g >= 0``.

Usage from an NLP::

    margins = Margins(model)                     # model: the NMPC's prediction model
    g = margins.function("surge")                # casadi.Function (x, u, w) -> g
    g_all = margins.all_function()               # (x, u, w[, sign]) -> 4 margins
    G = g_all.map(N)(X, U, W)                    # 4 x N over a horizon
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Literal

import casadi as ca
import numpy as np

from sailnav.analysis.surge import (
    DEFAULT_KAPPA_SCALE,
    DEFAULT_SPEED_RANGE,
    CubicFit,
    ResistanceKind,
    fit_hull_resistance,
    hull_resistance,
    kappa,
    surge_force,
)
from sailnav.model.yacht import YachtModel

__all__ = ["FAMILIES", "FORMS", "MarginSettings", "Margins", "RateForm"]

FAMILIES = ("sway", "yaw_rate", "roll", "surge")
RateForm = Literal["abs", "signed", "squared"]
_ALIASES = {"sign_locked": "signed"}
FORMS: dict[str, tuple[str, ...]] = {
    "sway": ("abs", "signed", "squared"),
    "yaw_rate": ("abs", "signed", "squared"),
    "roll": ("default",),
    "surge": ("default", "available"),
}


@dataclass(frozen=True)
class MarginSettings:
    """Parameters of the margins.

    Parameters
    ----------
    eps_v
        Sway-velocity margin (m/s). Default 0.01: below the sway that leeway produces in
        steady sailing of the 12 m yacht in a 4 m/s wind (0.012-0.021 m/s, beam reach to
        broad reach), so steady sailing satisfies it.
    eps_r
        Yaw-rate margin (rad/s). Default 0.002 (0.11 deg/s). Steady straight sailing has
        ``r = 0`` and violates any positive ``eps_r``: the family asks for a slight, steady
        turn or weave.
    sway_form, yaw_form
        Form used by :meth:`Margins.all_function` for the two rate families.
    resistance
        ``"cubic"`` (the paper's polynomial fit of ``F_rh``) or ``"table"`` (the model's
        resistance table).
    speed_range
        Hull speeds (m/s) of the cubic fit.
    kappa_scale
        ``s0`` of ``k_x = kappa(tau_x - F_rh)`` (N), reported by :meth:`Margins.auxiliary`.
    scales
        Normalisation of each family for ``normalized=True`` (defaults: ``eps_v``,
        ``eps_r``, 1 m/s for roll, ``kappa_scale`` for surge).
    surge_form
        ``"default"`` (the applied input's thrust) or ``"available"`` (the best sheet's).
    n_sheets, attack_range_deg
        The ``available`` form's maximum runs over the applied sheet and ``n_sheets``
        sheets that set the sail's angle of attack to values spread over
        ``attack_range_deg`` (the sheet ``|alpha_aw| - a``, within ``[0, pi/2]``).
    """

    eps_v: float = 0.01
    eps_r: float = 0.002
    sway_form: RateForm = "abs"
    yaw_form: RateForm = "abs"
    resistance: ResistanceKind = "cubic"
    speed_range: tuple[float, float] = DEFAULT_SPEED_RANGE
    kappa_scale: float = DEFAULT_KAPPA_SCALE
    scales: dict[str, float] = field(default_factory=dict)
    surge_form: Literal["default", "available"] = "default"
    n_sheets: int = 30
    attack_range_deg: tuple[float, float] = (2.0, 90.0)

    def __post_init__(self) -> None:
        if self.surge_form not in FORMS["surge"]:
            raise ValueError(f"MarginSettings.surge_form must be one of {FORMS['surge']}, got "
                             f"{self.surge_form!r}")
        if not (isinstance(self.n_sheets, int) and 2 <= self.n_sheets <= 50):
            raise ValueError(f"MarginSettings.n_sheets must be an integer in [2, 50], got "
                             f"{self.n_sheets!r}")
        for k, hi in (("eps_v", 1.0), ("eps_r", 1.0), ("kappa_scale", 1.0e6)):
            v = getattr(self, k)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and 0 < v <= hi):
                raise ValueError(f"MarginSettings.{k} must be in (0, {hi:g}], got {v}")
        lo, hi = self.speed_range
        if not (math.isfinite(lo) and math.isfinite(hi) and 0 <= lo < hi <= 30):
            raise ValueError("MarginSettings.speed_range must satisfy 0 <= lo < hi <= 30 m/s, "
                             f"got {self.speed_range}")
        for k in ("sway_form", "yaw_form"):
            if getattr(self, k) in _ALIASES:
                object.__setattr__(self, k, _ALIASES[getattr(self, k)])
            if getattr(self, k) not in FORMS["sway"]:
                raise ValueError(f"MarginSettings.{k} must be one of {FORMS['sway']}, got "
                                 f"{getattr(self, k)!r}")
        if self.resistance not in ("cubic", "table"):
            raise ValueError("MarginSettings.resistance must be 'cubic' or 'table', got "
                             f"{self.resistance!r}")
        unknown = set(self.scales) - set(FAMILIES)
        if unknown:
            raise ValueError(f"MarginSettings.scales: unknown families {sorted(unknown)}")

    def scale(self, family: str) -> float:
        """Normalisation of a family (see ``scales``)."""
        default = {"sway": self.eps_v, "yaw_rate": self.eps_r, "roll": 1.0,
                   "surge": self.kappa_scale}
        return float(self.scales.get(family, default[family]))

    def forms(self) -> dict[str, str]:
        """Form of each family used by :meth:`Margins.all_function`."""
        return {"sway": self.sway_form, "yaw_rate": self.yaw_form, "roll": "default",
                "surge": self.surge_form}


def _smooth_clip(v: ca.SX, lo: float, hi: float, eps: float = 1e-3) -> ca.SX:
    """``min(max(v, lo), hi)`` with both corners rounded over ``eps``."""
    v = 0.5 * (v + lo) + ca.sqrt((0.5 * (v - lo)) ** 2 + eps**2)
    return 0.5 * (v + hi) - ca.sqrt((0.5 * (v - hi)) ** 2 + eps**2)


class Margins:
    """The four margin families of eq 20 for one yacht model.

    Parameters
    ----------
    model
        The model to read; ``None``: the smooth variant of the shipped yacht. Pass the
        NMPC's prediction model (typically ``YachtModel(...).smooth_variant``) so that the
        margins are built on the same expressions.
    settings
        Margin parameters.
    fit
        The hull-resistance cubic (``None``: fitted to ``model``'s table over
        ``settings.speed_range``).

    Attributes
    ----------
    model, settings, fit
        As given (``fit`` resolved).
    names
        ``("sway", "yaw_rate", "roll", "surge")``, the rows of :meth:`all_function`.
    """

    names = FAMILIES

    def __init__(self, model: YachtModel | None = None, settings: MarginSettings | None = None,
                 fit: CubicFit | None = None):
        self.model = model if model is not None else YachtModel().smooth_variant
        self.settings = settings if settings is not None else MarginSettings()
        self.fit = fit if fit is not None else fit_hull_resistance(
            self.model, self.settings.speed_range)
        self._sign = ca.SX.sym("sign", 2)
        self._functions: dict[tuple[object, ...], ca.Function] = {}

    def with_settings(self, **changes: object) -> Margins:
        """The same model and fit with changed settings."""
        return Margins(self.model, replace(self.settings, **changes), self.fit)

    # ---------------------------------------------------------------- expressions
    def _check(self, family: str, form: str | None) -> str:
        if family not in FAMILIES:
            raise ValueError(f"unknown margin family {family!r}; allowed: {FAMILIES}")
        form = self.settings.forms()[family] if form is None else _ALIASES.get(form, form)
        if form not in FORMS[family]:
            raise ValueError(f"family {family!r} has forms {FORMS[family]}, got {form!r}")
        return form

    def expr(self, family: str, form: str | None = None, *,
             normalized: bool = False) -> ca.SX:
        """The margin as an SX expression of ``model.x``, ``model.u``, ``model.w``.

        A ``signed`` form also depends on :attr:`sign_symbol` (entry 0 for sway, 1 for
        yaw rate).

        Parameters
        ----------
        family
            One of :data:`FAMILIES`.
        form
            One of ``FORMS[family]``; ``None``: the settings' form.
        normalized
            Divide by ``settings.scale(family)``.

        Returns
        -------
        casadi.SX
            Scalar margin ``g`` (``>= 0`` means satisfied).
        """
        form = self._check(family, form)
        x = self.model.x
        s = self.settings
        if family in ("sway", "yaw_rate"):
            val, eps, sign = ((x[5], s.eps_v, self._sign[0]) if family == "sway"
                              else (x[7], s.eps_r, self._sign[1]))
            g = {"abs": lambda: ca.fabs(val) - eps,
                 "signed": lambda: sign * val - eps,
                 "squared": lambda: val**2 - eps**2}[form]()
        elif family == "roll":
            g = x[4] * (ca.cos(x[2]) + 1) - x[6]
        else:
            tau = (surge_force(self.model) if form == "default"
                   else self.available_thrust())
            g = tau - hull_resistance(self.model, s.resistance, self.fit)
        return g / s.scale(family) if normalized else g

    def available_thrust(self) -> ca.SX:
        """``tau_x`` at the best sheet (N), an expression of ``model.x``, ``model.u``, ``model.w``.

        A smooth maximum over ``n_sheets`` sheets and the applied one.
        """
        m = self.model
        tau = surge_force(m)
        best = tau
        # The sail's angle of attack is the apparent wind angle less the sheet (the luffing
        # law), so the candidates are angles of attack: the sheet |aw| - a_k, within
        # [0, pi/2] (smoothly).
        aw = ca.sqrt(m.expr["aw_angle"] ** 2 + 1e-6)
        for a_k in np.deg2rad(np.linspace(*self.settings.attack_range_deg,
                                          self.settings.n_sheets)):
            sheet = _smooth_clip(aw - float(a_k), 0.0, np.pi / 2)
            u_k = ca.vertcat(m.u[0], sheet, *([m.u[2]] if m.nu > 2 else []))
            tau_k = ca.substitute(tau, m.u, u_k)
            best = 0.5 * (best + tau_k) + ca.sqrt((0.5 * (best - tau_k)) ** 2 + 1.0)
        return best

    @property
    def sign_symbol(self) -> ca.SX:
        """The 2-vector ``[s_v, s_r]`` of sign parameters of the ``signed`` forms."""
        return self._sign

    # ------------------------------------------------------------------ functions
    def function(self, family: str, form: str | None = None, *,
                 normalized: bool = False) -> ca.Function:
        """One family as a CasADi function.

        Parameters
        ----------
        family, form, normalized
            See :meth:`expr`.

        Returns
        -------
        casadi.Function
            ``(x, u, w) -> g``, or ``(x, u, w, sign) -> g`` for a ``signed`` form (``sign``
            scalar, ``+1`` or ``-1``). Callable on DM, SX or MX; ``.map(N)`` vectorises.
        """
        form = self._check(family, form)
        key = (family, form, normalized)
        if key not in self._functions:
            self._functions[key] = self._build_function(family, form, normalized)
        return self._functions[key]

    def _build_function(self, family: str, form: str, normalized: bool) -> ca.Function:
        g = self.expr(family, form, normalized=normalized)
        m = self.model
        name = f"margin_{family}_{form}"
        if form == "signed":
            k = 0 if family == "sway" else 1
            s = ca.SX.sym("sign")
            g = ca.substitute(g, self._sign[k], s)
            return ca.Function(name, [m.x, m.u, m.w, s], [g], ["x", "u", "w", "sign"], ["g"])
        return ca.Function(name, [m.x, m.u, m.w], [g], ["x", "u", "w"], ["g"])

    @property
    def needs_sign(self) -> bool:
        """Whether :meth:`all_function` takes the ``sign`` input (a ``signed`` form is set)."""
        return "signed" in (self.settings.sway_form, self.settings.yaw_form)

    def all_function(self, families: Sequence[str] | None = None, *,
                     normalized: bool = False, sign_input: bool | None = None
                     ) -> ca.Function:
        """Several margins stacked, each in the settings' form.

        Parameters
        ----------
        families
            Families (rows) in order; ``None``: all of :attr:`names`.
        normalized
            Divide each row by its scale.
        sign_input
            Whether the function takes ``sign = [s_v, s_r]``: ``None`` when a ``signed`` form
            is set (:attr:`needs_sign`), ``True`` always (a uniform signature; unused when no
            form is signed).

        Returns
        -------
        casadi.Function
            ``(x, u, w) -> g`` or ``(x, u, w, sign) -> g`` (``len(families)`` x 1).
        """
        fams = tuple(FAMILIES if families is None else families)
        for f in fams:
            self._check(f, None)
        with_sign = self.needs_sign if sign_input is None else bool(sign_input)
        if self.needs_sign and not with_sign:
            raise ValueError("a signed form is set; the function needs the sign input")
        key = ("all", ",".join(fams), normalized, with_sign)
        if key not in self._functions:
            m = self.model
            g = ca.vertcat(*[self.expr(f, normalized=normalized) for f in fams])
            if with_sign:
                fn = ca.Function("margins", [m.x, m.u, m.w, self._sign], [g],
                                 ["x", "u", "w", "sign"], ["g"])
            else:
                fn = ca.Function("margins", [m.x, m.u, m.w], [g], ["x", "u", "w"], ["g"])
            self._functions[key] = fn
        return self._functions[key]

    def all(self, x: Sequence[float], u: Sequence[float], w: Sequence[float],
            sign: Sequence[float] | None = None, *, normalized: bool = False) -> np.ndarray:
        """All four margins at one point, as a NumPy vector (order of :attr:`names`)."""
        f = self.all_function(normalized=normalized)
        args = [x, self.model.pad_inputs(np.asarray(u)), w]
        if self.needs_sign:
            args.append([1.0, 1.0] if sign is None else sign)
        return np.asarray(f(*args)).ravel()

    def trajectory(self, X: np.ndarray, U: np.ndarray, W: np.ndarray,
                   sign: Sequence[float] | None = None, *,
                   normalized: bool = False) -> np.ndarray:
        """All margins along a trajectory.

        Parameters
        ----------
        X, U, W
            States (T x 8), inputs (T x 2, or T x 3 with a moving mass) and wind (T x 2).
        sign
            ``[s_v, s_r]`` for ``signed`` forms (default ``[1, 1]``).
        normalized
            See :meth:`all_function`.

        Returns
        -------
        numpy.ndarray
            T x 4 margins.
        """
        X, U, W = (np.atleast_2d(np.asarray(a, dtype=float)) for a in (X, U, W))
        n = X.shape[0]
        if U.shape[0] != n or W.shape[0] != n:
            raise ValueError(f"X, U, W need equal lengths, got {X.shape}, {U.shape}, {W.shape}")
        if U.shape[1] == 2 and self.model.nu == 3:
            U = np.hstack([U, np.zeros((n, 1))])
        f = self.all_function(normalized=normalized).map(n)
        args = [X.T, U.T, W.T]
        if self.needs_sign:
            s = np.asarray([1.0, 1.0] if sign is None else sign, dtype=float)
            args.append(np.tile(s.reshape(2, 1), (1, n)))
        return np.asarray(f(*args)).T

    # ------------------------------------------------------------------ auxiliary
    @functools.cached_property
    def auxiliary_function(self) -> ca.Function:
        """``(x, u, w) -> (tau_x, F_rh, k_x, aw_angle)`` for monitoring and plots."""
        m, s = self.model, self.settings
        tau = surge_force(m)
        frh = hull_resistance(m, s.resistance, self.fit)
        return ca.Function("surge_terms", [m.x, m.u, m.w],
                           [tau, frh, kappa(tau - frh, s.kappa_scale), m.expr["aw_angle"]],
                           ["x", "u", "w"], ["tau_x", "F_rh", "k_x", "aw_angle"])
