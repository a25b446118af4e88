"""The ``run``, ``reproduce`` and ``demo`` commands: scenarios in, files and tables out."""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np

from sailnav.data import KINDS, find, folder, names, shipped
from sailnav.errors import ConfigError
from sailnav.io import RunFiles, atomic_write_text, ensure_writable
from sailnav.study.closedloop import check_seed, run
from sailnav.study.result import LOW_CONTROLLABILITY_DEG, RunResult, run_id_of
from sailnav.study.scenario import Scenario, load_scenario

__all__ = ["PAPER_CASES", "copy_shipped", "demo", "prepare", "reproduce", "run_one",
           "scenario_path", "shipped_table", "spread_seeds", "study_path", "verdict"]

MAX_SPREAD_SEEDS = 1000
"""Most seeds ``sailnav reproduce --seeds`` runs per case."""

PAPER_CASES = (
    "side_wind_deterministic", "side_wind_deterministic_waves", "side_wind_stochastic",
    "side_wind_stochastic_waves", "tacking_deterministic", "tacking_deterministic_waves",
    "tacking_stochastic", "tacking_stochastic_waves", "comparison",
)
"""The paper's nine cases, shipped as ``sailnav/data/scenarios/<case>.toml``."""


def scenario_path(name: str | Path) -> Path:
    """The scenario file ``name`` names: a path, or a shipped scenario by name.

    ``name`` is an existing file, the name of a shipped scenario (``tacking_deterministic``,
    see ``sailnav scenarios``) or ``scenarios/<name>.toml`` of the shipped set; anything else
    is returned as a path for the loader to report (:func:`sailnav.data.find`).
    """
    return find("scenarios", name)


def _case(name: str) -> Path:
    """A shipped scenario by name, whatever the working directory holds."""
    path = shipped("scenarios", name)
    if path is None:  # pragma: no cover - an installation without its package data
        raise FileNotFoundError(f"the shipped scenario {name!r} is missing from this "
                                "installation (sailnav/data/scenarios)")
    return path


def study_path(name: str | Path) -> Path:
    """The study file ``name`` names: a path, or a shipped study by name (``comparison_200``)."""
    return find("studies", name)


def spread_seeds(scenario: Scenario, n: int) -> list[int]:
    """``n`` run seeds derived from the scenario's seed (``SeedSequence(seed).spawn``)."""
    kids = np.random.SeedSequence(scenario.seed).spawn(n)
    return [int(k.generate_state(1)[0]) for k in kids]


def _progress_bar(total: int, desc: str):  # noqa: ANN202
    from tqdm import tqdm

    bar = tqdm(total=total, desc=desc, unit="step", leave=False, dynamic_ncols=True)

    def cb(k: int, n: int) -> None:
        bar.update(k - bar.n)
        if k >= n:
            bar.close()

    return cb, bar


def prepare(path: str | Path, controller: str | None = None,
            jit: bool | None = None) -> Scenario:
    """The scenario of ``path`` (a file or a shipped name) with the command's overrides."""
    sc = load_scenario(scenario_path(str(path)))
    changes: dict = {}
    if controller is not None:
        changes["controller"] = {"kind": controller}
    if jit is not None:
        changes.setdefault("controller", {})["nmpc"] = {"jit": jit}
    return sc.with_changes(**changes) if changes else sc


def _checked_files(sc: Scenario, seed: int, out: Path, overwrite: bool) -> RunFiles:
    """The run's files in ``out``, checked before computing (writable, nothing replaced)."""
    run_id, identity = run_id_of(sc.resolved(), seed)
    files = RunFiles(out, run_id, overwrite=overwrite, identity=identity)
    files.check()
    return files


def _report(res: RunResult) -> None:
    for w in res.warnings():
        print(f"WARNING: {res.run_id}: {w}", file=sys.stderr, flush=True)


