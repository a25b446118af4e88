"""The study report: per cell and controller, the metrics a user of the boat cares about.

For every (cell, controller) of a study: the arrival rate with its Wilson 95 % interval,
the median time to arrival (over the runs that arrived), the median closest approach, the
median time in the low-controllability zone (|AWA| < 30 deg) and the mean number of solver
fallbacks; for every cell and pair of controllers ``(a, b)`` of the study, the paired
differences ``a - b`` over the seeds (every controller meets the same wind, boat and sensor
noise on a seed) with percentile-bootstrap intervals, and which controller is better on each
metric and whether the interval excludes 0. For a study with a ``[matrix]``, the arrival
rate is also pooled per level of each axis.

:func:`write_report` writes ``report.md``, ``report.html`` (self-contained: styles inline,
figures embedded as base64 PNG, no external resource; per cell a drill-down to its runs'
trajectories), ``report_cells.csv``, ``report_paired.csv``, ``report_factors.csv`` and
``report.json`` (strict JSON, one record per cell and controller). :func:`report_page`
(``sailnav report STUDY_DIR``) writes the page again from a finished study folder.
"""

from __future__ import annotations

import base64
import html
import io
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from sailnav.io import atomic_path, atomic_write_text, dumps_json
from sailnav.study.stats import paired_difference, paired_ratio, wilson_interval

if TYPE_CHECKING:
    import pandas as pd

    from sailnav.study.study import StudyResult

__all__ = [
    "REPORT_METRICS",
    "cell_anchors",
    "cell_table",
    "factor_table",
    "html_report",
    "json_summary",
    "markdown_report",
    "paired_cells",
    "report_page",
    "verdict_table",
    "write_report",
]

REPORT_METRICS: dict[str, tuple[str, str, str]] = {
    "arrived": ("higher", "", "arrived (share of runs)"),
    "arrival_time": ("lower", "s", "time to arrival (runs that arrived)"),
    "min_distance": ("lower", "m", "closest approach"),
    "time_low_controllability": ("lower", "s", "time with |AWA| < 30 deg"),
    "time_low_controllability_stalled": ("lower", "s",
                                         "zone time stalled (surge speed below the floor)"),
    "time_low_controllability_sailing": ("lower", "s",
                                         "zone time sailing (surge speed above the floor)"),
    "fallbacks": ("lower", "", "solver fallbacks"),
}
"""Metrics of the report: which direction is better, unit, description."""

_FAIL = ("capsized", "nonfinite", "left_domain", "error", "timed_out")


def _factors(res: StudyResult) -> dict[str, dict[str, str]]:
    out: dict[str, dict[str, str]] = {}
    for c in res.study["cells"]:
        out.setdefault(c["scenario"], dict(c.get("factors") or {}))
    return out


def _axes(res: StudyResult) -> list[str]:
    m = res.study["study"].get("matrix")
    return [a["name"] for a in m["axes"]] if m else []


def _conf(res: StudyResult) -> float:
    return float(res.study["study"]["statistics"]["confidence"])


def _median(values: np.ndarray) -> float:
    v = values[np.isfinite(values)]
    return float(np.median(v)) if v.size else float("nan")


def _mean(values: np.ndarray) -> float:
    v = values[np.isfinite(values)]
    return float(v.mean()) if v.size else float("nan")


