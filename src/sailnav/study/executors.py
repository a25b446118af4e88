"""Where a study's runs execute: a local process pool or a Dask distributed cluster.

Both executors have the same small interface, :meth:`map_unordered`, yielding
``(task, result, error)`` as runs finish (in completion order); the study orders and
writes the results, so what ends up on disk does not depend on the executor.

Both take a per-task time limit (a task over it yields :class:`RunTimedOut`: the local
pool kills and replaces its worker, Dask cancels it and restarts its worker, the serial pool
uses ``SIGALRM``) and a deadline for the whole map (:class:`TimeLimitReached`). Local
workers exit on their own when the driver is killed (``PR_SET_PDEATHSIG`` on Linux and a
watchdog thread everywhere).

CasADi solvers are not thread-safe, so a worker is a *process* running one run at a time:
the local pool starts its own processes (one pipe each) with the ``spawn`` (default) or
``forkserver`` start method; on Dask, run workers with one thread each (``--nthreads 1``);
a worker with more threads still runs one run at a time per process (the run function holds
a process lock), the extra threads stay idle. The per-process caches of :mod:`sailnav.study.cache`
make each worker build its model, plan and solvers once.
"""

from __future__ import annotations

import contextlib
import math
import multiprocessing as mp
import multiprocessing.connection as mp_connection
import os
import re
import signal
import socket
import sys
import threading
import time
import traceback
import uuid
import warnings
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from typing import Any, Protocol
from urllib.parse import urlsplit

__all__ = [
    "WORKER_ENV",
    "DaskPool",
    "Executor",
    "LocalPool",
    "RemoteTraceback",
    "RunTimedOut",
    "SchedulerAddressError",
    "SchedulerUnreachable",
    "SerialPool",
    "TimeLimitReached",
    "WorkerDied",
    "available_cores",
    "check_scheduler_address",
]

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

    def map_unordered(self, fn: Callable[[Any], Any], tasks: Iterable[Any],
                      timeout: Timeout = None, deadline: float | None = None
                      ) -> Iterator[Outcome]:
        """Yield ``(task, result, None)`` or ``(task, None, exception)`` as tasks finish.

        A task over its ``timeout`` yields :class:`RunTimedOut`; past ``deadline``
        (monotonic clock) nothing more is submitted and :class:`TimeLimitReached` is raised.
        """
        ...

    def close(self) -> None:
        """Release the workers (or the client)."""
        ...


# --------------------------------------------------------------------------- errors
class RunTimedOut(BaseException):
    """A run exceeded its time limit (its worker was killed, or the serial alarm fired).

    A ``BaseException``, like ``KeyboardInterrupt``, so that the run function's own
    ``except Exception`` does not swallow the serial alarm.
    """


class WorkerDied(RuntimeError):
    """The worker process running a task died (a crash, a kill, the OOM killer)."""


class TimeLimitReached(Exception):  # noqa: N818 - a condition, not a failure
    """The study's whole time limit passed: nothing more is submitted."""


class SchedulerAddressError(ValueError):
    """A malformed Dask scheduler address (bad input, nothing was tried)."""


class SchedulerUnreachable(OSError):
    """The Dask scheduler could not be reached, or no worker joined it."""


class RemoteTraceback(Exception):
    """The traceback of an exception raised in a worker (set as its ``__cause__``)."""

    def __init__(self, tb: str):
        super().__init__(tb)
        self.tb = tb

    def __str__(self) -> str:
        return self.tb


Timeout = float | Callable[[Any], float | None] | None
"""A per-task time limit in seconds: one number for every task, or a function of the task."""


def _limit(timeout: Timeout, task: Any) -> float | None:
    val = timeout(task) if callable(timeout) else timeout
    if val is None:
        return None
    val = float(val)
    return val if math.isfinite(val) and val > 0 else None


