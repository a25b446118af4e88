"""Checks and conversions for the commands that write results (simulate, polar, plan).

:func:`number_arg` is an argparse type that range-checks a number (argparse then exits with
code 2 and the allowed range); :func:`check_output_folder` is called before any computation,
so that an output folder that cannot be created or written is reported at once instead of
after the work is done; :func:`json_safe` turns the non-finite numbers of a summary into
``null`` (JSON has no NaN).
"""

from __future__ import annotations

import argparse
import math
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from sailnav.errors import ConfigError

__all__ = ["MAX_SIM_DURATION", "MAX_SIM_STEPS", "check_output_folder", "json_safe",
           "number_arg"]

MAX_SIM_DURATION = 86_400.0
"""Longest simulated time of ``sailnav simulate`` (s): one day."""

MAX_SIM_STEPS = 2_000_000
"""Most integration steps of ``sailnav simulate`` (one day at the default 0.05 s step)."""


def number_arg(lo: float, hi: float, *, lo_open: bool = False, integer: bool = False,
               ) -> Callable[[str], float]:
    """An argparse ``type``: a finite number in ``[lo, hi]`` (``(lo, hi]`` if ``lo_open``).

    Parameters
    ----------
    lo, hi
        The allowed range.
    lo_open
        Exclude ``lo``.
    integer
        Parse an integer (any size; ``hi`` may be ``2**63 - 1``).
    """
    left = "(" if lo_open else "["
    kind = "an integer" if integer else "a finite number"
    hi_s = "2**63 - 1" if integer and hi == 2**63 - 1 else f"{hi:g}"
    allowed = f"{kind} in {left}{lo:g}, {hi_s}]"

    def parse(text: str) -> float:
        try:
            val = int(text) if integer else float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not {kind}; allowed: "
                                             f"{allowed}") from None
        ok = math.isfinite(val) and (lo < val if lo_open else lo <= val) and val <= hi
        if not ok:
            raise argparse.ArgumentTypeError(f"{text!r} is out of range; allowed: {allowed}")
        return val

    return parse


def check_output_folder(path: str | Path, key: str = "--out") -> Path:
    """Create ``path`` (and its parents) if needed and check that a file can be written in it.

    Parameters
    ----------
    path
        The output folder.
    key
        The option or key that named it, for the message.

    Returns
    -------
    pathlib.Path
        The folder.

    Raises
    ------
    ConfigError
        If ``path`` is empty, is a file, or cannot be created or written.
    """
    if str(path).strip() == "" or "\x00" in str(path):
        raise ConfigError(f"{key}: the output folder must be a non-empty path without NUL "
                          f"characters, got {str(path)!r}", key=key)
    folder = Path(path)
    if folder.exists() and not folder.is_dir():
        raise ConfigError(f"{key}: {folder} exists and is not a folder", source=str(folder),
                          key=key)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=".sailnav-write-check-", dir=folder)
        os.close(fd)
        os.unlink(probe)
    except (OSError, ValueError) as exc:
        raise ConfigError(f"{key}: cannot write in the output folder {folder}: "
                          f"{getattr(exc, 'strerror', None) or exc}", source=str(folder),
                          key=key) from None
    return folder


def json_safe(value: Any) -> Any:
    """A copy of ``value`` fit for strict JSON: NaN and infinities become ``None``.

    Mappings, lists, tuples and NumPy arrays and scalars are converted recursively; other
    objects are returned as they are (``json.dumps(default=str)`` still applies to them).
    """
    if isinstance(value, dict):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [json_safe(v) for v in value]
    if isinstance(value, np.ndarray):
        return [json_safe(v) for v in value.tolist()]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