def cell_table(res: StudyResult) -> pd.DataFrame:
    """One row per (cell, controller): runs, arrivals, arrival rate [Wilson CI], medians.

    ``runs``: runs of the cell; ``n``: those that produced metrics (not ``error`` or
    ``timed_out``); ``arrived``: runs that reached the goal (every mark of a mission);
    ``arrival_rate`` = arrived / n with its Wilson interval; ``arrival_time_median`` over the
    runs that arrived; ``min_distance_median``, ``zone_time_median``
    (``time_low_controllability``), ``zone_stalled_mean`` and ``zone_sailing_mean`` (its
    stalled and sailing parts, means) and ``fallbacks_mean`` over the ``n`` runs;
    ``failed``: capsized, diverged, raised or timed out.
    """
    import pandas as pd

    conf = _conf(res)
    facs = _factors(res)
    axes = _axes(res)
    rows = []
    for s in res.scenarios:
        for c in res.controllers:
            sub = res.select(s, c)
            status = [str(v) for v in sub.status.values]
            arr = res.metric(s, c, "arrived")
            ok = np.isfinite(arr)
            n, k = int(ok.sum()), int(np.sum(arr[ok] > 0.5))
            lo, hi = wilson_interval(k, n, conf)
            at = res.metric(s, c, "arrival_time")
            at = at[np.isfinite(at) & (arr > 0.5)]


            fb = res.metric(s, c, "fallbacks")
            fb = fb[np.isfinite(fb)]
            row = {"cell": s, **{a: facs.get(s, {}).get(a, "") for a in axes},
                   "controller": c, "runs": len(status), "n": n, "arrived": k,
                   "arrival_rate": k / n if n else float("nan"), "arrival_lo": lo,
                   "arrival_hi": hi,
                   "arrival_time_median": float(np.median(at)) if at.size else float("nan"),
                   "min_distance_median": _median(res.metric(s, c, "min_distance")),
                   "zone_time_median": _median(res.metric(s, c,
                                                           "time_low_controllability")),
                   "zone_stalled_mean": _mean(res.metric(
                       s, c, "time_low_controllability_stalled")),
                   "zone_sailing_mean": _mean(res.metric(
                       s, c, "time_low_controllability_sailing")),
                   "fallbacks_mean": float(fb.mean()) if fb.size else float("nan"),
                   "failed": int(sum(st in _FAIL for st in status))}
            rows.append(row)
    return pd.DataFrame(rows)


def paired_cells(res: StudyResult, metrics: Sequence[str] = tuple(REPORT_METRICS)
                 ) -> pd.DataFrame:
    """Paired differences ``a - b`` per cell, pair and metric, with bootstrap intervals.

    Pairs are the seeds both controllers ran with finite values (for ``arrival_time``: the
    seeds on which both arrived). ``better``: the controller the mean difference favours
    (``"tie"`` at 0, empty without pairs); ``excludes_zero``: the interval of the mean lies
    on one side of 0. ``rel``, ``rel_lo``, ``rel_hi`` (``arrival_time`` only, NaN
    otherwise): ``mean(a) / mean(b) - 1`` over the same pairs with its bootstrap interval,
    and ``rel_median``, the median pair's ``a / b - 1``
    (:func:`~sailnav.study.stats.paired_ratio`), for targets stated in per cent of ``b``.
    """
    import pandas as pd

    st = res.study["study"]["statistics"]
    rows = []
    for s in res.scenarios:
        for a, b in res.pairs():
            for m in metrics:
                va, vb = res.paired_metric(s, a, b, m)
                if m == "arrival_time":
                    ra, rb = res.paired_metric(s, a, b, "arrived")
                    both = (ra > 0.5) & (rb > 0.5)
                    va, vb = np.where(both, va, np.nan), np.where(both, vb, np.nan)
                d = paired_difference(va, vb, seed=st["seed"], label=f"report/{s}/{a}-{b}/{m}",
                                      n_boot=st["bootstrap"], confidence=st["confidence"])
                mean, lo, hi = d["mean"], d["mean_lo"], d["mean_hi"]
                higher = REPORT_METRICS.get(m, ("lower",))[0] == "higher"
                if not np.isfinite(mean):
                    better = ""
                elif mean == 0:
                    better = "tie"
                else:
                    better = a if (mean > 0) == higher else b
                excl = bool(np.isfinite(lo) and np.isfinite(hi) and (lo > 0 or hi < 0))
                rel = {"rel": float("nan"), "rel_lo": float("nan"), "rel_hi": float("nan"),
                       "rel_median": float("nan")}
                if m == "arrival_time":
                    r = paired_ratio(va, vb, seed=st["seed"], n_boot=st["bootstrap"],
                                     label=f"report/{s}/{a}-{b}/{m}",
                                     confidence=st["confidence"])
                    rel = {k: r[k] for k in rel}
                rows.append({"cell": s, "a": a, "b": b, "metric": m, "n": d["n"],
                             "mean": mean, "lo": lo, "hi": hi, "median": d["median"],
                             "better": better, "excludes_zero": excl, **rel})
    cols = ["cell", "a", "b", "metric", "n", "mean", "lo", "hi", "median", "better",
            "excludes_zero", "rel", "rel_lo", "rel_hi", "rel_median"]
    return pd.DataFrame(rows, columns=cols)


