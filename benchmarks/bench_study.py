"""Throughput of the 200-seed x 3-controller comparison study, local pool vs Dask.

Usage::

    python benchmarks/bench_study.py                 # first 20 seeds (60 runs), extrapolated
    python benchmarks/bench_study.py --seeds 200     # the full study (600 runs)
    python benchmarks/bench_study.py --skip-dask
    python benchmarks/bench_study.py --profile-only   # where a run's time goes, memory
    python benchmarks/bench_study.py --study robustness --seeds 1 --skip-dask

Targets: the 600 runs of 45 s in <= 300 s wall on this 2-core machine (earlier: 15 min; 547 s
measured before the robustness matrix); a Dask LocalCluster with 2 workers within 15 % of the
local pool; a worker <= 1 GB RSS; the driver <= 500 MB for 10 000 runs. With ``--seeds N < 200`` the
figures are measured on the first N seeds (the same runs as the full study's first N) and
extrapolated: ``T_600 = (time to the first finished run) + 599 / (steady completion rate)``,
the rate taken from the completion times of the run records after the first.

"Workers busy" is the summed run time over (workers x wall): the executor's own overhead,
independent of how fast the runs themselves are (which varies with the machine's other load).

Also prints (``--profile``, on by default): a cProfile of one warm run of the comparison
case per controller, split into the NLP solver call and the rest of the loop (sensors,
plant, reference, recorder, metrics); the peak RSS of the pool's workers and of the driver
(``getrusage``); runs per core-second (finished runs / (wall x workers), and / the
workers' CPU seconds); and the driver's memory for 10 000 runs (slim records kept in
memory, measured with tracemalloc on copies of a real record, plus the ensemble arrays).

Also prints the headline: paired differences in final distance and in time in the
low-controllability zone (aware - baseline, aware - los, baseline - los), 95 % bootstrap
intervals.
"""

from __future__ import annotations

import argparse
import json
import resource
import shutil
import tempfile
import time
import tracemalloc
from pathlib import Path

import numpy as np

from sailnav.data import find
from sailnav.study import cache
from sailnav.study.executors import LocalPool, available_cores
from sailnav.study.spec import load_study
from sailnav.study.study import run_study

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = ROOT / "src" / "sailnav" / "data" / "studies"
STUDY = SHIPPED / "comparison_200.toml"
FULL_RUNS = 600


def _profile(study) -> None:
    """cProfile one warm run per controller kind: the solver call against the rest."""
    import cProfile
    import pstats

    from sailnav.study.closedloop import run

    seen = set()
    for c in study.cells:
        if c.kind in seen:
            continue
        seen.add(c.kind)
        run(c.scenario, study.seeds[0])  # warm: the worker's solver is built once
        pr = cProfile.Profile()
        t0 = time.process_time()
        pr.enable()
        res = run(c.scenario, study.seeds[1])
        pr.disable()
        cpu = time.process_time() - t0
        stats = pstats.Stats(pr).stats  # (file, line, name) -> (cc, nc, tt, ct, callers)

        def cum(file_end: str, name: str, stats=stats) -> float:
            return sum(v[3] for k, v in stats.items()
                       if k[0].endswith(file_end) and k[2] == name)

        total = cum("loop/run.py", "run")
        solve = cum("control/nmpc.py", "_solve")
        parts = {"controller step (all)": cum("control/nmpc.py", "step")
                 + cum("control/los.py", "step"),
                 "NLP solve (solver call, warm start, stats)": solve,
                 "plant integration": cum("sim/simulate.py", "advance"),
                 "sensors": cum("sensing/sensors.py", "observe"),
                 "recorder": cum("loop/recorder.py", "add"),
                 "metrics + data (from_records)": cum("study/result.py", "from_records"),
                 "plant model for the run": cum("study/cache.py", "plant")}
        n = len(res.data.time)
        print(f"[profile {c.controller}] one warm run, {n} steps: {cpu:.2f} CPU s "
              f"({1000 * cpu / n:.1f} ms/step); under cProfile {total:.2f} s")
        for k, v in parts.items():
            print(f"    {k:44s} {v:6.3f} s  {100 * v / max(total, 1e-9):5.1f} %")
        print(f"    {'outside the NLP solve':44s} {total - solve:6.3f} s  "
              f"{100 * (total - solve) / max(total, 1e-9):5.1f} %")


