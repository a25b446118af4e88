"""Screen controller settings on cells of the robustness matrix, paired seeds.

The tables of ``docs/tuning.md`` come from this script: each named cell of
``studies/robustness.toml`` (its resolved scenario) is run for each controller kind and each
of the study's first ``--seeds`` seeds, once per setting; a setting is a JSON object of
overrides of the ``[controller.nmpc]`` table, with an optional ``"_scenario"`` entry of
scenario-level overrides. Every setting meets the same winds, boats and noise (the study's
seeds). The script prints one Markdown row per (cell, controller, setting): arrival rate,
mean time to arrival of the runs that arrive, mean closest approach, mean time with
|AWA| < 30 deg, fallbacks summed, and the mean controller step (ms; a loaded machine inflates
it, so compare settings by the figures of a benchmark, not by this column).

Usage::

    python benchmarks/screen_settings.py --cells light_gusty-nominal-perfect \\
        --kinds aware --seeds 3 \\
        --setting 'default={}' --setting 'gate={"constraints": {"surge_gate": "attainable"}}' \\
        [--json OUT.json]
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

import numpy as np

from sailnav.data import find
from sailnav.study.closedloop import run
from sailnav.study.spec import load_study


def _merge(a: dict[str, Any], b: dict[str, Any]) -> dict[str, Any]:
    out = dict(a)
    for k, v in b.items():
        out[k] = _merge(dict(out.get(k, {})), v) if isinstance(v, dict) else v
    return out


def _scenario(cell: Any, overrides: dict[str, Any]) -> Any:
    sc = cell.scenario
    overrides = dict(overrides)
    scenario_level = overrides.pop("_scenario", None)
    changes: dict[str, Any] = dict(scenario_level or {})
    if overrides:
        nmpc = sc.controller.nmpc.model_dump(mode="json", exclude_unset=True)
        changes = _merge(changes, {"controller": {"nmpc": _merge(nmpc, overrides)}})
    return sc.with_changes(**changes) if changes else sc


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--study", default="robustness", help="shipped study name or file")
    ap.add_argument("--cells", required=True, help="comma-separated cell names")
    ap.add_argument("--kinds", default="aware,baseline", help="comma-separated controllers")
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--setting", action="append", required=True,
                    help="LABEL=JSON overrides of [controller.nmpc] (repeat)")
    ap.add_argument("--json", help="also write every run's metrics here")
    args = ap.parse_args(argv)
    study = load_study(find("studies", args.study))
    settings = []
    for s in args.setting:
        label, _, text = s.partition("=")
        settings.append((label, json.loads(text or "{}")))
    print("| cell | controller | setting | arrived | t arrival | closest | zone s | fallbacks "
          "| step ms |")
    print("|---|---|---|---|---|---|---|---|---|")
    records = []
    for name in args.cells.split(","):
        for kind in args.kinds.split(","):
            matches = [c for c in study.cells if c.scenario_name == name and c.controller == kind]
            if not matches:
                print(f"no cell {name!r} with controller {kind!r}", file=sys.stderr)
                return 2
            for label, overrides in settings:
                sc = _scenario(matches[0], overrides)
                rows = [run(sc, seed).metrics for seed in study.seeds[:args.seeds]]
                records += [{"cell": name, "kind": kind, "setting": label, **m} for m in rows]
                arr = [m["arrival_time"] for m in rows if m["arrived"] == 1.0]
                print(f"| {name} | {kind} | {label} | "
                      f"{np.mean([m['arrived'] for m in rows]):.2f} | "
                      f"{np.mean(arr) if arr else float('nan'):.1f} | "
                      f"{np.mean([m['min_distance'] for m in rows]):.2f} | "
                      f"{np.mean([m['time_low_controllability'] for m in rows]):.1f} | "
                      f"{int(sum(m['fallbacks'] for m in rows))} | "
                      f"{np.mean([m['step_ms_median'] for m in rows]):.1f} |", flush=True)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(records, fh, default=float)
    return 0


if __name__ == "__main__":
    sys.exit(main())
