"""Every subpackage names its public API in ``__all__`` and each name is reachable from it."""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import subprocess
import sys

import pytest

import sailnav

SUBPACKAGES = sorted(m.name for m in pkgutil.iter_modules(sailnav.__path__) if m.ispkg)


def test_the_subpackages():
    assert {"analysis", "control", "data", "io", "loop", "model", "planner", "sensing", "sim",
            "study", "viz", "wind"} <= set(SUBPACKAGES)


@pytest.mark.parametrize("name", SUBPACKAGES)
def test_every_exported_name_is_reachable_and_is_its_modules(name):
    pkg = importlib.import_module(f"sailnav.{name}")
    exported = getattr(pkg, "__all__", None)
    assert exported, f"sailnav.{name} has no __all__"
    assert len(set(exported)) == len(exported)
    for m in pkgutil.iter_modules(pkg.__path__):  # every module imported: no name shadowed
        importlib.import_module(f"sailnav.{name}.{m.name}")
    for n in exported:
        obj = getattr(pkg, n)
        assert not inspect.ismodule(obj), f"sailnav.{name}.{n} is a module, not the export"
        assert n in dir(pkg)
        home = getattr(obj, "__module__", None)
        if home and home.startswith(f"sailnav.{name}."):
            assert getattr(importlib.import_module(home), n, obj) is obj
    with pytest.raises(AttributeError):
        pkg.no_such_name  # noqa: B018


def test_the_readme_entry_points_are_reachable():
    from sailnav.control import NMPC, LOSController, LOSSettings
    from sailnav.control.los import LOSSettings as home
    from sailnav.model import ModelOptions, Polar, YachtModel, compute_polar, load_boat, trim
    from sailnav.sim import Plant, SimResult
    from sailnav.study import StudyResult, load_scenario, load_study, report_page, run
    assert LOSSettings is home
    assert all(callable(x) for x in (NMPC, LOSController, ModelOptions, Polar, YachtModel,
                                     compute_polar, load_boat, trim, Plant, SimResult,
                                     StudyResult, load_scenario, load_study, report_page, run))


def test_importing_a_subpackage_stays_light():
    code = ("import sys, sailnav.model, sailnav.control, sailnav.study, sailnav.sim, "
            "sailnav.viz; print(sorted(m for m in ('casadi', 'matplotlib', 'xarray') "
            "if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == "[]", out
