"""Studies: the study file, seeds, statistics, records, outputs and failure handling."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from sailnav.errors import ConfigError
from sailnav.study import study as study_mod
from sailnav.study.executors import SerialPool
from sailnav.study.spec import build_study, load_study, run_seeds, validate_study_mapping
from sailnav.study.stats import bootstrap_ci, cell_counts, describe, paired_difference
from sailnav.study.study import StudyResult, execute_run, resample, run_study

DATA = Path(__file__).parent / "data"
TINY = DATA / "tiny_study.toml"
STUDIES = Path(__file__).parents[1] / "src" / "sailnav" / "data" / "studies"


def _study(tmp_path: Path, text: str, name: str = "s.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


BASE = f"""
name = "t"
n_seeds = 2
scenarios = ["{DATA / 'tiny_scenario.toml'}"]
[[controllers]]
kind = "los"
"""


# ------------------------------------------------------------------ the study file
def test_tiny_study_loads_with_paired_seeds():
    st = load_study(TINY)
    assert st.seeds == tuple(int(k.generate_state(1)[0])
                             for k in np.random.SeedSequence(7).spawn(3))
    tasks = st.tasks()
    assert len(tasks) == 3 * 2
    by_ctl: dict[str, list[int]] = {}
    for t in tasks:
        by_ctl.setdefault(t.controller, []).append(t.seed)
        assert t.run_id == f"{t.scenario_name}_{t.controller}_{t.seed}"
        assert t.scenario.controller.kind == t.kind
    assert by_ctl["los"] == by_ctl["los-narrow"] == list(st.seeds)  # paired
    narrow = [t for t in tasks if t.controller == "los-narrow"][0]
    assert narrow.scenario.controller.los.corridor == 3.0
    # A prefix of the seeds is the same runs.
    assert [t.config_hash for t in st.tasks(2)] == [t.config_hash for t in tasks[:4]]
    assert run_seeds(7, 2) == list(st.seeds[:2])
    assert st.spec.pair_list() == [("los", "los-narrow")]


def test_shipped_comparison_study_validates():
    st = load_study(STUDIES / "comparison_200.toml")
    assert len(st.seeds) == 200
    assert st.controller_names == ["baseline", "aware", "los"]
    assert len(st.tasks()) == 600
    assert {c.scenario.duration for c in st.cells} == {45.0}


def test_shipped_winds_study_validates_and_applies_its_overrides():
    st = load_study(STUDIES / "comparison_winds.toml")
    assert len(st.tasks()) == 11 * 2 * 10
    assert len(st.cells) == 22  # 11 scenario entries x 2 controllers
    planners = {c.scenario.planner.reference_wind for c in st.cells}
    assert planners == {"realised", "forecast", "planner"}
    sigmas = sorted({round(c.scenario.wind.sigma, 4) for c in st.cells
                     if getattr(c.scenario.wind, "kind", "") == "sde"})
    assert sigmas == [0.0035, 0.0349, 0.0873, 0.1745]


@pytest.mark.parametrize(("extra", "needle"), [
    ("colour = 1\n", "key 'colour': unknown key (check the spelling; allowed keys: name,"),
    ("[output]\nkeep = ['x', 'nope']\n", "key 'output.keep'"),
    ("pairs = [['los', 'aware']]\n", "pairs: ('los', 'aware')"),
    ("[statistics]\nconfidence = 1.5\n", "key 'statistics.confidence'"),
])
def test_bad_study_files_name_file_and_key(tmp_path, extra, needle):
    head, ctl = BASE.split("[[controllers]]")
    p = _study(tmp_path, head + extra + "[[controllers]]" + ctl)
    with pytest.raises(ConfigError) as exc:
        load_study(p)
    assert str(p) in str(exc.value)
    assert needle in str(exc.value)


def test_unknown_controller_key_lists_allowed(tmp_path):
    p = _study(tmp_path, BASE + "rudder = 3\n")
    with pytest.raises(ConfigError, match=r"controllers\.0\.rudder.*allowed keys: kind, label"):
        load_study(p)


def test_bad_overrides_and_missing_scenario(tmp_path):
    p = _study(tmp_path, BASE + "los = { corridor = -1.0 }\n")
    with pytest.raises(ConfigError, match=r"key 'controllers\.0'.*\n.*los\.corridor"):
        load_study(p)
    p = _study(tmp_path, BASE.replace("tiny_scenario.toml", "missing.toml"))
    with pytest.raises(ConfigError, match=r"scenarios\.0.*not found"):
        load_study(p)
    p = _study(tmp_path, BASE + "[[controllers]]\nkind = 'los'\n")
    with pytest.raises(ConfigError, match="labels must be unique"):
        load_study(p)


# ------------------------------------------------------------------ statistics
def test_bootstrap_known_answers():
    rng = np.random.default_rng(0)
    v = rng.normal(10.0, 2.0, 400)
    d = describe(v, seed=1, label="x")
    half = 1.96 * v.std(ddof=1) / math.sqrt(v.size)
    assert d["mean_lo"] == pytest.approx(v.mean() - half, rel=0.02)
    assert d["mean_hi"] == pytest.approx(v.mean() + half, rel=0.02)
    assert d["median_lo"] < d["median"] < d["median_hi"]
    assert d["p90"] == pytest.approx(np.percentile(v, 90))
    assert describe(v, seed=1, label="x") == d  # seeded
    assert describe(v, seed=2, label="x")["mean_lo"] != d["mean_lo"]
    lo, hi = bootstrap_ci(np.full(10, 3.0), lambda a: a.mean(axis=1), rng)
    assert lo == hi == 3.0
    assert math.isnan(describe([np.nan], seed=0, label="y")["mean"])


def test_paired_difference_and_counts():
    rng = np.random.default_rng(5)
    b = rng.normal(0, 5, 100)
    a = b - 2.0 + rng.normal(0, 0.1, 100)
    a[3] = np.nan  # unpaired: dropped
    p = paired_difference(a, b, seed=0, label="d")
    assert p["n"] == 99
    assert p["mean"] == pytest.approx(-2.0, abs=0.05)
    assert p["mean_lo"] < -2.0 + 0.05 and p["mean_hi"] > -2.0 - 0.05
    assert p["mean_hi"] - p["mean_lo"] < 0.1  # pairing removes the shared spread
    assert p["frac_a_lower"] == 1.0
    c = cell_counts(["completed", "arrived", "capsized", "error", "nonfinite", "timed_out"],
                    [np.nan, 30.0, np.nan, np.nan, np.nan, np.nan], [0, 2, 0, np.nan, 1, 0])
    assert c == {"runs": 6, "success": 1, "capsized": 1, "diverged": 1, "error": 1,
                 "timed_out": 1, "with_fallbacks": 2, "fallbacks": 3}


def test_resample_exact_at_samples_and_nan_after_end():
    t = np.array([0.0, 0.2, 0.4, 0.5])
    v = np.array([1.0, 2.0, np.nan, 4.0])
    g = np.arange(4) * 0.2
    out = resample(t, v, g)
    assert out[0] == 1.0 and out[1] == 2.0 and np.isnan(out[2]) and np.isnan(out[3])
    ang = resample(np.array([0.0, 1.0]), np.array([3.0, -3.0]), np.array([0.5]), angle=True,
                   wrap=True)
    assert abs(ang[0]) == pytest.approx(math.pi)


# ------------------------------------------------------------------ running
@pytest.fixture(scope="module")
def tiny_result(tmp_path_factory):
    out = tmp_path_factory.mktemp("tiny")
    st = load_study(TINY)
    res = run_study(st, out, executor=SerialPool(), progress=False, figures=True)
    return st, out, res


def test_outputs_of_a_tiny_study(tiny_result):
    st, out, res = tiny_result
    for name in ("ensemble.nc", "runs.csv", "summary.csv", "counts.csv", "paired.csv",
                 "summary.md", "study.json", "report.md", "report.html", "report.json",
                 "report_cells.csv", "report_paired.csv", "report_factors.csv"):
        assert (out / name).exists(), name
    for kind in ("ecdf", "boxes", "fan"):
        assert (out / "figures" / f"tiny_{kind}.png").exists()
    ds = res.ensemble
    assert list(ds.run.values) == [t.run_id for t in st.tasks()]
    assert ds.x.dims == ("run", "time") and ds.sizes["time"] == 31
    assert set(ds.status.values) == {"completed"}
    loaded = StudyResult.load(out)
    np.testing.assert_array_equal(loaded.ensemble.final_distance.values,
                                  ds.final_distance.values)
    md = (out / "summary.md").read_text()
    assert "| los - los-narrow | final_distance | 3 |" in md
    assert "## tiny" in md
    assert res.counts_table().success.sum() == 0  # 6 s is too short to arrive


def test_records_match_a_direct_run(tiny_result):
    from sailnav.study.closedloop import run

    st, out, res = tiny_result
    task = st.tasks()[1]
    rec = json.loads((out / "runs" / f"{task.run_id}.json").read_text())
    direct = run(task.scenario, task.seed)
    assert rec["metrics"]["final_distance"] == direct.metrics["final_distance"]
    sub = res.ensemble.sel(run=task.run_id)
    np.testing.assert_array_equal(sub.x.values, direct.data.x.values[:31])
    np.testing.assert_array_equal(sub.aw_angle.values, direct.data.aw_angle.values[:31])


def test_rerun_skips_finished_runs(tiny_result, monkeypatch):
    st, out, _ = tiny_result

    def boom(task):  # noqa: ANN001, ANN202
        raise AssertionError("a finished run was rerun")

    monkeypatch.setattr(study_mod, "execute_run", boom)
    res = run_study(st, out, executor=SerialPool(), progress=False, figures=False)
    assert res.ensemble.sizes["run"] == 6


def test_failing_and_capsizing_runs_are_recorded(tmp_path, monkeypatch):
    spec = validate_study_mapping({
        "name": "fail", "seed": 3, "n_seeds": 2,
        "scenarios": [str(DATA / "tiny_scenario.toml"),
                      {"path": str(DATA / "tiny_scenario.toml"), "name": "tiny-capsize",
                       "overrides": {"sim": {"max_heel_deg": 1.0}}}],
        "controllers": [{"kind": "los"}], "output": {"figures": False}}, "<test>")
    st = build_study(spec)
    bad_seed = st.seeds[1]
    real = study_mod.execute_run

    def flaky(task):  # noqa: ANN001, ANN202
        if task.seed == bad_seed and task.scenario_name == "tiny":
            from sailnav.study import closedloop

            monkeypatch.setattr(closedloop, "run", _raise)
            try:
                return real(task)
            finally:
                monkeypatch.undo()
        return real(task)

    monkeypatch.setattr(study_mod, "execute_run", flaky)
    res = run_study(st, tmp_path, executor=SerialPool(), progress=False)
    monkeypatch.undo()
    counts = res.counts_table().set_index("scenario")
    assert counts.loc["tiny", "error"] == 1 and counts.loc["tiny", "runs"] == 2
    assert counts.loc["tiny-capsize", "capsized"] == 2
    rec = json.loads((tmp_path / "runs" / f"tiny_los_{bad_seed}.json").read_text())
    assert rec["status"] == "error" and "RuntimeError: solver exploded" in rec["error"]
    assert "solver exploded" in rec["traceback"]
    assert np.isnan(res.metric("tiny", "los", "final_distance")[1])
    assert np.isfinite(res.metric("tiny", "los", "final_distance")[0])
    # --retry-failed reruns only the errored run (now succeeding).
    res2 = run_study(st, tmp_path, executor=SerialPool(), progress=False, retry_failed=True)
    assert res2.counts_table().error.sum() == 0


def _raise(*args, **kwargs):  # noqa: ANN002, ANN003, ANN202
    raise RuntimeError("solver exploded")


def test_execute_run_never_raises():
    st = load_study(TINY)
    task = st.tasks(1)[0]
    bad = type(task)(**{**task.__dict__, "scenario": None})
    out = execute_run(bad)
    assert out["record"]["status"] == "error"
    assert out["record"]["run_id"] == task.run_id


def test_cli_reports_bad_file(tmp_path, capsys):
    from sailnav.study.cli import study_main

    p = _study(tmp_path, BASE + "oops = 1\n")
    assert study_main([str(p), "--out", str(tmp_path / "o")]) == 2
    assert "oops" in capsys.readouterr().err


def test_figures_drawn_from_a_scenarios_runs_are_the_studys_figures(tiny_result, tmp_path):
    """Each scenario's figures drawn by a worker from its own runs equal the serial ones."""
    from matplotlib.image import imread

    from sailnav.study.study import draw_figures

    _, _, res = tiny_result
    serial = res.plot(tmp_path / "serial")
    pooled = draw_figures(res, tmp_path / "pooled", SerialPool())
    assert sorted(p.name for p in pooled) == sorted(p.name for p in serial.values())
    for p in pooled:
        np.testing.assert_array_equal(imread(p), imread(tmp_path / "serial" / p.name))
        assert p.with_suffix(".svg").stat().st_size > 0


def test_a_scenario_whose_figure_worker_fails_is_drawn_by_the_driver(tiny_result, tmp_path):
    from sailnav.study.study import draw_figures

    class Failing:
        def map_unordered(self, fn, tasks, timeout=None, deadline=None):  # noqa: ANN001, ANN202
            for t in tasks:
                yield t, None, RuntimeError("worker lost")

    _, _, res = tiny_result
    pooled = draw_figures(res, tmp_path, Failing())
    assert sorted(p.name for p in pooled) == ["tiny_boxes.png", "tiny_ecdf.png", "tiny_fan.png"]
