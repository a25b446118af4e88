"""Monte Carlo studies: scenarios x controllers x paired seeds, resumable, on any executor.

:func:`run_study` runs every (scenario, controller, seed) of a :class:`~sailnav.study.spec.
Study` that is not finished yet, on a local process pool (default) or a Dask cluster, and
writes each run's record atomically to ``<out>/runs/<scenario>_<controller>_<seed>.json`` as
soon as it finishes. Rerunning the same study skips the runs whose record exists with the
same configuration hash, so a killed study loses at most the runs in flight. A run that
raises is recorded with ``status = "error"`` and the error, a run over its time limit
(``execution.run_timeout``) with ``status = "timed_out"`` (its worker is killed and
replaced); a run that diverges or capsizes keeps the status the simulation gave it; the study
goes on either way.

When every run is done the records are gathered, in task order (so the outputs do not
depend on the executor or on completion order), into a :class:`StudyResult`: the NetCDF
ensemble (dims ``run`` x ``time``), per-run metrics, per-cell statistics with bootstrap
intervals, paired differences between controllers, a Markdown + CSV summary and figures.

A run record holds the labels, seed, status, error, the run's metrics and its kept
trajectories resampled on the study's time grid (``k * time_step``, ``k = 0, 1, ...`` up
to the duration; NaN after an early end). Every JSON file of a study is strict JSON:
non-finite numbers are written as ``null`` (:func:`sailnav.io.jsonable`) and read back as NaN.
"""

from __future__ import annotations

import functools
import json
import math
import os
import socket
import threading
import time
import traceback
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sailnav.errors import OutputError
from sailnav.io import (
    atomic_path,
    atomic_write_text,
    dumps_json,
    ensure_writable,
    jsonable,
    package_versions,
)
from sailnav.io.atomic import sweep_stale_temporaries
from sailnav.study.spec import RunTask, Study

__all__ = [
    "PROBLEM_STATUSES",
    "StudyOutputError",
    "StudyResult",
    "StudyTimeLimit",
    "execute_run",
    "gather",
    "load_records",
    "prepare_output",
    "record_path",
    "resample",
    "run_study",
]

PROBLEM_STATUSES = ("error", "timed_out")
"""Record statuses of runs that did not execute to their end (they raised, timed out or
their worker died); a study with any of them exits 1."""


class StudyOutputError(OutputError):
    """The study's output folder cannot be created or written (the message names it)."""


class StudyTimeLimit(Exception):  # noqa: N818 - a condition, not a failure
    """The study's whole time limit passed; the finished runs are kept."""

    def __init__(self, message: str, done: int, total: int):
        super().__init__(message)
        self.done = done
        self.total = total

_RUN_LOCK = threading.Lock()
_UNWRAP = {"psi", "aw_angle", "wind_direction_to", "wind_direction_measured", "ref_psi"}
_REWRAP = {"aw_angle", "wind_direction_to", "wind_direction_measured"}
_LABELS = ("run_id", "scenario", "controller", "kind", "seed_index", "seed", "config_hash")


# --------------------------------------------------------------------------- worker side
def _grid(duration: float, step: float) -> np.ndarray:
    n = int(math.floor(duration / step + 1e-9)) + 1
    return np.arange(n) * step


def resample(t: np.ndarray, values: np.ndarray, grid: np.ndarray, angle: bool = False,
             wrap: bool = False) -> np.ndarray:
    """Values at ``grid``: exact at sample times, linear in between, NaN after ``t[-1]``.

    ``angle`` unwraps before interpolating; ``wrap`` maps the result back to (-pi, pi].
    """
    t = np.asarray(t, dtype=float)
    v0 = np.asarray(values, dtype=float)
    v = v0
    if angle:
        ok = np.isfinite(v0)
        v = v0.copy()
        v[ok] = np.unwrap(v0[ok])
    n = len(t)
    j = np.clip(np.searchsorted(t, grid - 1e-9), 0, n - 1)
    exact = np.abs(t[j] - grid) <= 1e-9
    jl = np.clip(j - 1, 0, n - 1)
    span = t[j] - t[jl]
    w = np.divide(grid - t[jl], span, out=np.zeros_like(grid), where=span > 0)
    with np.errstate(invalid="ignore"):
        between = v[jl] + w * (v[j] - v[jl])
    if wrap:
        between = np.arctan2(np.sin(between), np.cos(between))
    out = np.where(exact, v0[j], between)  # samples themselves are returned untouched
    out[grid > t[-1] + 1e-9] = np.nan
    return out