def _driver_memory(out: Path, study, n_runs: int = 10_000) -> None:
    """The driver's memory for ``n_runs`` runs: slim records in memory + ensemble arrays."""
    from sailnav.study.study import _slim

    files = sorted((out / "runs").glob("*.json"))
    if not files:
        return
    rec = _slim(json.loads(files[0].read_text()))
    text = json.dumps(rec)
    tracemalloc.start()
    kept = {f"r{i}": json.loads(text) for i in range(n_runs)}
    records_mb = tracemalloc.get_traced_memory()[0] / 2**20
    tracemalloc.stop()
    del kept
    t_max = max(float(c.scenario.duration) for c in study.cells)
    grid = int(t_max / study.spec.output.time_step) + 1
    ens_mb = n_runs * grid * len(study.spec.output.keep) * 8 / 2**20
    print(f"driver memory for {n_runs} runs of {study.name}: slim records {records_mb:.0f} "
          f"MB + ensemble arrays ({grid} x {len(study.spec.output.keep)} per run) "
          f"{ens_mb:.0f} MB = {records_mb + ens_mb:.0f} MB (target <= 500 MB); trajectories "
          "are read back from the record files one at a time")


def _rss() -> str:
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    me = resource.getrusage(resource.RUSAGE_SELF)
    return (f"peak RSS: largest worker {kids.ru_maxrss / 1024:.0f} MB (target <= 1024 MB), "
            f"driver {me.ru_maxrss / 1024:.0f} MB; workers' CPU "
            f"{kids.ru_utime + kids.ru_stime:.1f} s")


def _measure(label: str, study, out: Path, n_seeds: int, workers: int, **kw) -> dict:
    k0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.time()
    p0 = time.perf_counter()
    res = run_study(study, out, n_seeds=n_seeds, progress=True, figures=False, **kw)
    wall = time.perf_counter() - p0
    done = sorted(p.stat().st_mtime for p in (out / "runs").glob("*.json"))
    n = len(done)
    first = done[0] - t0
    rate = (n - 1) / (done[-1] - done[0]) if n > 1 and done[-1] > done[0] else float("nan")
    est = first + (FULL_RUNS - 1) / rate
    per_core = rate * 60.0 / workers
    el = res.runs_table()
    recs = [json.loads(p.read_text()) for p in (out / "runs").glob("*.json")]
    busy = sum(r.get("elapsed") or 0.0 for r in recs) / (workers * wall)  # null: errors
    print(f"[{label}] {n} runs in {wall:.1f} s wall (first run done after {first:.1f} s; "
          f"steady {rate * 60:.1f} runs/min = {per_core:.1f} runs/min/core on {workers} "
          f"workers); workers busy {100 * busy:.1f} % of the wall time")
    for c in study.controller_names:
        w = el[el.controller == c].wall_time
        print(f"    {c:9s} closed-loop wall per run: median {np.median(w):.2f} s, "
              f"max {np.max(w):.2f} s")
    print(f"    -> 600 runs: {'measured' if n >= FULL_RUNS else 'extrapolated'} "
          f"{(wall if n >= FULL_RUNS else est) / 60:.1f} min (target <= 5 min)")
    k1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (k1.ru_utime + k1.ru_stime) - (k0.ru_utime + k0.ru_stime)
    print(f"    throughput: {n / (wall * workers):.3f} runs per core-second of wall "
          f"({n} runs / ({wall:.1f} s x {workers})); {n / max(cpu, 1e-9):.3f} runs per "
          f"CPU-second of the workers ({cpu:.1f} s)")
    print(f"    {_rss()}")
    return {"wall": wall, "rate": rate, "est": wall if n >= FULL_RUNS else est, "result": res,
            "per_core": per_core, "busy": busy}


