"""The building blocks of every validated input file: one strict base and the shared types.

Every TOML table sailnav reads (boat, scenario, study, planner, wind, waves, sensing,
perturbation, NMPC settings) is a subclass of :class:`Strict`: unknown keys are refused, a
validated object is immutable, and no float may be NaN or infinite. Bounded numbers are made
with :func:`bounded`; the common ones are named here once.
"""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, Field

__all__ = ["NonNeg", "Pos", "Real", "Strict", "StrictNumbers", "bounded"]


class Strict(BaseModel):
    """Base of every validated table: unknown keys refused, frozen, finite floats only."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class StrictNumbers(Strict):
    """A :class:`Strict` table whose values are not coerced (``true`` or ``"1.0"`` refused)."""

    model_config = ConfigDict(strict=True)


def bounded(lo: float | None = None, hi: float | None = None, *,
            lo_open: bool = False, hi_open: bool = False) -> Any:
    """A finite float type in ``[lo, hi]`` (open ends with ``lo_open`` / ``hi_open``)."""
    kw: dict[str, float] = {}
    if lo is not None:
        kw["gt" if lo_open else "ge"] = lo
    if hi is not None:
        kw["lt" if hi_open else "le"] = hi
    return Annotated[float, Field(allow_inf_nan=False, **kw)]


Real = bounded()
"""Any finite float."""
Pos = bounded(0.0, lo_open=True)
"""A finite float > 0."""
NonNeg = bounded(0.0)
"""A finite float >= 0."""
