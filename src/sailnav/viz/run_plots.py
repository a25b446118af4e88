"""Figures of closed-loop runs (read :class:`~sailnav.study.result.RunResult` objects only)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from sailnav.viz._mpl import pyplot
from sailnav.viz.sim_plots import save_figure

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from sailnav.study.result import RunResult

__all__ = ["plot_comparison", "plot_run", "trajectory_axes", "upwind_axes"]

_LOW = 30.0


def trajectory_axes(ax: Axes, res: RunResult, label: str | None = None,
                    reference: bool = True, wind_arrows: bool = True, color: str | None = None
                    ) -> None:
    """Plan view (East right, North up): realised path, reference, goal, wind arrows."""
    ds = res.data
    if reference and len(res.nominal):
        ax.plot(res.nominal[:, 2], res.nominal[:, 1], "k--", lw=1, label="reference (plan)")
    ax.plot(ds.y.values, ds.x.values, lw=1.8, color=color,
            label=label or f"{res.metrics.get('controller', '')} (seed {res.seed})")
    g = res.scenario["goal"]
    ax.add_patch(pyplot().Circle((g["y"], g["x"]), g["radius"], fill=False, color="tab:green"))
    ax.plot(g["y"], g["x"], "g*", ms=10)
    ax.plot(ds.y.values[0], ds.x.values[0], "ko", ms=4)
    if wind_arrows:
        xs, ys = ds.x.values, ds.y.values
        span = max(np.ptp(xs), np.ptp(ys), 10.0)
        for i in np.linspace(0, len(xs) - 1, 7).astype(int):
            to = ds.wind_direction_to.values[i]
            ax.annotate("", xy=(ys[i] + 0.07 * span * np.sin(to), xs[i] + 0.07 * span * np.cos(to)),
                        xytext=(ys[i], xs[i]), arrowprops={"arrowstyle": "->",
                                                             "color": "tab:gray"})
    ax.set_xlabel("East y (m)")
    ax.set_ylabel("North x (m)")
    ax.set_aspect("equal", adjustable="datalim")


def upwind_axes(ax: Axes, runs: Sequence[RunResult], labels: Sequence[str] | None = None
                ) -> None:
    """|apparent wind angle| over time with the low-controllability band shaded."""
    ax.axhspan(0, _LOW, color="tab:red", alpha=0.15,
               label=f"low controllability (< {_LOW:.0f} deg)")
    for i, r in enumerate(runs):
        lab = labels[i] if labels else r.metrics.get("controller", "")
        aw = np.abs(np.rad2deg(r.data.aw_angle.values))
        ax.plot(r.data.time.values, aw, lw=1.5,
                label=f"{lab}: {r.metrics['time_low_controllability']:.1f} s in zone")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("|apparent wind angle| (deg)")
    ax.set_ylim(0, 180)
    ax.legend(fontsize=8)


def plot_run(res: RunResult, folder: str | Path | None = None,
             stem: str | None = None) -> dict[str, Figure]:
    """The four figures of a run: trajectory, inputs, upwind angle, margins."""
    plt = pyplot()
    figs: dict[str, Figure] = {}
    ds = res.data
    t = ds.time.values

    fig, ax = plt.subplots(figsize=(7, 6), constrained_layout=True)
    trajectory_axes(ax, res)
    ax.set_title(f"{res.scenario['name']}: path RMSE {res.metrics['rmse_path']:.2f} m, "
                 f"final distance {res.metrics['final_distance']:.2f} m")
    ax.legend(fontsize=8, loc="best")
    figs["trajectory"] = fig

    fig, axs = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True, constrained_layout=True)
    nm = res.scenario["controller"]["nmpc"]
    rmax = np.rad2deg(nm["delta_r_max"])
    axs[0].step(t, np.rad2deg(ds.delta_r.values), where="post", label="rudder delta_r")
    for b in (-rmax, rmax):
        axs[0].axhline(b, color="k", ls=":", lw=0.8)
    axs[0].set_ylabel("deg")
    axs[0].legend(fontsize=8)
    axs[1].step(t, np.rad2deg(ds.delta_s_bar.values), where="post", color="tab:orange",
                label="sheet delta_s_bar")
    for b in (np.rad2deg(nm["delta_s_bar_min"]), np.rad2deg(nm["delta_s_bar_max"])):
        axs[1].axhline(b, color="k", ls=":", lw=0.8)
    axs[1].set_ylabel("deg")
    axs[1].set_xlabel("t (s)")
    axs[1].legend(fontsize=8)
    axs[0].set_title("inputs (dotted: bounds)")
    figs["inputs"] = fig

    fig, ax = plt.subplots(figsize=(8, 4), constrained_layout=True)
    upwind_axes(ax, [res])
    ax.set_title("upwind angle")
    figs["upwind"] = fig

    fig, axs = plt.subplots(4, 1, figsize=(8, 8), sharex=True, constrained_layout=True)
    units = {"sway": "m/s", "yaw_rate": "rad/s", "roll": "m/s", "surge": "N"}
    for ax, name in zip(axs, ("sway", "yaw_rate", "roll", "surge"), strict=True):
        g = ds[f"margin_{name}"].values
        ax.plot(t, g, lw=1.2)
        ax.axhline(0, color="k", lw=0.8)
        ax.fill_between(t, g, 0, where=g < 0, color="tab:red", alpha=0.3)
        ax.set_ylabel(f"{name} ({units[name]})")
    axs[-1].set_xlabel("t (s)")
    axs[0].set_title("controllability margins along the run (red: violated)")
    figs["margins"] = fig

    if folder is not None:
        stem = stem or f"{res.scenario['name']}_seed{res.seed}"
        for k, f in figs.items():
            save_figure(f, Path(folder) / f"{stem}_{k}")
        for f in figs.values():
            plt.close(f)
    return figs


def plot_comparison(runs: Sequence[RunResult], labels: Sequence[str],
                    path: str | Path | None = None) -> Figure:
    """The paper's comparison figure: (a) trajectories, (b) controllability comparison."""
    plt = pyplot()
    fig, axs = plt.subplots(1, 2, figsize=(13, 5.5), constrained_layout=True)
    for i, (r, lab) in enumerate(zip(runs, labels, strict=True)):
        trajectory_axes(axs[0], r, label=f"{lab}: final distance "
                        f"{r.metrics['final_distance']:.2f} m", reference=i == 0,
                        wind_arrows=i == 0)
    axs[0].legend(fontsize=8)
    axs[0].set_title("(a) trajectory comparison")
    upwind_axes(axs[1], runs, labels)
    axs[1].set_title("(b) controllability comparison")
    if path is not None:
        save_figure(fig, path)
    return fig