def _same_records(a: Path, b: Path) -> str:
    """How many records of ``a`` equal those of ``b`` (timing metrics aside)."""
    timing = {"wall_time", "solve_ms_min", "solve_ms_median", "solve_ms_p95", "solve_ms_max"}

    def det(p: Path) -> tuple:
        r = json.loads(p.read_text())
        m = {k: v for k, v in r["metrics"].items() if k not in timing}
        return r["status"], json.dumps(m, sort_keys=True), json.dumps(r["trajectory"])

    names = sorted(p.name for p in (a / "runs").glob("*.json"))
    same = sum(det(a / "runs" / n) == det(b / "runs" / n) for n in names)
    return f"{same}/{len(names)}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, default=20, help="first N seeds of the 200")
    ap.add_argument("--workers", type=int, default=None, help="processes (default: cores)")
    ap.add_argument("--skip-dask", action="store_true")
    ap.add_argument("--skip-local", action="store_true",
                    help="only the Dask measurement (compare with an earlier local one)")
    ap.add_argument("--dask-first", action="store_true",
                    help="run the Dask measurement before the local pool (order effects)")
    ap.add_argument("--out", default=None, help="keep the outputs here (default: temp)")
    ap.add_argument("--study", default=str(STUDY),
                    help="study file or shipped name (default: comparison_200)")
    ap.add_argument("--no-profile", action="store_true", help="skip the one-run profile")
    ap.add_argument("--profile-only", action="store_true",
                    help="only the profile and the memory figures (a few runs)")
    args = ap.parse_args()

    study = load_study(find("studies", args.study))
    if not args.no_profile:
        _profile(study)
    if args.profile_only:
        tmp = Path(tempfile.mkdtemp(prefix="bench_study_mem_"))
        run_study(study, tmp, n_seeds=1, progress=False, write=False,
                  executor=LocalPool(workers=args.workers or available_cores()))
        print(_rss())
        _driver_memory(tmp, load_study(SHIPPED / "robustness.toml"))
        shutil.rmtree(tmp, ignore_errors=True)
        return
    workers = args.workers or available_cores()
    n = min(args.seeds, len(study.seeds))
    print(f"study {study.name}: first {n} of {len(study.seeds)} seeds x "
          f"{len(study.controller_names)} controllers = {3 * n} runs of 45 s; {workers} "
          f"workers on {available_cores()} cores")
    # Once per machine, not per run: compile (or load) the jit NMPCs so that workers find
    # them in the on-disk cache.
    t0 = time.perf_counter()
    for c in study.cells:
        if c.kind != "los":
            cache.controller(c.scenario)
    print(f"solver build/load in the parent (once per machine): "
          f"{time.perf_counter() - t0:.1f} s")

    base = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="bench_study_"))
    for sub in ("local", "dask"):
        shutil.rmtree(base / sub, ignore_errors=True)
    def run_local() -> dict:
        return _measure("local pool", study, base / "local", n, workers,
                        executor=LocalPool(workers=workers))

    def run_dask() -> dict:
        from distributed import LocalCluster

        t0 = time.perf_counter()
        with LocalCluster(processes=True, n_workers=workers, threads_per_worker=1,
                          dashboard_address=None) as cluster:
            print(f"Dask LocalCluster start: {time.perf_counter() - t0:.1f} s")
            return _measure("dask", study, base / "dask", n, workers,
                            scheduler=cluster.scheduler_address)

    if args.skip_dask:
        local = run_local()
    elif args.skip_local:
        local = run_dask()  # the headline below comes from the Dask run then
    else:
        if args.dask_first:
            dask = run_dask()
            local = run_local()
        else:
            local = run_local()
            dask = run_dask()
        ratio = dask["est"] / local["est"]
        print(f"Dask / local pool, 600-run time: {ratio:.3f} (target <= 1.15); "
              f"measured wall ratio {dask['wall'] / local['wall']:.3f}; executor efficiency "
              f"(busy fraction) ratio {dask['busy'] / local['busy']:.3f}")
        same = _same_records(base / "local", base / "dask")
        print(f"identical records (timing metrics aside), local vs Dask: {same}")
    _driver_memory(base / ("dask" if args.skip_local else "local"),
                   load_study(SHIPPED / "robustness.toml"))
    res = local["result"]
    print("\nheadline (paired over the same seeds; mean difference [95 % CI]):")
    print(res.headline())
    s = res.summary_table()
    print("\nper controller (mean [95 % CI]):")
    for m in ("final_distance", "time_low_controllability"):
        for _, r in s[s.metric == m].iterrows():
            print(f"  {m} {r.controller:9s} {r['mean']:.2f} [{r.mean_lo:.2f}, "
                  f"{r.mean_hi:.2f}] (median {r['median']:.2f}, n={r.n})")
    print(res.counts_table().to_string(index=False))
    if args.out is None:
        shutil.rmtree(base, ignore_errors=True)
    else:
        folder = base / ("dask" if args.skip_local else "local")
        res.write(folder)
        res.plot(folder / "figures")
        print(f"outputs in {base}")


if __name__ == "__main__":
    main()