def _base_record(task: RunTask) -> dict[str, Any]:
    return {"run_id": task.run_id, "scenario": task.scenario_name,
            "controller": task.controller, "kind": task.kind, "seed_index": task.seed_index,
            "seed": task.seed, "config_hash": task.config_hash}


def _error_record(task: RunTask, exc: BaseException, tb: str = "",
                  status: str = "error") -> dict[str, Any]:
    rec = _base_record(task)
    rec.update(status=status, message="", error=f"{type(exc).__name__}: {exc}",
               traceback=tb[-4000:], metrics={}, events={}, trajectory=None)
    return rec


def execute_run(task: RunTask) -> dict[str, Any]:
    """Run one task (in a worker process); never raises for a failing run.

    Returns
    -------
    dict
        ``{"record": <the run record>, "dataset": <full xarray Dataset or None>}``.
    """
    with _RUN_LOCK:  # one run at a time per process: CasADi solvers are not thread-safe
        t0 = time.perf_counter()
        c0 = time.process_time()
        dataset = None
        try:
            from sailnav.study.closedloop import run

            res = run(task.scenario, task.seed)
            ds = res.data
            t = ds.time.values
            grid = _grid(float(task.scenario.duration), task.time_step)
            traj = {}
            for name in task.keep:
                vals = ds[name].values if name in ds else np.full(len(t), np.nan)
                traj[name] = resample(t, vals, grid, angle=name in _UNWRAP,
                                      wrap=name in _REWRAP).tolist()
            rec = _base_record(task)
            kinds: dict[str, int] = {}
            for e in res.events:
                kinds[e["kind"]] = kinds.get(e["kind"], 0) + 1
            rec.update(status=res.status, message=res.message, error="", traceback="",
                       metrics=jsonable(res.metrics), events=kinds,
                       trajectory={"time_step": task.time_step, "n": len(grid),
                                   "vars": traj})
            if task.full:
                dataset = res.to_dataset()
        except Exception as exc:  # noqa: BLE001 - recorded, the study goes on
            rec = _error_record(task, exc, traceback.format_exc())
        rec["elapsed"] = time.perf_counter() - t0
        rec["cpu"] = time.process_time() - c0  # this process's CPU seconds (load-independent)
        rec["worker"] = f"{socket.gethostname()}:{os.getpid()}"
        return {"record": rec, "dataset": dataset}


# --------------------------------------------------------------------------- files
def record_path(out: str | Path, run_id: str) -> Path:
    """Where a run's record lives: ``<out>/runs/<run_id>.json``."""
    return Path(out) / "runs" / f"{run_id}.json"


def _read_record(path: Path) -> dict[str, Any] | None:
    try:
        rec = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    return rec if isinstance(rec, dict) and "config_hash" in rec else None


def _write_record(out: Path, rec: dict[str, Any], dataset: Any = None) -> Path:
    path = record_path(out, rec["run_id"])
    if dataset is not None:
        with atomic_path(path.with_suffix(".nc")) as tmp:
            dataset.to_netcdf(tmp)
    # The JSON is the completion marker: written last, atomically.
    atomic_write_text(path, dumps_json(rec))
    return path


def _slim(rec: dict[str, Any]) -> dict[str, Any]:
    """A record without its trajectories (what the driver keeps in memory)."""
    return {k: v for k, v in rec.items() if k != "trajectory"}


def load_records(out: str | Path, tasks: Sequence[RunTask],
                 slim: bool = False) -> dict[str, dict[str, Any]]:
    """The finished records of ``tasks`` under ``out`` (matching configuration hash only).

    ``slim``: drop the trajectories (:func:`gather` reads them from the files again).
    """
    done = {}
    for t in tasks:
        rec = _read_record(record_path(out, t.run_id))
        if rec is not None and rec.get("config_hash") == t.config_hash:
            done[t.run_id] = _slim(rec) if slim else rec
    return done


# --------------------------------------------------------------------------- driver
def _make_executor(workers: int | None, scheduler: str | None, context: str,
                   connect_timeout: float = 10.0) -> Any:
    from sailnav.study.executors import DaskPool, LocalPool, SerialPool

    if scheduler is not None:
        return DaskPool(address=scheduler, connect_timeout=connect_timeout)
    if workers == 0:
        return SerialPool()
    return LocalPool(workers=workers, context=context)


def _task_timeout(task: RunTask) -> float | None:
    return getattr(task, "timeout", None)


