"""Figures of a plant simulation (reads a :class:`~sailnav.sim.result.SimResult` only)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from sailnav.viz._mpl import pyplot

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from sailnav.sim.result import SimResult

__all__ = ["figure_bytes", "plot_simulation", "save_figure"]

_SAVE = {"png": {"dpi": 130, "bbox_inches": "tight"}, "svg": {"bbox_inches": "tight"}}
"""How every figure file is written, by format."""


def figure_bytes(fig: Figure, fmt: str) -> bytes:
    """``fig`` as the bytes of a ``"png"`` or ``"svg"`` file, as :func:`save_figure` writes it."""
    import io

    buf = io.BytesIO()
    fig.savefig(buf, format=fmt, **_SAVE[fmt])
    return buf.getvalue()


def save_figure(fig: Figure, path: str | Path, vector: bool = True) -> None:
    """Save ``fig`` as PNG (and as SVG next to it when ``vector``), atomically."""
    from sailnav.io import atomic_path

    path = Path(path)
    for fmt in ("png", "svg") if vector else ("png",):
        with atomic_path(path.with_suffix(f".{fmt}")) as tmp:
            fig.savefig(tmp, format=fmt, **_SAVE[fmt])


def plot_simulation(res: SimResult, path: str | Path | None = None) -> Figure:
    """Plan view (East right, North up), heel and heading, speeds, and inputs with bounds."""
    plt = pyplot()

    fig, axs = plt.subplots(2, 2, figsize=(11, 8), constrained_layout=True)
    t, x = res.t, res.x
    ax = axs[0, 0]
    ax.plot(x[:, 1], x[:, 0], "-", lw=1.5, label="path")
    ax.plot(x[0, 1], x[0, 0], "go", label="start")
    ax.plot(x[-1, 1], x[-1, 0], "rs", label=f"end ({res.status})")
    k = np.linspace(0, len(t) - 1, 6).astype(int)
    span = max(np.ptp(x[:, 0]), np.ptp(x[:, 1]), 1.0)
    for i in k:
        to = res.wind[i, 1]
        ax.annotate("", xy=(x[i, 1] + 0.08 * span * np.sin(to), x[i, 0] + 0.08 * span * np.cos(to)),
                    xytext=(x[i, 1], x[i, 0]),
                    arrowprops={"arrowstyle": "->", "color": "tab:gray"})
    ax.set_xlabel("East y (m)")
    ax.set_ylabel("North x (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title("trajectory (grey: wind, blowing to)")
    ax.legend(loc="best", fontsize=8)

    ax = axs[0, 1]
    ax.plot(t, np.rad2deg(x[:, 2]), label="heel phi")
    ax.plot(t, np.rad2deg(np.unwrap(x[:, 3])), label="heading psi")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("deg")
    ax.legend(fontsize=8)
    ax.set_title("attitude")

    ax = axs[1, 0]
    for i, n in ((4, "u"), (5, "v")):
        ax.plot(t, x[:, i], label=n)
    ax.plot(t, np.rad2deg(x[:, 7]), label="r (deg/s)")
    ax.set_xlabel("t (s)")
    ax.legend(fontsize=8)
    ax.set_title("body velocities (m/s)")

    ax = axs[1, 1]
    if len(res.u):
        tu = t[: len(res.u)]
        ax.step(tu, np.rad2deg(res.u[:, 0]), where="post", label="rudder delta_r")
        ax.step(tu, np.rad2deg(res.u[:, 1]), where="post", label="sheet delta_s_bar")
    ax.axhline(60, color="k", ls=":", lw=0.8)
    ax.axhline(-60, color="k", ls=":", lw=0.8)
    ax.axhline(90, color="tab:orange", ls=":", lw=0.8)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("deg")
    ax.legend(fontsize=8)
    ax.set_title("inputs (dotted: bounds)")
    if path is not None:
        save_figure(fig, path)
    return fig
