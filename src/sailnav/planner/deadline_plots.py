"""Figures of the deadline planner: ``w`` maps, the policy at a remaining time, arrival CDFs.

Maps are drawn in the wind-fixed plane of :mod:`sailnav.viz.planner_plots` (upwind up, the
target at the origin).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from sailnav.viz.planner_plots import _frame, _mesh, _periodic

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from sailnav.planner.deadline_result import DeadlineResult
    from sailnav.planner.montecarlo import MonteCarloResult

__all__ = ["plot_deadline_cdf", "plot_deadline_policy", "plot_deadline_value"]


def _layer_w(result: DeadlineResult, s: float, tack: int) -> np.ndarray:
    r, th = np.meshgrid(result.grid.r, result.grid.theta, indexing="ij")
    return result.value_at(r, th, tack, float(s))


def plot_deadline_value(result: DeadlineResult, s: Any, tack: int = 1,
                        figsize: tuple[float, float] | None = None) -> Figure:
    """Maps of ``w`` (probability of arriving within ``s``) for each remaining time in ``s``."""
    import matplotlib.pyplot as plt

    times = np.atleast_1d(np.asarray(s, float))
    fig, axes = plt.subplots(1, times.size, figsize=figsize or (4.6 * times.size, 4.4),
                             constrained_layout=True, squeeze=False)
    x, y = _mesh(result)
    m = None
    for ax, si in zip(axes[0], times, strict=True):
        w = _periodic(_layer_w(result, si, tack))
        m = ax.pcolormesh(x, y, w, shading="gouraud", cmap="magma", vmin=0.0, vmax=1.0)
        ax.contour(x, y, w, levels=[0.1, 0.5, 0.9], colors="w", linewidths=0.6)
        _frame(ax, result, f"w, s = {si:g} s, tack {tack}")
    fig.colorbar(m, ax=list(axes[0]), label="P(arrive within s)")
    return fig


def plot_deadline_policy(result: DeadlineResult, s: float, tack: int = 1,
                         figsize: tuple[float, float] = (10, 4.6)) -> Figure:
    """Steering angle off the wind and switch set of the deadline policy at remaining ``s``."""
    import matplotlib.pyplot as plt

    k = int(result.layer_for(s))
    fig, (a0, a1) = plt.subplots(1, 2, figsize=figsize, constrained_layout=True)
    x, y = _mesh(result)
    idx = result.control[k, :, tack - 1, :].astype(np.int64)
    ang = np.where(idx >= 0, np.rad2deg(result.controls.angle[np.maximum(idx, 0)]), np.nan)
    m = a0.pcolormesh(x, y, _periodic(ang), shading="gouraud", cmap="twilight", vmin=0,
                      vmax=180)
    fig.colorbar(m, ax=a0, label="angle off the wind (deg)")
    _frame(a0, result, f"steering, s = {k * result.ds:.4g} s, tack {tack}")
    sw = _periodic(result.switch[k, :, tack - 1, :].astype(float))
    sw[0] = np.nan
    a1.contourf(x, y, sw, levels=[0.5, 1.5], colors=["0.3"])
    a1.set_xlim(-result.grid.r_max, result.grid.r_max)
    a1.set_ylim(-result.grid.r_max, result.grid.r_max)
    _frame(a1, result, f"switch set, s = {k * result.ds:.4g} s, tack {tack}")
    return fig


def plot_deadline_cdf(result: DeadlineResult, start: tuple[float, float, int],
                      baseline: MonteCarloResult | None = None,
                      own: dict[float, MonteCarloResult] | None = None,
                      figsize: tuple[float, float] = (6.5, 4.2)) -> Figure:
    """``w`` at a start against ``s``, next to Monte Carlo arrival CDFs.

    Parameters
    ----------
    result
        A solved deadline plan.
    start
        ``(r, theta, tack)``.
    baseline
        Monte Carlo of the risk-neutral (expected-time) policy from the same start: its
        empirical CDF, which ``w`` bounds from above.
    own
        Monte Carlo runs of the deadline policy, keyed by their deadline: each gives one
        point ``P(T <= deadline)`` with a 95 % interval.
    """
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=figsize, constrained_layout=True)
    s = np.linspace(0.0, result.horizon, 400)
    ax.plot(s, result.cdf_at(start, s), color="C3", label="w: best P(T <= s)")
    if baseline is not None:
        ts, p = baseline.ecdf()
        ax.step(ts, p, where="post", color="C0", label="risk-neutral policy (Monte Carlo)")
    for i, (d, mc) in enumerate(sorted((own or {}).items())):
        p = float(mc.cdf(d))
        half = 1.96 * np.sqrt(max(p * (1.0 - p), 1e-12) / mc.times.size)
        ax.errorbar([d], [p], yerr=[half], fmt="o", color="k", ms=4,
                    label="deadline policy (Monte Carlo)" if i == 0 else None)
    ax.set_xlim(0.0, result.horizon)
    ax.set_ylim(-0.02, 1.02)
    ax.set_xlabel("time s (s)")
    ax.set_ylabel("P(arrival within s)")
    ax.set_title(f"start r = {start[0]:g}, theta = {start[1]:g}, tack {start[2]}")
    ax.legend(loc="upper left", fontsize=8)
    return fig
