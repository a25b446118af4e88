"""Study execution: identical results on every executor; kill mid-way and resume."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from sailnav.study.executors import LocalPool, SerialPool
from sailnav.study.spec import build_study, validate_study_mapping
from sailnav.study.study import run_study

DATA = Path(__file__).parent / "data"
TIMING = {"wall_time", "solve_ms_min", "solve_ms_median", "solve_ms_p95", "solve_ms_max",
          "step_ms_median", "step_ms_p95", "step_ms_max", "nlp_ms_median", "nlp_ms_p95",
          "nlp_ms_max", "cpu_ms_median", "cpu_ms_p95", "cpu_ms_max"}


def _deterministic(rec: dict) -> dict:
    keep = {k: rec[k] for k in ("run_id", "seed", "status", "error", "trajectory", "events")}
    keep["metrics"] = {k: v for k, v in rec["metrics"].items() if k not in TIMING}
    return keep


def _records(out: Path) -> dict[str, dict]:
    return {p.stem: _deterministic(json.loads(p.read_text()))
            for p in sorted((out / "runs").glob("*.json"))}


@pytest.fixture(scope="module")
def mixed_study():
    spec = validate_study_mapping({
        "name": "exec", "seed": 11, "n_seeds": 2,
        "scenarios": [{"path": str(DATA / "tiny_scenario.toml"),
                       "overrides": {"duration": 4.0}}],
        "controllers": [{"kind": "los"}, {"kind": "baseline", "nmpc": {"jit": False}}],
        "output": {"figures": False}}, "<test>")
    return build_study(spec)


def test_results_identical_on_every_executor(mixed_study, tmp_path):
    from distributed import LocalCluster

    run_study(mixed_study, tmp_path / "serial", executor=SerialPool(), progress=False)
    run_study(mixed_study, tmp_path / "pool", executor=LocalPool(workers=2), progress=False)
    with LocalCluster(processes=True, n_workers=2, threads_per_worker=1,
                      dashboard_address=None) as cluster:
        res = run_study(mixed_study, tmp_path / "dask", scheduler=cluster.scheduler_address,
                        progress=False)
    ref = _records(tmp_path / "serial")
    assert len(ref) == 4
    assert {r["status"] for r in ref.values()} == {"completed"}
    assert _records(tmp_path / "pool") == ref
    assert _records(tmp_path / "dask") == ref
    # The gathered ensembles agree too (timing metrics aside).
    import xarray as xr

    with xr.open_dataset(tmp_path / "serial" / "ensemble.nc") as a, \
            xr.open_dataset(tmp_path / "dask" / "ensemble.nc") as b:
        for name in ("x", "y", "aw_angle", "final_distance", "rmse_path", "seed"):
            np.testing.assert_array_equal(a[name].values, b[name].values)
    assert res.ensemble.sizes["run"] == 4


KILL_STUDY = """
name = "killme"
seed = 5
n_seeds = 24
scenarios = [{{ path = "{scenario}", overrides = {{ duration = 40.0 }} }}]
[[controllers]]
kind = "los"
[output]
figures = false
"""


def test_killed_study_resumes(tmp_path):
    study_file = tmp_path / "kill.toml"
    study_file.write_text(KILL_STUDY.format(scenario=DATA / "tiny_scenario.toml"))
    out = tmp_path / "out"
    runs = out / "runs"
    cmd = [sys.executable, "-m", "sailnav.study.cli", str(study_file), "--workers", "1",
           "--out", str(out), "--no-progress"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            start_new_session=True)
    try:
        t0 = time.monotonic()
        while time.monotonic() - t0 < 90:
            if runs.exists() and len(list(runs.glob("*.json"))) >= 2:
                break
            if proc.poll() is not None:
                break
            time.sleep(0.02)
        assert proc.poll() is None, f"the study ended before it was killed: " \
                                    f"{proc.stderr.read().decode()[-2000:]}"
        os.killpg(proc.pid, signal.SIGKILL)  # the study and its worker
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        proc.stderr.close()
    before = {p.name: p.read_bytes() for p in runs.glob("*.json")}
    assert 2 <= len(before) < 24
    for name, blob in before.items():  # every record on disk is complete
        assert json.loads(blob)["status"] == "completed", name
    assert not (out / "ensemble.nc").exists()

    from sailnav.study.spec import load_study

    st = load_study(study_file)
    res = run_study(st, out, executor=SerialPool(), progress=False)
    assert res.ensemble.sizes["run"] == 24
    assert set(res.ensemble.status.values) == {"completed"}
    after = {p.name: p.read_bytes() for p in runs.glob("*.json")}
    assert len(after) == 24
    for name, blob in before.items():  # finished runs were not rerun
        assert after[name] == blob
    assert not list(runs.glob(".*.tmp"))


def test_local_workers_get_single_threaded_blas(monkeypatch):
    monkeypatch.delenv("OPENBLAS_NUM_THREADS", raising=False)
    monkeypatch.setenv("MKL_NUM_THREADS", "3")  # a user's setting is kept
    out = list(LocalPool(workers=1).map_unordered(
        os.getenv, ["OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"]))
    assert sorted((t, r) for t, r, _ in out) == [("MKL_NUM_THREADS", "3"),
                                                 ("OPENBLAS_NUM_THREADS", "1")]
    assert "OPENBLAS_NUM_THREADS" not in os.environ  # the parent's environment is restored


@pytest.mark.slow
def test_multistage_results_identical_on_every_executor(tmp_path):
    """A multi-stage cell: the serial executor runs both seeds on one cached tree, each pool
    worker on its own; the records agree (no state of one run's solves reaches the next).

    Slow: every worker process builds the interpreted tree (about 10 s each).
    """
    from sailnav.study.commands import scenario_path

    spec = validate_study_mapping({
        "name": "exec_ms", "seed": 11, "n_seeds": 2,
        "scenarios": [{"path": str(scenario_path("tacking_stochastic")),
                       "overrides": {"duration": 2.0}}],
        "controllers": [{"kind": "multistage", "nmpc": {"jit": False}}],
        "output": {"figures": False}}, "<test>")
    study = build_study(spec)
    run_study(study, tmp_path / "serial", executor=SerialPool(), progress=False)
    run_study(study, tmp_path / "pool", executor=LocalPool(workers=2), progress=False)
    ref = _records(tmp_path / "serial")
    assert len(ref) == 2
    assert _records(tmp_path / "pool") == ref