def prepare_output(study: Study, out: str | Path, *, fresh: bool = False,
                   overwrite: bool = False) -> Path:
    """Check that ``out`` can hold this study, before any run; write ``study.json``.

    Creates ``out/runs``, proves it writable (a probe file), removes temporary files left
    by a killed writer, and refuses a folder that holds a different study (its
    ``study.json`` describes other scenarios, controllers, settings or seeds) unless
    ``fresh`` or ``overwrite``: the records of two studies must not be mixed.

    Raises
    ------
    StudyOutputError
        The folder cannot be created or written (naming it and the OS error).
    sailnav.errors.ConfigError
        The folder holds another study (key ``--out``).
    """
    from sailnav.errors import ConfigError
    from sailnav.study.spec import same_study

    if not str(out).strip():
        raise StudyOutputError("the output folder is empty ('--out \"\"'); name a folder")
    out = Path(out)
    runs = out / "runs"
    try:
        ensure_writable(runs, "--out")
    except OutputError as exc:
        raise StudyOutputError(f"{exc}; choose another --out", path=runs) from None
    sweep_stale_temporaries(runs)  # left by a killed writer
    mine = json.loads(dumps_json(study.resolved()))
    meta = out / "study.json"
    if meta.exists() and not (fresh or overwrite):
        try:
            theirs = jsonable(json.loads(meta.read_text()))
        except (OSError, ValueError):
            theirs = None
        if not isinstance(theirs, dict) or not same_study(theirs, mine):
            name = (theirs or {}).get("study", {}).get("name") if isinstance(theirs, dict) \
                else None
            raise ConfigError(
                f"--out {out}: the folder holds another study ({meta} describes "
                f"{'study ' + repr(name) if name else 'something else'} with other "
                f"scenarios, controllers, settings or seeds than {study.source}); its "
                "records would be mixed with this study's. Choose another --out, or pass "
                "--overwrite (keep the folder, rerun what differs) or --fresh (rerun "
                "every run)", source=study.source, key="--out")
    try:
        atomic_write_text(meta, json.dumps(mine, indent=1))
    except OSError as exc:
        raise StudyOutputError(f"output folder {out}: cannot write {meta}: "
                               f"{exc.strerror or exc}") from None
    return out