# --------------------------------------------------------------------------- worker side
PR_SET_PDEATHSIG = 1
PDEATHSIG_ENV = "SAILNAV_WORKER_PDEATHSIG"
WATCH_PERIOD = 1.0
"""Seconds between two checks of a worker's watchdog thread that its driver is alive."""


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # pragma: no cover - another user's process with that pid
        return True
    try:
        import psutil

        return psutil.Process(pid).status() != psutil.STATUS_ZOMBIE
    except Exception:  # noqa: BLE001 - psutil missing or the process just went
        return True


def _set_parent_death_signal() -> bool:
    """Ask Linux to SIGKILL this process when its parent exits (``prctl``).

    ``SAILNAV_WORKER_PDEATHSIG=0`` in the environment leaves it to the watchdog thread.
    """
    if not sys.platform.startswith("linux") or os.environ.get(PDEATHSIG_ENV) == "0":
        return False
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0) == 0
    except (OSError, AttributeError):  # pragma: no cover - no libc / prctl
        return False


def _watch_driver(driver_pid: int, parent_pid: int, period: float) -> None:
    while True:
        time.sleep(period)
        if os.getppid() != parent_pid or not _pid_alive(driver_pid):
            os._exit(1)


def _init_worker(driver_pid: int | None = None, period: float = WATCH_PERIOD) -> None:
    """Worker set-up: leave Ctrl-C to the driver, and die with it.

    The driver cleans up on SIGINT/SIGTERM; when it is killed (SIGKILL) its workers must
    notice on their own: on Linux, ``PR_SET_PDEATHSIG`` kills the worker as soon as its
    parent (the driver with ``spawn``, the fork server with ``forkserver``, which itself
    exits with the driver) exits; everywhere, a daemon thread checks every ``period``
    seconds that the parent is unchanged and the driver alive, and ends the process
    otherwise.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if driver_pid is None:
        return
    parent = os.getppid()
    _set_parent_death_signal()
    # The parent may have died before the request was made: then it was never delivered.
    if os.getppid() != parent or not _pid_alive(driver_pid):
        os._exit(1)
    threading.Thread(target=_watch_driver, args=(driver_pid, parent, period), daemon=True,
                     name="sailnav-driver-watch").start()


def _worker_main(conn: Any, fn: Callable[[Any], Any], driver_pid: int) -> None:
    """A local pool worker: receive ``(index, task)``, send ``(index, ok, payload)``."""
    _init_worker(driver_pid)
    while True:
        try:
            msg = conn.recv()
        except (EOFError, OSError):
            break
        if msg is None:
            break
        idx, task = msg
        try:
            out = (idx, True, fn(task))
        except BaseException as exc:  # noqa: BLE001 - sent to the driver
            out = (idx, False, (exc, traceback.format_exc()))
        try:
            conn.send(out)
        except Exception as exc:  # noqa: BLE001 - an unpicklable result or exception
            conn.send((idx, False, (RuntimeError(f"the task's outcome could not be sent "
                                                 f"back: {exc!r}"), "")))


class SerialPool:
    """Runs every task in the calling process, one after the other (debugging, tests).

    A time limit uses ``SIGALRM`` (main thread, POSIX only); it interrupts Python code,
    not a call that blocks inside a C extension until that call returns.
    """

    n_workers = 1
    description = "this process (serial)"

    def map_unordered(self, fn: Callable[[Any], Any], tasks: Iterable[Any],
                      timeout: Timeout = None, deadline: float | None = None
                      ) -> Iterator[Outcome]:
        """Run ``fn`` over ``tasks`` in order (see :meth:`LocalPool.map_unordered`)."""
        for t in tasks:
            if deadline is not None and time.monotonic() >= deadline:
                raise TimeLimitReached("the time limit was reached")
            limit = _limit(timeout, t)
            left = None if deadline is None else max(1e-3, deadline - time.monotonic())
            by_deadline = left is not None and (limit is None or left < limit)
            try:
                with _alarm(left if by_deadline else limit):
                    res = fn(t)
            except RunTimedOut as exc:
                if by_deadline:
                    raise TimeLimitReached("the time limit was reached") from None
                yield t, None, exc
                continue
            except Exception as exc:  # noqa: BLE001 - reported, the study goes on
                yield t, None, exc
                continue
            yield t, res, None

    def close(self) -> None:
        """Nothing to release."""


@contextlib.contextmanager
def _alarm(seconds: float | None) -> Iterator[None]:
    usable = (seconds is not None and hasattr(signal, "setitimer")
              and threading.current_thread() is threading.main_thread())
    if not usable:
        yield
        return

    def fire(signum: int, frame: Any) -> None:
        raise RunTimedOut(f"the run exceeded its time limit of {seconds:g} s")

    old = signal.signal(signal.SIGALRM, fire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


@dataclass
class _Worker:
    proc: Any
    conn: Any
    job: tuple[int, Any] | None = None
    started: float = 0.0
    limit: float | None = None

    def kill(self) -> None:
        if self.proc.is_alive():
            self.proc.kill()
        self.proc.join(5)
        self.conn.close()


class LocalPool:
    """A local pool of worker processes, each with its own pipe.

    One task runs at a time per worker. A task that exceeds its time limit has its worker
    killed (the only way to stop a run blocked inside a solver) and replaced; a task whose
    worker dies is resubmitted (``max_retries``) before it is reported as failed. Workers
    exit on their own within about a second when the driver is killed (see
    :func:`_init_worker`).

    Parameters
    ----------
    workers
        Number of processes (default: every available core).
    context
        Start method, ``"spawn"`` or ``"forkserver"`` (never ``fork``: CasADi, Numba and
        threads do not survive it reliably).
    max_retries
        How often a task whose worker process died (a crash, the OOM killer) is resubmitted
        to a fresh worker before it is reported as failed (:class:`WorkerDied`).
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

    def map_unordered(self, fn: Callable[[Any], Any], tasks: Iterable[Any],
                      timeout: Timeout = None, deadline: float | None = None
                      ) -> Iterator[Outcome]:
        """Run ``fn`` over ``tasks``; yield outcomes as they finish.

        Parameters
        ----------
        fn
            A picklable function of one task.
        tasks
            The tasks (picklable).
        timeout
            Seconds a task may run (a number, or a function of the task; ``None``: no
            limit). A task over its limit is reported with :class:`RunTimedOut`.
        deadline
            ``time.monotonic()`` value after which nothing more is submitted: the tasks in
            flight are stopped and :class:`TimeLimitReached` is raised.
        """
        with _environ(self.worker_env):  # inherited by the spawned workers
            yield from self._map(fn, list(tasks), timeout, deadline)

    def _spawn(self, ctx: Any, fn: Callable[[Any], Any]) -> _Worker:
        mine, theirs = ctx.Pipe(duplex=True)
        proc = ctx.Process(target=_worker_main, args=(theirs, fn, os.getpid()), daemon=True,
                           name="sailnav-worker")
        proc.start()
        theirs.close()
        return _Worker(proc, mine)

    def _map(self, fn: Callable[[Any], Any], todo: list[Any], timeout: Timeout,
             deadline: float | None) -> Iterator[Outcome]:
        ctx = mp.get_context(self.context)
        pending = deque(enumerate(todo))
        tries: dict[int, int] = {}
        idle: list[_Worker] = []
        busy: list[_Worker] = []
        n_max = min(self.n_workers, len(todo))
        try:
            while pending or busy:
                while pending and len(busy) < n_max:
                    if deadline is not None and time.monotonic() >= deadline:
                        raise TimeLimitReached("the time limit was reached")
                    w = idle.pop() if idle else self._spawn(ctx, fn)
                    w.job = pending.popleft()
                    w.started, w.limit = time.monotonic(), _limit(timeout, w.job[1])
                    try:
                        w.conn.send(w.job)
                    except (OSError, ValueError):  # died while idle: the task goes back
                        pending.appendleft(w.job)
                        w.kill()
                        continue
                    busy.append(w)
                if not busy:
                    continue
                now = time.monotonic()
                ends = [w.started + w.limit for w in busy if w.limit is not None]
                if deadline is not None:
                    ends.append(deadline)
                wait = max(0.0, min(ends) - now) if ends else None
                ready = set(mp_connection.wait([w.conn for w in busy]
                                               + [w.proc.sentinel for w in busy], wait))
                now = time.monotonic()
                for w in list(busy):
                    idx, task = w.job
                    if w.conn in ready:
                        try:
                            _, ok, payload = w.conn.recv()
                        except (EOFError, OSError):
                            ready.add(w.proc.sentinel)
                        else:
                            busy.remove(w)
                            w.job = None
                            idle.append(w)
                            if ok:
                                yield task, payload, None
                            else:
                                exc, tb = payload
                                if tb:
                                    exc.__cause__ = RemoteTraceback(tb)
                                yield task, None, exc
                            continue
                    if w.proc.sentinel in ready:
                        busy.remove(w)
                        w.kill()
                        n = tries[idx] = tries.get(idx, 0) + 1
                        if n > self.max_retries:
                            yield task, None, WorkerDied(
                                f"worker process {w.proc.pid} died (exit code "
                                f"{w.proc.exitcode}) while running the task"
                                + (f", {n} times" if n > 1 else ""))
                        else:
                            pending.appendleft((idx, task))
                    elif w.limit is not None and now >= w.started + w.limit:
                        busy.remove(w)
                        pid = w.proc.pid
                        w.kill()
                        yield task, None, RunTimedOut(
                            f"the run exceeded its time limit of {w.limit:g} s; its worker "
                            f"process {pid} was killed and replaced")
                if deadline is not None and time.monotonic() >= deadline and busy:
                    raise TimeLimitReached("the time limit was reached")
        finally:
            for w in busy:
                w.kill()
            for w in idle:
                with contextlib.suppress(OSError, ValueError):
                    w.conn.send(None)
            for w in idle:
                w.proc.join(2)
                w.kill()

    def close(self) -> None:
        """Nothing to release (each :meth:`map_unordered` call owns its workers)."""