def run_one(path: str | Path, seed: int | None = None, out: str | Path = "out/run",
            controller: str | None = None, progress: bool = True,
            jit: bool | None = None, animate: bool = False,
            overwrite: bool = False) -> RunResult:
    """``sailnav run``: one run with a progress bar, a summary and the files.

    The output folder is checked (writable; no complete set of the same run replaced unless
    ``overwrite``) before anything is computed, and the run's lock is held from then on.
    The summary is printed before the files are written, so it survives a failed write.
    """
    sc = prepare(path, controller, jit)
    seed = check_seed(sc.seed if seed is None else seed, sc.source)
    files = _checked_files(sc, seed, Path(out), overwrite)
    with files.claimed():
        n = int(round(sc.duration / sc.sim.dt_control))
        cb, bar = _progress_bar(n, sc.name) if progress else (None, None)
        try:
            res = run(sc, seed, progress=cb)
        finally:
            if bar is not None:
                bar.close()
        print(res.summary(), flush=True)
        _report(res)
        written = res.save(out, overwrite=overwrite, figures=True, animation=animate)
    print("wrote " + ", ".join(str(p) for k, p in written.items()
                               if not k.startswith("figure_")) + " and figures")
    return res


def _fmt(v: float, nd: int = 3) -> str:
    return "n/a" if v is None or not math.isfinite(v) else f"{v:.{nd}f}"


def _paper_runs(jit: bool | None) -> list[tuple[str, str, Scenario]]:
    """(case, controller, scenario) of the paper's cases; the comparison with both."""
    out = []
    for name in PAPER_CASES:
        sc = load_scenario(_case(name))
        if jit is not None:
            sc = sc.with_changes(controller={"nmpc": {"jit": jit}})
        kinds = ("baseline", "aware") if name == "comparison" else (sc.controller.kind,)
        for kind in kinds:
            s = sc.with_changes(controller={"kind": kind}) if kind != sc.controller.kind else sc
            out.append((name, kind, s))
    return out


def reproduce(out: str | Path = "out/reproduce", n_seeds: int = 1, progress: bool = True,
              jit: bool | None = None, overwrite: bool = False
              ) -> tuple[str, list[RunResult]]:
    """``sailnav reproduce``: the nine cases, our figure next to the paper's.

    For each tracking case the path RMSE of the scenario's seed is reported; with
    ``n_seeds > 1`` also its mean, standard deviation and range over that many derived
    seeds. The comparison case runs both controllers. Every stated-seed run is saved (with
    its figures) under ``<out>/runs``; the output folder is checked for all of them before
    the first run starts.

    Returns
    -------
    tuple
        The Markdown table (also written to ``<out>/reproduce.md``) and the stated-seed runs.
    """
    out = Path(out)
    if not 1 <= n_seeds <= MAX_SPREAD_SEEDS:
        raise ConfigError(f"--seeds {n_seeds}: give 1 to {MAX_SPREAD_SEEDS}", key="--seeds")
    ensure_writable(out)
    cases = _paper_runs(jit)
    for _, _, s in cases:
        _checked_files(s, s.seed, out / "runs", overwrite)
    rows = ["| case | paper | ours (stated seed) | spread over seeds | final distance (m) "
            "| status |", "|---|---|---|---|---|---|"]
    comparison: dict[str, list[RunResult]] = {}
    mains: list[RunResult] = []
    for name, kind, s in cases:
        t0 = time.perf_counter()
        main = run(s)
        _report(main)
        main.save(out / "runs", overwrite=overwrite, figures=True)
        mains.append(main)
        seeds = spread_seeds(s, n_seeds) if n_seeds > 1 else []
        extra = [run(s, sd) for sd in seeds]
        if name == "comparison":
            comparison[kind] = [main, *extra]
        key = "final_distance" if name == "comparison" else "rmse_path"
        vals = np.array([r.metrics[key] for r in extra])
        spread = (f"{vals.mean():.3f} +- {vals.std(ddof=1):.3f} "
                  f"[{vals.min():.3f}, {vals.max():.3f}] (n={len(vals)})"
                  if len(vals) > 1 else "-")
        paper = s.paper.rmse
        if name == "comparison":
            paper = s.paper.final_distance if kind == "aware" \
                else s.paper.final_distance_baseline
        label = f"{name} ({kind})"
        what = "final distance" if name == "comparison" else "path RMSE"
        rows.append(f"| {label} | {what} {_fmt(paper, 3)} m | {_fmt(main.metrics[key])} m "
                    f"| {spread} | {_fmt(main.metrics['final_distance'], 2)} "
                    f"| {main.status} |")
        if progress:
            print(f"{label}: {main.summary()} ({time.perf_counter() - t0:.1f} s)",
                  flush=True)
    md = "\n".join([
        "# The paper's cases, reproduced",
        "",
        "Path RMSE: RMS distance from the realised position to the nearest point of the "
        "reference path (the plan rolled out in the realised wind). Comparison case: "
        "distance to the goal at the end of the 45 s.",
        "",
        *rows,
        "",
    ])
    if comparison:
        from sailnav.viz.run_plots import plot_comparison

        b, a = comparison["baseline"][0], comparison["aware"][0]
        plot_comparison([b, a], ["baseline (constraints off)", "aware (constraints on)"],
                        out / "figures" / "comparison")
        md += (f"\nComparison, stated seed: time with |apparent wind angle| < "
               f"{LOW_CONTROLLABILITY_DEG:.0f} deg: baseline "
               f"{b.metrics['time_low_controllability']:.1f} s, aware "
               f"{a.metrics['time_low_controllability']:.1f} s; closest approach to the "
               f"goal: baseline {b.metrics['min_distance']:.2f} m, aware "
               f"{a.metrics['min_distance']:.2f} m (a sailboat cannot stop: after the "
               "plan's arrival both sail on past the goal).\n")
    atomic_write_text(out / "reproduce.md", md)
    return md, mains


