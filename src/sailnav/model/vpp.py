"""Velocity prediction: the steady-state speed polar of the yacht model.

For a true wind speed and each true wind angle (TWA, the angle between the wind-from
direction and the course over ground), find the steady state (all accelerations zero, no
yaw rate, no roll rate) with the course at that angle which maximises the speed over
ground, over the sheet ``delta_s_bar`` and with the rudder trimmed for zero yaw moment. The
steady heel and leeway come with it. Each angle is one small NLP solved by IPOPT on the
model's own CasADi definition, warm-started from the neighbouring angle and solved again
from the cold guess: the continuation from a neighbour can fail, or settle on a slower
steady state (in light air the model has more than one), and the faster success is kept
(the cold one only when it is faster by more than ``COLD_GAIN``). The continuation itself
goes on from its own solutions, so the polar is never slower than the continuation's.

The wind is taken from the North (``alpha_tw = pi``) and the boat on the tack with the
wind on its port side (course = +TWA); the other tack differs only through the asymmetric
righting term.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from sailnav.model.polar import Polar
from sailnav.model.yacht import YachtModel

__all__ = ["LEEWAY_KINDS", "SteadyState", "compute_polar", "steady_sailing_state", "steady_state",
           "trim"]

_DEFAULT_TWA = np.arange(0.0, 181.0, 5.0)
COLD_GAIN = 1e-6
"""Speed (m/s) by which a cold-started steady state must beat the warm-started one to be
kept instead: the two converge to the same optimum to about 1e-9 where there is one, and
that polar stays the warm one's to the last bit."""


class SteadyState(dict):
    """Steady sailing state at one angle.

    Keys ``speed, u, v, phi, psi, delta_r, sheet, leeway, heel, success, z``; angles in rad.
    """


def _build_solver(model: YachtModel) -> ca.Function:
    z = ca.SX.sym("z", 6)  # u, v, phi, delta_r, psi, sheet
    par = ca.SX.sym("par", 2)  # tws, course
    su, sv, phi, dr, psi, sheet = (z[i] for i in range(6))
    x = ca.vertcat(0, 0, phi, psi, su, sv, 0, 0)
    u = ca.vertcat(dr, sheet, *([0] if model.nu == 3 else []))
    xdot = model.f(x, u, ca.vertcat(par[0], np.pi), ca.DM.zeros(4))
    course = psi + ca.atan2(sv * ca.cos(phi), su)
    g = ca.vertcat(xdot[4:8] / ca.DM(np.diag(model.M)), course - par[1])
    speed2 = xdot[0] ** 2 + xdot[1] ** 2
    nlp = {"x": z, "p": par, "f": -speed2, "g": g}
    opts = {"ipopt.print_level": 0, "print_time": 0, "ipopt.sb": "yes",
            "ipopt.max_iter": 300, "ipopt.tol": 1e-10, "ipopt.acceptable_tol": 1e-8}
    return ca.nlpsol("vpp", "ipopt", nlp, opts)


def steady_state(model: YachtModel, tws: float, twa_deg: float,
                 guess: np.ndarray | None = None, _solver: ca.Function | None = None
                 ) -> SteadyState:
    """Fastest steady state at one true wind angle (see module docstring).

    Parameters
    ----------
    model
        The yacht model.
    tws
        True wind speed (m/s).
    twa_deg
        Course angle off the wind-from direction (deg).
    guess
        Initial guess ``[u, v, phi, delta_r, psi, sheet]``.
    """
    solver = _solver if _solver is not None else _build_solver(model)
    twa = np.deg2rad(twa_deg)
    rmax = np.deg2rad(model.boat.rudder.max_angle_deg)
    lbx = [0.0, -5.0, -np.deg2rad(60), -rmax, twa - 0.5, 0.0]
    ubx = [20.0, 5.0, np.deg2rad(60), rmax, twa + 0.5, np.pi / 2]
    if guess is None:
        guess = np.array([0.5 * tws, 0.0, 0.05, 0.0, twa, min(twa / 2, np.pi / 2)])
    guess = np.clip(guess, lbx, ubx)
    sol = solver(x0=guess, p=[tws, twa], lbx=lbx, ubx=ubx, lbg=0, ubg=0)
    ok = bool(solver.stats()["success"])
    z = np.asarray(sol["x"]).ravel()
    su, sv, phi, dr, psi, sheet = z
    speed = float(np.sqrt(max(-float(sol["f"]), 0.0)))
    return SteadyState(speed=speed, u=su, v=sv, phi=phi, psi=psi, delta_r=dr, sheet=sheet,
                       leeway=twa - psi, heel=phi, success=ok, z=z)


