"""The ``sailnav`` command line: one subcommand per job.

``sailnav demo``      the main job: the comparison case, baseline vs controllability-aware
``sailnav run``       one scenario (a TOML file or a shipped name) for one seed
``sailnav reproduce`` the paper's nine cases, our figures next to the paper's
``sailnav study``     a Monte Carlo study over scenarios x controllers x seeds
``sailnav report``    a finished study's report as one self-contained HTML page
``sailnav scenarios`` the shipped scenarios and studies; copy one out for editing
``sailnav simulate``  the yacht under a fixed steering law, figure + CSV + NetCDF
``sailnav polar``     the model's steady-state speed polar, as a ``.pol`` file and a figure
``sailnav plan``      the stochastic planner (see ``sailnav plan --help``)
``sailnav analyze``   the controllability analysis report (see ``sailnav analyze --help``)
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
import time
from pathlib import Path

import numpy as np

from sailnav.cliargs import number_arg, seed_arg
from sailnav.errors import ConfigError, OutputError
from sailnav.exitcodes import ExitCode
from sailnav.signals import terminate_as_interrupt

__all__ = ["main"]

# Subcommands implemented by a subpackage's own ``*_main(argv)`` entry point.
_DELEGATED = {
    "plan": ("sailnav.planner.cli", "plan_main", "solve the stochastic planner"),
    "analyze": ("sailnav.analysis.cli", "analyze_main", "controllability analysis report"),
    "study": ("sailnav.study.cli", "study_main", "Monte Carlo study (see sailnav study -h)"),
}


def _simulate(args: argparse.Namespace) -> int:
    from sailnav.exitcodes import ExitCode
    from sailnav.io import ensure_writable
    from sailnav.model.params import load_boat
    from sailnav.model.yacht import YachtModel
    from sailnav.sim.simulate import MAX_SIM_STEPS, Plant, simulate
    from sailnav.wind.base import direction_to_from_deg

    steps = args.duration / min(args.dt, args.dt_control)
    if steps > MAX_SIM_STEPS:
        raise ConfigError(f"--duration/--dt: {args.duration:g} s at a step of "
                          f"{min(args.dt, args.dt_control):g} s is {steps:.3g} steps; allowed at "
                          f"most {MAX_SIM_STEPS:.0e} (raise --dt or shorten --duration)",
                          key="--duration")
    if args.dt_control > args.duration:
        raise ConfigError(f"--dt-control ({args.dt_control:g} s) must not exceed --duration "
                          f"({args.duration:g} s)", key="--dt-control")
    model = YachtModel(load_boat(args.boat))
    out = ensure_writable(Path(args.out))
    to = float(direction_to_from_deg(args.wind_from))

    def wind(t: np.ndarray) -> np.ndarray:
        n = np.size(t)
        return np.column_stack([np.full(n, args.wind_speed), np.full(n, to)])

    target = np.deg2rad(args.heading)
    rmax = np.deg2rad(model.boat.rudder.max_angle_deg)

    def law(t: float, x: np.ndarray) -> list[float]:
        err = np.arctan2(np.sin(x[3] - target), np.cos(x[3] - target))
        return [float(np.clip(-0.5 * err, -rmax, rmax)), np.deg2rad(args.sheet)]

    x0 = np.array([0, 0, 0, np.deg2rad(args.start_heading), args.start_speed, 0, 0, 0])
    t0 = time.perf_counter()
    res = simulate(Plant(model, wind, dt=args.dt), x0, law, args.duration, args.dt_control)
    wall = time.perf_counter() - t0
    res.meta = {"command": "simulate", **{k: v for k, v in vars(args).items()
                                          if k != "func"}}
    xe = res.x[-1]
    print(f"{model.describe()}: {res.t[-1]:.1f} s simulated in {wall * 1e3:.0f} ms, "
          f"status {res.status}")
    print(f"final position ({xe[0]:.1f}, {xe[1]:.1f}) m, heading "
          f"{np.rad2deg(xe[3]) % 360:.1f} deg, heel {np.rad2deg(xe[2]):.2f} deg, "
          f"speed {np.hypot(xe[4], xe[5]):.2f} m/s")
    try:
        nc, csv = res.save(out / "simulation")
        res.plot(out / "simulation")
    except (OSError, RuntimeError) as exc:
        print(f"error: cannot write the results in {out}: {exc}", file=sys.stderr)
        return ExitCode.OUTPUT
    print(f"wrote {nc}, {csv}, {out / 'simulation.png'}")
    if res.status != "completed":
        print(f"warning: the simulation ended {res.status}: {res.message}; the last state "
              "is the last one within the limits", file=sys.stderr)
        return ExitCode.ABNORMAL
    return ExitCode.OK


def _polar(args: argparse.Namespace) -> int:
    from sailnav.exitcodes import ExitCode
    from sailnav.io import ensure_writable
    from sailnav.model.params import load_boat
    from sailnav.model.vpp import compute_polar
    from sailnav.model.yacht import YachtModel
    from sailnav.viz.polar_plots import plot_polar

    tws = sorted(set(args.tws))
    if len(tws) != len(args.tws):
        raise ConfigError(f"--tws: wind speeds must be distinct, got {args.tws}", key="--tws")
    model = YachtModel(load_boat(args.boat))
    out = ensure_writable(Path(args.out))
    t0 = time.perf_counter()
    pol = compute_polar(model, np.asarray(tws, dtype=float))
    print(f"polar of {model.boat.name} at TWS {tws} m/s: {len(pol.twa_deg)} angles in "
          f"{time.perf_counter() - t0:.2f} s")
    failed = [float(w) for j, w in enumerate(pol.tws) if not np.any(pol.speed[:, j] > 0)]
    for j, w in enumerate(pol.tws):
        if float(w) in failed:
            continue
        up, a_up = pol.best_vmg(w)
        dn, a_dn = pol.best_vmg(w, upwind=False)
        none = pol.twa_deg[(pol.speed[:, j] <= 0) & (pol.twa_deg > 0)]
        gaps = f"; no steady state at TWA {', '.join(f'{a:g}' for a in none)} deg" if len(
            none) else ""
        print(f"  TWS {w:.2f} m/s: best upwind VMG {up:.2f} m/s at {a_up:.0f} deg, downwind "
              f"{dn:.2f} m/s at {a_dn:.0f} deg, max speed {pol.at_tws(w)[1].max():.2f} m/s"
              f"{gaps}")
    if failed:
        print(f"error: the steady-state solver found no sailing state at TWS {failed} m/s; "
              "nothing written (a polar of zeros would be wrong)", file=sys.stderr)
        return ExitCode.ABNORMAL
    try:
        path = pol.write_pol(out / "polar.pol")
        plot_polar(pol, out / "polar")
    except (OSError, RuntimeError) as exc:
        print(f"error: cannot write the polar in {out}: {exc}", file=sys.stderr)
        return ExitCode.OUTPUT
    print(f"wrote {path} and {out / 'polar.png'}")
    return ExitCode.OK


def _worst(codes: list[ExitCode]) -> int:
    """The exit status of a job of several runs: the most severe of theirs."""
    order = (ExitCode.ABNORMAL, ExitCode.CONTROLLER, ExitCode.OK)
    return int(next((c for c in order if c in codes), ExitCode.OK))


def _demo(args: argparse.Namespace) -> int:
    from sailnav.study.commands import demo

    results = demo(args.out, progress=not args.quiet)
    return _worst([r.exit_code() for r in results.values()])


def _run(args: argparse.Namespace) -> int:
    from sailnav.study.commands import run_one

    res = run_one(args.scenario, args.seed, args.out, args.controller,
                  progress=not args.quiet, jit=False if args.no_jit else None,
                  animate=args.animate, overwrite=args.overwrite)
    return int(res.exit_code())


def _reproduce(args: argparse.Namespace) -> int:
    from sailnav.study.commands import reproduce

    md, runs = reproduce(args.out, args.seeds, jit=False if args.no_jit else None,
                         overwrite=args.overwrite)
    print(md)
    return _worst([r.exit_code() for r in runs])


def _scenarios(args: argparse.Namespace) -> int:
    from sailnav.study.commands import copy_shipped, shipped_table

    if args.action == "copy":
        if not args.name:
            raise ConfigError("sailnav scenarios copy: name the scenario or study to copy "
                              "(sailnav scenarios lists them)", key="NAME")
        for path in copy_shipped(args.name, args.dest, overwrite=args.overwrite):
            print(f"wrote {path}")
        return ExitCode.OK
    if args.name or args.dest:
        raise ConfigError("sailnav scenarios list takes no NAME or DEST (did you mean "
                          "sailnav scenarios copy NAME?)", key="NAME")
    rows = shipped_table()
    width = max(len(name) for _, name, _ in rows)
    for kind in ("scenarios", "studies"):
        run = "sailnav run NAME" if kind == "scenarios" else "sailnav study NAME"
        print(f"{kind} ({run}; sailnav scenarios copy NAME to edit one):")
        for k, name, text in rows:
            if k == kind:
                print(f"  {name:<{width}}  {text}")
    return ExitCode.OK


def _report(args: argparse.Namespace) -> int:
    from sailnav.study.report import report_page

    path = report_page(args.study_dir, args.out, figures=not args.no_figures,
                       tables=args.tables)
    print(f"wrote {path}")
    return ExitCode.OK


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="sailnav", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True)

    d = sub.add_parser("demo", help="the main job: the comparison case, both controllers")
    d.add_argument("--out", default="out/demo", help="output folder")
    d.add_argument("--quiet", action="store_true", help="no progress bars")
    d.set_defaults(func=_demo)

    r = sub.add_parser("run", help="run one scenario for one seed")
    r.add_argument("scenario", help="scenario TOML file, or the name of a shipped scenario")
    r.add_argument("--seed", type=seed_arg(), default=None,
                   help="seed, 0 to 2**63 - 1 (default: the scenario's)")
    r.add_argument("--out", default="out/run", help="output folder")
    r.add_argument("--controller", choices=["baseline", "aware", "los", "multistage"],
                   default=None,
                   help="override the scenario's controller")
    r.add_argument("--no-jit", action="store_true", help="do not compile the NMPC")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.add_argument("--animate", action="store_true",
                   help="also write a GIF of boat, sail, rudder, wind and predicted horizon")
    r.add_argument("--overwrite", action="store_true",
                   help="replace a complete earlier set of results of the same run")
    r.set_defaults(func=_run)

    rp = sub.add_parser("reproduce", help="the paper's nine cases with the paper's figures")
    rp.add_argument("--out", default="out/reproduce", help="output folder")
    rp.add_argument("--seeds", type=number_arg(1, 1000, integer=True), default=10,
                    help="seeds for the spread of each figure, 1 to 1000 (1: only the "
                         "stated seed)")
    rp.add_argument("--no-jit", action="store_true", help="do not compile the NMPC")
    rp.add_argument("--overwrite", action="store_true",
                    help="replace complete earlier sets of results of the same runs")
    rp.set_defaults(func=_reproduce)

    from sailnav.sim.bounds import MAX_SIM_DURATION, MAX_SIM_STEPS

    angle = number_arg(-3600.0, 3600.0)
    s = sub.add_parser("simulate", help="simulate the yacht under a heading-hold law",
                       description="Simulate the yacht under a heading-hold law. Every number "
                       "is range-checked (exit code 2); exit code 1 when the run capsized, "
                       "went non-finite or left the domain.")
    s.add_argument("--boat", default=None, help="boat TOML file (default: the 12 m yacht)")
    s.add_argument("--wind-speed", type=number_arg(0.0, 40.0), default=4.0,
                   help="true wind speed, m/s, in [0, 40] (default 4)")
    s.add_argument("--wind-from", type=angle, default=0.0, help="direction the wind comes "
                   "from, deg clockwise from North, in [-3600, 3600]")
    s.add_argument("--heading", type=angle, default=-90.0,
                   help="heading to hold, deg, in [-3600, 3600]")
    s.add_argument("--start-heading", type=angle, default=90.0,
                   help="initial heading, deg, in [-3600, 3600]")
    s.add_argument("--start-speed", type=number_arg(0.0, 15.0), default=3.0,
                   help="initial surge, m/s, in [0, 15]")
    s.add_argument("--sheet", type=number_arg(0.0, 90.0), default=30.0,
                   help="sheet delta_s_bar, deg, in [0, 90]")
    s.add_argument("--duration", type=number_arg(0.0, MAX_SIM_DURATION, lo_open=True),
                   default=40.0, help=f"simulated time, s, in (0, {MAX_SIM_DURATION:g}] (one "
                   f"day) and at most {MAX_SIM_STEPS:.0e} steps")
    s.add_argument("--dt", type=number_arg(1e-4, 1.0), default=0.05,
                   help="internal RK4 step, s, in [1e-4, 1]")
    s.add_argument("--dt-control", type=number_arg(1e-3, 60.0), default=0.2,
                   help="control interval, s, in [1e-3, 60] and at most --duration")
    s.add_argument("--out", default="out/simulate", help="output folder")
    s.set_defaults(func=_simulate)

    q = sub.add_parser("polar", help="the model's steady-state speed polar",
                       description="The model's steady-state speed polar, as a .pol file "
                       "and a figure. Exit code 1 (nothing written) when no steady state "
                       "exists at a wind speed.")
    q.add_argument("--boat", default=None, help="boat TOML file")
    q.add_argument("--tws", type=number_arg(0.0, 40.0, lo_open=True), nargs="+",
                   default=[4.0], help="true wind speeds, m/s, each in (0, 40], distinct")
    q.add_argument("--out", default="out/polar", help="output folder")
    q.set_defaults(func=_polar)

    sc = sub.add_parser("scenarios", help="list the shipped scenarios and studies, or copy one",
                        description="List the shipped scenarios and studies (every command "
                        "that takes a scenario or study file also takes one of these names), "
                        "or copy one out for editing. A study is copied with the shipped "
                        "scenarios it refers to, in the shipped layout (DEST/studies, "
                        "DEST/scenarios).")
    sc.add_argument("action", nargs="?", choices=["list", "copy"], default="list",
                    help="list (default) or copy")
    sc.add_argument("name", nargs="?", default=None, metavar="NAME",
                    help="the scenario or study to copy")
    sc.add_argument("dest", nargs="?", default=None, metavar="DEST",
                    help="scenario: a file or folder (default ./NAME.toml); study: a folder "
                    "(default ./NAME)")
    sc.add_argument("--overwrite", action="store_true", help="replace existing files")
    sc.set_defaults(func=_scenarios)

    rep = sub.add_parser("report", help="a finished study's report as one HTML page",
                         description="Read a finished study folder (the --out of sailnav "
                         "study: ensemble.nc) and write one self-contained HTML page: tables, "
                         "heat maps and, per cell, the trajectories of its runs; figures "
                         "embedded, nothing fetched, opens offline. Exit code 2 when the "
                         "folder holds no finished study.")
    rep.add_argument("study_dir", metavar="STUDY_DIR", help="the study's output folder")
    rep.add_argument("--out", default=None, metavar="FILE",
                     help="the page to write, or a folder for report.html (default "
                     "STUDY_DIR/report.html)")
    rep.add_argument("--no-figures", action="store_true",
                     help="tables only (no heat maps, no trajectory plots)")
    rep.add_argument("--tables", action="store_true",
                     help="write every report file (report.html, report.md, report_*.csv, "
                     "report.json) into the folder --out (default STUDY_DIR), with this "
                     "version's columns")
    rep.set_defaults(func=_report)

    for name, (_, _, text) in _DELEGATED.items():
        sub.add_parser(name, help=text, add_help=False)
    return p


def _dispatch(argv: list[str]) -> int:
    if argv and argv[0] in _DELEGATED:
        mod, fn, _ = _DELEGATED[argv[0]]
        try:
            entry = getattr(importlib.import_module(mod), fn)
        except (ImportError, AttributeError):
            print(f"sailnav {argv[0]}: not available in this installation", file=sys.stderr)
            return int(ExitCode.INTERNAL)
        return int(entry(argv[1:]) or 0)
    args = _parser().parse_args(argv)
    return int(args.func(args) or 0)


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``sailnav`` command; returns the exit status.

    See :mod:`sailnav.exitcodes`: 0 done, 1 a run ended abnormally, 2 bad input, 3 the
    controller failed, 4 results not written, 70 an internal error, 130 interrupted.
    Set ``SAILNAV_DEBUG=1`` to see the traceback of an internal error.
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        with terminate_as_interrupt():
            return _dispatch(argv)
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return int(ExitCode.BAD_INPUT)
    except OutputError as exc:
        print(f"error: results not written: {exc}", file=sys.stderr)
        if exc.kept:
            print("kept: " + ", ".join(str(p) for p in exc.kept), file=sys.stderr)
        return int(ExitCode.OUTPUT)
    except KeyboardInterrupt:
        print("\ninterrupted: finished files are kept", file=sys.stderr)
        return int(ExitCode.INTERRUPTED)
    except MemoryError:
        print("error: out of memory; reduce the problem (grid, horizon, seeds)",
              file=sys.stderr)
        return int(ExitCode.ABNORMAL)
    except Exception as exc:
        if os.environ.get("SAILNAV_DEBUG"):
            raise
        print(f"internal error: {type(exc).__name__}: {exc}\nThis is a bug in sailnav; "
              "rerun with SAILNAV_DEBUG=1 for the traceback and report it.", file=sys.stderr)
        return int(ExitCode.INTERNAL)


if __name__ == "__main__":
    sys.exit(main())
