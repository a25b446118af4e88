"""Figures of Monte Carlo studies (read :class:`~sailnav.study.study.StudyResult` only).

Per scenario: ECDFs of the final distance to the goal and of the arrival time, box plots of
the path RMSE and of the time in the low-controllability zone, and a fan of the realised
trajectories of every controller.
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from sailnav.viz._mpl import pyplot
from sailnav.viz.sim_plots import figure_bytes, save_figure

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from sailnav.study.study import StudyResult

__all__ = ["SCENARIO_FIGURES", "ecdf_axes", "plot_arrival_heatmap", "plot_boxes",
           "plot_cell_heatmap", "plot_ecdf", "plot_fan", "plot_study", "scenario_figure_files",
           "write_figure_files"]


def _colors(n: int) -> list:
    cmap = pyplot().get_cmap("tab10")
    return [cmap(i % 10) for i in range(n)]


def ecdf_axes(ax: Axes, values: np.ndarray, n_total: int | None = None, **kw: object) -> None:
    """Empirical CDF of the finite ``values``, normalised by ``n_total`` (default: their count).

    With ``n_total`` larger than the finite count (runs that never arrived), the curve
    plateaus below 1 at the fraction that has a value.
    """
    v = np.sort(np.asarray(values, dtype=float)[np.isfinite(values)])
    n = n_total if n_total is not None else len(v)
    if not len(v) or not n:
        ax.plot([], [], **kw)
        return
    y = np.arange(1, len(v) + 1) / n
    ax.step(np.concatenate([[v[0]], v]), np.concatenate([[0.0], y]), where="post", **kw)


def _goal(res: StudyResult, scenario: str) -> dict:
    for c in res.study["cells"]:
        if c["scenario"] == scenario:
            return c["resolved"]["goal"]
    raise KeyError(scenario)


def plot_ecdf(res: StudyResult, scenario: str, path: str | Path | None = None) -> Figure:
    """ECDFs of the final distance to the goal and of the arrival time, per controller."""
    plt = pyplot()
    fig, axs = plt.subplots(1, 2, figsize=(11, 4.2), constrained_layout=True)
    radius = _goal(res, scenario)["radius"]
    any_arrival = False
    for c, col in zip(res.controllers, _colors(len(res.controllers)), strict=True):
        fd = res.metric(scenario, c, "final_distance")
        arr = res.metric(scenario, c, "arrival_time")
        n = len(fd)
        ecdf_axes(axs[0], fd, label=f"{c} (median {np.nanmedian(fd):.1f} m)" if np.isfinite(
            fd).any() else c, color=col)
        n_arr = int(np.isfinite(arr).sum())
        ecdf_axes(axs[1], arr, n_total=n, label=f"{c} ({n_arr}/{n} arrived)", color=col)
        any_arrival = any_arrival or n_arr > 0
    axs[0].axvline(radius, color="tab:green", ls=":", lw=1, label="goal radius")
    axs[0].set_xlabel("final distance to the goal (m)")
    axs[1].set_xlabel("arrival time (s)")
    duration = max(c["resolved"]["duration"] for c in res.study["cells"]
                   if c["scenario"] == scenario)
    axs[1].set_xlim(0, duration)
    if not any_arrival:
        axs[1].text(0.5, 0.5, "no run reached the goal radius", ha="center",
                    transform=axs[1].transAxes, color="0.4")
    for ax in axs:
        ax.set_ylabel("fraction of runs")
        ax.set_ylim(0, 1.02)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(f"{scenario}: empirical CDFs over seeds")
    if path is not None:
        save_figure(fig, path)
    return fig


def plot_boxes(res: StudyResult, scenario: str, path: str | Path | None = None) -> Figure:
    """Box plots of the path RMSE and of the time with |AWA| < 30 deg, per controller."""
    plt = pyplot()
    fig, axs = plt.subplots(1, 2, figsize=(10, 4.2), constrained_layout=True)
    labels = res.controllers
    for ax, (m, ylabel) in zip(axs, (("rmse_path", "path RMSE (m)"),
                                     ("time_low_controllability",
                                      "time with |AWA| < 30 deg (s)")), strict=True):
        data = [v[np.isfinite(v)] for v in (res.metric(scenario, c, m) for c in labels)]
        ax.boxplot(data, tick_labels=labels, showfliers=True)
        for i, v in enumerate(data):
            jitter = np.random.default_rng(i).uniform(-0.12, 0.12, len(v))
            ax.plot(np.full(len(v), i + 1.0) + jitter, v, ".", ms=3, alpha=0.35, color="k")
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3, axis="y")
    fig.suptitle(f"{scenario}: distribution over seeds")
    if path is not None:
        save_figure(fig, path)
    return fig


def plot_fan(res: StudyResult, scenario: str, path: str | Path | None = None,
             max_runs: int = 200) -> Figure:
    """Plan view (East right, North up) of every realised path, one panel per controller."""
    plt = pyplot()
    labels = res.controllers
    fig, axs = plt.subplots(1, len(labels), figsize=(4.6 * len(labels), 4.8),
                            constrained_layout=True, squeeze=False)
    g = _goal(res, scenario)
    keep = json.loads(res.ensemble.attrs["trajectories"])
    east, north = [g["y"] - g["radius"], g["y"] + g["radius"]], \
        [g["x"] - g["radius"], g["x"] + g["radius"]]
    for ax, c, col in zip(axs[0], labels, _colors(len(labels)), strict=True):
        sub = res.select(scenario, c)
        if "x" in keep and "y" in keep:
            xs, ys = sub.x.values[:max_runs], sub.y.values[:max_runs]
            alpha = float(np.clip(8.0 / max(len(xs), 1), 0.05, 0.8))
            for x, y in zip(xs, ys, strict=True):
                ax.plot(y, x, color=col, lw=0.8, alpha=alpha)
            if len(xs) and np.isfinite(xs).any():
                # Columns after every run has stopped are all NaN: their median is NaN
                # (not drawn), which numpy warns about.
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", RuntimeWarning)
                    ax.plot(np.nanmedian(ys, axis=0), np.nanmedian(xs, axis=0), color="k",
                            lw=1.2, ls="--", label="pointwise median")
                east += [np.nanmin(ys), np.nanmax(ys)]
                north += [np.nanmin(xs), np.nanmax(xs)]
                if "final_x" in sub and "final_y" in sub:
                    ax.plot(sub.final_y.values, sub.final_x.values, ".", color=col, ms=3)
        ax.add_patch(plt.Circle((g["y"], g["x"]), g["radius"], fill=False, color="tab:green"))
        ax.plot(g["y"], g["x"], "g*", ms=10)
        ax.set_title(f"{c} ({sub.sizes['run']} runs)")
        ax.set_xlabel("East y (m)")
        ax.grid(alpha=0.3)
    # The same square window on every panel, equal scales.
    cx, cy = (min(east) + max(east)) / 2, (min(north) + max(north)) / 2
    half = 0.55 * max(max(east) - min(east), max(north) - min(north), 10.0)
    for ax in axs[0]:
        ax.set_xlim(cx - half, cx + half)
        ax.set_ylim(cy - half, cy + half)
        ax.set_aspect("equal", adjustable="box")
    axs[0][0].set_ylabel("North x (m)")
    if axs[0][0].get_legend_handles_labels()[0]:  # no median line where no run has a path
        axs[0][0].legend(fontsize=8, loc="best")
    fig.suptitle(f"{scenario}: realised trajectories over seeds")
    if path is not None:
        save_figure(fig, path)
    return fig


SCENARIO_FIGURES = {"ecdf": plot_ecdf, "boxes": plot_boxes, "fan": plot_fan}
"""The figures drawn per scenario of a study, by the file name's suffix."""