def demo(out: str | Path = "out/demo", progress: bool = True) -> dict[str, RunResult]:
    """``sailnav demo``: the comparison case, baseline vs controllability-aware.

    The demo's folder is its own: a rerun replaces the demo's previous results of the same
    identity (other files in the folder are never touched).
    """
    out = Path(out)
    sc = load_scenario(_case("comparison"))
    runs = [(kind, label, sc.with_changes(controller={"kind": kind}))
            for kind, label in (("baseline", "constraints off"), ("aware", "constraints on"))]
    for _, _, s in runs:
        _checked_files(s, s.seed, out, overwrite=True)
    results = {}
    for kind, label, s in runs:
        n = int(round(s.duration / s.sim.dt_control))
        cb, bar = _progress_bar(n, f"{kind}") if progress else (None, None)
        t0 = time.perf_counter()
        try:
            res = run(s, progress=cb)
        finally:
            if bar is not None:
                bar.close()
        _report(res)
        res.save(out, overwrite=True, figures=True)
        results[kind] = res
        m = res.metrics
        arrival = (f"arrived at {m['arrival_time']:.1f} s" if m["arrived"]
                   else "did not arrive")
        print(f"{kind:8s} ({label}): {arrival} (radius {s.goal.radius:g} m), final point "
              f"({m['final_x']:.2f}, {m['final_y']:.2f}) m, final distance to the goal "
              f"{m['final_distance']:.2f} m (closest {m['min_distance']:.2f} m), "
              f"{m['time_low_controllability']:.1f} s with |apparent wind angle| < "
              f"{LOW_CONTROLLABILITY_DEG:.0f} deg, step ms median {m['step_ms_median']:.1f} "
              f"(solve {m['solve_ms_median']:.1f}), {m['fallbacks']} fallbacks "
              f"({time.perf_counter() - t0:.1f} s)", flush=True)
    from sailnav.viz.run_plots import plot_comparison

    plot_comparison([results["baseline"], results["aware"]],
                    ["baseline (constraints off)", "aware (constraints on)"],
                    out / "comparison")
    b, a = results["baseline"].metrics, results["aware"].metrics
    ratio = b["final_distance"] / max(a["final_distance"], 1e-9)
    p = sc.paper
    print(f"paper: aware {_fmt(p.final_distance, 2)} m vs baseline "
          f"{_fmt(p.final_distance_baseline, 2)} m from the goal. Here: aware "
          f"{a['final_distance']:.2f} m vs baseline {b['final_distance']:.2f} m "
          f"(ratio {ratio:.1f}); figures in {out}/")
    for line in verdict(a, b):
        print(line)
    return results


_VERDICT = (
    # metric, label, lower is better, unit, tolerance for "the same"
    ("arrived", "arrival", False, "", 0.5),
    ("arrival_time", "time to arrival", True, " s", 0.05),
    ("min_distance", "closest approach", True, " m", 0.05),
    ("final_distance", "distance at the end", True, " m", 0.05),
    ("time_low_controllability", "time with |AWA| < 30 deg", True, " s", 0.05),
    ("fallbacks", "solver fallbacks", True, "", 0.5),
)


