"""The hand-off between :class:`~sailnav.env.vector_async.YachtAsyncVectorEnv` and a worker.

A link carries a command from the calling process to one worker and the worker's reply
back. Two kinds share one interface (:meth:`send` and :meth:`wait` on the caller's side,
:meth:`receive` and :meth:`reply` on the worker's):

- :class:`SharedLink` (``handoff="shared"``): the command code and a sequence number in a
  small shared ``int64`` block, the same for the reply, and one ``multiprocessing``
  semaphore per direction. The waiting side reads the other side's sequence number in a
  loop for up to ``spin`` seconds (no sleep: the fast path when the other process is
  running on another core; each turn of the loop yields the core with ``sched_yield``, so
  on a busy machine the process it waits for, or another job, can run instead), then
  blocks on the semaphore, so an idle env does not hold a core. The semaphore is released
  on every post and acquired on every wait, so it stays the one source of truth; the
  sequence number only says when acquiring it will not sleep. A payload (the seeds and
  options of a reset, an info dict that is not the lean one, a traceback) goes through a
  pipe, sent after the post, so a large payload can never block a side that has not yet
  been told to read it.
- :class:`PipeLink` (``handoff="pipe"``): every command and reply pickled through a pipe.

Every wait on the caller's side has a time-out (``timeout`` seconds, then
:class:`TimeoutError`) and checks every :data:`POLL` seconds that the worker is alive (a
worker that died raises :class:`WorkerLost`). A worker waiting for a command checks every
:data:`POLL` seconds that its parent is alive and returns when it is not, so an orphaned
worker exits (the workers are also daemon processes, ended when the parent exits).
"""

from __future__ import annotations

import multiprocessing as mp
import os
import time
from typing import Any

__all__ = ["HANDOFFS", "POLL", "PipeLink", "SharedLink", "WorkerLost", "make_link"]

HANDOFFS = ("shared", "pipe")
"""The kinds of link: ``"shared"`` (:class:`SharedLink`) and ``"pipe"`` (:class:`PipeLink`)."""

POLL = 0.05
"""Seconds between the liveness checks of a blocked wait."""

_NO_PAYLOAD = object()
# the shared block: the command in words 0-2, the reply 64 bytes further on, so a side's
# writes do not share a cache line with the word the other side reads in its loop (where
# the block starts on a 64-byte boundary)
_CMD_SEQ, _CMD_CODE, _CMD_ARG = 0, 1, 2
_DONE_SEQ, _DONE_CODE, _DONE_ARG = 8, 9, 10
_BLOCK = 16


class WorkerLost(RuntimeError):
    """A worker process ended while the caller waited for its reply."""


def yield_core() -> None:
    """Let another runnable process have this core (a no-op where the OS has no call)."""
    sched_yield = getattr(os, "sched_yield", None)
    if sched_yield is not None:
        sched_yield()


def _parent_alive() -> bool:
    parent = mp.parent_process()
    return parent is None or parent.is_alive()


def _check(proc: Any, index: int, deadline: float, timeout: float) -> None:
    if proc is not None and proc.exitcode is not None:
        raise WorkerLost(f"worker {index} (pid {proc.pid}) exited with code {proc.exitcode} "
                         "without answering")
    if time.monotonic() >= deadline:
        raise TimeoutError(f"worker {index} did not answer within {timeout:g} s (the "
                           "'timeout' setting of YachtAsyncVectorEnv)")


