"""Hardening figures: workers after SIGKILL of a study, a study with a run that never ends in
time, and output safety (writes outside --out, replaced results, partial sets).

Prints, with the targets:

- seconds from SIGKILL of ``sailnav study`` (local pool, two workers inside real runs) until
  every worker process is gone (target <= 5 s);
- a study whose second scenario runs far longer than its ``run_timeout``: it finishes, that
  run is recorded ``timed_out``, the exit code is 1;
- ``sailnav run`` with a scenario named ``../../escape/evil``: files outside ``--out``
  (target 0); a rerun without ``--overwrite``: results replaced (target 0); a run killed
  while writing: sets that verify as complete without being so (target 0).

    python benchmarks/bench_hardening.py
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import psutil

ROOT = Path(__file__).resolve().parents[1]
TINY = ROOT / "tests" / "data" / "tiny_scenario.toml"
CLI = [sys.executable, "-m", "sailnav.cli"]


def _workers(driver: psutil.Process) -> list[psutil.Process]:
    out = []
    for p in driver.children(recursive=True):
        try:
            cmd = " ".join(p.cmdline())
        except psutil.Error:
            continue
        if "resource_tracker" not in cmd:
            out.append(p)
    return out


def _gone(p: psutil.Process) -> bool:
    try:
        return p.status() == psutil.STATUS_ZOMBIE
    except psutil.NoSuchProcess:
        return True


def sigkill_study(tmp: Path) -> float:
    """Seconds from SIGKILL of a running study until every worker is gone."""
    study = tmp / "kill.toml"
    study.write_text(f'name = "kill"\nseed = 1\nn_seeds = 40\n'
                     f'scenarios = [{{ path = "{TINY}", overrides = {{ duration = 60.0 }} }}]\n'
                     '[[controllers]]\nkind = "los"\n[output]\nfigures = false\n')
    proc = subprocess.Popen([*CLI, "study", str(study), "--workers", "2", "--no-progress",
                             "--out", str(tmp / "kill_out")], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    driver = psutil.Process(proc.pid)
    workers: list[psutil.Process] = []
    t0 = time.monotonic()
    while time.monotonic() - t0 < 120 and len(workers) < 2:
        time.sleep(0.2)
        workers = _workers(driver)
    time.sleep(5.0)  # inside real runs
    os.kill(proc.pid, signal.SIGKILL)
    t_kill = time.monotonic()
    proc.wait()
    while time.monotonic() - t_kill < 30 and not all(_gone(w) for w in workers):
        time.sleep(0.05)
    elapsed = time.monotonic() - t_kill
    for w in workers:
        if not _gone(w):
            w.kill()
    print(f"  {len(workers)} workers, all gone {elapsed:.2f} s after SIGKILL of the driver")
    return elapsed


def timed_out_study(tmp: Path) -> None:
    """A study with one run far longer than its time limit finishes and records it."""
    study = tmp / "slow.toml"
    study.write_text(
        f'name = "slow"\nseed = 1\nn_seeds = 1\n'
        f'[[scenarios]]\npath = "{TINY}"\nname = "quick"\noverrides = {{ duration = 2.0 }}\n'
        f'[[scenarios]]\npath = "{TINY}"\nname = "endless"\n'
        'overrides = { duration = 3600.0, goal = { on_arrival = "continue" } }\n'
        '[[controllers]]\nkind = "baseline"\nnmpc = { jit = false }\n'
        '[execution]\nrun_timeout = 40.0\n[output]\nfigures = false\n')
    out = tmp / "slow_out"
    t0 = time.monotonic()
    rc = subprocess.run([*CLI, "study", str(study), "--workers", "2", "--no-progress",
                         "--out", str(out)], capture_output=True, text=True).returncode
    wall = time.monotonic() - t0
    status = sorted(json.loads(p.read_text())["status"] for p in (out / "runs").glob("*.json"))
    print(f"  finished in {wall:.1f} s, exit code {rc} (target 1), run statuses {status} "
          "(target: one completed, one timed_out)")


def output_safety(tmp: Path) -> None:
    """Escape attempts, reruns and kills while writing."""
    text = TINY.read_text().replace('name = "tiny"', 'name = "../../escape/evil"')
    evil = tmp / "in" / "evil.toml"
    evil.parent.mkdir()
    evil.write_text(text.replace("duration = 6.0", "duration = 1.0"))
    before = set(tmp.rglob("*"))
    rc = subprocess.run([*CLI, "run", str(evil), "--out", str(tmp / "out" / "a"), "--quiet"],
                        capture_output=True, text=True).returncode
    outside = [p for p in set(tmp.rglob("*")) - before if (tmp / "out") not in p.parents]
    print(f"  scenario named ../../escape/evil: exit {rc} (2), files written outside --out: "
          f"{len(outside)} (target 0)")
    good = tmp / "in" / "good.toml"
    good.write_text(TINY.read_text().replace("duration = 6.0", "duration = 1.0"))
    out = tmp / "out" / "b"
    subprocess.run([*CLI, "run", str(good), "--out", str(out), "--quiet"], capture_output=True)
    nc = next(out.glob("*.nc"))
    stamp = nc.stat().st_mtime_ns
    rc = subprocess.run([*CLI, "run", str(good), "--out", str(out), "--quiet"],
                        capture_output=True).returncode
    replaced = int(nc.stat().st_mtime_ns != stamp)
    print(f"  rerun without --overwrite: exit {rc} (4), results replaced: {replaced} "
          "(target 0)")
    import xarray as xr

    from sailnav.io import verify_manifest

    fooled = complete = partial = 0
    kills = 8
    for k in range(kills):
        proc = subprocess.Popen([*CLI, "run", str(good), "--out", str(out), "--quiet",
                                 "--overwrite"], stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL)
        time.sleep(1.5 + 0.5 * k)  # at different moments of the run and of the writing
        proc.kill()
        proc.wait()
        man = next(out.glob("*.manifest.json"), None)
        if man is None or verify_manifest(man):
            partial += 1  # a reader is told: no manifest, or files that differ from it
            continue
        complete += 1
        try:  # a set that verifies must read back completely
            with xr.open_dataset(man.with_name(man.name.replace(".manifest.json", ".nc"))):
                pass
            json.loads(man.with_name(man.name.replace(".manifest.json", ".json")).read_text())
        except (OSError, ValueError):
            fooled += 1
    print(f"  {kills} runs killed at different moments: {complete} left a set that verifies "
          f"as complete, {partial} a set flagged partial; partial sets that verify as "
          f"complete: {fooled} (target 0)")


def main() -> int:
    with tempfile.TemporaryDirectory(prefix="sailnav-bench-hardening-") as d:
        tmp = Path(d)
        print("== orphaned workers: SIGKILL of sailnav study (target <= 5 s)")
        sigkill_study(tmp)
        print("== a study with a run that never ends in time")
        timed_out_study(tmp)
        print("== output safety")
        output_safety(tmp)
    return 0


if __name__ == "__main__":
    sys.exit(main())
