"""``sailnav study STUDY.toml``: run a Monte Carlo study (resumable) and summarise it.

Examples::

    sailnav study studies/comparison_200.toml                      # every core, local pool
    sailnav study studies/comparison_200.toml --workers 1 --seeds 20
    sailnav study studies/comparison_200.toml --scheduler tcp://10.0.0.5:8786

Rerunning the same command skips the runs already finished under ``--out``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from sailnav.errors import ConfigError

__all__ = ["study_main"]


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="sailnav study", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("study", help="study file (TOML)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run on a Dask distributed cluster (e.g. tcp://host:8786)")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="local worker processes (default: every core; 0: run serially in "
                        "this process)")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="output folder (default: out/studies/<name>)")
    p.add_argument("--seeds", type=int, default=None, metavar="N",
                   help="run only the first N seeds of the study (the same runs)")
    p.add_argument("--context", choices=("spawn", "forkserver"), default="spawn",
                   help="start method of the local pool")
    p.add_argument("--retry-failed", action="store_true",
                   help="rerun finished runs that raised")
    p.add_argument("--fresh", action="store_true", help="ignore finished runs, rerun all")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--no-figures", action="store_true", help="skip the figures")
    return p


def study_main(argv: list[str] | None = None) -> int:
    """Entry point of ``sailnav study``; returns the exit status.

    0: every run finished (failed runs are recorded, not fatal); 2: invalid input;
    130: interrupted (the finished runs are kept; rerun to resume).
    """
    args = _parser().parse_args(sys.argv[1:] if argv is None else argv)
    from sailnav.study.spec import load_study
    from sailnav.study.study import run_study

    try:
        study = load_study(args.study)
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if args.workers is not None and args.workers < 0:
        print("error: --workers must be >= 0", file=sys.stderr)
        return 2
    if args.seeds is not None and args.seeds < 1:
        print("error: --seeds must be >= 1", file=sys.stderr)
        return 2
    if args.scheduler and args.workers is not None:
        print("note: --workers is ignored with --scheduler (the cluster decides)",
              file=sys.stderr)
    out = Path(args.out) if args.out else Path("out") / "studies" / study.name
    n_tasks = len(study.tasks(args.seeds))
    where = f"Dask scheduler {args.scheduler}" if args.scheduler else \
        ("this process" if args.workers == 0 else
         f"local pool ({args.workers or 'every core'} processes)")
    print(f"study {study.name}: {len(study.scenario_names)} scenario(s) x "
          f"{len(study.controller_names)} controller(s) x "
          f"{min(args.seeds or len(study.seeds), len(study.seeds))} seeds = {n_tasks} runs on "
          f"{where}; output {out}", flush=True)
    t0 = time.perf_counter()
    try:
        res = run_study(study, out, workers=args.workers, scheduler=args.scheduler,
                        context=args.context, n_seeds=args.seeds,
                        progress=not args.no_progress, retry_failed=args.retry_failed,
                        fresh=args.fresh, figures=False if args.no_figures else None)
    except KeyboardInterrupt:
        print("\ninterrupted: finished runs are kept; rerun the same command to resume",
              file=sys.stderr)
        return 130
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    counts = res.counts_table()
    print(f"done in {time.perf_counter() - t0:.1f} s")
    for _, r in counts.iterrows():
        print(f"  {r.scenario} [{r.controller}]: {r.runs} runs, {r.success} reached the goal, "
              f"{r.capsized} capsized, {r.diverged} diverged, {r.error} errors, "
              f"{r.with_fallbacks} with solver fallbacks")
    print(res.headline())
    print(f"wrote {out / 'summary.md'}, {out / 'ensemble.nc'}, CSV tables"
          + ("" if args.no_figures or not study.spec.output.figures
             else f" and figures in {out / 'figures'}"))
    return 0


if __name__ == "__main__":
    sys.exit(study_main())
