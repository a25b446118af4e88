"""Timing helper shared by the benchmark scripts."""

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
