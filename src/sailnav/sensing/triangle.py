"""The wind triangle: the model's apparent wind, and its inverse, the true-wind estimate.

Forward: the apparent wind is read from the one yacht model (``YachtModel.expr`` outputs
``aw_speed`` and ``aw_angle``), never re-typed here. It is the wind at the sail's centre of
effort ``(x_s, y_s, z_s)`` (the boat file's ``sail.position``), the true wind scaled by the
model's ``wind_profile`` factor ``k(phi)`` at the heeled height of that point, minus the
velocity of that point (surge, sway, and the lever arms of roll and yaw rates), resolved in
the heeled body frame. ``aw_angle = atan2(v_awv, -v_awu)`` is 0 for a head wind. A masthead
sensor reads the same outputs of the model with that point moved to the masthead
(:func:`at_sensor`).

Inverse: given a measured apparent wind ``(S, a)`` at that point and the boat's motion
``(phi, psi, u, v, p, r)``, the true wind follows in closed form::

    v_awu = -S cos a,            v_awv = S sin a
    w_u   = v_awu + u - r y_s,   w_v   = v_awv + v + r x_s - p z_s
    V_tw  = hypot(w_u, w_v / cos phi) / k(phi)
    alpha_tw = psi + atan2(w_v / cos phi, w_u)

(``w_u, w_v``: the profile-scaled true wind in the heeled body frame; ``k(phi)`` is read from
the model's ``wind_profile`` output). This inverse is the estimator's geometry and lives only
here. ``alpha_tw`` is the direction the wind blows TO (rad, clockwise from North), wrapped to
``(-pi, pi]``.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from sailnav.control.buffered import BufferedFunction
from sailnav.model.yacht import YachtModel

__all__ = ["WindTriangle", "at_sensor", "to_polar"]


def at_sensor(model: object, height: float | str = "sail") -> object:
    """The model whose apparent-wind outputs are the wind at the anemometer.

    ``"sail"``: the model itself (the sensor at the sail's centre of effort). A height
    ``h`` (m above the waterline): the same boat and options with the sail's centre of
    effort moved to the masthead ``(x_m, 0, -h)`` (``x_m`` the boat file's mast position),
    so that ``aw_speed``, ``aw_angle`` and ``wind_profile`` are those at the masthead. Only
    those outputs of the moved model are read.
    """
    if height == "sail":
        return model
    boat = model.boat  # type: ignore[attr-defined]
    sail = boat.sail.model_copy(update={"position": [float(boat.sail.x_m), 0.0,
                                                     -float(height)]})
    return YachtModel(boat.model_copy(update={"sail": sail}),
                      model.options)  # type: ignore[attr-defined]


class WindTriangle:
    """Apparent wind from the model and the true wind back from it.

    Parameters
    ----------
    model
        A :class:`sailnav.model.yacht.YachtModel`; its sail position is the sensor's
        position and its ``wind_profile`` the height correction.
    """

    def __init__(self, model: object):
        e = model.expr  # type: ignore[attr-defined]
        x, w = model.x, model.w  # type: ignore[attr-defined]
        self._apparent = BufferedFunction(ca.Function(
            "apparent_wind", [x, w], [ca.vertcat(e["aw_speed"], e["aw_angle"])]))
        self._profile = BufferedFunction(ca.Function("wind_profile", [x],
                                                     [e["wind_profile"]]))
        xs, ys, zs = model.boat.sail.position  # type: ignore[attr-defined]
        self.position = (float(xs), float(ys), float(zs))

    def apparent(self, x: np.ndarray, w: np.ndarray) -> np.ndarray:
        """The model's apparent wind ``[aw_speed, aw_angle]`` (m/s, rad) at state ``x``."""
        return self._apparent(x, w).ravel()

    def profile(self, x: np.ndarray) -> float:
        """The model's wind-profile factor ``k(phi)`` at the sensor."""
        return float(self._profile(x)[0, 0])

    def true_wind_ned(self, x: np.ndarray, aw: np.ndarray) -> np.ndarray:
        """The true wind vector ``[V cos alpha, V sin alpha]`` (NED, m/s) from ``aw``.

        Parameters
        ----------
        x
            The boat's state (its position is not used).
        aw
            Apparent wind ``[speed, angle]`` (m/s, rad) in the model's convention.
        """
        xs, ys, zs = self.position
        _, _, phi, psi, su, sv, sp, sr = (float(c) for c in np.asarray(x, float))
        s, a = float(aw[0]), float(aw[1])
        w_u = -s * np.cos(a) + su - sr * ys
        w_v = (s * np.sin(a) + sv + sr * xs - sp * zs) / np.cos(phi)
        k = self.profile(x)
        c, sn = np.cos(psi), np.sin(psi)
        # Body (w_u, w_v) rotated by psi into NED, divided by the profile factor.
        return np.array([(c * w_u - sn * w_v) / k, (sn * w_u + c * w_v) / k])

    def true_wind(self, x: np.ndarray, aw: np.ndarray) -> np.ndarray:
        """The true wind ``[V_tw, alpha_tw]`` (m/s, rad in ``(-pi, pi]``) from ``aw``."""
        return to_polar(self.true_wind_ned(x, aw))


def to_polar(vec: np.ndarray) -> np.ndarray:
    """``[speed, direction_to]`` of an NED wind vector (direction in ``(-pi, pi]``)."""
    return np.array([float(np.hypot(vec[0], vec[1])), float(np.arctan2(vec[1], vec[0]))])