def compute_polar(model: YachtModel | None = None, tws: float | np.ndarray = 4.0,
                  twa_deg: np.ndarray | None = None, min_speed: float = 1e-3) -> Polar:
    """The model's speed polar for one or more true wind speeds.

    Parameters
    ----------
    model
        The yacht model (default: the shipped 12 m yacht, exact tables).
    tws
        True wind speed(s) in m/s.
    twa_deg
        True wind angles (deg, increasing in [0, 180]); default 0, 5, ..., 180.
    min_speed
        Speeds below this, and angles where no steady state exists, are reported as 0.

    Returns
    -------
    Polar
        Speeds over ground (m/s) with heel and leeway (deg).
    """
    model = model if model is not None else YachtModel()
    twa = np.asarray(_DEFAULT_TWA if twa_deg is None else twa_deg, dtype=float)
    tws_arr = np.atleast_1d(np.asarray(tws, dtype=float))
    solver = _build_solver(model)
    speed = np.zeros((twa.size, tws_arr.size))
    heel = np.zeros_like(speed)
    leeway = np.zeros_like(speed)
    order = np.argsort(-twa)  # from downwind (easy) to upwind, warm-starting each angle
    for j, w in enumerate(tws_arr):
        guess, prev = None, 0.0
        for i in order:
            if twa[i] <= 0.0:
                continue
            if guess is not None:
                guess = guess.copy()
                guess[4] += np.deg2rad(twa[i]) - prev
            warm = steady_state(model, float(w), float(twa[i]), guess, solver)
            st = warm
            if guess is not None:
                cold = steady_state(model, float(w), float(twa[i]), None, solver)
                if cold["success"] and (not warm["success"]
                                        or cold["speed"] > warm["speed"] + COLD_GAIN):
                    st = cold
            prev = np.deg2rad(twa[i])
            if st["success"] and st["speed"] >= min_speed:
                speed[i, j] = st["speed"]
                heel[i, j] = np.rad2deg(st["phi"])
                leeway[i, j] = np.rad2deg(st["leeway"])
            if warm["success"] and warm["speed"] >= min_speed:
                guess = warm["z"]  # the continuation goes on from its own solution
    return Polar(twa, tws_arr, speed, heel_deg=heel, leeway_deg=leeway,
                 source=f"{model.boat.name} model polar")


LEEWAY_KINDS = ("body", "hull", "ground")
"""Definitions of the leeway angle that :func:`trim` can hold the course with."""


def _leeway_expr(model: YachtModel, x: ca.SX, u: ca.SX, w: ca.SX, kind: str) -> ca.SX:
    """The leeway angle of a steady state (``p = r = 0``), from the model's own outputs."""
    if kind == "body":
        return ca.atan2(x[5], x[4])
    out = model.outputs(x=x, u=u, w=w, d=ca.DM.zeros(4))
    if kind == "hull":
        # the hull's apparent flow angle of eq 28: atan2(v / cos(phi), u) at p = r = 0
        return -out["hull_flow_angle"]
    if kind == "ground":
        xdot = out["xdot"]
        dc = ca.atan2(xdot[1], xdot[0]) - x[3]
        return ca.atan2(ca.sin(dc), ca.cos(dc))
    raise ValueError(f"leeway must be one of {LEEWAY_KINDS}, got {kind!r}")


