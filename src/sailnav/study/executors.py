"""Where a study's runs execute: a local process pool or a Dask distributed cluster.

Both executors have the same small interface, :meth:`map_unordered`, yielding
``(task, result, error)`` as runs finish (in completion order); the study orders and
writes the results, so what ends up on disk does not depend on the executor.

CasADi solvers are not thread-safe, so a worker is a *process* running one run at a time:
the local pool uses ``ProcessPoolExecutor`` with the ``spawn`` (default) or ``forkserver``
start method; on Dask, run workers with one thread each (``--nthreads 1``); a worker with
more threads still runs one run at a time per process (the run function holds a process
lock), the extra threads stay idle. The per-process caches of :mod:`sailnav.study.cache`
make each worker build its model, plan and solvers once.
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import os
import signal
import uuid
import warnings
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from typing import Any, Protocol

__all__ = ["DaskPool", "Executor", "LocalPool", "SerialPool", "WORKER_ENV",
           "available_cores"]

Outcome = tuple[Any, Any, BaseException | None]

WORKER_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
"""Environment of local workers (where not set by the user), as Dask's nanny sets it: one
BLAS/OpenMP thread per process. With one process per core, multi-threaded BLAS only adds
contention (measured: the closed loop of an NMPC run ~1.8x slower with two pool workers
each running two OpenBLAS threads on two cores)."""


@contextlib.contextmanager
def _environ(extra: dict[str, str]) -> Iterator[None]:
    """Set the variables of ``extra`` that are unset, for the duration of the block."""
    added = [k for k in extra if k not in os.environ]
    for k in added:
        os.environ[k] = extra[k]
    try:
        yield
    finally:
        for k in added:
            os.environ.pop(k, None)


def available_cores() -> int:
    """CPU cores this process may use (the affinity mask where the OS has one)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - macOS, Windows
        return max(1, os.cpu_count() or 1)


class Executor(Protocol):
    """Runs a function over tasks in worker processes."""

    n_workers: int
    description: str

    def map_unordered(self, fn: Callable[[Any], Any], tasks: Iterable[Any]
                      ) -> Iterator[Outcome]:
        """Yield ``(task, result, None)`` or ``(task, None, exception)`` as tasks finish."""
        ...

    def close(self) -> None:
        """Release the workers (or the client)."""
        ...


