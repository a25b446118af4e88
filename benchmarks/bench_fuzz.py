"""Fuzzing figures: inputs tried per loader and per command, and how each one ended.

Collecting mode: a seeded random mutator drives the same mutation functions as the
property tests (tests/fuzz) and classifies every outcome instead of stopping at the first
failure, so the counts are complete even while defects remain. Prints, per loader and per
command: inputs tried, loaded/ran, cleanly rejected, tracebacks, hangs, silent garbage
(loaded with non-finite values), errors that do not name the file or the key, and writes
outside ``--out`` (target 0 for all but the first two), then the distinct failures.

    python benchmarks/bench_fuzz.py                       # 1000 per loader, 25 per command
    python benchmarks/bench_fuzz.py --loaders 200 --commands 0
    python benchmarks/bench_fuzz.py --pytest              # also the thorough hypothesis run

``--pytest`` also runs ``pytest tests/fuzz`` with ``HYPOTHESIS_PROFILE=thorough``.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from collections import Counter, defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT / "src"))
os.environ.setdefault("MPLBACKEND", "Agg")

from fuzz.cli_cases import (  # noqa: E402
    COMMANDS,
    TIME_LIMITS,
    allowed_outputs,
    make_cli_case,
    prepare_workspace,
)
from fuzz.harness import FAILURES, check_loader, run_cli, warm_imports  # noqa: E402
from fuzz.strategies import KINDS, RandomChooser, make_case, write_case  # noqa: E402

COLUMNS = ("ok", "rejected", "traceback", "hang", "garbage", "no-file", "no-key", "escape")


def _signature(detail: str) -> str:
    """A failure's cause without its input (exception type and location)."""
    if "(at " in detail:
        return detail.split(":")[0] + " at " + detail.rsplit("(at ", 1)[1].rstrip(")")
    return detail[:90]


def fuzz_loaders(n: int, seed: int) -> tuple[dict, dict]:
    counts: dict[str, Counter] = {}
    failures: dict[tuple, list] = defaultdict(list)
    for kind in KINDS:
        c = Counter()
        t0 = time.perf_counter()
        with tempfile.TemporaryDirectory(prefix="sailnav-bench-fuzz-") as tmp:
            folder = Path(tmp).resolve()
            for i in range(n):
                case = make_case(kind, RandomChooser(seed * 1_000_003 + i))
                path = write_case(case, folder)
                out = check_loader(kind, case, path)
                c[out.category] += 1
                if out.failed:
                    failures[(kind, out.category, _signature(out.detail))].append(
                        (case.describe(), out.detail))
        c["seconds"] = time.perf_counter() - t0
        counts[kind] = c
    return counts, failures


def fuzz_commands(n: int, seed: int, only: list[str] | None = None,
                  verbose: bool = False) -> tuple[dict, dict]:
    warm_imports()
    counts: dict[str, Counter] = {}
    failures: dict[tuple, list] = defaultdict(list)
    for cmd in only or COMMANDS:
        c = Counter()
        t0 = time.perf_counter()
        for i in range(n):
            with tempfile.TemporaryDirectory(prefix="sailnav-bench-cli-") as tmp:
                ws = prepare_workspace(Path(tmp))
                case = make_cli_case(cmd, RandomChooser(seed * 7_000_003 + i), ws)
                out = run_cli(case.argv, ws.root, ws.cwd, allowed_outputs(case.argv, ws.cwd),
                          TIME_LIMITS[cmd])
            c[out.category] += 1
            if verbose:
                print(f"    {out.category:9s} {out.seconds:5.1f} s  {case.describe()[:200]}"
                      f"  -> {out.detail[:160]}", flush=True)
            if out.failed:
                failures[(cmd, out.category, _signature(out.detail))].append(
                    (case.describe(), out.detail))
        c["seconds"] = time.perf_counter() - t0
        counts[cmd] = c
        print(f"  {cmd}: {n} calls in {c['seconds']:.0f} s", flush=True)
    return counts, failures


def _table(title: str, counts: dict) -> None:
    print(f"\n{title}")
    print(f"{'':10s} {'tried':>6s} " + " ".join(f"{c:>9s}" for c in COLUMNS) + "   seconds")
    tot = Counter()
    for name, c in counts.items():
        tried = sum(c[k] for k in COLUMNS)
        tot.update({k: c[k] for k in COLUMNS})
        print(f"{name:10s} {tried:6d} " + " ".join(f"{c[k]:9d}" for k in COLUMNS)
              + f"   {c['seconds']:7.1f}")
    print(f"{'total':10s} {sum(tot.values()):6d} " + " ".join(f"{tot[k]:9d}" for k in COLUMNS))
    bad = sum(tot[k] for k in FAILURES)
    print(f"failures (traceback + hang + garbage + unnamed + escape): {bad} (target 0)")


def _failures(failures: dict, per: int) -> None:
    if not failures:
        return
    print(f"\ndistinct failures ({len(failures)}; example input of each):")
    for (who, cat, sig), items in sorted(failures.items(), key=lambda kv: (kv[0][0], kv[0][1])):
        desc, detail = items[0]
        print(f"- [{who}] {cat} x{len(items)}: {sig}\n    e.g. {desc[:160]}\n"
              f"    -> {detail[:240]}")


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--loaders", type=int, default=1000, help="inputs per loader")
    p.add_argument("--commands", type=int, default=25, help="calls per subcommand")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--only", nargs="+", choices=COMMANDS, help="fuzz only these commands")
    p.add_argument("--verbose", action="store_true", help="print every call")
    p.add_argument("--pytest", action="store_true",
                   help="also run pytest tests/fuzz with HYPOTHESIS_PROFILE=thorough")
    a = p.parse_args()
    t0 = time.perf_counter()
    if a.loaders:
        counts, fails = fuzz_loaders(a.loaders, a.seed)
        _table(f"loaders: {a.loaders} mutated inputs each", counts)
        _failures(fails, 1)
    if a.commands:
        print(f"\ncommands: {a.commands} mutated calls each (forked, time limits "
              f"{min(TIME_LIMITS.values()):.0f}-{max(TIME_LIMITS.values()):.0f} s)")
        counts, fails = fuzz_commands(a.commands, a.seed, a.only, a.verbose)
        _table(f"commands: {a.commands} mutated calls each", counts)
        _failures(fails, 1)
    if a.pytest:
        env = {**os.environ, "HYPOTHESIS_PROFILE": "thorough", "PYTHONPATH": str(ROOT / "src")}
        t1 = time.perf_counter()
        r = subprocess.run([sys.executable, "-m", "pytest", "tests/fuzz", "-q", "-p",
                            "no:randomly"], cwd=ROOT, env=env, capture_output=True, text=True)
        tail = r.stdout.strip().splitlines()[-1] if r.stdout.strip() else r.stderr[-300:]
        print(f"\npytest tests/fuzz (thorough profile): {tail} in "
              f"{time.perf_counter() - t1:.0f} s")
    print(f"\ntotal {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
