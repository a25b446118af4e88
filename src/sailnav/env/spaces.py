"""What the agent sees and does: the observation vector and the normalised actions.

Observation (``float32``, in this order; every angle as its sine and cosine)

===================  =========================================================  ==========
name                 meaning                                                    bounds
===================  =========================================================  ==========
``goal_dx``          North offset of the current leg's goal from the boat (m)   +-4e4
``goal_dy``          East offset of the goal from the boat (m)                  +-4e4
``phi``              heel (rad)                                                 +-pi
``sin_psi``          heading ``psi`` (clockwise from North)                     +-1
``cos_psi``                                                                     +-1
``u``, ``v``         surge, sway (m/s, body frame)                              +-50
``p``, ``r``         roll and yaw rates (rad/s)                                 +-50
``wind_speed``       estimated true wind speed (m/s)                            [0, 100]
``sin_wind_to``      estimated true wind direction (blowing TO, from North)     +-1
``cos_wind_to``                                                                 +-1
===================  =========================================================  ==========

With ``observe_reference`` five more follow: the reference (the plan the NMPC tracks) at
the current time, ``ref_dx``, ``ref_dy`` (its North and East offset from the boat, m,
+-4e4), ``sin_ref_psi``, ``cos_ref_psi`` (its angle) and ``ref_speed`` (m/s, [0, 100]).

The boat's quantities are the estimates of the scenario's ``[sensing]`` (the true state
with perfect sensing); values beyond the bounds, which a state within the plant's limits
never reaches, are clipped.

Actions
    Continuous: ``Box(-1, 1, (2,))``, rudder ``delta_r = a_0 delta_r_max`` and sheet
    ``delta_s_bar = lo + (a_1 + 1) / 2 (hi - lo)``, the bounds being the scenario's
    ``controller.nmpc`` ``delta_r_max``, ``delta_s_bar_min`` and ``delta_s_bar_max`` (the
    NMPC's own input bounds); values outside [-1, 1] are clipped. Discrete:
    ``Discrete(rudder_levels * sheet_levels)``, action ``i`` is the grid point
    ``(i // sheet_levels, i % sheet_levels)`` of equally spaced normalised levels in
    [-1, 1].
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces

__all__ = ["ActionMap", "OBS_NAMES", "REFERENCE_OBS_NAMES", "observation_space"]

OBS_NAMES = ("goal_dx", "goal_dy", "phi", "sin_psi", "cos_psi", "u", "v", "p", "r",
             "wind_speed", "sin_wind_to", "cos_wind_to")
"""The base observation's entries, in order."""
REFERENCE_OBS_NAMES = ("ref_dx", "ref_dy", "sin_ref_psi", "cos_ref_psi", "ref_speed")
"""The entries ``observe_reference`` appends."""

_POS, _VEL, _RATE, _WIND = 4.0e4, 50.0, 50.0, 100.0
_HIGH = {"goal_dx": _POS, "goal_dy": _POS, "phi": np.pi, "u": _VEL, "v": _VEL, "p": _RATE,
         "r": _RATE, "wind_speed": _WIND, "ref_dx": _POS, "ref_dy": _POS, "ref_speed": _WIND}
_LOW_ZERO = ("wind_speed", "ref_speed")


def _bounds(names: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray]:
    high = np.array([_HIGH.get(n, 1.0) for n in names], dtype=np.float32)
    low = np.array([0.0 if n in _LOW_ZERO else -h for n, h in zip(names, high, strict=True)],
                   dtype=np.float32)
    return low, high


def observation_space(observe_reference: bool) -> tuple[spaces.Box, tuple[str, ...]]:
    """The observation space and its entries' names."""
    names = OBS_NAMES + (REFERENCE_OBS_NAMES if observe_reference else ())
    low, high = _bounds(names)
    return spaces.Box(low, high, dtype=np.float32), names


class ActionMap:
    """Normalised actions to the model's inputs ``[delta_r, delta_s_bar]`` and back.

    Parameters
    ----------
    delta_r_max
        Rudder bound (rad): ``|delta_r| <= delta_r_max``.
    sheet_min, sheet_max
        Sheet range (rad).
    discrete
        A ``Discrete`` space over a grid of normalised levels instead of the ``Box``.
    rudder_levels, sheet_levels
        Levels of the discrete grid.
    """

    def __init__(self, delta_r_max: float, sheet_min: float, sheet_max: float,
                 discrete: bool = False, rudder_levels: int = 5, sheet_levels: int = 5):
        self.delta_r_max, self.sheet_min, self.sheet_max = delta_r_max, sheet_min, sheet_max
        self.discrete = discrete
        self.sheet_levels = sheet_levels
        self.levels = np.array([[r, s] for r in np.linspace(-1.0, 1.0, rudder_levels)
                                for s in np.linspace(-1.0, 1.0, sheet_levels)])
        self.space: spaces.Space = (spaces.Discrete(rudder_levels * sheet_levels)
                                    if discrete else spaces.Box(-1.0, 1.0, (2,), np.float32))

    def normalised(self, action: object) -> np.ndarray:
        """The action as a normalised ``[rudder, sheet]`` pair in [-1, 1] (float64)."""
        if self.discrete:
            return self.levels[int(action)].copy()
        a = np.asarray(action, dtype=float).reshape(2)
        return np.clip(a, -1.0, 1.0)

    def to_inputs(self, a: np.ndarray) -> np.ndarray:
        """Normalised ``[rudder, sheet]`` to ``[delta_r, delta_s_bar]`` (rad)."""
        span = self.sheet_max - self.sheet_min
        return np.array([a[0] * self.delta_r_max,
                         self.sheet_min + 0.5 * (a[1] + 1.0) * span])

    def from_inputs(self, u: np.ndarray) -> np.ndarray:
        """``[delta_r, delta_s_bar]`` (rad) to the normalised pair, clipped to [-1, 1]."""
        u = np.asarray(u, dtype=float).ravel()
        span = self.sheet_max - self.sheet_min
        a = np.array([u[0] / self.delta_r_max, 2.0 * (u[1] - self.sheet_min) / span - 1.0])
        return np.clip(a, -1.0, 1.0)

    def nearest(self, a: np.ndarray) -> int:
        """The discrete action nearest a normalised pair."""
        return int(np.argmin(np.sum((self.levels - np.asarray(a)[None, :2]) ** 2, axis=1)))
