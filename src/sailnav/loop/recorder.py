"""The closed loop's recorder: one preallocated row per control step."""

from __future__ import annotations

from typing import Any

import numpy as np

from sailnav.control.base import RETRY_KINDS, StepInfo
from sailnav.study.result import MARGIN_NAMES

__all__ = ["Recorder"]


def _margin_minima(margins: np.ndarray | None, families: tuple[str, ...]) -> np.ndarray:
    """Smallest predicted margin of each of the four families (NaN: family off)."""
    out = np.full(len(MARGIN_NAMES), np.nan)
    if margins is not None and np.size(margins):
        mins = np.min(np.asarray(margins), axis=0)
        for j, f in enumerate(families[: len(mins)]):
            out[MARGIN_NAMES.index(f)] = mins[j]
    return out


class Recorder:
    """Per-step records of a closed-loop run in preallocated arrays.

    Parameters
    ----------
    n_steps
        Control steps at most.
    horizon
        The controller's horizon (the predicted path has ``horizon + 1`` points).
    families
        The margin families the controller reports, in its column order.
    """

    def __init__(self, n_steps: int, horizon: int, families: tuple[str, ...]):
        self.n = 0
        self.families = tuple(families)
        self.t = np.zeros(n_steps)
        self.x = np.zeros((n_steps, 8))
        self.x_est = np.zeros((n_steps, 8))
        self.u = np.zeros((n_steps, 2))
        self.wind = np.zeros((n_steps, 2))
        self.wind_meas = np.zeros((n_steps, 2))
        self.ref = np.zeros((n_steps, 4))
        self.solve_time = np.zeros(n_steps)
        self.solver_time = np.full(n_steps, np.nan)
        self.iterations = np.zeros(n_steps)
        self.success = np.zeros(n_steps, dtype=bool)
        self.fallback = np.zeros(n_steps, dtype=bool)
        self.retry = np.zeros(n_steps, dtype=int)
        """The solve's last attempt, the index of ``info.extra["retry"]`` in
        :data:`~sailnav.control.base.RETRY_KINDS` (0 for controllers without retries)."""
        self.max_slack = np.zeros(n_steps)
        self.cost = np.zeros(n_steps)
        self.step_time = np.zeros(n_steps)
        self.cpu_time = np.full(n_steps, np.nan)
        self.leg = np.zeros(n_steps, dtype=int)
        self.pred_margin_min = np.full((n_steps, len(MARGIN_NAMES)), np.nan)
        self.predicted = np.full((n_steps, horizon + 1, 2), np.nan)
        self.decisions: list[dict[str, Any]] = []
        """The controller's own events, as run events: the tack pilot's decisions, and the
        solves whose multipliers were replaced by a cold start's (``multiplier_limit``)."""

    def add(self, t: float, x: np.ndarray, u: np.ndarray, wind: np.ndarray,
            wind_meas: np.ndarray, ref: np.ndarray, info: StepInfo,
            step_time: float = float("nan"), leg: int = 0,
            x_est: np.ndarray | None = None, cpu_time: float = float("nan")) -> None:
        """Record one control step.

        ``step_time``: the whole step as the loop timed it; ``leg``: the mission leg sailed;
        ``x_est``: the state the controller was given (default: the true state);
        ``cpu_time``: the processor time of the controller's step in its thread (what the
        step costs, without the time spent waiting for a core on a loaded machine).
        """
        k = self.n
        self.t[k] = t
        self.x[k] = x
        self.x_est[k] = x if x_est is None else x_est
        self.u[k] = np.asarray(u, dtype=float)[:2]
        self.wind[k] = wind
        self.wind_meas[k] = wind_meas
        self.ref[k] = ref
        self.solve_time[k] = info.solve_time
        self.solver_time[k] = info.extra.get("solver_time", np.nan)
        self.iterations[k] = info.iterations
        self.success[k] = info.success
        self.fallback[k] = info.fallback
        self.retry[k] = RETRY_KINDS.index(info.extra.get("retry", "none"))
        self.max_slack[k] = info.max_slack
        self.cost[k] = info.cost
        self.step_time[k] = step_time
        self.cpu_time[k] = cpu_time
        self.leg[k] = leg
        if info.predicted is not None:
            p_xy = np.asarray(info.predicted)[: self.predicted.shape[1], :2]
            self.predicted[k, : len(p_xy)] = p_xy
        self.pred_margin_min[k] = _margin_minima(info.margins, self.families)
        ev = info.extra.get("tack_event")
        if ev is not None:
            self.decisions.append({"t": float(ev.t), "kind": f"decision_{ev.kind}",
                                   "detail": ev.detail, "side": int(ev.side)})
        ev = info.extra.get("turn_event")
        if ev is not None:
            self.decisions.append({"t": float(ev.t), "kind": "turn_choice",
                                   "detail": ev.detail, "side": int(ev.side)})
        if info.extra.get("multipliers_reset"):
            self.decisions.append({"t": float(t), "kind": "solver_multipliers_reset",
                                   "detail": "multipliers above the limit, a cold start's "
                                             "carried on"})
        self.n = k + 1

    def records(self) -> dict[str, Any]:
        """The recorded rows (only the steps taken), by name."""
        n = self.n
        return {k: getattr(self, k)[:n] for k in (
            "t", "x", "x_est", "u", "wind", "wind_meas", "ref", "solve_time", "solver_time",
            "iterations",
            "success", "fallback", "retry", "max_slack", "cost", "step_time", "cpu_time", "leg",
            "pred_margin_min",
            "predicted")} | {"decisions": list(self.decisions)}
