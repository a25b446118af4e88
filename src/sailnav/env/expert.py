"""The NMPC as an expert policy: ``action = expert(observation, info)``.

The expert is the scenario's NMPC (``baseline``, ``aware`` or the wind-uncertainty
``multistage`` controller, built and cached by
:func:`sailnav.study.cache.controller`), fed what the loop feeds it: the estimated state,
the measured wind, the reference and, when its settings ask for one, the wind forecast,
all read from the environment's ``info``. It returns the normalised action of the
environment's action space (the nearest grid point for the discrete variant). One expert
follows one environment (the NMPC warm-starts from its previous solve); it resets itself
at the start of every episode (``info["t"] == 0``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

import numpy as np

from sailnav.control.base import ReferenceWindow, StepInfo
from sailnav.env.spaces import ActionMap
from sailnav.env.yacht_env import EnvSettings, resolve_scenario
from sailnav.study import cache
from sailnav.study.scenario import NMPC_KINDS, NMPCKind, Scenario

__all__ = ["NMPCExpert"]

class NMPCExpert:
    """The scenario's NMPC as a policy on the environment's observations.

    Parameters
    ----------
    scenario
        The environment's scenario (name, file or :class:`Scenario`).
    kind
        ``"baseline"``, ``"aware"`` or ``"multistage"`` (the scenario tree of
        ``[controller.multistage]``); default the scenario's controller (``"aware"`` when the
        scenario sails with line-of-sight guidance).
    action, rudder_levels, sheet_levels
        The environment's action settings (:class:`sailnav.env.yacht_env.EnvSettings`).

    Attributes
    ----------
    controller
        The NMPC.
    last_info
        The NMPC's :class:`~sailnav.control.base.StepInfo` of the last call.
    """

    def __init__(self, scenario: str | Path | Scenario,
                 kind: NMPCKind | None = None, *,
                 action: Literal["continuous", "discrete"] = "continuous",
                 rudder_levels: int = 5, sheet_levels: int = 5):
        sc = resolve_scenario(scenario)
        s = EnvSettings(action=action, rudder_levels=rudder_levels, sheet_levels=sheet_levels)
        if kind is None:
            kind = sc.controller.kind if sc.controller.kind != "los" else "aware"
        if kind not in NMPC_KINDS:
            raise ValueError(f"kind must be one of {', '.join(map(repr, NMPC_KINDS))}, "
                             f"got {kind!r}")
        if kind != sc.controller.kind:
            sc = sc.with_changes(controller={"kind": kind})
        self.scenario = sc
        self.controller = cache.controller(sc)
        nm = sc.controller.nmpc
        self.actions = ActionMap(nm.delta_r_max, nm.delta_s_bar_min, nm.delta_s_bar_max,
                                 discrete=s.action == "discrete",
                                 rudder_levels=s.rudder_levels, sheet_levels=s.sheet_levels)
        self.dt = sc.sim.dt_control
        self.last_info: StepInfo | None = None
        self.inputs = np.zeros(2)

    @classmethod
    def from_env(cls, env: Any, kind: NMPCKind | None = None
                 ) -> NMPCExpert:
        """The expert for a (possibly wrapped) :class:`~sailnav.env.yacht_env.YachtEnv`."""
        base = env.unwrapped
        s = base.settings
        return cls(base.scenario, kind, action=s.action, rudder_levels=s.rudder_levels,
                   sheet_levels=s.sheet_levels)

    def reset(self) -> None:
        """Forget the warm start (a new episode)."""
        self.controller.reset()

    def inputs_for(self, info: dict[str, Any]) -> np.ndarray:
        """The NMPC's inputs ``[delta_r, delta_s_bar]`` (rad) for a step's ``info``."""
        if "reference" not in info:
            raise ValueError("info holds no reference: make the environment with "
                             "expert_info=True (the default)")
        t = float(info["t"])
        if t <= 0.0:
            self.reset()
        ref = np.asarray(info["reference"], dtype=float)
        if len(ref) < self.controller.horizon + 1:
            raise ValueError(f"info['reference'] holds {len(ref)} samples, the NMPC needs "
                             f"{self.controller.horizon + 1}: make the environment with "
                             f"reference_steps >= {self.controller.horizon + 2}")
        window = ReferenceWindow(t + self.dt * np.arange(len(ref)), ref,
                                 info.get("reference_switching"))
        forecast = info.get("wind_forecast") if self.controller.wants_forecast else None
        u, self.last_info = self.controller.step(np.asarray(info["x_est"], dtype=float), t,
                                                 window, np.asarray(info["wind_est"],
                                                                    dtype=float), forecast)
        self.inputs = np.asarray(u, dtype=float)
        return self.inputs

    def __call__(self, observation: np.ndarray, info: dict[str, Any]) -> np.ndarray | int:
        """The normalised action (``float32`` pair, or an ``int`` for the discrete grid)."""
        a = self.actions.from_inputs(self.inputs_for(info))
        if self.actions.discrete:
            return self.actions.nearest(a)
        return a.astype(np.float32)
