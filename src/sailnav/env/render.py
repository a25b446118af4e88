"""The environment's ``rgb_array`` frames: the run's plan view, drawn by the run figures."""

from __future__ import annotations

from types import SimpleNamespace
from typing import Any

import numpy as np

from sailnav.study.scenario import Scenario

__all__ = ["draw"]


def _column(values: np.ndarray) -> SimpleNamespace:
    return SimpleNamespace(values=np.asarray(values, dtype=float))


def draw(figure: Any, scenario: Scenario, track: list[tuple[float, float, float]],
         nominal: SimpleNamespace, wind0: np.ndarray, dt: float, seed: int
         ) -> tuple[Any, np.ndarray]:
    """Draw the path so far over the plan; the figure (reused) and its RGB pixels.

    The path, the plan, the goal and the wind arrows are those of
    :func:`sailnav.viz.run_plots.trajectory_axes` (it reads the same fields as it reads
    from a :class:`~sailnav.study.result.RunResult`); a mission's waypoints are marked.
    """
    from sailnav.viz._mpl import pyplot
    from sailnav.viz.run_plots import trajectory_axes

    plt = pyplot()
    if figure is None:
        figure = plt.figure(figsize=(4.8, 4.8), dpi=100)
    figure.clf()
    ax = figure.add_subplot(111)
    t, x, y = (np.array(c) for c in zip(*track, strict=True))
    k = np.minimum(np.rint(t / dt).astype(int), len(wind0) - 1)
    run = SimpleNamespace(
        data=SimpleNamespace(x=_column(x), y=_column(y),
                             wind_direction_to=_column(wind0[k, 1])),
        nominal=np.column_stack([nominal.t, nominal.x, nominal.y, nominal.psi,
                                 nominal.speed]),
        scenario=scenario.resolved(), metrics={"controller": "agent"}, seed=seed)
    trajectory_axes(ax, run, label=f"t = {t[-1]:.1f} s (seed {seed})")
    if scenario.mission is not None:
        for g in scenario.legs[:-1]:
            ax.add_patch(plt.Circle((g.y, g.x), g.radius, fill=False, color="tab:olive"))
    ax.legend(fontsize=7, loc="best")
    figure.tight_layout()
    figure.canvas.draw()
    image = np.asarray(figure.canvas.buffer_rgba())[..., :3].copy()
    return figure, image