def _init_worker() -> None:
    """Workers leave Ctrl-C to the parent (which cancels the study cleanly)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


class SerialPool:
    """Runs every task in the calling process, one after the other (debugging, tests)."""

    n_workers = 1
    description = "this process (serial)"

    def map_unordered(self, fn: Callable[[Any], Any], tasks: Iterable[Any]
                      ) -> Iterator[Outcome]:
        """Run ``fn`` over ``tasks`` in order."""
        for t in tasks:
            try:
                res = fn(t)
            except Exception as exc:  # noqa: BLE001 - reported, the study goes on
                yield t, None, exc
                continue
            yield t, res, None

    def close(self) -> None:
        """Nothing to release."""


class LocalPool:
    """A local pool of worker processes.

    Parameters
    ----------
    workers
        Number of processes (default: every available core).
    context
        Start method, ``"spawn"`` or ``"forkserver"`` (never ``fork``: CasADi, Numba and
        threads do not survive it reliably).
    max_retries
        How often a task whose worker process died (``BrokenProcessPool``: a crash, the OOM
        killer) is resubmitted to a fresh pool before it is reported as failed.
    worker_env
        Environment variables set for the workers where the user has not set them (default
        :data:`WORKER_ENV`: one BLAS/OpenMP thread per process).
    """

    def __init__(self, workers: int | None = None, context: str = "spawn",
                 max_retries: int = 1, worker_env: dict[str, str] | None = None):
        if context not in ("spawn", "forkserver"):
            raise ValueError(f"context must be 'spawn' or 'forkserver', got {context!r}")
        if workers is not None and int(workers) < 1:
            raise ValueError(f"workers must be >= 1, got {workers}")
        self.n_workers = int(workers) if workers is not None else available_cores()
        self.context = context
        self.max_retries = int(max_retries)
        self.worker_env = dict(WORKER_ENV if worker_env is None else worker_env)
        self.description = f"local pool, {self.n_workers} processes ({context})"

    def map_unordered(self, fn: Callable[[Any], Any], tasks: Iterable[Any]
                      ) -> Iterator[Outcome]:
        """Run ``fn`` over ``tasks``; yield outcomes as they finish."""
        with _environ(self.worker_env):  # inherited by the spawned workers
            yield from self._map(fn, list(tasks))

    def _map(self, fn: Callable[[Any], Any], todo: list[Any]) -> Iterator[Outcome]:
        ctx = mp.get_context(self.context)
        tries: dict[int, int] = {}
        while todo:
            pool = ProcessPoolExecutor(max_workers=min(self.n_workers, len(todo)),
                                       mp_context=ctx, initializer=_init_worker)
            finished = False
            try:
                futs = {pool.submit(fn, t): t for t in todo}
                todo = []
                for fut in as_completed(futs):
                    t = futs[fut]
                    try:
                        res = fut.result()
                    except BrokenProcessPool as exc:
                        n = tries.get(id(t), 0) + 1
                        tries[id(t)] = n
                        if n > self.max_retries:
                            yield t, None, exc
                        else:
                            todo.append(t)
                        continue
                    except Exception as exc:  # noqa: BLE001 - reported, the study goes on
                        yield t, None, exc
                        continue
                    yield t, res, None
                finished = True
            finally:
                pool.shutdown(wait=finished, cancel_futures=True)

    def close(self) -> None:
        """Nothing to release (each :meth:`map_unordered` call owns its pool)."""


class DaskPool:
    """A Dask distributed cluster.

    Parameters
    ----------
    address
        Scheduler address (``tcp://host:8786``); ignored when ``client`` is given.
    client
        An existing ``distributed.Client`` (it is not closed by :meth:`close`).
    wait_for_workers
        Seconds to wait for at least one worker to join.
    """

    def __init__(self, address: str | None = None, client: Any = None,
                 wait_for_workers: float = 60.0):
        from distributed import Client

        if client is None and address is None:
            raise ValueError("DaskPool needs a scheduler address or a client")
        self._own = client is None
        self.client = Client(address) if client is None else client
        try:
            self.client.wait_for_workers(1, timeout=wait_for_workers)
        except Exception:  # noqa: BLE001 - reported below as zero workers
            pass
        workers = self.client.scheduler_info().get("workers", {})
        threads = [int(w.get("nthreads", 1)) for w in workers.values()]
        if any(n > 1 for n in threads):
            warnings.warn("Dask workers with more than one thread: runs still execute one at "
                          "a time per process (CasADi solvers are not thread-safe); start "
                          "workers with --nthreads 1 and more processes instead",
                          stacklevel=2)
        self.n_workers = max(1, len(threads))
        self.description = (f"Dask cluster {self.client.scheduler.address}, {len(threads)} "
                            f"workers")

    def map_unordered(self, fn: Callable[[Any], Any], tasks: Iterable[Any]
                      ) -> Iterator[Outcome]:
        """Submit every task; yield outcomes as they finish (cancel the rest on exit)."""
        from distributed import as_completed as dask_completed

        token = uuid.uuid4().hex[:8]
        futs = {}
        for t in tasks:
            key = f"sailnav-run-{getattr(t, 'run_id', id(t))}-{token}"
            futs[self.client.submit(fn, t, key=key, pure=False)] = t
        pending = dict(futs)
        try:
            for fut in dask_completed(list(futs)):
                t = pending.pop(fut)
                try:
                    res = fut.result()
                except Exception as exc:  # noqa: BLE001 - KilledWorker, cancelled, ...
                    yield t, None, exc
                else:
                    yield t, res, None
                fut.release()
        finally:
            if pending:
                self.client.cancel(list(pending))

    def close(self) -> None:
        """Close the client if this pool opened it."""
        if self._own:
            self.client.close()