def run_study(study: Study, out: str | Path, *, executor: Any = None,
              workers: int | None = None, scheduler: str | None = None,
              context: str = "spawn", n_seeds: int | None = None, progress: bool = True,
              retry_failed: bool = False, fresh: bool = False, write: bool = True,
              figures: bool | None = None, overwrite: bool = False,
              time_limit: float | None = None, connect_timeout: float = 10.0
              ) -> StudyResult:
    """Run a study (skipping finished runs), then gather and write its outputs.

    Parameters
    ----------
    study
        The loaded study (:func:`~sailnav.study.spec.load_study`).
    out
        Output folder: ``runs/``, ``ensemble.nc``, ``summary.md``, CSVs, ``figures/``.
    executor
        A :class:`~sailnav.study.executors.LocalPool` or
        :class:`~sailnav.study.executors.DaskPool`; default: built from ``scheduler`` /
        ``workers`` / ``context`` (a Dask client to ``scheduler`` if given, else a local
        pool of ``workers`` processes, default every core; ``workers = 0`` runs serially in
        this process).
    n_seeds
        Run only the first ``n_seeds`` seeds (a prefix of the study: the same runs).
    progress
        Show a progress bar (runs done, failures, ETA) on stderr.
    retry_failed
        Rerun finished runs whose status is ``"error"`` or ``"timed_out"``.
    fresh
        Ignore every existing record (rerun all).
    write, figures
        Write the gathered outputs; draw the figures (default: the study's
        ``output.figures``).
    overwrite
        Use ``out`` even if it holds a different study (see :func:`prepare_output`).
    time_limit
        Seconds for the whole call: when they pass nothing more is submitted, the runs in
        flight are stopped (not recorded) and :class:`StudyTimeLimit` is raised; finished
        runs are kept, so the same call resumes.
    connect_timeout
        Seconds to wait for the Dask scheduler.

    Returns
    -------
    StudyResult
        The gathered results of every run of the (possibly truncated) study.

    Raises
    ------
    StudyOutputError
        ``out`` cannot be written (checked before any run; or a write failed later, the
        records already written being kept).
    sailnav.errors.ConfigError
        ``out`` holds another study.
    StudyTimeLimit
        ``time_limit`` passed.
    """
    from sailnav.study.executors import RunTimedOut, TimeLimitReached

    deadline = None if time_limit is None else time.monotonic() + float(time_limit)
    out = prepare_output(study, out, fresh=fresh, overwrite=overwrite)
    tasks = study.tasks(n_seeds)
    done = {} if fresh else load_records(out, tasks, slim=True)
    if retry_failed:
        done = {k: r for k, r in done.items() if r.get("status") not in PROBLEM_STATUSES}
    todo = [t for t in tasks if t.run_id not in done]
    failures = {"capsized", "nonfinite", "left_domain", *PROBLEM_STATUSES}
    n_failed = sum(r.get("status") in failures for r in done.values())
    executed = {"runs": 0, "elapsed": 0.0, "cpu": 0.0}
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(tasks), initial=len(tasks) - len(todo), unit="run",
                   desc=study.name, dynamic_ncols=True, smoothing=0.1)
        bar.set_postfix(failed=n_failed)
    own = executor is None and bool(todo)
    try:
        if own:
            executor = _make_executor(workers, scheduler, context, connect_timeout)
        if todo:
            for task, res, err in executor.map_unordered(execute_run, todo,
                                                         timeout=_task_timeout,
                                                         deadline=deadline):
                if err is not None:
                    tb = "".join(traceback.format_exception(err))
                    status = "timed_out" if isinstance(err, RunTimedOut) else "error"
                    rec, ds = _error_record(task, err, tb, status), None
                    rec.update(elapsed=float("nan"), worker="")
                else:
                    rec, ds = res["record"], res.get("dataset")
                    if math.isfinite(rec.get("cpu", math.nan)):
                        executed["runs"] += 1
                        executed["elapsed"] += float(rec["elapsed"])
                        executed["cpu"] += float(rec["cpu"])
                try:
                    _write_record(out, rec, ds)
                except OSError as exc:
                    raise StudyOutputError(
                        f"cannot write the record of run {task.run_id} to "
                        f"{record_path(out, task.run_id)}: {exc.strerror or exc}; the "
                        f"{len(done)} records already in {out / 'runs'} are kept") from None
                done[task.run_id] = _slim(rec)  # the trajectories stay on disk
                n_failed += rec["status"] in failures
                if bar is not None:
                    bar.update(1)
                    bar.set_postfix(failed=n_failed)
        if bar is not None:
            bar.close()
            bar = None
        result = gather(study, [done[t.run_id] for t in tasks], out)
        result.executed = executed
        if write:
            draw = study.spec.output.figures if figures is None else figures
            try:
                result.write(out)  # the report's two heat maps are always embedded
                if draw:
                    if executor is None and workers != 0 and len(result.scenarios) > 1:
                        executor, own = _make_executor(workers, scheduler, context,
                                                       connect_timeout), True
                    draw_figures(result, out / "figures", executor)
            except OSError as exc:
                raise StudyOutputError(
                    f"cannot write the study outputs to {out}: {exc.strerror or exc}; the "
                    f"{len(tasks)} run records in {out / 'runs'} are kept: rerun the same "
                    "command to gather them") from None
    except TimeLimitReached:
        n_done = sum(t.run_id in done for t in tasks)
        raise StudyTimeLimit(f"the study's time limit of {time_limit:g} s was reached with "
                             f"{n_done} of {len(tasks)} runs finished (kept in "
                             f"{out / 'runs'})", n_done, len(tasks)) from None
    finally:
        if bar is not None:
            bar.close()
        if own and executor is not None:
            executor.close()
    return result


FIGURE_TIMEOUT = 600.0
"""Seconds one scenario's figures may take in a worker."""


def _scenario_figures(task: tuple[Any, str]) -> dict[str, bytes]:
    """Worker side of :func:`draw_figures`: one scenario's figure files."""
    from sailnav.viz.study_plots import scenario_figure_files

    ensemble, scenario = task
    return scenario_figure_files(StudyResult(ensemble), scenario)


def draw_figures(result: StudyResult, folder: str | Path, executor: Any = None) -> list[Path]:
    """Draw every scenario's figures into ``folder`` (PNG and SVG), in parallel if possible.

    With an ``executor`` each scenario is drawn by a worker from its own runs (the
    ensemble's selection of that scenario) and sent back as file contents, which this
    process writes atomically, so the workers need not share the folder (a Dask cluster).
    A scenario whose worker fails is drawn here. Without one, every scenario is drawn here.

    Returns
    -------
    list of Path
        The PNG files.
    """
    from sailnav.viz.study_plots import scenario_figure_files, write_figure_files

    if executor is None:
        return [p for s in result.scenarios
                for p in write_figure_files(folder, scenario_figure_files(result, s))]
    ds, scen = result.ensemble, result.ensemble.scenario.values
    tasks = [(ds.isel(run=np.nonzero(scen == s)[0]), s) for s in result.scenarios]
    written: list[Path] = []
    for (_, s), files, err in executor.map_unordered(_scenario_figures, tasks,
                                                     timeout=FIGURE_TIMEOUT):
        written += write_figure_files(folder, scenario_figure_files(result, s)
                                      if err is not None else files)
    return written


