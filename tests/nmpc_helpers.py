"""Shared closed-loop cases of the NMPC tests (no tests here).

The reference legs come from the model's own steady states (the polar), never faster.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from sailnav.control.base import ReferenceWindow
from sailnav.control.nmpc import NMPC
from sailnav.model.vpp import steady_state
from sailnav.model.yacht import YachtModel
from sailnav.sim.simulate import Plant

TWS = 4.0


@lru_cache(maxsize=1)
def model() -> YachtModel:
    """The shipped yacht (exact tables: the plant)."""
    return YachtModel()


@dataclass
class Leg:
    """A straight reference leg with constant wind and a trimmed start."""

    reference: ReferenceWindow
    x0: np.ndarray
    u0: np.ndarray
    wind: np.ndarray
    course: float
    speed: float

    def cross_track(self, x: np.ndarray) -> float:
        """Signed distance (m) of position ``x[:2]`` from the line (positive to starboard)."""
        normal = np.array([-np.sin(self.course), np.cos(self.course)])
        return float(normal @ (np.asarray(x[:2]) - self.reference.values[0, :2]))


def beam_leg(offset: float = 2.0, speed: float | None = None) -> Leg:
    """Beam reach: wind 4 m/s from North, heading East, ``offset`` m to leeward of the line.

    ``speed``: the reference speed (default 97 % of the model's steady beam-reach speed).
    """
    st = steady_state(model(), TWS, 90.0)
    course = np.pi / 2
    heading = course - st["leeway"]
    v_ref = 0.97 * st["speed"] if speed is None else speed
    ref = ReferenceWindow.straight_line(np.zeros(2), course, v_ref, 60.0)
    vals = ref.values.copy()
    vals[:, 2] = heading
    ref = ReferenceWindow(ref.t, vals)
    x0 = np.array([-offset, 0.0, st["phi"], heading, st["u"], st["v"], 0.0, 0.0])
    return Leg(ref, x0, np.array([st["delta_r"], st["sheet"]]), np.array([TWS, np.pi]),
               course, v_ref)


def closed_loop(ctrl: NMPC, leg: Leg, t_end: float, wind: np.ndarray | None = None
                ) -> dict[str, list]:
    """Run ``ctrl`` on the plant along ``leg``; per-step records."""
    wind = leg.wind if wind is None else np.asarray(wind, dtype=float)
    plant = Plant(model(), lambda t: np.tile(leg.wind, (np.size(t), 1)))
    ctrl.reset()
    ctrl.set_previous_input(leg.u0)
    x, t = leg.x0.copy(), 0.0
    rec: dict[str, list] = {k: [] for k in ("t", "x", "u", "info")}
    for _ in range(int(round(t_end / ctrl.dt))):
        u, info = ctrl.step(x, t, leg.reference, wind)
        rec["t"].append(t)
        rec["x"].append(x.copy())
        rec["u"].append(u.copy())
        rec["info"].append(info)
        x, status, msg, t = plant.advance(x, u, t, ctrl.dt)
        assert status is None, msg
    return rec