def verdict_table(paired: pd.DataFrame) -> pd.DataFrame:
    """Cell by cell and pair: for each metric, the better controller, ``*`` if CI excludes 0.

    A cell reads e.g. ``aware*`` (aware better, interval excludes 0), ``baseline`` (better on
    average, interval includes 0), ``tie`` or ``-`` (no pairs).
    """
    import pandas as pd

    rows = []
    for (cell, a, b), grp in paired.groupby(["cell", "a", "b"], sort=False):
        row = {"cell": cell, "pair": f"{a} - {b}"}
        for _, r in grp.iterrows():
            row[r.metric] = (r.better + ("*" if r.excludes_zero else "")) if r.better else "-"
        rows.append(row)
    return pd.DataFrame(rows)


def factor_table(res: StudyResult, cells: pd.DataFrame | None = None) -> pd.DataFrame:
    """Arrival rate pooled per matrix axis level and controller (Wilson interval).

    Empty for a study without ``[matrix]``; the extra (non-matrix) cells are left out.
    """
    import pandas as pd

    cells = cell_table(res) if cells is None else cells
    conf = _conf(res)
    rows = []
    for ax in _axes(res):
        sub = cells[cells[ax] != ""]
        for level in dict.fromkeys(sub[ax]):
            for c in res.controllers:
                g = sub[(sub[ax] == level) & (sub.controller == c)]
                n, k = int(g.n.sum()), int(g.arrived.sum())
                lo, hi = wilson_interval(k, n, conf)
                rows.append({"axis": ax, "level": level, "controller": c, "n": n,
                             "arrived": k, "arrival_rate": k / n if n else float("nan"),
                             "arrival_lo": lo, "arrival_hi": hi})
    return pd.DataFrame(rows, columns=["axis", "level", "controller", "n", "arrived",
                                       "arrival_rate", "arrival_lo", "arrival_hi"])


# ------------------------------------------------------------------------ formatting
def _f(v: Any, nd: int = 1) -> str:
    try:
        x = float(v)
    except (TypeError, ValueError):
        return str(v)
    return "n/a" if not np.isfinite(x) else f"{x:.{nd}f}"


def _rate(r: Any) -> str:
    if not r.n:
        return "n/a"
    return f"{r.arrived}/{r.n} = {100 * r.arrival_rate:.0f} % [{100 * r.arrival_lo:.0f}, " \
           f"{100 * r.arrival_hi:.0f}]"


def _cell_rows(cells: pd.DataFrame) -> tuple[list[str], list[list[str]]]:
    head = ["cell", "controller", "arrived [95 % CI]", "t arrival (s)", "closest (m)",
            "zone (s)", "zone stalled / sailing (s, means)", "fallbacks", "failed"]
    body = [[r.cell, r.controller, _rate(r), _f(r.arrival_time_median),
             _f(r.min_distance_median, 2), _f(r.zone_time_median),
             f"{_f(r.zone_stalled_mean)} / {_f(r.zone_sailing_mean)}",
             _f(r.fallbacks_mean, 2), str(r.failed)] for r in cells.itertuples()]
    return head, body


def _relative(r: Any) -> str:
    if not np.isfinite(r.rel):
        return ""
    return f"{100 * r.rel:+.1f} % [{_f(100 * r.rel_lo)}, {_f(100 * r.rel_hi)}]"


def _paired_rows(paired: pd.DataFrame) -> tuple[list[str], list[list[str]]]:
    head = ["cell", "a - b", "metric", "n", "mean [95 % CI]", "better", "CI excludes 0",
            "a / b - 1 [95 % CI]"]
    body = [[r.cell, f"{r.a} - {r.b}", r.metric, str(r.n),
             f"{_f(r.mean, nd)} [{_f(r.lo, nd)}, {_f(r.hi, nd)}]",
             r.better or "-", "yes" if r.excludes_zero else "no", _relative(r)]
            for r in paired.itertuples()
            for nd in [3 if r.metric == "arrived" else 2]]
    return head, body


