"""Figures of runs, plans, margins and studies."""

from __future__ import annotations

from sailnav._exports import lazy_exports

__all__ = [
    "animate_run",
    "ecdf_axes",
    "plot_arrival",
    "plot_arrival_heatmap",
    "plot_boxes",
    "plot_cell_heatmap",
    "plot_comparison",
    "plot_ecdf",
    "plot_fan",
    "plot_margins",
    "plot_plan",
    "plot_polar",
    "plot_reference",
    "plot_run",
    "plot_simulation",
    "plot_study",
    "plot_switch",
    "plot_value",
    "save_figure",
    "trajectory_axes",
    "upwind_axes",
    "wind_plane",
]

# Each public name and the module that defines it, imported on first use: ``import sailnav.viz``
# stays cheap and free of import cycles between the subpackages.
_EXPORTS = {
    "animate_run": "animation",
    "ecdf_axes": "study_plots",
    "plot_arrival": "planner_plots",
    "plot_arrival_heatmap": "study_plots",
    "plot_boxes": "study_plots",
    "plot_cell_heatmap": "study_plots",
    "plot_comparison": "run_plots",
    "plot_ecdf": "study_plots",
    "plot_fan": "study_plots",
    "plot_margins": "margins_plots",
    "plot_plan": "planner_plots",
    "plot_polar": "polar_plots",
    "plot_reference": "planner_plots",
    "plot_run": "run_plots",
    "plot_simulation": "sim_plots",
    "plot_study": "study_plots",
    "plot_switch": "planner_plots",
    "plot_value": "planner_plots",
    "save_figure": "sim_plots",
    "trajectory_axes": "run_plots",
    "upwind_axes": "run_plots",
    "wind_plane": "planner_plots",
}


__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, __all__)
