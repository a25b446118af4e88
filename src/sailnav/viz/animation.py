"""Animation of a closed-loop run: boat, sail, rudder, wind and the predicted horizon."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from sailnav.io import atomic_path
from sailnav.viz._mpl import pyplot

if TYPE_CHECKING:
    from sailnav.study.result import RunResult

__all__ = ["animate_run"]

_HULL = np.array([[6.0, 0.0], [3.0, 1.8], [-5.0, 1.6], [-6.0, 0.9], [-6.0, -0.9],
                  [-5.0, -1.6], [3.0, -1.8], [6.0, 0.0]])  # body frame (x fwd, y stbd), m


def _to_plot(body: np.ndarray, x: float, y: float, psi: float) -> np.ndarray:
    """Body-frame points to plot coordinates (East, North)."""
    c, s = np.cos(psi), np.sin(psi)
    north = x + c * body[:, 0] - s * body[:, 1]
    east = y + s * body[:, 0] + c * body[:, 1]
    return np.column_stack([east, north])


def animate_run(res: RunResult, path: str | Path, fps: int = 10, every: int = 1) -> Path:
    """Write an animation of ``res`` to ``path`` (``.gif``; ``.mp4`` needs ffmpeg).

    Parameters
    ----------
    res
        The run.
    path
        Output file; its suffix picks the writer. Written atomically.
    fps, every
        Frames per second and the step stride between frames.
    """
    plt = pyplot()
    from matplotlib.animation import FFMpegWriter, FuncAnimation, PillowWriter

    from sailnav.viz.run_plots import trajectory_axes

    ds = res.data
    frames = np.arange(0, ds.sizes["time"], max(1, int(every)))
    fig, ax = plt.subplots(figsize=(7, 7), constrained_layout=True)
    trajectory_axes(ax, res, wind_arrows=False)
    hull_patch = plt.Polygon(_HULL, closed=True, color="tab:blue", alpha=0.7)
    ax.add_patch(hull_patch)
    sail, = ax.plot([], [], color="tab:orange", lw=3)
    rudder, = ax.plot([], [], color="k", lw=2.5)
    horizon, = ax.plot([], [], "m.-", lw=1, ms=3, label="predicted horizon")
    span = max(np.ptp(ds.x.values), np.ptp(ds.y.values), 20.0)
    wind_q = ax.annotate("", xy=(0, 0), xytext=(0, 0),
                         arrowprops={"arrowstyle": "->", "color": "tab:gray", "lw": 2})
    label = ax.text(0.02, 0.97, "", transform=ax.transAxes, va="top", fontsize=9)
    ax.legend(fontsize=8, loc="lower right")
    has_pred = "pred_x" in ds

    def draw(k: int) -> tuple:
        x, y, psi = (float(ds[v].values[k]) for v in ("x", "y", "psi"))
        hull_patch.set_xy(_to_plot(_HULL, x, y, psi))
        ds_ang = float(ds.sail_angle.values[k])
        mast = np.array([1.5, 0.0])
        boom = mast + 5.0 * np.array([-np.cos(ds_ang), np.sin(ds_ang)])
        sail.set_data(*_to_plot(np.vstack([mast, boom]), x, y, psi).T)
        dr = float(ds.delta_r.values[k])
        stern = np.array([-6.0, 0.0])
        blade = stern + 1.5 * np.array([-np.cos(dr), -np.sin(dr)])
        rudder.set_data(*_to_plot(np.vstack([stern, blade]), x, y, psi).T)
        if has_pred:
            horizon.set_data(ds.pred_y.values[k], ds.pred_x.values[k])
        to = float(ds.wind_direction_to.values[k])
        x0, y0 = ax.get_ylim()[1] - 0.1 * span, ax.get_xlim()[0] + 0.1 * span
        wind_q.xy = (y0 + 0.12 * span * np.sin(to), x0 + 0.12 * span * np.cos(to))
        wind_q.set_position((y0, x0))
        label.set_text(f"t = {ds.time.values[k]:5.1f} s   heel {np.rad2deg(ds.phi.values[k]):5.1f}"
                       f" deg   AWA {np.rad2deg(ds.aw_angle.values[k]):6.1f} deg")
        return hull_patch, sail, rudder, horizon, wind_q, label

    anim = FuncAnimation(fig, draw, frames=frames, blit=False)
    path = Path(path)
    if path.suffix.lower() == ".mp4" and not FFMpegWriter.isAvailable():
        path = path.with_suffix(".gif")
    writer = FFMpegWriter(fps=fps) if path.suffix.lower() == ".mp4" else PillowWriter(fps=fps)
    with atomic_path(path, keep_suffix=True) as tmp:
        anim.save(str(tmp), writer=writer)
    plt.close(fig)
    return path
