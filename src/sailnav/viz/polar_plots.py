"""Figures of a speed polar."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from sailnav.viz._mpl import pyplot
from sailnav.viz.sim_plots import save_figure

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from sailnav.model.polar import Polar

__all__ = ["plot_polar"]


def plot_polar(polar: Polar, path: str | Path | None = None) -> Figure:
    """Polar diagram (speed over TWA, both tacks mirrored) and, if known, heel and leeway."""
    plt = pyplot()

    has_heel = polar.heel_deg is not None
    fig = plt.figure(figsize=(11 if has_heel else 6, 5.5), constrained_layout=True)
    ax = fig.add_subplot(1, 2 if has_heel else 1, 1, projection="polar")
    ax.set_theta_zero_location("N")
    ax.set_theta_direction(-1)
    th = np.deg2rad(polar.twa_deg)
    for j, w in enumerate(polar.tws):
        line, = ax.plot(th, polar.speed[:, j], label=f"TWS {w:.1f} m/s")
        ax.plot(-th, polar.speed[:, j], color=line.get_color(), lw=0.8, ls="--")
    ax.set_title("boat speed (m/s) over true wind angle")
    ax.legend(loc="lower left", fontsize=8)
    if has_heel:
        ax2 = fig.add_subplot(1, 2, 2)
        for j, w in enumerate(polar.tws):
            ok = polar.speed[:, j] > 0
            ax2.plot(polar.twa_deg[ok], polar.heel_deg[ok, j], label=f"heel, TWS {w:.1f}")
            ax2.plot(polar.twa_deg[ok], polar.leeway_deg[ok, j], ls="--",
                     label=f"leeway, TWS {w:.1f}")
        ax2.set_xlabel("true wind angle (deg)")
        ax2.set_ylabel("deg")
        ax2.legend(fontsize=8)
        ax2.set_title("steady heel and leeway")
    if path is not None:
        save_figure(fig, path)
    return fig