def _md_table(head: list[str], body: list[list[str]]) -> list[str]:
    esc = [[str(x).replace("|", "\\|") for x in row] for row in body]
    return (["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
            + ["| " + " | ".join(row) + " |" for row in esc])


def _intro(res: StudyResult) -> list[str]:
    spec = res.study["study"]
    st = spec["statistics"]
    ds = res.ensemble
    n_seeds = int(ds.seed_index.max()) + 1 if ds.sizes["run"] else 0
    conf = int(round(100 * st["confidence"]))
    return [f"{spec.get('description') or ''}".strip(),
            f"{len(res.scenarios)} cells x {len(res.controllers)} controllers x {n_seeds} "
            f"paired seeds = {ds.sizes['run']} runs (study seed {spec['seed']}). Arrival "
            f"rate with its Wilson {conf} % interval; time to arrival: median over the runs "
            "that arrived; closest approach, zone time (|AWA| < 30 deg): medians; "
            "fallbacks: mean per run. Paired differences a - b over the seeds, mean with "
            f"its {conf} % percentile-bootstrap interval ({st['bootstrap']} resamples, "
            f"seed {st['seed']}); time to arrival over the seeds on which both arrived. "
            "Verdicts: the controller the mean difference favours, '*' when the interval "
            "excludes 0."]


def markdown_report(res: StudyResult, cells: pd.DataFrame | None = None,
                    paired: pd.DataFrame | None = None) -> str:
    """The report as Markdown: verdicts, per-level arrival, per-cell table, differences."""
    cells = cell_table(res) if cells is None else cells
    paired = paired_cells(res) if paired is None else paired
    spec = res.study["study"]
    lines = [f"# Report: study {spec['name']}", ""]
    lines += [p for p in _intro(res) if p] + [""]
    lines += ["## Verdicts (cell by cell: better controller per metric, * = CI excludes 0)",
              ""]
    verd = verdict_table(paired)
    if len(verd):
        head = list(verd.columns)
        lines += _md_table(head, [[str(r[h]) for h in head] for _, r in verd.iterrows()])
    lines.append("")
    fac = factor_table(res, cells)
    if len(fac):
        lines += ["## Arrival rate per factor level (pooled over the other factors)", ""]
        lines += _md_table(["axis", "level", "controller", "arrived [95 % CI]"],
                           [[r.axis, r.level, r.controller, _rate(r)]
                            for r in fac.itertuples()])
        lines.append("")
    lines += ["## Per cell", ""]
    lines += _md_table(*_cell_rows(cells))
    lines += ["", "## Paired differences", ""]
    lines += _md_table(*_paired_rows(paired))
    lines.append("")
    return "\n".join(lines)


def _png_data_uri(fig: Any, dpi: int = 110) -> str:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight")
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


def _html_table(head: list[str], body: list[list[str]], shade: int | None = None,
                rates: list[float] | None = None, links: list[str] | None = None) -> str:
    """A table; ``links[i]``: the anchor the first cell of row ``i`` points to."""
    out = ["<table><thead><tr>"
           + "".join(f"<th>{html.escape(h)}</th>" for h in head) + "</tr></thead><tbody>"]
    for i, row in enumerate(body):
        tds = []
        for j, x in enumerate(row):
            style = ""
            if shade is not None and j == shade and rates is not None \
                    and np.isfinite(rates[i]):
                r = float(rates[i])
                style = f' style="background: hsl({120 * r:.0f}, 70%, 80%)"'
            text = html.escape(str(x))
            if j == 0 and links is not None and links[i]:
                text = f'<a href="#{links[i]}">{text}</a>'
            tds.append(f"<td{style}>{text}</td>")
        out.append("<tr>" + "".join(tds) + "</tr>")
    out.append("</tbody></table>")
    return "\n".join(out)


_CSS = ("body{font-family:sans-serif;margin:1.5em;max-width:1400px}"
        "table{border-collapse:collapse;margin:0.5em 0 1.5em;font-size:13px}"
        "th,td{border:1px solid #bbb;padding:2px 6px;text-align:left}"
        "th{background:#eee;position:sticky;top:0}img{max-width:100%}"
        "p.note{color:#444;max-width:60em}"
        "details{margin:0.3em 0;border:1px solid #ddd;padding:0.2em 0.6em}"
        "summary{cursor:pointer;font-weight:bold}a{color:#1a5fb4}")

_RUN_COLUMNS = (("arrived", "arrived", 0), ("arrival_time", "t arrival (s)", 1),
                ("min_distance", "closest (m)", 2), ("final_distance", "final (m)", 2),
                ("time_low_controllability", "zone (s)", 1), ("fallbacks", "fallbacks", 0))


def cell_anchors(cells: Sequence[str]) -> dict[str, str]:
    """The page anchor of each cell's drill-down section (``cell-1``, ``cell-2``, ...)."""
    return {c: f"cell-{i + 1}" for i, c in enumerate(dict.fromkeys(cells))}


def _run_rows(res: StudyResult, cell: str) -> tuple[list[str], list[list[str]]]:
    head = ["run", "controller", "seed index", "seed", "status",
            *[label for _, label, _ in _RUN_COLUMNS]]
    body = []
    for c in res.controllers:
        sub = res.select(cell, c)
        for i in range(sub.sizes["run"]):
            vals = [_f(sub[k].values[i], nd) if k in sub else "n/a"
                    for k, _, nd in _RUN_COLUMNS]
            body.append([str(sub.run.values[i]), c, str(int(sub.seed_index.values[i])),
                         str(int(sub.seed.values[i])), str(sub.status.values[i]), *vals])
    return head, body


def _drill_down(res: StudyResult, cell: str, anchor: str, figures: bool) -> str:
    """One cell's section: its runs' realised paths (plan view) and a row per run."""
    import json

    parts = [f'<details id="{anchor}"><summary>{html.escape(cell)}</summary>']
    keep = json.loads(res.ensemble.attrs.get("trajectories", "[]"))
    if figures and "x" in keep and "y" in keep:
        from sailnav.viz._mpl import pyplot
        from sailnav.viz.study_plots import plot_fan

        plt = pyplot()
        with warnings.catch_warnings():  # a time column where every run has ended
            warnings.simplefilter("ignore", RuntimeWarning)
            fig = plot_fan(res, cell)
        parts.append(f'<img alt="{html.escape(cell)}: realised trajectories" '
                     f'src="{_png_data_uri(fig, dpi=80)}">')
        plt.close(fig)
    elif figures:
        parts.append('<p class="note">No trajectory plot: the study did not keep x and y '
                     "(output.keep).</p>")
    parts.append(_html_table(*_run_rows(res, cell)))
    parts.append("</details>")
    return "\n".join(parts)


def html_report(res: StudyResult, cells: pd.DataFrame | None = None,
                paired: pd.DataFrame | None = None, figures: bool = True) -> str:
    """A self-contained HTML page: styles inline, figures as base64 PNG, no external link.

    Sections: heat maps of the arrival rate and the time to arrival, verdicts, arrival rate
    per factor level, the per-cell table (each cell links to its drill-down), the paired
    differences, and per cell a drill-down: the plan view of every kept run's realised path
    per controller, and one row per run (seed, status, metrics). Links are page anchors
    only; ``figures = False`` leaves every image out.
    """
    cells = cell_table(res) if cells is None else cells
    paired = paired_cells(res) if paired is None else paired
    spec = res.study["study"]
    title = f"Report: study {spec['name']}"
    anchors = cell_anchors(res.scenarios)
    parts = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
             f"<title>{html.escape(title)}</title><style>{_CSS}</style></head><body>",
             f"<h1>{html.escape(title)}</h1>"]
    parts += [f'<p class="note">{html.escape(p)}</p>' for p in _intro(res) if p]
    if figures and len(cells):
        from sailnav.viz._mpl import pyplot
        from sailnav.viz.study_plots import plot_arrival_heatmap, plot_cell_heatmap

        plt = pyplot()
        parts.append("<h2>Arrival rate (cells x controllers)</h2>")
        fig = plot_arrival_heatmap(cells, res.controllers)
        parts.append(f'<img alt="arrival rate heat map" src="{_png_data_uri(fig)}">')
        plt.close(fig)
        parts.append("<h2>Median time to arrival (s, runs that arrived)</h2>")
        fig = plot_cell_heatmap(cells, res.controllers, "arrival_time_median",
                                "median time to arrival (s)", fmt="{:.0f}")
        parts.append(f'<img alt="time to arrival heat map" src="{_png_data_uri(fig)}">')
        plt.close(fig)
    verd = verdict_table(paired)
    if len(verd):
        parts.append("<h2>Verdicts (better controller per metric; * = CI excludes 0)</h2>")
        head = list(verd.columns)
        parts.append(_html_table(head, [[str(r[h]) for h in head]
                                        for _, r in verd.iterrows()],
                                 links=[anchors.get(str(c), "") for c in verd.cell]))
    fac = factor_table(res, cells)
    if len(fac):
        parts.append("<h2>Arrival rate per factor level (pooled over the other factors)</h2>")
        parts.append(_html_table(["axis", "level", "controller", "arrived [95 % CI]"],
                                 [[r.axis, r.level, r.controller, _rate(r)]
                                  for r in fac.itertuples()], shade=3,
                                 rates=list(fac.arrival_rate)))
    parts.append("<h2>Per cell</h2>")
    parts.append('<p class="note">A cell\'s name leads to its runs (below).</p>')
    head, body = _cell_rows(cells)
    parts.append(_html_table(head, body, shade=2, rates=list(cells.arrival_rate),
                             links=[anchors.get(str(c), "") for c in cells.cell]))
    parts.append("<h2>Paired differences</h2>")
    parts.append(_html_table(*_paired_rows(paired)))
    parts.append("<h2>Runs per cell</h2>")
    parts.append('<p class="note">Open a cell: the realised paths of its runs (plan view, '
                 "East right, North up; dashed: pointwise median; green: the goal) and one "
                 "row per run.</p>")
    parts += [_drill_down(res, cell, anchors[cell], figures) for cell in res.scenarios]
    parts.append("</body></html>")
    return "\n".join(parts)