# --------------------------------------------------------------------------- results
def gather(study: Study, records: Sequence[dict[str, Any]],
           out: str | Path | None = None) -> StudyResult:
    """Assemble run records (in task order) into the ensemble and its statistics.

    A record without a ``trajectory`` key (a slim record, see :func:`load_records`) has its
    trajectories read from its file under ``out``, one file at a time, straight into the
    ensemble's arrays: the driver never holds more than one run's trajectories as Python
    objects.
    """
    import xarray as xr

    step = study.spec.output.time_step
    t_max = max(float(c.scenario.duration) for c in study.cells)
    grid = _grid(t_max, step)
    keep = list(study.spec.output.keep)
    n = len(records)
    arrays = {name: np.full((n, len(grid)), np.nan) for name in keep}
    for i, r in enumerate(records):
        if "trajectory" in r or out is None:
            tr = r.get("trajectory")
        else:
            full = _read_record(record_path(out, r["run_id"]))
            tr = full.get("trajectory") if full is not None else None
        if not tr:
            continue
        for name in keep:
            if name in tr["vars"]:
                v = np.asarray(tr["vars"][name], dtype=float)[:len(grid)]
                arrays[name][i, :len(v)] = v
    data: dict[str, Any] = {name: (("run", "time"), arrays[name]) for name in keep}
    metric_names: list[str] = []
    for r in records:
        for k, v in (r.get("metrics") or {}).items():
            numeric = v is None or (isinstance(v, int | float) and not isinstance(v, bool))
            if k not in metric_names and numeric:
                metric_names.append(k)
    clash = set(metric_names) & set(keep)
    if clash:  # pragma: no cover - guarded by KEEPABLE
        raise ValueError(f"metric and trajectory names clash: {sorted(clash)}")
    for k in metric_names:
        vals = [(r.get("metrics") or {}).get(k, np.nan) for r in records]
        data[k] = ("run", np.array([np.nan if not isinstance(v, int | float) else v
                                    for v in vals], dtype=float))
    for k in ("status", "error", "message"):
        data[k] = ("run", np.array([str(r.get(k, "")) for r in records], dtype=object))
    coords = {
        "run": np.array([r["run_id"] for r in records], dtype=object),
        "time": grid,
        "scenario": ("run", np.array([r["scenario"] for r in records], dtype=object)),
        "controller": ("run", np.array([r["controller"] for r in records], dtype=object)),
        "kind": ("run", np.array([r["kind"] for r in records], dtype=object)),
        "seed_index": ("run", np.array([r["seed_index"] for r in records], dtype=np.int64)),
        "seed": ("run", np.array([r["seed"] for r in records], dtype=np.int64)),
    }
    ds = xr.Dataset(data, coords=coords)
    ds["time"].attrs["units"] = "s"
    ds.attrs.update(study=dumps_json(study.resolved()),
                    metrics=json.dumps(metric_names), trajectories=json.dumps(keep),
                    versions=json.dumps(package_versions()))
    return StudyResult(ds)


def _fmt(v: float, nd: int = 2) -> str:
    return "n/a" if v is None or not np.isfinite(v) else f"{v:.{nd}f}"


_UNITS = {"final_distance": "m", "min_distance": "m", "min_distance_estimated": "m",
          "arrived_estimated": "", "arrival_time": "s", "rmse_path": "m",
          "rmse_time": "m", "time_low_controllability": "s",
          "time_low_controllability_stalled": "s", "time_low_controllability_sailing": "s",
          "n_tacks": "", "fallbacks": "", "continuations": "", "cold_retries": "",
          "multiplier_resets": "",
          "max_slack": "", "solve_ms_median": "ms", "solve_ms_p95": "ms", "solve_ms_max": "ms",
          "step_ms_median": "ms", "step_ms_p95": "ms", "step_ms_max": "ms",
          "nlp_ms_median": "ms", "cpu_ms_median": "ms", "cpu_ms_p95": "ms", "n_decisions": "",
          "n_replans": "", "n_turn_choices": "", "wall_time": "s"}