def plot_study(res: StudyResult, folder: str | Path | None = None
               ) -> dict[str, Figure | Path]:
    """Every study figure: ``<scenario>_{ecdf,boxes,fan}``.

    Without ``folder`` the figures are returned (open). With ``folder`` each one is saved
    there (PNG and SVG, :func:`scenario_figure_files`) and closed as soon as it is drawn,
    and the PNG paths are returned: a matrix study draws 3 figures per cell, and holding
    them all open took the driver to 1.1 GB.
    """
    out: dict[str, Figure | Path] = {}
    for s in res.scenarios:
        if folder is not None:
            out.update({p.stem: p for p in write_figure_files(folder,
                                                              scenario_figure_files(res, s))})
            continue
        for kind, draw in SCENARIO_FIGURES.items():
            out[f"{s}_{kind}"] = draw(res, s)
    return out


def write_figure_files(folder: str | Path, files: dict[str, bytes]) -> list[Path]:
    """Write figure files (name -> contents) into ``folder`` atomically; the PNG paths."""
    from sailnav.io import atomic_path

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for name, data in files.items():
        path = folder / name
        with atomic_path(path) as tmp:
            Path(tmp).write_bytes(data)
        if path.suffix == ".png":
            written.append(path)
    return written


def scenario_figure_files(res: StudyResult, scenario: str) -> dict[str, bytes]:
    """The files of one scenario's figures, ``{"<scenario>_<kind>.png": bytes, ...}``.

    The same figures and files as :func:`plot_study` writes (PNG and SVG), drawn and closed
    one at a time; for drawing a study's scenarios in worker processes, which need not see
    the study's folder.
    """
    plt = pyplot()
    files: dict[str, bytes] = {}
    for kind, draw in SCENARIO_FIGURES.items():
        fig = draw(res, scenario)
        try:
            for fmt in ("png", "svg"):
                files[f"{scenario}_{kind}.{fmt}"] = figure_bytes(fig, fmt)
        finally:
            plt.close(fig)
    return files