def json_summary(res: StudyResult, cells: pd.DataFrame | None = None,
                 paired: pd.DataFrame | None = None) -> str:
    """Strict JSON: the study's labels and one record per (cell, controller).

    Each record holds the cell's factors, the columns of :func:`cell_table` and ``paired``:
    this controller's differences against each other controller it is paired with (sign:
    this minus the other, so ``better`` and ``excludes_zero`` read from its side).
    """
    cells = cell_table(res) if cells is None else cells
    paired = paired_cells(res) if paired is None else paired
    spec = res.study["study"]
    axes = _axes(res)
    records = []
    for r in cells.to_dict(orient="records"):
        rec = {"cell": r["cell"], "controller": r["controller"],
               "factors": {a: r[a] for a in axes if r.get(a)},
               **{k: v for k, v in r.items() if k not in ("cell", "controller", *axes)}}
        comps = []
        for p in paired[paired.cell == r["cell"]].to_dict(orient="records"):
            if r["controller"] not in (p["a"], p["b"]):
                continue
            sign = 1.0 if p["a"] == r["controller"] else -1.0
            lo, hi = sign * p["lo"], sign * p["hi"]
            comp = {"other": p["b"] if sign > 0 else p["a"], "metric": p["metric"],
                    "n": int(p["n"]), "mean": sign * p["mean"],
                    "lo": min(lo, hi), "hi": max(lo, hi), "better": p["better"],
                    "excludes_zero": bool(p["excludes_zero"])}
            if np.isfinite(p["rel"]):
                # from the other side: mean(b) / mean(a) - 1 (the interval's ends swap)
                inv = (lambda q: q) if sign > 0 else (lambda q: 1.0 / (1.0 + q) - 1.0)
                ends = sorted(inv(p[k]) for k in ("rel_lo", "rel_hi"))
                comp.update(rel=inv(p["rel"]), rel_lo=ends[0], rel_hi=ends[1],
                            rel_median=inv(p["rel_median"]))
            comps.append(comp)
        rec["paired"] = comps
        records.append(rec)
    doc = {"study": spec["name"], "confidence": spec["statistics"]["confidence"],
           "axes": axes, "controllers": res.controllers, "cells": res.scenarios,
           "metrics": {k: {"better": v[0], "unit": v[1], "description": v[2]}
                       for k, v in REPORT_METRICS.items()},
           "records": records}
    return dumps_json(doc, indent=1)