@dataclass
class StudyResult:
    """The gathered results of a study.

    Attributes
    ----------
    ensemble
        xarray Dataset: coordinate ``run`` (run ids) with ``scenario``, ``controller``,
        ``kind``, ``seed_index``, ``seed``; per-run ``status``, ``error`` and one variable
        per metric (dim ``run``); the kept trajectories (dims ``run`` x ``time``). The
        resolved study is in ``attrs["study"]``.
    """

    ensemble: Any
    executed: dict[str, float] | None = None
    """The runs this call executed (records found on disk are not counted): ``runs``, their
    summed wall time ``elapsed`` and CPU time ``cpu`` (s), each as its worker measured it.
    ``None`` for a result gathered from records alone."""

    # ------------------------------------------------------------- access
    # The tables and the report read each cell's runs thousands of times: the resolved
    # study, each cell's run positions and each metric's column are read off the ensemble
    # once and kept (the ensemble is not changed after gathering).
    @functools.cached_property
    def _study(self) -> dict[str, Any]:
        return json.loads(self.ensemble.attrs["study"])

    @property
    def study(self) -> dict[str, Any]:
        """The resolved study (spec, seeds, resolved scenario per cell); a fresh copy."""
        return json.loads(self.ensemble.attrs["study"])

    @functools.cached_property
    def scenarios(self) -> list[str]:
        """Scenario labels in study order."""
        return list(dict.fromkeys(c["scenario"] for c in self._study["cells"]))

    @functools.cached_property
    def controllers(self) -> list[str]:
        """Controller labels in study order."""
        return list(dict.fromkeys(c["controller"] for c in self._study["cells"]))

    def _stats_spec(self) -> dict[str, Any]:
        return self._study["study"]["statistics"]

    def pairs(self) -> list[tuple[str, str]]:
        """The paired comparisons ``(a, b)`` of the study (differences ``a - b``)."""
        from sailnav.study.spec import StudySpec

        return StudySpec.model_validate(self._study["study"]).pair_list()

    @functools.cached_property
    def _cells(self) -> dict[tuple[str, str], np.ndarray]:
        """Positions of each cell's runs in the ensemble, sorted by seed index (stable)."""
        ds = self.ensemble
        order = np.argsort(ds.seed_index.values, kind="stable")
        cells: dict[tuple[str, str], list[int]] = {}
        for i, key in zip(order.tolist(), zip(ds.scenario.values[order].tolist(),
                                               ds.controller.values[order].tolist(),
                                               strict=True), strict=True):
            cells.setdefault(key, []).append(i)
        return {k: np.asarray(v, dtype=int) for k, v in cells.items()}

    def _positions(self, scenario: str, controller: str) -> np.ndarray:
        return self._cells.get((scenario, controller), np.zeros(0, dtype=int))

    @functools.cached_property
    def _columns(self) -> dict[str, np.ndarray]:
        return {}

    def _column(self, name: str) -> np.ndarray:
        col = self._columns.get(name)
        if col is None:
            col = self._columns[name] = np.asarray(self.ensemble[name].values)
        return col

    def select(self, scenario: str, controller: str) -> Any:
        """The ensemble's runs of one cell, sorted by seed index."""
        return self.ensemble.isel(run=self._positions(scenario, controller))

    def metric(self, scenario: str, controller: str, name: str) -> np.ndarray:
        """One metric over a cell's runs (by seed index; NaN for failed runs)."""
        idx = self._positions(scenario, controller)
        if name not in self.ensemble:
            return np.full(idx.size, np.nan)
        vals = self._column(name)[idx].astype(float)
        vals[np.isin(self._column("status")[idx], PROBLEM_STATUSES)] = np.nan
        return vals

    def paired_metric(self, scenario: str, a: str, b: str, name: str
                      ) -> tuple[np.ndarray, np.ndarray]:
        """A metric of controllers ``a`` and ``b`` in one cell, aligned on their common seeds."""
        seeds = self._column("seed_index")
        sa = seeds[self._positions(scenario, a)]
        sb = seeds[self._positions(scenario, b)]
        common = np.intersect1d(sa, sb)
        ia = np.searchsorted(sa, common)
        ib = np.searchsorted(sb, common)
        return self.metric(scenario, a, name)[ia], self.metric(scenario, b, name)[ib]

    def runs_table(self) -> Any:
        """One row per run: labels, status, error and every metric (a pandas DataFrame)."""
        import pandas as pd

        ds = self.ensemble
        cols: dict[str, Any] = {"run_id": ds.run.values}
        for k in ("scenario", "controller", "kind", "seed_index", "seed", "status", "error"):
            cols[k] = ds[k].values
        for k in json.loads(ds.attrs["metrics"]):
            cols[k] = ds[k].values
        return pd.DataFrame(cols)

    # ------------------------------------------------------------ statistics
    def summary_table(self) -> Any:
        """Per cell and metric: n, mean [CI], std, median [CI], p90, min, max (DataFrame)."""
        return self._summary.copy()

    @functools.cached_property
    def _summary(self) -> Any:
        import pandas as pd

        from sailnav.study.stats import SUMMARY_METRICS, describe

        st = self._stats_spec()
        rows = []
        for s in self.scenarios:
            for c in self.controllers:
                for m in SUMMARY_METRICS:
                    d = describe(self.metric(s, c, m), seed=st["seed"], label=f"{s}/{c}/{m}",
                                 n_boot=st["bootstrap"], confidence=st["confidence"])
                    rows.append({"scenario": s, "controller": c, "metric": m, **d})
        return pd.DataFrame(rows)

    def counts_table(self) -> Any:
        """Per cell: runs, success, capsized, diverged, error, timed out, fallbacks (DataFrame)."""
        import pandas as pd

        from sailnav.study.stats import cell_counts

        rows = []
        for s in self.scenarios:
            for c in self.controllers:
                sub = self.select(s, c)
                n = sub.sizes["run"]
                arr = sub["arrival_time"].values if "arrival_time" in sub else np.full(n, np.nan)
                fb = sub["fallbacks"].values if "fallbacks" in sub else np.zeros(n)
                rows.append({"scenario": s, "controller": c,
                             **cell_counts(list(sub.status.values), arr, fb)})
        return pd.DataFrame(rows)

    def paired_table(self) -> Any:
        """Paired differences ``a - b`` over the common seeds, per scenario and metric."""
        return self._paired.copy()

    @functools.cached_property
    def _paired(self) -> Any:
        import pandas as pd

        from sailnav.study.stats import PAIRED_METRICS, paired_difference

        st = self._stats_spec()
        rows = []
        for s in self.scenarios:
            for a, b in self.pairs():
                for m in PAIRED_METRICS:
                    va, vb = self.paired_metric(s, a, b, m)
                    d = paired_difference(va, vb, seed=st["seed"], label=f"{s}/{a}-{b}/{m}",
                                          n_boot=st["bootstrap"], confidence=st["confidence"])
                    rows.append({"scenario": s, "a": a, "b": b, "metric": m, **d})
        cols = ["scenario", "a", "b", "metric", "n", "mean", "mean_lo", "mean_hi", "median",
                "median_lo", "median_hi", "frac_a_lower"]
        return pd.DataFrame(rows, columns=cols)

    # ------------------------------------------------------------ reporting
    def markdown(self) -> str:
        """The summary as Markdown: counts, per-cell statistics, paired differences."""
        st = self._stats_spec()
        spec = self.study["study"]
        conf = int(round(100 * st["confidence"]))
        summ, counts, paired = self.summary_table(), self.counts_table(), self.paired_table()
        n_seeds = int(self.ensemble.seed_index.max()) + 1 if self.ensemble.sizes["run"] else 0
        lines = [f"# Study {spec['name']}", ""]
        if spec.get("description"):
            lines += [spec["description"], ""]
        lines += [f"{n_seeds} seeds (study seed {spec['seed']}, paired: every controller sees "
                  f"the same wind and wave realisations), {len(self.controllers)} "
                  f"controllers, {self.ensemble.sizes['run']} runs. Intervals: {conf} % "
                  f"percentile bootstrap ({st['bootstrap']} resamples, seed {st['seed']}). "
                  "Success: reached the goal radius without capsizing, diverging or "
                  "raising. Metric statistics include every run that produced metrics "
                  "(capsized and diverged runs at their last state); arrival time over the "
                  "runs that arrived.", ""]
        for s in self.scenarios:
            lines += [f"## {s}", "", "| controller | runs | success | capsized | diverged | "
                      "errors | timed out | runs with fallbacks | fallbacks |",
                      "|---|---|---|---|---|---|---|---|---|"]
            for _, r in counts[counts.scenario == s].iterrows():
                lines.append(f"| {r.controller} | {r.runs} | {r.success} | {r.capsized} | "
                             f"{r.diverged} | {r.error} | {r.timed_out} | "
                             f"{r.with_fallbacks} | {r.fallbacks} |")
            lines += ["", "Mean [" + f"{conf} % CI]; median [CI]; p90", "",
                      "| metric | " + " | ".join(self.controllers) + " |",
                      "|---" * (len(self.controllers) + 1) + "|"]
            sub = summ[summ.scenario == s]
            for m in dict.fromkeys(sub.metric):
                cells = []
                for c in self.controllers:
                    r = sub[(sub.controller == c) & (sub.metric == m)].iloc[0]
                    cells.append(f"{_fmt(r['mean'])} [{_fmt(r.mean_lo)}, {_fmt(r.mean_hi)}]; "
                                 f"{_fmt(r['median'])} [{_fmt(r.median_lo)}, "
                                 f"{_fmt(r.median_hi)}]; {_fmt(r.p90)} (n={r.n})")
                unit = _UNITS.get(m, "")
                lines.append(f"| {m}{f' ({unit})' if unit else ''} | " + " | ".join(cells)
                             + " |")
            if not len(paired):
                lines.append("")
                continue
            lines += ["", f"Paired differences a - b over the common seeds (mean [{conf} % "
                      "CI], median [CI]; P(a < b): fraction of seeds where a is lower)", "",
                      "| a - b | metric | n | mean | median | P(a < b) |",
                      "|---|---|---|---|---|---|"]
            for _, r in paired[paired.scenario == s].iterrows():
                lines.append(f"| {r.a} - {r.b} | {r.metric} | {r.n} | {_fmt(r['mean'])} "
                             f"[{_fmt(r.mean_lo)}, {_fmt(r.mean_hi)}] | {_fmt(r['median'])} "
                             f"[{_fmt(r.median_lo)}, {_fmt(r.median_hi)}] | "
                             f"{_fmt(r.frac_a_lower)} |")
            lines.append("")
        return "\n".join(lines)

    def headline(self, metrics: Sequence[str] = ("final_distance",
                                                  "time_low_controllability")) -> str:
        """One line per scenario, pair and metric: the paired mean difference and its CI."""
        p = self.paired_table()
        conf = int(round(100 * self._stats_spec()["confidence"]))
        out = []
        for _, r in p[p.metric.isin(list(metrics))].iterrows():
            out.append(f"{r.scenario}: {r.metric} {r.a} - {r.b} = {_fmt(r['mean'])} "
                       f"[{_fmt(r.mean_lo)}, {_fmt(r.mean_hi)}] ({conf} % CI, n={r.n}); "
                       f"median {_fmt(r['median'])}; {r.a} lower on "
                       f"{_fmt(100 * r.frac_a_lower, 0)} % of seeds")
        return "\n".join(out)

    def report(self, out: str | Path, figures: bool = True) -> dict[str, Path]:
        """Write the report (:mod:`sailnav.study.report`): arrival rates, verdicts, heat map.

        Files: ``report.md``, ``report.html`` (self-contained; its heat maps drawn when
        ``figures``), ``report_cells.csv``, ``report_paired.csv``, ``report_factors.csv``
        and ``report.json``.
        """
        from sailnav.study.report import write_report

        return write_report(self, out, figures=figures)

    def write(self, out: str | Path, figures: bool = True) -> dict[str, Path]:
        """Write the ensemble, the CSV tables, the Markdown summary and the report atomically.

        Files: ``ensemble.nc``, ``runs.csv``, ``summary.csv``, ``counts.csv``, ``paired.csv``,
        ``summary.md`` and those of :meth:`report` (``figures``: embed its heat maps).
        """
        out = Path(out)
        files = {"ensemble": out / "ensemble.nc", "runs": out / "runs.csv",
                 "summary": out / "summary.csv", "counts": out / "counts.csv",
                 "paired": out / "paired.csv", "markdown": out / "summary.md"}
        with atomic_path(files["ensemble"]) as tmp:
            self.ensemble.to_netcdf(tmp)
        for key, table in (("runs", self.runs_table()), ("summary", self.summary_table()),
                           ("counts", self.counts_table()), ("paired", self.paired_table())):
            with atomic_path(files[key]) as tmp:
                table.to_csv(tmp, index=False)
        atomic_write_text(files["markdown"], self.markdown())
        files.update({f"report_{k}": v for k, v in self.report(out, figures).items()})
        return files

    def plot(self, folder: str | Path | None = None) -> dict[str, Any]:
        """ECDFs, box plots and trajectory fans per scenario (PNG + SVG in ``folder``)."""
        from sailnav.viz.study_plots import plot_study

        return plot_study(self, folder)

    @classmethod
    def load(cls, path: str | Path) -> StudyResult:
        """Read ``ensemble.nc`` (a file or the study's output folder)."""
        import xarray as xr

        path = Path(path)
        if path.is_dir():
            path = path / "ensemble.nc"
        with xr.open_dataset(path) as ds:
            return cls(ds.load())