def verdict(aware: dict, baseline: dict) -> list[str]:
    """One line per metric the demo prints: which controller did better, in plain words."""
    out = []
    for key, label, lower, unit, tol in _VERDICT:
        a, b = float(aware[key]), float(baseline[key])
        if key == "arrived":
            word = {(1, 1): "both arrived", (0, 0): "neither arrived",
                    (1, 0): "aware better: only the aware controller arrived",
                    (0, 1): "baseline better: only the baseline arrived"}[(int(a), int(b))]
            out.append(f"  {label}: {word}")
            continue
        if not (math.isfinite(a) and math.isfinite(b)):
            sa, sb = (f"{v:.2f}{unit}" if math.isfinite(v) else "none" for v in (a, b))
            out.append(f"  {label}: not comparable (aware {sa}, baseline {sb})")
            continue
        if abs(a - b) <= tol:
            word = "the same"
        else:
            word = "aware better" if (a < b) == lower else "baseline better"
        out.append(f"  {label}: {word} (aware {a:.2f}{unit}, baseline {b:.2f}{unit})")
    return out


# ------------------------------------------------------------------ shipped files
def _description(path: Path) -> str:
    import tomllib

    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):  # pragma: no cover
        return ""
    return str(doc.get("description", "")).strip()


def shipped_table() -> list[tuple[str, str, str]]:
    """``(kind, name, description)`` of every shipped scenario and study, by kind and name."""
    return [(kind, name, _description(folder(kind) / f"{name}.toml"))
            for kind in KINDS for name in names(kind)]


def copy_shipped(name: str, dest: str | Path | None = None,
                 overwrite: bool = False) -> list[Path]:
    """``sailnav scenarios copy``: copy a shipped scenario or study out for editing.

    A scenario (its boat is a shipped name) is written to ``dest``: a file, or a folder that
    receives ``<name>.toml``; default ``./<name>.toml``. A study names its scenarios
    relative to itself (``../scenarios/...``), so it is copied with the shipped scenarios, in
    the shipped layout: ``<dest>/studies/<name>.toml`` and ``<dest>/scenarios/*.toml``
    (default ``dest``: ``./<name>``); the copy then runs as it is.

    Returns
    -------
    list of Path
        The files written.

    Raises
    ------
    sailnav.errors.ConfigError
        ``name`` is not a shipped scenario or study (the message lists them).
    sailnav.errors.OutputError
        A file would be replaced (without ``overwrite``) or cannot be written.
    """
    from sailnav.errors import OutputError

    scenario, study = shipped("scenarios", name), shipped("studies", name)
    if scenario is None and study is None:
        listed = ", ".join(names("scenarios") + names("studies"))
        raise ConfigError(f"NAME {name!r}: not a shipped scenario or study; one of {listed} "
                          "(sailnav scenarios lists them)", key="NAME")
    pairs: list[tuple[Path, Path]] = []
    if scenario is not None:
        target = Path(dest) if dest is not None else Path(f"{scenario.stem}.toml")
        if target.is_dir() or (dest is not None and str(dest).endswith(("/", "\\"))):
            target = target / f"{scenario.stem}.toml"
        pairs.append((scenario, target))
    else:
        assert study is not None
        root = Path(dest) if dest is not None else Path(study.stem)
        pairs.append((study, root / "studies" / study.name))
        pairs += [(p, root / "scenarios" / p.name)
                  for p in sorted(folder("scenarios").glob("*.toml"))]
    clash = [t for _, t in pairs if t.exists()]
    if clash and not overwrite:
        raise OutputError(f"{clash[0]} exists ({len(clash)} file(s) would be replaced); "
                          "give another destination or --overwrite", path=clash[0])
    for folder_ in dict.fromkeys(t.parent for _, t in pairs):
        ensure_writable(folder_, "DEST")
    for src, target in pairs:
        if target.is_dir():
            raise OutputError(f"{target} is a folder", path=target)
        atomic_write_text(target, src.read_text(encoding="utf-8"))
    return [t for _, t in pairs]
