"""The installable package: shipped files found by name, the wheel's contents, a fresh install."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

from sailnav import data
from sailnav.cli import main
from sailnav.errors import ConfigError
from sailnav.study.commands import PAPER_CASES, copy_shipped, scenario_path, study_path
from sailnav.study.scenario import load_scenario
from sailnav.study.spec import load_study

REPO = Path(__file__).resolve().parents[1]
PACKAGE = REPO / "src" / "sailnav"
SCENARIOS = ("comparison", "comparison_veer", "side_wind_deterministic",
             "side_wind_deterministic_waves", "side_wind_stochastic",
             "side_wind_stochastic_waves", "tacking_deterministic",
             "tacking_deterministic_waves", "tacking_stochastic", "tacking_stochastic_waves",
             "triangle", "windward_leeward")
STUDIES = ("comparison_200", "comparison_winds", "multistage", "robustness", "tack_decision")


# ------------------------------------------------------------------ shipped files by name
def test_shipped_files_live_in_the_package():
    assert data.folder("scenarios") == PACKAGE / "data" / "scenarios"
    assert data.names("scenarios") == sorted(SCENARIOS)
    assert data.names("studies") == sorted(STUDIES)
    assert set(PAPER_CASES) <= set(SCENARIOS)
    with pytest.raises(ValueError, match="kind"):
        data.folder("boats")


def test_names_and_paths_resolve_to_files(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # nowhere near the checkout
    want = PACKAGE / "data" / "scenarios" / "tacking_deterministic.toml"
    assert scenario_path("tacking_deterministic") == want
    assert scenario_path("tacking_deterministic.toml") == want
    assert scenario_path("scenarios/tacking_deterministic.toml") == want  # the old layout
    assert study_path("comparison_200") == PACKAGE / "data" / "studies" / "comparison_200.toml"
    assert study_path("studies/robustness.toml").name == "robustness.toml"
    # a file in the working directory wins over a shipped name
    own = tmp_path / "comparison.toml"
    own.write_text("x = 1\n")
    assert scenario_path("comparison.toml") == Path("comparison.toml")
    # anything else is left for the loader to report
    for value in ("nope", "other/tacking_deterministic.toml", "../comparison", ""):
        assert scenario_path(value) == Path(value)
    with pytest.raises(ConfigError, match="nope"):
        load_scenario(scenario_path("nope.toml"))


def test_shipped_studies_find_their_scenarios_and_boats(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for name in STUDIES:
        st = load_study(study_path(name))
        for cell in st.cells:
            src = Path(cell.scenario.source).resolve()
            assert src.parent == PACKAGE / "data" / "scenarios", src
    for name in SCENARIOS:
        assert load_scenario(scenario_path(name)).boat == "xiao_jouffroy_12m"


def test_scenarios_command_lists_every_shipped_file(capsys):
    assert main(["scenarios"]) == 0
    out = capsys.readouterr().out
    for name in (*SCENARIOS, *STUDIES):
        assert f"  {name} " in out, name
    assert "Goal dead upwind, constant 4 m/s wind" in out  # tacking_deterministic's text
    assert main(["scenarios", "list", "extra"]) == 2


def test_scenarios_copy_writes_an_editable_copy(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["scenarios", "copy", "tacking_deterministic"]) == 0
    copy = tmp_path / "tacking_deterministic.toml"
    assert copy.read_text() == scenario_path("tacking_deterministic").read_text()
    assert load_scenario(copy).name == "tacking_deterministic"
    # never replaced without --overwrite (exit 4), then replaced
    copy.write_text("# edited\n")
    assert main(["scenarios", "copy", "tacking_deterministic"]) == 4
    assert copy.read_text() == "# edited\n"
    assert main(["scenarios", "copy", "tacking_deterministic", "--overwrite"]) == 0
    assert copy.read_text().startswith("# ")
    (tmp_path / "mine").mkdir()
    assert copy_shipped("triangle", tmp_path / "mine") == [tmp_path / "mine" / "triangle.toml"]
    # a study comes with the scenarios it names, in the shipped layout: it loads as it is
    written = copy_shipped("comparison_winds", tmp_path / "cw")
    assert tmp_path / "cw" / "studies" / "comparison_winds.toml" in written
    st = load_study(tmp_path / "cw" / "studies" / "comparison_winds.toml")
    assert {Path(c.scenario.source).resolve().parent for c in st.cells} == {
        (tmp_path / "cw" / "scenarios").resolve()}
    capsys.readouterr()
    assert main(["scenarios", "copy", "nope"]) == 2
    assert "not a shipped scenario or study" in capsys.readouterr().err
    assert main(["scenarios", "copy"]) == 2


def test_study_command_takes_a_shipped_name(tmp_path, monkeypatch, capsys):
    from sailnav.study.cli import study_main

    monkeypatch.chdir(tmp_path)
    # --seeds 0 is refused after the name resolved (the flags are checked first): use a bad
    # --out instead, which is reported only once the study loaded
    (tmp_path / "file").write_text("")
    rc = study_main(["comparison_200", "--out", str(tmp_path / "file"), "--no-progress"])
    err = capsys.readouterr().err
    assert rc == 4 and "file" in err and "not a file" not in err
    assert study_main(["no_such_study", "--no-progress"]) == 2


# ------------------------------------------------------------------ the wheel
def _build_wheel(dest: Path) -> Path:
    """Build the wheel from a copy of the sources (the checkout is left untouched)."""
    src = dest / "src-copy"
    shutil.copytree(REPO / "src", src / "src",
                    ignore=shutil.ignore_patterns("__pycache__", "*.egg-info"))
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(REPO / name, src / name)
    subprocess.run([sys.executable, "-m", "pip", "wheel", str(src), "--no-deps",
                    "--no-build-isolation", "--disable-pip-version-check", "-q", "-w",
                    str(dest)], check=True, capture_output=True, text=True, timeout=300)
    (wheel,) = dest.glob("sailnav-*.whl")
    return wheel


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    return _build_wheel(tmp_path_factory.mktemp("wheel"))


def test_wheel_holds_the_data_files(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    want = {f"sailnav/data/scenarios/{n}.toml" for n in SCENARIOS}
    want |= {f"sailnav/data/studies/{n}.toml" for n in STUDIES}
    want |= {"sailnav/model/data/xiao_jouffroy_12m.toml",
             "sailnav/model/data/sun_odyssey_40_8kn.pol"}
    assert want <= names, sorted(want - names)
    # the entry point is declared
    ep = next(n for n in names if n.endswith("entry_points.txt"))
    assert "sailnav = sailnav.cli:main" in zipfile.ZipFile(wheel).read(ep).decode()
    # no test or checkout file in the wheel
    assert not any(n.startswith(("tests/", "scenarios/", "studies/")) for n in names)


def _venv_with(wheel: Path, root: Path) -> Path:
    """A fresh venv seeing the test environment's dependencies, with only the wheel added.

    ``--system-site-packages`` of a venv made from a venv sees the base interpreter's
    packages, not the running environment's: a ``.pth`` file adds the running environment's
    site-packages after the new venv's own (its ``.pth`` files, among them an editable
    install of the checkout, are not processed), so ``sailnav`` comes from the wheel.
    """
    env = root / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--system-site-packages", "--without-pip",
                    str(env)], check=True, capture_output=True, timeout=300)
    py = env / "bin" / "python"
    own = subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()"
                          "['purelib'])"], check=True, capture_output=True, text=True,
                         env=_clean_env()).stdout.strip()
    shared = dict.fromkeys(sysconfig.get_paths()[k] for k in ("purelib", "platlib"))
    Path(own, "_sailnav_test_dependencies.pth").write_text("\n".join(shared) + "\n")
    subprocess.run([sys.executable, "-m", "pip", "--python", str(py), "install", "--no-deps",
                    "--no-index", "--disable-pip-version-check", "-q", str(wheel)],
                   check=True, capture_output=True, text=True, timeout=300)
    return env


def _clean_env() -> dict[str, str]:
    """No PYTHONPATH and no editable checkout: only the installed wheel provides sailnav."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "SAILNAV_DEBUG")}
    env["MPLBACKEND"] = "Agg"
    return env


