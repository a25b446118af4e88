"""Figures of the planner: value and switch maps, sample paths, arrival times, references.

Maps are drawn in the wind-fixed plane centred on the target, upwind pointing up: a boat at
``(r, theta)`` sits at ``(r sin theta, -r cos theta)`` (``theta = 0``: straight below the
target, i.e. the target dead upwind).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from sailnav.planner.montecarlo import MonteCarloResult
    from sailnav.planner.reference import Reference
    from sailnav.planner.result import PlanResult

__all__ = ["plot_arrival", "plot_plan", "plot_reference", "plot_switch", "plot_value",
           "wind_plane"]


def wind_plane(r: Any, theta: Any) -> tuple[np.ndarray, np.ndarray]:
    """Coordinates of states ``(r, theta)`` in the wind-fixed plane (upwind up, target at 0)."""
    r = np.asarray(r, float)
    theta = np.asarray(theta, float)
    return r * np.sin(theta), -r * np.cos(theta)


def _mesh(plan: PlanResult) -> tuple[np.ndarray, np.ndarray]:
    th = np.append(plan.grid.theta, 2.0 * np.pi)
    rr, tt = np.meshgrid(plan.grid.r, th, indexing="ij")
    return wind_plane(rr, tt)


def _periodic(a: np.ndarray) -> np.ndarray:
    return np.concatenate([a, a[:, :1]], axis=1)


def _axes(ax: Axes | None) -> Axes:
    if ax is None:
        import matplotlib.pyplot as plt

        _, ax = plt.subplots(figsize=(5.5, 5))
    return ax


def _frame(ax: Axes, plan: PlanResult, title: str) -> None:
    t = np.linspace(0.0, 2.0 * np.pi, 200)
    ax.fill(plan.grid.r_min * np.cos(t), plan.grid.r_min * np.sin(t), color="k", alpha=0.6)
    ax.annotate("", xy=(0.0, -0.1 * plan.grid.r_max), xytext=(0.0, 0.1 * plan.grid.r_max),
                arrowprops={"arrowstyle": "->", "color": "0.3"})
    ax.set_aspect("equal")
    ax.set_title(title)
    ax.set_xlabel("across the wind")
    ax.set_ylabel("along the wind (upwind up)")


def _draw_paths(ax: Axes, paths: Any, tack: int | None) -> None:
    if paths is None:
        return
    seq = getattr(paths, "paths", paths)
    for p in seq:
        x, y = wind_plane(p[:, 1], p[:, 2])
        if tack is None:
            ax.plot(x, y, lw=0.8, color="w")
        else:
            on = p[:, 3] == tack
            ax.plot(np.where(on, x, np.nan), np.where(on, y, np.nan), lw=1.0, color="w")
            ax.plot(np.where(on, np.nan, x), np.where(on, np.nan, y), lw=0.6, color="w",
                    ls=":")
        ax.plot(x[:1], y[:1], "o", color="w", ms=3)


def plot_value(plan: PlanResult, tack: int = 1, ax: Axes | None = None, paths: Any = None,
               levels: int = 20) -> Axes:
    """Value map (expected time to the target) of one tack, with sample paths if given.

    Parameters
    ----------
    plan
        A solved plan.
    tack
        1 or 2.
    ax
        Axes to draw into (a new figure if None).
    paths
        A :class:`~sailnav.planner.montecarlo.MonteCarloResult` with recorded paths, or a
        sequence of ``(t, r, theta, tack)`` arrays; solid on ``tack``, dotted on the other.
    levels
        Number of contour lines.
    """
    ax = _axes(ax)
    x, y = _mesh(plan)
    v = _periodic(plan.value[:, tack - 1, :])
    finite = np.isfinite(v)
    vmax = float(np.max(v[finite])) if finite.any() else 1.0
    m = ax.pcolormesh(x, y, np.where(finite, v, np.nan), shading="gouraud", cmap="viridis",
                      vmin=0.0, vmax=vmax)
    ax.contour(x, y, np.where(finite, v, vmax), levels=levels, colors="k", linewidths=0.3)
    ax.figure.colorbar(m, ax=ax, label="expected time to target (s)")
    _draw_paths(ax, paths, tack)
    _frame(ax, plan, f"value, tack {tack}")
    return ax


def plot_switch(plan: PlanResult, tack: int = 1, ax: Axes | None = None, paths: Any = None
                ) -> Axes:
    """Switch map of one tack: where changing tack beats steering (dark)."""
    ax = _axes(ax)
    x, y = _mesh(plan)
    s = _periodic(plan.switch[:, tack - 1, :].astype(float))
    s[0] = np.nan
    ax.contourf(x, y, s, levels=[0.5, 1.5], colors=["0.3"])
    ax.set_xlim(-plan.grid.r_max, plan.grid.r_max)
    ax.set_ylim(-plan.grid.r_max, plan.grid.r_max)
    _draw_paths(ax, paths, tack)
    _frame(ax, plan, f"switch set, tack {tack}")
    return ax


def plot_plan(plan: PlanResult, paths: Any = None, figsize: tuple[float, float] = (11, 9.5)
              ) -> Figure:
    """Value and switch maps of both tacks (2 x 2), with sample paths if given."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=figsize, constrained_layout=True)
    for k, tack in enumerate((1, 2)):
        plot_value(plan, tack, ax=axes[0, k], paths=paths)
        plot_switch(plan, tack, ax=axes[1, k], paths=paths)
    pr = plan.problem
    fig.suptitle(f"sigma = {pr.volatility:g}, a = {pr.drift:g}, C = {pr.tack_time:g}, "
                 f"grid {plan.grid.n_r} x {plan.grid.n_theta} x 2, "
                 f"{plan.stats.sweeps} sweeps")
    return fig


