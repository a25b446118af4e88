"""Figures of the controllability margins along a trajectory.

Reads a :class:`~sailnav.analysis.monitor.MarginTrace` only.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from sailnav.viz._mpl import pyplot

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from sailnav.analysis.monitor import MarginTrace

__all__ = ["plot_margins"]

_LABELS = {
    "sway": r"sway $g_v$",
    "yaw_rate": r"yaw rate $g_r$",
    "roll": r"roll $u(\cos\phi+1)-p$",
    "surge": r"surge $\tau_x - F_{rh}$ (N)",
}


def _shade(ax: object, t: np.ndarray, mask: np.ndarray, color: str, label: str | None) -> None:
    """Shade the time intervals where ``mask`` holds."""
    if not mask.any():
        return
    edges = np.diff(np.concatenate([[0], mask.astype(int), [0]]))
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
    for i, (a, b) in enumerate(zip(starts, stops, strict=True)):
        hi = t[min(b + 1, t.size - 1)]
        ax.axvspan(t[a], hi, color=color, alpha=0.2, lw=0, label=label if i == 0 else None)


def plot_margins(trace: MarginTrace, families: Sequence[str] | None = None, *,
                 show_kx: bool = True, path: str | Path | None = None) -> Figure:
    """Margins over time, one panel per family, negative stretches shaded.

    Parameters
    ----------
    trace
        The monitored margins.
    families
        Families to draw (default: all four).
    show_kx
        Add a panel with ``k_x = kappa(tau_x - F_rh)`` and the apparent wind angle.
    path
        Save the figure there (PNG and SVG, atomically) when given.

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    plt = pyplot()

    from sailnav.analysis.margins import FAMILIES

    fams = list(FAMILIES if families is None else families)
    n = len(fams) + (1 if show_kx else 0)
    fig, axs = plt.subplots(n, 1, figsize=(9, 1.9 * n + 0.6), sharex=True,
                            constrained_layout=True, squeeze=False)
    axs = axs[:, 0]
    t = trace.time
    viol = trace.violated
    for ax, fam in zip(axs, fams, strict=False):
        g = trace.margin(fam)
        ax.plot(t, g, lw=1.3, color="tab:blue")
        ax.axhline(0.0, color="k", lw=0.8)
        _shade(ax, t, viol[fam], "tab:red", "violated")
        ax.set_ylabel(_LABELS.get(fam, fam), fontsize=8)
        ax.set_title(f"{fam}: min {trace.min_margin[fam]:.3g}, "
                     f"violated {trace.time_violated[fam]:.2f} s", fontsize=9, loc="left")
    if show_kx:
        ax = axs[-1]
        ds = trace.dataset
        ax.plot(t, ds["k_x"].values, color="tab:green", label=r"$k_x$")
        ax.set_ylim(-0.05, 1.05)
        ax.set_ylabel(r"$k_x$")
        _shade(ax, t, viol["any"], "tab:orange", "any margin < 0")
        ax2 = ax.twinx()
        ax2.plot(t, np.rad2deg(ds["aw_angle"].values), color="tab:gray", lw=0.9,
                 label="apparent wind angle")
        ax2.set_ylabel("AWA (deg)", fontsize=8)
        ax.legend(loc="upper left", fontsize=7)
        ax2.legend(loc="upper right", fontsize=7)
    axs[-1].set_xlabel("t (s)")
    fig.suptitle(f"controllability margins (any violated {trace.time_violated['any']:.2f} s "
                 f"of {trace.duration:.1f} s)", fontsize=10)
    if path is not None:
        from sailnav.viz.sim_plots import save_figure

        save_figure(fig, path)
    return fig
