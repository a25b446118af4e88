"""Throughput of the 200-seed x 3-controller comparison study, local pool vs Dask.

Usage::

    python benchmarks/bench_study.py                 # first 20 seeds (60 runs), extrapolated
    python benchmarks/bench_study.py --seeds 200     # the full study (600 runs)
    python benchmarks/bench_study.py --skip-dask

Targets (issue 7): the 600 runs of 45 s in <= 15 min wall on this 2-core machine; a Dask
LocalCluster with 2 workers within 15 % of the local pool. With ``--seeds N < 200`` the
figures are measured on the first N seeds (the same runs as the full study's first N) and
extrapolated: ``T_600 = (time to the first finished run) + 599 / (steady completion rate)``,
the rate taken from the completion times of the run records after the first.

"Workers busy" is the summed run time over (workers x wall): the executor's own overhead,
independent of how fast the runs themselves are (which varies with the machine's other load).

Also prints the headline: paired differences in final distance and in time in the
low-controllability zone (aware - baseline, aware - los, baseline - los), 95 % bootstrap
intervals.
"""

from __future__ import annotations

import argparse
import json
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

from sailnav.study import cache
from sailnav.study.executors import LocalPool, available_cores
from sailnav.study.spec import load_study
from sailnav.study.study import run_study

ROOT = Path(__file__).resolve().parents[1]
STUDY = ROOT / "studies" / "comparison_200.toml"
FULL_RUNS = 600


def _measure(label: str, study, out: Path, n_seeds: int, workers: int, **kw) -> dict:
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
          f"{(wall if n >= FULL_RUNS else est) / 60:.1f} min (target <= 15 min)")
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
    args = ap.parse_args()

    study = load_study(STUDY)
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