SCHEDULER_SCHEMES = ("tcp", "tls", "ucx", "inproc")
"""Address schemes a Dask scheduler can be reached by."""

_HOST = re.compile(r"^[A-Za-z0-9]([A-Za-z0-9.-]*[A-Za-z0-9])?$")


def check_scheduler_address(address: str) -> str:
    """Validate a Dask scheduler address and return it with its scheme.

    ``[scheme://]host:port`` with scheme ``tcp`` (the default), ``tls`` or ``ucx``, a host
    name or IP address (IPv6 in brackets) and a port 1-65535; or ``inproc://...``.

    Raises
    ------
    SchedulerAddressError
        Naming the address and what is wrong with it.
    """
    addr = str(address).strip()
    where = f"--scheduler {address!r}"
    if not addr:
        raise SchedulerAddressError(f"{where}: empty scheduler address; expected "
                                    "tcp://HOST:PORT")
    scheme, sep, rest = addr.partition("://")
    if not sep:
        scheme, rest = "tcp", addr
    scheme = scheme.lower()
    if scheme not in SCHEDULER_SCHEMES:
        raise SchedulerAddressError(
            f"{where}: unsupported scheduler scheme {scheme!r}; use one of "
            + ", ".join(f"{s}://" for s in SCHEDULER_SCHEMES) + " (e.g. tcp://HOST:8786)")
    if scheme == "inproc":
        if not rest:
            raise SchedulerAddressError(f"{where}: inproc:// needs an address")
        return f"inproc://{rest}"
    try:
        parts = urlsplit(f"{scheme}://{rest}")
        port = parts.port
    except ValueError as exc:
        raise SchedulerAddressError(f"{where}: bad port ({exc}); expected an integer "
                                    "1-65535, e.g. tcp://HOST:8786") from None
    host = parts.hostname or ""
    if parts.path or parts.query or parts.fragment or parts.username or parts.password:
        raise SchedulerAddressError(f"{where}: expected {scheme}://HOST:PORT, nothing more")
    if not host or not (_HOST.match(host) or ":" in host):
        raise SchedulerAddressError(f"{where}: missing or invalid host; expected "
                                    f"{scheme}://HOST:PORT")
    if port is None or not 1 <= port <= 65535:
        raise SchedulerAddressError(f"{where}: the port must be an integer 1-65535, e.g. "
                                    f"{scheme}://{parts.netloc.rsplit(':', 1)[0]}:8786")
    netloc = f"[{host}]" if ":" in host else host
    return f"{scheme}://{netloc}:{port}"