def write_report(res: StudyResult, out: str | Path, figures: bool = True) -> dict[str, Path]:
    """Write the report files into ``out`` (atomically) and return their paths."""
    out = Path(out)
    cells = cell_table(res)
    paired = paired_cells(res)
    files = {"markdown": out / "report.md", "html": out / "report.html",
             "cells": out / "report_cells.csv", "paired": out / "report_paired.csv",
             "factors": out / "report_factors.csv", "json": out / "report.json"}
    for key, table in (("cells", cells), ("paired", paired),
                       ("factors", factor_table(res, cells))):
        with atomic_path(files[key]) as tmp:
            table.to_csv(tmp, index=False)
    atomic_write_text(files["markdown"], markdown_report(res, cells, paired))
    atomic_write_text(files["html"], html_report(res, cells, paired, figures=figures))
    atomic_write_text(files["json"], json_summary(res, cells, paired))
    return files


def report_page(study_dir: str | Path, out: str | Path | None = None,
                figures: bool = True, tables: bool = False) -> Path:
    """``sailnav report STUDY_DIR``: the HTML page of a finished study folder.

    Reads ``STUDY_DIR/ensemble.nc`` (written when every run of the study is gathered) and
    writes :func:`html_report` to ``out`` (default ``STUDY_DIR/report.html``; an existing
    folder receives ``report.html``), atomically.
    The output folder is checked before the page is drawn.
    ``tables = True`` (``--tables``) writes every report file of :func:`write_report`
    (the page, ``report.md``, ``report_*.csv``, ``report.json``) into the folder ``out``
    (default ``STUDY_DIR``) and returns the page's path: a study finished with an older
    version of sailnav gets today's columns without rerunning a run.

    Raises
    ------
    sailnav.errors.ConfigError
        ``study_dir`` is not a folder, holds no finished study (no ``ensemble.nc``) or its
        ensemble cannot be read as a study's.
    sailnav.errors.OutputError
        The page cannot be written.
    """
    from sailnav.errors import ConfigError, OutputError
    from sailnav.io import ensure_writable
    from sailnav.study.study import StudyResult

    folder = Path(study_dir)
    where = f"STUDY_DIR {folder}"
    if not folder.is_dir():
        what = "does not exist" if not folder.exists() else "is not a folder"
        raise ConfigError(f"{where}: {what} (give the --out folder of a finished sailnav "
                          "study)", source=str(folder), key="STUDY_DIR")
    ens = folder / "ensemble.nc"
    if not ens.is_file():
        why = ("holds run records but no ensemble.nc: the study has not finished; rerun the "
               "same sailnav study command to finish it") if (folder / "runs").is_dir() \
            else "holds no ensemble.nc: not the output folder of a sailnav study"
        raise ConfigError(f"{where}: {why}", source=str(ens), key="STUDY_DIR")
    try:
        res = StudyResult.load(ens)
        _ = res.study["study"]["name"], res.study["cells"], res.controllers
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ConfigError(f"{where}: {ens.name} cannot be read as a study's ensemble "
                          f"({type(exc).__name__}: {exc})", source=str(ens),
                          key="STUDY_DIR") from None
    if tables:
        dest = Path(out) if out is not None else folder
        if dest.exists() and not dest.is_dir():
            raise ConfigError(f"--out {dest}: with --tables --out names a folder, and this "
                              "is a file", source=str(dest), key="--out")
        ensure_writable(dest, "--out")
        try:
            return write_report(res, dest, figures=figures)["html"]
        except OSError as exc:
            raise OutputError(f"--out {dest}: cannot write the report "
                              f"({exc.strerror or exc})", path=dest) from exc
    target = Path(out) if out is not None else folder / "report.html"
    if target.is_dir():
        target = target / "report.html"
    ensure_writable(target.parent, "--out")
    page = html_report(res, figures=figures)
    try:
        return atomic_write_text(target, page)
    except OSError as exc:
        raise OutputError(f"--out {target}: cannot write the page ({exc.strerror or exc})",
                          path=target) from exc