def plot_cell_heatmap(cells: Any, controllers: list[str], column: str, label: str,
                      path: str | Path | None = None, fmt: str = "{:.2f}",
                      vmin: float | None = None, vmax: float | None = None,
                      cmap: str = "viridis") -> Figure:
    """A heat map of one column of a report's cell table: cells (rows) x controllers.

    ``cells`` is :func:`sailnav.study.report.cell_table`'s DataFrame; each square is
    annotated with its value (``fmt``), blank where it is NaN.
    """
    plt = pyplot()
    names = list(dict.fromkeys(cells.cell))
    grid = np.full((len(names), len(controllers)), np.nan)
    for r in cells.itertuples():
        if r.controller in controllers:
            grid[names.index(r.cell), controllers.index(r.controller)] = getattr(r, column)
    fig, ax = plt.subplots(figsize=(2.0 + 1.3 * len(controllers), 1.2 + 0.26 * len(names)))
    im = ax.imshow(np.ma.masked_invalid(grid), aspect="auto", cmap=cmap, vmin=vmin,
                   vmax=vmax)
    ax.set_xticks(range(len(controllers)), controllers)
    ax.set_yticks(range(len(names)), names, fontsize=7)
    ax.xaxis.tick_top()
    for i in range(len(names)):
        for j in range(len(controllers)):
            if np.isfinite(grid[i, j]):
                r, g, b, _ = im.cmap(im.norm(grid[i, j]))
                dark = 0.299 * r + 0.587 * g + 0.114 * b < 0.5
                ax.text(j, i, fmt.format(grid[i, j]), ha="center", va="center", fontsize=7,
                        color="white" if dark else "black")
    fig.colorbar(im, ax=ax, label=label, shrink=0.6)
    fig.tight_layout()
    if path is not None:
        save_figure(fig, path)
    return fig


def plot_arrival_heatmap(cells: Any, controllers: list[str],
                         path: str | Path | None = None) -> Figure:
    """Arrival rate (0 to 1) per cell (rows) and controller (columns), annotated."""
    return plot_cell_heatmap(cells, controllers, "arrival_rate", "arrival rate", path,
                             fmt="{:.2f}", vmin=0.0, vmax=1.0, cmap="RdYlGn")