class DaskPool:
    """A Dask distributed cluster.

    Parameters
    ----------
    address
        Scheduler address (``tcp://host:8786``, validated by
        :func:`check_scheduler_address`); ignored when ``client`` is given.
    client
        An existing ``distributed.Client`` (it is not closed by :meth:`close`).
    wait_for_workers
        Seconds to wait for at least one worker to join.
    connect_timeout
        Seconds to wait for the connection to the scheduler.

    Raises
    ------
    SchedulerAddressError
        A malformed address (nothing was tried).
    SchedulerUnreachable
        The scheduler did not answer within ``connect_timeout`` or no worker joined within
        ``wait_for_workers``; the message names the address and what was tried.
    """

    def __init__(self, address: str | None = None, client: Any = None,
                 wait_for_workers: float = 60.0, connect_timeout: float = 10.0):
        if client is None and address is None:
            raise ValueError("DaskPool needs a scheduler address or a client")
        self._own = client is None
        if client is None:
            address = check_scheduler_address(address)
            client = _connect(address, connect_timeout)
        self.client = client
        try:
            self.client.wait_for_workers(1, timeout=wait_for_workers)
        except Exception:  # noqa: BLE001 - reported below as zero workers
            pass
        workers = self.client.scheduler_info().get("workers", {})
        if not workers:
            where = self.client.scheduler.address
            if self._own:
                self.client.close()
            raise SchedulerUnreachable(
                f"the Dask scheduler at {where} answered, but no worker joined it within "
                f"{wait_for_workers:g} s; start workers with 'dask worker {where} "
                "--nthreads 1'")
        threads = [int(w.get("nthreads", 1)) for w in workers.values()]
        if any(n > 1 for n in threads):
            warnings.warn("Dask workers with more than one thread: runs still execute one at "
                          "a time per process (CasADi solvers are not thread-safe); start "
                          "workers with --nthreads 1 and more processes instead",
                          stacklevel=2)
        self.n_workers = max(1, len(threads))
        self.description = (f"Dask cluster {self.client.scheduler.address}, {len(threads)} "
                            f"workers")

    def map_unordered(self, fn: Callable[[Any], Any], tasks: Iterable[Any],
                      timeout: Timeout = None, deadline: float | None = None
                      ) -> Iterator[Outcome]:
        """Run ``fn`` over ``tasks`` on the cluster; yield outcomes as they finish.

        At most one task per worker is in flight, so a task's time limit counts from its
        submission, i.e. from about when it starts. A task over its limit is cancelled,
        the worker running it restarted (when it has a nanny, as ``dask worker`` starts
        it) and :class:`RunTimedOut` reported. See :meth:`LocalPool.map_unordered`.
        """
        from distributed import wait as dask_wait

        token = uuid.uuid4().hex[:8]
        todo = deque(tasks)
        running: dict[Any, tuple[Any, float, float | None]] = {}
        try:
            while todo or running:
                while todo and len(running) < self.n_workers:
                    if deadline is not None and time.monotonic() >= deadline:
                        raise TimeLimitReached("the time limit was reached")
                    t = todo.popleft()
                    key = f"sailnav-run-{getattr(t, 'run_id', id(t))}-{token}"
                    fut = self.client.submit(fn, t, key=key, pure=False)
                    running[fut] = (t, time.monotonic(), _limit(timeout, t))
                ends = [t0 + lim for _, t0, lim in running.values() if lim is not None]
                if deadline is not None:
                    ends.append(deadline)
                wait = max(0.05, min(ends) - time.monotonic()) if ends else None
                try:
                    with self.client.as_current():
                        done, _ = dask_wait(list(running), timeout=wait,
                                            return_when="FIRST_COMPLETED")
                except TimeoutError:
                    done = set()
                now = time.monotonic()
                for fut in list(running):
                    t, t0, lim = running[fut]
                    if fut in done:
                        del running[fut]
                        try:
                            res = fut.result()
                        except Exception as exc:  # noqa: BLE001 - KilledWorker, cancelled
                            yield t, None, exc
                        else:
                            yield t, res, None
                        fut.release()
                    elif lim is not None and now >= t0 + lim:
                        del running[fut]
                        self._abandon(fut)
                        yield t, None, RunTimedOut(
                            f"the run exceeded its time limit of {lim:g} s; it was "
                            "cancelled on the cluster")
                if deadline is not None and time.monotonic() >= deadline and running:
                    raise TimeLimitReached("the time limit was reached")
        finally:
            if running:
                self.client.cancel(list(running))

    def _abandon(self, fut: Any) -> None:
        """Cancel a running future and restart the worker stuck in it (if possible)."""
        stuck = [w for w, keys in (self.client.processing() or {}).items()
                 if fut.key in keys]
        self.client.cancel([fut], force=True)
        if stuck:
            try:
                self.client.restart_workers(stuck, timeout=60, raise_for_error=False)
            except Exception as exc:  # noqa: BLE001 - the run is recorded anyway
                warnings.warn(f"could not restart the Dask worker(s) {stuck} stuck in a "
                              f"timed-out run: {exc}", stacklevel=2)

    def close(self) -> None:
        """Close the client if this pool opened it."""
        if self._own:
            self.client.close()