class SharedLink:
    """Commands and replies through a shared sequence number, then a semaphore.

    Parameters
    ----------
    ctx
        The ``multiprocessing`` context the worker is started from.
    spin
        Seconds a wait reads the other side's sequence number before blocking on the
        semaphore (``0``: block at once).
    """

    def __init__(self, ctx: Any, spin: float):
        self.spin = float(spin)
        self._ctrl = ctx.RawArray("q", _BLOCK)
        self._cmd = ctx.Semaphore(0)
        self._done = ctx.Semaphore(0)
        self._conn, self._child = ctx.Pipe()
        self._seq = 0

    # ------------------------------------------------------------------ both sides
    def _spin(self, index: int, seq: int) -> None:
        """Return when ``ctrl[index]`` reaches ``seq`` or the spin budget is spent."""
        if self.spin <= 0.0:
            return
        ctrl, clock = self._ctrl, time.perf_counter
        end = clock() + self.spin
        while ctrl[index] != seq:
            if clock() > end:
                return
            yield_core()

    @staticmethod
    def _post(ctrl: Any, at: int, seq: int, code: int, has_payload: bool, sem: Any) -> None:
        """Write the code, then the sequence number, then release the semaphore."""
        ctrl[at + 1] = code
        ctrl[at + 2] = int(has_payload)
        ctrl[at] = seq
        sem.release()

    # ------------------------------------------------------------------ the caller's side
    def started(self) -> None:
        """In the caller, once the worker runs: close the worker's end of the pipe."""
        self._child.close()

    def send(self, code: int, payload: Any = _NO_PAYLOAD) -> None:
        """Post command ``code`` (and ``payload``, if given, through the pipe)."""
        has = payload is not _NO_PAYLOAD
        self._seq += 1
        self._post(self._ctrl, _CMD_SEQ, self._seq, code, has, self._cmd)
        if has:
            self._conn.send(payload)

    def wait(self, proc: Any, index: int, timeout: float) -> tuple[int, Any]:
        """The worker's reply to the last command: ``(code, payload or None)``.

        Raises
        ------
        TimeoutError
            No reply within ``timeout`` seconds.
        WorkerLost
            The worker process ended.
        """
        self._spin(_DONE_SEQ, self._seq)
        deadline = time.monotonic() + timeout
        while not self._done.acquire(True, POLL):
            _check(proc, index, deadline, timeout)
        code, has = self._ctrl[_DONE_CODE], self._ctrl[_DONE_ARG]
        if not has:
            return int(code), None
        while not self._conn.poll(POLL):
            _check(proc, index, deadline, timeout)
        return int(code), self._conn.recv()

    def close(self) -> None:
        """Close the caller's end of the pipe."""
        self._conn.close()

    # ------------------------------------------------------------------ the worker's side
    def attach(self) -> None:
        """In the worker: close the caller's end of the pipe."""
        self._conn.close()
        self._conn = self._child
        self._seq = 0

    def receive(self) -> tuple[int, Any] | None:
        """The next command ``(code, payload or None)``; ``None`` once the parent is gone."""
        self._spin(_CMD_SEQ, self._seq + 1)
        while not self._cmd.acquire(True, POLL):
            if not _parent_alive():
                return None
        self._seq += 1
        code, has = self._ctrl[_CMD_CODE], self._ctrl[_CMD_ARG]
        if not has:
            return int(code), None
        while not self._conn.poll(POLL):
            if not _parent_alive():
                return None
        return int(code), self._conn.recv()

    def reply(self, code: int, payload: Any = _NO_PAYLOAD) -> None:
        """Post reply ``code`` (and ``payload``, if given, through the pipe)."""
        has = payload is not _NO_PAYLOAD
        self._post(self._ctrl, _DONE_SEQ, self._seq, code, has, self._done)
        if has:
            self._conn.send(payload)


class PipeLink:
    """Commands and replies pickled through one pipe (a blocking wait).

    Parameters
    ----------
    ctx
        The ``multiprocessing`` context the worker is started from.
    """

    def __init__(self, ctx: Any):
        self._conn, self._child = ctx.Pipe()

    def started(self) -> None:
        """In the caller, once the worker runs: close the worker's end of the pipe."""
        self._child.close()

    def send(self, code: int, payload: Any = None) -> None:
        """Send command ``code`` and its payload."""
        self._conn.send((code, payload))

    def wait(self, proc: Any, index: int, timeout: float) -> tuple[int, Any]:
        """The worker's reply ``(code, payload)``; raises as :meth:`SharedLink.wait`."""
        deadline = time.monotonic() + timeout
        while not self._conn.poll(POLL):
            _check(proc, index, deadline, timeout)
        return self._conn.recv()

    def close(self) -> None:
        """Close the caller's end of the pipe."""
        self._conn.close()

    def attach(self) -> None:
        """In the worker: close the caller's end of the pipe."""
        self._conn.close()
        self._conn = self._child

    def receive(self) -> tuple[int, Any] | None:
        """The next command ``(code, payload)``; ``None`` once the parent is gone."""
        while not self._conn.poll(POLL):
            if not _parent_alive():
                return None
        try:
            return self._conn.recv()
        except EOFError:
            return None

    def reply(self, code: int, payload: Any = None) -> None:
        """Send reply ``code`` and its payload."""
        self._conn.send((code, payload))


def make_link(handoff: str, ctx: Any, spin: float) -> SharedLink | PipeLink:
    """A link of kind ``handoff`` (one of :data:`HANDOFFS`)."""
    return SharedLink(ctx, spin) if handoff == "shared" else PipeLink(ctx)
