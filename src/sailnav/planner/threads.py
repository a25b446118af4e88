"""Numba threading for the planner's parallel kernels: a layer that holds up under load.

The row-wise sweep opens one short parallel region per grid row (hundreds per sweep). With
OpenMP's default *active* waiting the idle worker spins between regions; when another process
occupies the second core the spinning thread and the descheduled worker turn every region
into a scheduler time slice and a sweep becomes many times slower. With *passive* waiting
(``OMP_WAIT_POLICY=PASSIVE``, workers sleep on a futex) a loaded machine costs no more than
running single-threaded, and an idle machine keeps most of the two-core speed-up.

:func:`configure_threading` therefore selects, before Numba starts its thread pool:

1. nothing, if the pool is already running or the user set ``NUMBA_THREADING_LAYER``;
2. the ``omp`` layer with ``OMP_WAIT_POLICY=PASSIVE`` when the OpenMP runtime is not loaded
   yet (so the policy takes effect) and the user did not ask for another policy;
3. otherwise the ``workqueue`` layer (its workers nap between tasks, which also holds up).
"""

from __future__ import annotations

import os

import numba
from numba.np.ufunc import parallel as _nb_parallel

__all__ = ["configure_threading", "resolve_threads", "threading_layer"]


def _openmp_loaded() -> bool:
    try:
        with open("/proc/self/maps") as fh:
            return any("libgomp" in line or "libiomp" in line for line in fh)
    except OSError:
        return False


def _pool_running() -> bool:
    return bool(getattr(_nb_parallel, "_is_initialized", False))


def configure_threading() -> None:
    """Pick the Numba threading layer and OpenMP wait policy (see the module docstring).

    Has an effect only before the first parallel kernel of the process runs; later calls do
    nothing. The choice is process-wide and is reported by :func:`threading_layer`.
    """
    if _pool_running() or "NUMBA_THREADING_LAYER" in os.environ:
        return
    policy = os.environ.get("OMP_WAIT_POLICY")
    if policy is None and not _openmp_loaded():
        os.environ["OMP_WAIT_POLICY"] = "PASSIVE"
        policy = "PASSIVE"
    if policy is not None and policy.strip().upper() == "PASSIVE":
        numba.config.THREADING_LAYER_PRIORITY = ["omp", "workqueue", "tbb"]
    else:
        numba.config.THREADING_LAYER_PRIORITY = ["workqueue", "omp", "tbb"]


def threading_layer() -> str:
    """Name of the active Numba threading layer, or ``"not started"``."""
    if not _pool_running():
        return "not started"
    try:
        return str(numba.threading_layer())
    except ValueError:
        return "not started"


def resolve_threads(threads: int | str) -> int:
    """Number of threads for ``threads`` (``"auto"``: the CPUs this process may use)."""
    limit = int(numba.config.NUMBA_NUM_THREADS)
    if threads == "auto":
        try:
            n = len(os.sched_getaffinity(0))
        except AttributeError:
            n = os.cpu_count() or 1
        return max(1, min(n, limit))
    return max(1, min(int(threads), limit))
