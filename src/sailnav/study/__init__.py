"""Scenarios, closed-loop runs and Monte Carlo studies."""

from __future__ import annotations

from sailnav._exports import lazy_exports

__all__ = [
    "ControllerSpec",
    "DaskPool",
    "LocalPool",
    "PAPER_CASES",
    "RunResult",
    "Scenario",
    "SerialPool",
    "Study",
    "StudyResult",
    "StudySpec",
    "check_seed",
    "copy_shipped",
    "demo",
    "gather",
    "html_report",
    "load_scenario",
    "load_study",
    "report_page",
    "reproduce",
    "resolve_files",
    "run",
    "run_one",
    "run_study",
    "scenario_path",
    "shipped_table",
    "study_main",
    "study_path",
    "write_report",
]

# Each public name and the module that defines it, imported on first use: ``import sailnav.study``
# stays cheap and free of import cycles between the subpackages.
_EXPORTS = {
    "check_seed": "closedloop",
    "ControllerSpec": "scenario",
    "copy_shipped": "commands",
    "DaskPool": "executors",
    "demo": "commands",
    "gather": "study",
    "html_report": "report",
    "load_scenario": "scenario",
    "load_study": "spec",
    "LocalPool": "executors",
    "PAPER_CASES": "commands",
    "report_page": "report",
    "reproduce": "commands",
    "resolve_files": "scenario",
    "run": "closedloop",
    "run_one": "commands",
    "run_study": "study",
    "RunResult": "result",
    "Scenario": "scenario",
    "scenario_path": "commands",
    "SerialPool": "executors",
    "shipped_table": "commands",
    "Study": "spec",
    "study_main": "cli",
    "study_path": "commands",
    "StudyResult": "study",
    "StudySpec": "spec",
    "write_report": "report",
}


__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, __all__)