def trim(model: YachtModel, tws: float, alpha_tw: float, psi: float, sheet: float,
         y_w: float | None = None, course: float | None = None,
         guess: np.ndarray | None = None, leeway: str = "body") -> SteadyState:
    """Steady state with the heading (or the course) held and the rudder trimmed.

    Solves ``udot = vdot = pdot = rdot = 0`` with ``p = r = 0`` for ``(u, v, phi, delta_r)``
    by Newton's method on the model's exact Jacobian. With ``course`` given, the heading is
    an unknown too and the course ``psi + leeway`` (heading plus leeway angle) is held
    instead of ``psi``.

    Parameters
    ----------
    model
        The yacht model.
    tws, alpha_tw
        True wind speed (m/s) and the direction it blows to (rad).
    psi
        Heading (rad); the initial guess of the heading when ``course`` is given.
    sheet
        The sheet ``delta_s_bar`` (rad).
    y_w
        Moving-mass input (needs a model with ``moving_mass=True``).
    course
        Course to hold (rad), or ``None`` to hold ``psi``.
    guess
        Initial ``[u, v, phi, delta_r]``.
    leeway
        The leeway angle that makes the course, and that is returned as ``leeway``:
        ``"body"`` ``atan2(v, u)``, the drift angle in the body frame; ``"hull"`` the hull's
        apparent flow angle of eq 28, ``atan2(v / cos(phi), u)`` (the reading of the
        published course-60 deg figures); ``"ground"`` the angle of the velocity over
        ground, ``atan2(v cos(phi), u)`` (the model's kinematics: the course made good).
    """
    if leeway not in LEEWAY_KINDS:
        raise ValueError(f"leeway must be one of {LEEWAY_KINDS}, got {leeway!r}")
    if course is not None and leeway != "body":
        # The body-frame course is the robust first step: start the other definitions there.
        first = trim(model, tws, alpha_tw, psi, sheet, y_w, course, guess)
        if first["success"]:
            guess, psi = first["z"][:4], float(first["psi"])
    z = ca.SX.sym("z", 5)
    su, sv, phi, dr, hd = (z[i] for i in range(5))
    x = ca.vertcat(0, 0, phi, hd, su, sv, 0, 0)
    inputs = [dr, sheet] + ([y_w if y_w is not None else 0.0] if model.nu == 3 else [])
    uu, ww = ca.vertcat(*inputs), ca.vertcat(tws, alpha_tw)
    xdot = model.f(x, uu, ww, ca.DM.zeros(4))
    res = xdot[4:8] / ca.DM(np.diag(model.M))
    lee = _leeway_expr(model, x, uu, ww, leeway)
    if course is None:
        g = ca.vertcat(res, hd - psi)
    else:
        g = ca.vertcat(res, hd + lee - course)
    newton = ca.rootfinder("trim", "newton", ca.Function("g", [z], [g]),
                           {"abstol": 1e-12, "max_iter": 100, "error_on_fail": False})
    z0 = np.r_[guess if guess is not None else [3.0, 0.05, 0.1, 0.0], psi]
    zs = np.asarray(newton(z0)).ravel()
    ok = bool(newton.stats()["success"])
    su_, sv_, phi_, dr_, psi_ = zs
    lee_val = float(ca.Function("lee", [z], [lee])(zs))
    return SteadyState(speed=float(np.hypot(su_, sv_)), u=su_, v=sv_, phi=phi_, psi=psi_,
                       delta_r=dr_, sheet=sheet, leeway=lee_val, heel=phi_, success=ok, z=zs)


def steady_sailing_state(model: YachtModel, tws: float, alpha_tw: float, course: float,
                         x: float = 0.0, y: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """The state of fastest steady sailing on ``course`` (rad) in a true wind.

    The sheet of the fastest steady state at that true wind angle
    (:func:`steady_state`, mirrored to the boat's tack), then the rudder, heel, leeway and
    heading re-trimmed by :func:`trim` so that the course over ground is held exactly on
    this tack (the righting term is asymmetric).

    Parameters
    ----------
    model
        The yacht model.
    tws, alpha_tw
        True wind speed (m/s) and the direction it blows to (rad).
    course
        Course over ground (rad).
    x, y
        NED position (m).

    Returns
    -------
    state, inputs
        ``[x, y, phi, psi, u, v, p, r]`` with ``p = r = 0``, and the trimmed inputs
        ``[delta_r, delta_s_bar]``.

    Raises
    ------
    RuntimeError
        When no steady state holds the course (in the no-go zone).
    """
    wind_from = alpha_tw - np.pi
    rel = float(np.angle(np.exp(1j * (course - wind_from))))  # + : wind over port
    side = 1.0 if rel >= 0 else -1.0
    ss = steady_state(model, tws, float(np.rad2deg(abs(rel))))
    guess = np.array([ss["u"], side * ss["v"], side * ss["phi"], side * ss["delta_r"]])
    tr = trim(model, tws, alpha_tw, course - side * ss["leeway"], ss["sheet"],
              course=course, guess=guess, leeway="ground")
    if not (ss["success"] and tr["success"]) or tr["u"] <= 0:
        raise RuntimeError(f"no steady sailing state on course {np.rad2deg(course):.1f} deg "
                           f"with the wind from {np.rad2deg(wind_from) % 360:.1f} deg")
    state = np.array([x, y, tr["phi"], tr["psi"], tr["u"], tr["v"], 0.0, 0.0])
    return state, np.array([tr["delta_r"], ss["sheet"]])