def _connect(address: str, timeout: float) -> Any:
    """A ``distributed.Client`` to ``address``, or :class:`SchedulerUnreachable`."""
    from distributed import Client

    scheme, _, rest = address.partition("://")
    tried = []
    if scheme in ("tcp", "tls"):
        parts = urlsplit(address)
        tried.append(f"a TCP connection to {parts.hostname}:{parts.port}")
        try:
            with socket.create_connection((parts.hostname, parts.port), timeout=timeout):
                pass
        except OSError as exc:
            raise SchedulerUnreachable(
                f"cannot reach the Dask scheduler at {address}: {tried[-1]} failed "
                f"({exc.strerror or exc}) within {timeout:g} s; is the scheduler running "
                "('dask scheduler') and the address right?") from None
    tried.append(f"a Dask handshake (timeout {timeout:g} s)")
    # A peer that accepts and stays silent stalls the handshake beyond Client's own
    # timeout: build the client in a thread and stop waiting for it.
    box: dict[str, Any] = {}

    def build() -> None:
        try:
            box["client"] = Client(address, timeout=timeout, set_as_default=False)
        except BaseException as exc:  # noqa: BLE001 - handed to the caller
            box["error"] = exc

    th = threading.Thread(target=build, daemon=True, name="sailnav-dask-connect")
    th.start()
    th.join(timeout + 1.0)
    try:
        if th.is_alive():
            raise TimeoutError(f"no answer to the handshake within {timeout + 1.0:g} s")
        if "error" in box:
            raise box["error"]
        return box["client"]
    except Exception as exc:  # noqa: BLE001 - also garbage from a peer that is not Dask
        raise SchedulerUnreachable(
            f"cannot reach the Dask scheduler at {address}: tried "
            + " then ".join(tried) + f"; the last failed: {type(exc).__name__}: "
            f"{str(exc)[:300]} (is a Dask scheduler listening there?)") from None