def plot_arrival(mc: MonteCarloResult, bins: int = 40, figsize: tuple[float, float] = (9, 3.5)
                 ) -> Figure:
    """Histogram and empirical CDF of Monte Carlo arrival times, with the plan's value."""
    import matplotlib.pyplot as plt

    fig, (a0, a1) = plt.subplots(1, 2, figsize=figsize, constrained_layout=True)
    t = mc.times[np.isfinite(mc.times)]
    a0.hist(t, bins=bins, color="0.6")
    for ax in (a0, a1):
        ax.axvline(mc.value, color="C3", label=f"V = {mc.value:.3f}")
        ax.axvline(mc.mean, color="C0", ls="--", label=f"mean = {mc.mean:.3f}")
        ax.set_xlabel("arrival time (s)")
    a0.set_ylabel("paths")
    ts, p = mc.ecdf()
    a1.step(ts, p, where="post")
    a1.set_ylabel("P(T <= t)")
    a1.legend(loc="lower right")
    fig.suptitle(f"{mc.times.size} paths from r = {mc.start[0]:g}, theta = {mc.start[1]:g}, "
                 f"tack {mc.start[2]}")
    return fig


def plot_reference(ref: Reference, ax: Axes | None = None, goal: Any = None,
                   target_radius: float | None = None, arrows: int = 12) -> Axes:
    """Reference path in the North-East plane (East right, North up), headings as arrows."""
    ax = _axes(ax)
    ax.plot(ref.y, ref.x, color="C0", label="reference")
    sw = ref.switching
    ax.plot(np.where(sw, ref.y, np.nan), np.where(sw, ref.x, np.nan), color="C3", lw=3,
            label="tack switch")
    step = max(1, len(ref) // max(arrows, 1))
    ax.quiver(ref.y[::step], ref.x[::step], np.sin(ref.psi[::step]), np.cos(ref.psi[::step]),
              angles="xy", width=0.004, color="C0")
    if goal is not None:
        ax.plot(goal[1], goal[0], "*", color="C2", ms=12, label="goal")
        if target_radius is not None:
            t = np.linspace(0.0, 2.0 * np.pi, 100)
            ax.plot(goal[1] + target_radius * np.sin(t), goal[0] + target_radius * np.cos(t),
                    color="C2", lw=0.8)
    ax.set_aspect("equal")
    ax.set_xlabel("East y (m)")
    ax.set_ylabel("North x (m)")
    ax.legend(loc="best")
    return ax
