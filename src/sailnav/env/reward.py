"""The environment's reward: progress, time, arrival, failure and optional margin shaping.

Per control step ``k -> k + 1`` (``dt`` = the scenario's ``sim.dt_control``)::

    r = progress * (d_k - d_{k+1})            distance to the current leg's goal gained (m)
        - time * dt                           the clock (s)
        + arrival          at each goal or waypoint reached
        - capsize          when the boat capsizes (|heel| above sim.max_heel_deg)
        - left_domain      when it leaves the domain or the integration diverges
        + margin * sum_f clip(g_f, -1, 0)     controllability-margin shaping (optional)

``d`` is measured to the goal of the leg being sailed at the start of the step (so a
mission's next waypoint does not count as a jump in distance). ``g_f`` are the normalised
controllability margins of the families ``margin_families``
(:class:`sailnav.analysis.margins.Margins` on the controller's smooth model, default forms)
at the state reached, with the input applied and the true wind there: a state with every
margin met costs nothing, a violated family at most ``margin`` per step.
"""

from __future__ import annotations

from typing import Annotated, Literal

import casadi as ca
import numpy as np
from pydantic import Field

from sailnav.model.yacht import YachtModel
from sailnav.schema import Strict, bounded

__all__ = ["MarginShaping", "RewardSpec"]

Weight = bounded(0.0, 1.0e6)
Family = Literal["sway", "yaw_rate", "roll", "surge"]


class RewardSpec(Strict):
    """The reward's weights (see the module docstring); all >= 0."""

    progress: Weight = 1.0
    time: Weight = 0.1
    arrival: Weight = 100.0
    capsize: Weight = 100.0
    left_domain: Weight = 100.0
    margin: Weight = 0.0
    margin_families: Annotated[tuple[Family, ...], Field(min_length=1, max_length=4)] = (
        "roll", "surge")


class MarginShaping:
    """The margin term: ``sum_f clip(g_f(x, u, w), -1, 0)`` over the chosen families.

    Parameters
    ----------
    model
        The model the margins are built on (the controller's: its smooth variant is used).
    families
        The margin families.
    """

    def __init__(self, model: YachtModel, families: tuple[str, ...]):
        from sailnav.analysis.margins import Margins

        smooth = model.smooth_variant
        g = Margins(smooth).all_function(families, normalized=True)
        nx, nu = smooth.nx, smooth.nu
        p = ca.SX.sym("p", nx + nu + 2)
        fn = ca.Function("sailnav_env_margins", [p], [g(p[:nx], p[nx:nx + nu], p[nx + nu:])])
        self.nu = nu
        self._arg = np.zeros(nx + nu + 2)
        self._res = np.zeros(len(families))
        self._fn = fn
        self._buf, self._eval = fn.buffer()
        self._buf.set_arg(0, memoryview(self._arg))
        self._buf.set_res(0, memoryview(self._res))

    def margins(self, x: np.ndarray, u: np.ndarray, w: np.ndarray) -> np.ndarray:
        """The normalised margins at ``(x, u, w)``."""
        self._arg[:8] = x
        self._arg[8:8 + self.nu] = 0.0
        self._arg[8:8 + len(u)] = u
        self._arg[8 + self.nu:] = w
        self._eval()
        return self._res.copy()

    def __call__(self, x: np.ndarray, u: np.ndarray, w: np.ndarray) -> float:
        """The shaping term (<= 0) before its weight."""
        return float(np.sum(np.clip(self.margins(x, u, w), -1.0, 0.0)))