def _installed(env: Path, cwd: Path, *args: str, timeout: float = 600
               ) -> subprocess.CompletedProcess:
    return subprocess.run([str(env / "bin" / "sailnav"), *args], cwd=cwd, env=_clean_env(),
                          capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope="module")
def installed(wheel, tmp_path_factory) -> Path:
    return _venv_with(wheel, tmp_path_factory.mktemp("install"))


def test_installed_wheel_finds_its_files_from_any_folder(installed, tmp_path):
    py = installed / "bin" / "python"
    where = subprocess.run([str(py), "-c", "import sailnav.data as d; print(d.folder("
                            "'scenarios'))"], cwd=tmp_path, env=_clean_env(),
                           capture_output=True, text=True, check=True).stdout.strip()
    assert Path(where).is_relative_to(installed), where  # not the checkout's
    res = _installed(installed, tmp_path, "scenarios")
    assert res.returncode == 0, res.stderr
    assert "tacking_deterministic" in res.stdout and "robustness" in res.stdout
    res = _installed(installed, tmp_path, "scenarios", "copy", "comparison")
    assert res.returncode == 0 and (tmp_path / "comparison.toml").is_file(), res.stderr


@pytest.mark.slow
def test_installed_wheel_runs_a_shipped_scenario_and_the_demo(installed, tmp_path):
    res = _installed(installed, tmp_path, "run", "side_wind_deterministic", "--controller",
                     "los", "--quiet", "--out", "run")
    assert res.returncode == 0, res.stdout + res.stderr
    assert any((tmp_path / "run").glob("*.json"))
    res = _installed(installed, tmp_path, "demo", "--quiet", "--out", "demo", timeout=1800)
    assert res.returncode in (0, 1), res.stdout + res.stderr
    assert "aware" in res.stdout and "baseline" in res.stdout
    assert (tmp_path / "demo" / "comparison.png").is_file()
