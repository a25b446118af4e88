"""Argument types of the command line: range-checked numbers and seeds.

An argparse ``type`` that fails raises ``ArgumentTypeError``; argparse then prints the
allowed range and exits with code 2 (``ExitCode.BAD_INPUT``). Kept free of heavy imports so
that building a parser stays fast.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable

__all__ = ["MAX_SEED", "number_arg", "seed_arg"]

MAX_SEED = 2**63 - 1
"""Largest seed of any command (seeds are stored as signed 64-bit integers)."""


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
        finite = integer or math.isfinite(val)  # a huge int is finite but overflows a float
        ok = finite and (lo < val if lo_open else lo <= val) and val <= hi
        if not ok:
            raise argparse.ArgumentTypeError(f"{text!r} is out of range; allowed: {allowed}")
        return val

    return parse


def seed_arg() -> Callable[[str], float]:
    """An argparse ``type`` for a seed: an integer from 0 to 2**63 - 1."""
    return number_arg(0, MAX_SEED, integer=True)
