"""Timing helpers shared by the benchmark scripts: best-of timing and the machine's load."""

import os
import time

import numpy as np


def best_of(fn, n=5):
    """Best and median wall time (s) of ``n`` calls of ``fn``."""
    times = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times), float(np.median(times))


def load_text() -> str:
    """``"load average a, b, c"`` (1, 5 and 15 min), to print next to a timing."""
    return "load average " + ", ".join(f"{x:.2f}" for x in os.getloadavg())


def cpu_counters() -> list[int]:
    """The aggregate ``cpu`` line of ``/proc/stat`` (empty where there is none)."""
    try:
        with open("/proc/stat") as fh:
            return [int(v) for v in fh.readline().split()[1:]]
    except (OSError, ValueError):
        return []


def stolen_share(before: list[int], after: list[int]) -> str:
    """Share of the processor time the host stole between two :func:`cpu_counters`."""
    if len(before) < 8 or len(after) < 8:
        return "n/a"
    d = [b - a for a, b in zip(before[:8], after[:8], strict=True)]
    total = sum(d)
    return f"{100.0 * d[7] / total:.1f} %" if total > 0 else "n/a"
