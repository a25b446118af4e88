"""SIGTERM handled like Ctrl-C, so that every command cleans up the same way."""

from __future__ import annotations

import contextlib
import signal
from collections.abc import Iterator

__all__ = ["Terminated", "terminate_as_interrupt"]


class Terminated(KeyboardInterrupt):
    """Raised in the main thread on SIGTERM, so that clean-up code runs as on Ctrl-C."""


@contextlib.contextmanager
def terminate_as_interrupt() -> Iterator[None]:
    """Turn SIGTERM into :class:`Terminated` for the ``with`` block (main thread only).

    Temporary folders, compiler processes, worker pools and partial files are then cleaned
    up by the same ``finally`` blocks as after Ctrl-C.
    """
    def handler(signum: int, frame: object) -> None:
        raise Terminated(f"signal {signum}")

    try:
        old = signal.signal(signal.SIGTERM, handler)
    except ValueError:  # not the main thread
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)
