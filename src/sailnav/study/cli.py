"""``sailnav study STUDY.toml``: run a Monte Carlo study (resumable) and summarise it.

Examples::

    sailnav study comparison_200                       # a shipped study, every core
    sailnav study comparison_200 --workers 1 --seeds 20
    sailnav study my_study.toml --scheduler tcp://10.0.0.5:8786

Rerunning the same command skips the runs already finished under ``--out``.

Exit status:
  0    every run executed (capsizes, divergences and runs that never reach the goal are
       results, not failures)
  1    a run raised, timed out (execution.run_timeout) or its worker died; the study's
       --time-limit was reached; or the Dask scheduler was unreachable
  2    invalid input: study file, flags, a malformed --scheduler address, or an --out that
       holds another study (nothing was run)
  4    --out cannot be created or written (checked before any run)
  70   an unexpected internal error (SAILNAV_DEBUG=1 shows the traceback)
  130  interrupted (SIGINT/SIGTERM): finished runs are kept; rerun to resume
A warning lists the runs whose share of solver fallbacks exceeds 20 %.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
import traceback
from pathlib import Path
from typing import Any

from sailnav.errors import ConfigError
from sailnav.exitcodes import FALLBACK_WARN_FRACTION, ExitCode
from sailnav.signals import terminate_as_interrupt

__all__ = ["MAX_CONSOLE_ROWS", "MAX_WORKERS", "study_main"]

MAX_WORKERS = 1024
"""Largest ``--workers`` value."""

MAX_CONSOLE_ROWS = 24
"""Most (cell, controller) rows printed on the console; larger studies point to the report."""


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="sailnav study", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("study", help="study file (TOML), or the name of a shipped study "
                   "(sailnav scenarios lists them)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run on a Dask distributed cluster ([tcp|tls|ucx]://HOST:PORT)")
    p.add_argument("--connect-timeout", type=float, default=10.0, metavar="SECONDS",
                   help="seconds to wait for the Dask scheduler (default 10)")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help=f"local worker processes, 0-{MAX_WORKERS} (default: every core; 0: "
                        "run serially in this process)")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="output folder (default: out/studies/<name>)")
    p.add_argument("--seeds", type=int, default=None, metavar="N",
                   help="run only the first N seeds of the study (the same runs)")
    p.add_argument("--context", choices=("spawn", "forkserver"), default="spawn",
                   help="start method of the local pool")
    p.add_argument("--time-limit", type=float, default=None, metavar="SECONDS",
                   help="stop after this many seconds: finished runs are kept, exit 1; "
                        "rerun to resume")
    p.add_argument("--retry-failed", action="store_true",
                   help="rerun finished runs that raised or timed out")
    p.add_argument("--fresh", action="store_true", help="ignore finished runs, rerun all")
    p.add_argument("--overwrite", action="store_true",
                   help="use --out even if it holds another study (its runs that differ "
                        "are rerun and replaced)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--no-figures", action="store_true", help="skip the figures")
    return p


def _bad(message: str) -> int:
    print(f"error: {message}", file=sys.stderr)
    return ExitCode.BAD_INPUT


def _check_flags(args: argparse.Namespace) -> str | None:
    """The first problem with the flags, or ``None``."""
    if args.workers is not None and not 0 <= args.workers <= MAX_WORKERS:
        return f"--workers {args.workers}: must be 0-{MAX_WORKERS}"
    if args.seeds is not None and args.seeds < 1:
        return f"--seeds {args.seeds}: must be >= 1"
    if args.time_limit is not None and not (math.isfinite(args.time_limit)
                                            and args.time_limit > 0):
        return f"--time-limit {args.time_limit}: must be a finite number of seconds > 0"
    if not (math.isfinite(args.connect_timeout) and 0 < args.connect_timeout <= 3600):
        return (f"--connect-timeout {args.connect_timeout}: must be a number of seconds in "
                "(0, 3600]")
    return None


def _fallback_warning(res: Any) -> str | None:
    ds = res.ensemble
    if "fallback_share" not in ds:
        return None
    share = ds["fallback_share"].values.astype(float)
    bad = [(str(r), float(v)) for r, v in zip(ds.run.values, share, strict=True)
           if v > FALLBACK_WARN_FRACTION]
    if not bad:
        return None
    lines = [f"WARNING: {len(bad)} run(s) fell back on more than "
             f"{FALLBACK_WARN_FRACTION:.0%} of their control steps (the NMPC did not solve; "
             "their results describe the fallback, not the controller):"]
    lines += [f"  {r}: {100 * v:.0f} % of the steps" for r, v in bad[:50]]
    if len(bad) > 50:
        lines.append(f"  ... and {len(bad) - 50} more (column fallback_share of runs.csv)")
    return "\n".join(lines)


def study_main(argv: list[str] | None = None) -> int:
    """Entry point of ``sailnav study``; returns the exit status (see the module help)."""
    args = _parser().parse_args(sys.argv[1:] if argv is None else argv)
    try:
        return _main(args)
    except KeyboardInterrupt:
        print("\ninterrupted: finished runs are kept; rerun the same command to resume",
              file=sys.stderr)
        return ExitCode.INTERRUPTED
    except Exception as exc:  # noqa: BLE001 - never a bare traceback for the user
        if os.environ.get("SAILNAV_DEBUG"):
            traceback.print_exc()
        print(f"internal error: {type(exc).__name__}: {exc} (please report it; "
              "SAILNAV_DEBUG=1 shows the traceback)", file=sys.stderr)
        return ExitCode.INTERNAL


def _main(args: argparse.Namespace) -> int:
    from sailnav.data import find
    from sailnav.study.executors import (
        SchedulerAddressError,
        SchedulerUnreachable,
        check_scheduler_address,
    )
    from sailnav.study.spec import load_study
    from sailnav.study.study import (
        PROBLEM_STATUSES,
        StudyOutputError,
        StudyTimeLimit,
        prepare_output,
        run_study,
    )

    problem = _check_flags(args)
    if problem:
        return _bad(problem)
    scheduler = None
    if args.scheduler is not None:
        try:
            scheduler = check_scheduler_address(args.scheduler)
        except SchedulerAddressError as exc:
            return _bad(str(exc))
    try:
        study = load_study(find("studies", args.study))
    except ConfigError as exc:
        return _bad(str(exc))
    if scheduler and args.workers is not None:
        print("note: --workers is ignored with --scheduler (the cluster decides)",
              file=sys.stderr)
    if args.out is not None and not args.out.strip():
        print("error: --out is empty; name an output folder", file=sys.stderr)
        return ExitCode.OUTPUT
    out = Path(args.out) if args.out is not None else Path("out") / "studies" / study.name
    try:
        prepare_output(study, out, fresh=args.fresh, overwrite=args.overwrite)
    except ConfigError as exc:
        return _bad(str(exc))
    except StudyOutputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return ExitCode.OUTPUT
    n_tasks = len(study.tasks(args.seeds))
    where = f"Dask scheduler {scheduler}" if scheduler else \
        ("this process" if args.workers == 0 else
         f"local pool ({args.workers or 'every core'} processes)")
    print(f"study {study.name}: {len(study.scenario_names)} scenario(s) x "
          f"{len(study.controller_names)} controller(s) x "
          f"{min(args.seeds or len(study.seeds), len(study.seeds))} seeds = {n_tasks} runs on "
          f"{where}; output {out}", flush=True)
    records_before = 0 if args.fresh else sum(1 for _ in (out / "runs").glob("*.json")) \
        if (out / "runs").is_dir() else 0
    t0 = time.perf_counter()
    try:
        with terminate_as_interrupt():
            res = run_study(study, out, workers=args.workers, scheduler=scheduler,
                            context=args.context, n_seeds=args.seeds,
                            progress=not args.no_progress, retry_failed=args.retry_failed,
                            fresh=args.fresh, figures=False if args.no_figures else None,
                            overwrite=args.overwrite, time_limit=args.time_limit,
                            connect_timeout=args.connect_timeout)
    except ConfigError as exc:
        return _bad(str(exc))
    except SchedulerUnreachable as exc:
        print(f"error: {exc}", file=sys.stderr)
        return ExitCode.ABNORMAL
    except StudyOutputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return ExitCode.OUTPUT
    except StudyTimeLimit as exc:
        print(f"stopped: {exc}; rerun the same command (with a larger --time-limit, or "
              "none) to resume from there", file=sys.stderr)
        return ExitCode.ABNORMAL
    counts = res.counts_table()
    wall = time.perf_counter() - t0
    print(f"done in {wall:.1f} s")
    if not scheduler:
        from sailnav.study.executors import available_cores

        cores = 1 if args.workers == 0 else (args.workers or available_cores())
        ran = max(0, n_tasks - records_before)  # records found at the start were reused
        print(f"throughput: {ran} runs executed / ({wall:.1f} s x {cores} worker(s)) = "
              f"{ran / max(wall * cores, 1e-9):.3f} runs per core-second (wall, including "
              "start-up and gathering; records reused from an earlier call not counted)")
    ex = res.executed or {}
    if ex.get("runs") and ex.get("cpu", 0.0) > 0.0:
        print(f"  the runs' own CPU time: {ex['runs']} runs in {ex['cpu']:.1f} CPU s = "
              f"{ex['runs'] / ex['cpu']:.3f} runs per CPU-second (each run's process time "
              f"as its worker measured it; their wall times sum to {ex['elapsed']:.1f} s: "
              "other jobs on the cores inflate the wall-time figure much more than this one)")
    if len(counts) <= MAX_CONSOLE_ROWS:
        for _, r in counts.iterrows():
            print(f"  {r.scenario} [{r.controller}]: {r.runs} runs, {r.success} reached the "
                  f"goal, {r.capsized} capsized, {r.diverged} diverged, {r.error} errors, "
                  f"{r.timed_out} timed out, {r.with_fallbacks} with solver fallbacks")
        print(res.headline())
    else:
        print(f"  {len(counts)} (cell, controller) rows: see {out / 'report.md'}")
    print(f"wrote {out / 'summary.md'}, {out / 'ensemble.nc'}, CSV tables"
          + ("" if args.no_figures or not study.spec.output.figures
             else f" and figures in {out / 'figures'}"))
    print(f"report: {out / 'report.html'} (self-contained page), {out / 'report.md'}, "
          f"{out / 'report.json'}, report_*.csv")
    warning = _fallback_warning(res)
    if warning:
        print(warning, file=sys.stderr)
    ds = res.ensemble
    status = [str(s) for s in ds.status.values]
    problems = [(str(r), s, str(e)) for r, s, e in zip(ds.run.values, status,
                                                         ds.error.values, strict=True)
                if s in PROBLEM_STATUSES]
    if problems:
        n_err = sum(s == "error" for _, s, _ in problems)
        print(f"error: {len(problems)} of {len(status)} runs did not execute to their end "
              f"({n_err} raised or lost their worker, {len(problems) - n_err} timed out):",
              file=sys.stderr)
        for r, s, e in problems[:20]:
            print(f"  {r}: {'timed out' if s == 'timed_out' else 'raised'}: "
                  f"{e.splitlines()[0] if e else ''}", file=sys.stderr)
        if len(problems) > 20:
            print(f"  ... and {len(problems) - 20} more (runs.csv)", file=sys.stderr)
        print("their records are kept; --retry-failed reruns them", file=sys.stderr)
        return ExitCode.ABNORMAL
    return ExitCode.OK


if __name__ == "__main__":
    sys.exit(study_main())
