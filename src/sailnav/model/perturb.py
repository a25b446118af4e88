"""Perturbations of a boat: factors on its tables and coefficients, fixed or drawn per seed.

A plant that differs from the controller's model is the nominal boat with some of its
parameters multiplied by factors. :class:`PerturbSpec` is the validated ``[plant.perturb]``
table of a scenario: one optional entry per key of :data:`PERTURB_KEYS`, each a fixed
factor (a number) or a distribution around 1::

    [plant.perturb]
    hull_resistance = 1.1                                 # fixed
    sail_lift = {dist = "uniform", half_width = 0.1}      # U(0.9, 1.1)
    mass = {dist = "normal", sd = 0.05}                   # 1 + 0.05 N(0, 1), cut at 3 sd

:meth:`PerturbSpec.draw` turns it into factors with a ``numpy.random.Generator``;
:func:`apply_factors` returns the perturbed, re-validated :class:`BoatParams`. A factor of 1
leaves every value bit-identical, so the model of the perturbed boat is the nominal one.

Draw order (so that results reproduce): ``draw`` takes exactly ``len(PERTURB_KEYS)``
uniform numbers from the generator in one call, ``rng.random(len(PERTURB_KEYS))``, and key
``PERTURB_KEYS[i]`` uses number ``i`` whether it is stated, fixed or random. The factor of a
key therefore depends only on the generator's state and that key's own entry: adding,
removing or fixing another key does not change it. New keys are only ever appended to
:data:`PERTURB_KEYS`. A uniform factor is ``1 + half_width (2 U - 1)``; a normal one is
``1 + sd Z`` with ``Z = Phi^-1(Phi(-t) + U (Phi(t) - Phi(-t)))``, the standard normal cut
at ``+-t = truncate`` by inversion (one number per key, no rejection).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import (
    Discriminator,
    Field,
    Tag,
    ValidationError,
    model_validator,
)
from scipy.special import ndtr, ndtri

from sailnav.errors import ConfigError, validate_mapping
from sailnav.model.params import BoatParams
from sailnav.schema import Strict

__all__ = [
    "MASS_MATRIX_KEYS",
    "MAX_FACTOR",
    "MAX_HALF_WIDTH",
    "MAX_NORMAL_SPREAD",
    "MAX_SD",
    "MIN_FACTOR",
    "PERTURB_KEYS",
    "PERTURB_TARGETS",
    "NormalFactor",
    "PerturbSpec",
    "UniformFactor",
    "apply_factors",
    "perturbed_boat",
]

PERTURB_TARGETS: dict[str, tuple[tuple[str, str], ...]] = {
    "hull_resistance": (("hull", "resistance_kN"),),
    "sail_lift": (("sail", "cl"),),
    "sail_drag": (("sail", "cd"),),
    "rudder_lift": (("rudder", "cl"),),
    "rudder_drag": (("rudder", "cd"),),
    "keel_lift": (("keel", "cl"),),
    "keel_drag": (("keel", "cd"),),
    "mass": (("rigid_body", "m"),),
    "inertia_xx": (("rigid_body", "Ixx"),),
    "inertia_zz": (("rigid_body", "Izz"),),
    "inertia_xz": (("rigid_body", "Ixz"),),
    "added_mass": tuple(("added_mass", k) for k in ("X_udot", "Y_vdot", "K_pdot", "N_rdot",
                                                     "Y_pdot", "Y_rdot", "K_rdot")),
    "roll_damping": (("damping", "roll"),),
    "yaw_damping": (("damping", "yaw"),),
    "righting_moment": (("righting", "a"), ("righting", "b")),
}
"""The boat-file values each key multiplies (``section``, ``key``; lists element-wise)."""

PERTURB_KEYS: tuple[str, ...] = tuple(PERTURB_TARGETS)
"""The keys of ``[plant.perturb]``, in draw order (new keys are appended, never inserted)."""

MASS_MATRIX_KEYS = ("mass", "inertia_xx", "inertia_zz", "inertia_xz", "added_mass")
"""The keys the total mass matrix depends on (linearly, one term each)."""

MIN_FACTOR = 0.01
"""Smallest factor (a factor <= 0 would remove or reverse a force or a mass)."""
MAX_FACTOR = 10.0
"""Largest factor."""
MAX_HALF_WIDTH = 0.9
"""Largest half width of a uniform factor: factors stay in [0.1, 1.9]."""
MAX_SD = 0.5
"""Largest standard deviation of a normal factor."""
MAX_NORMAL_SPREAD = 0.9
"""Largest ``sd * truncate`` of a normal factor: factors stay in [0.1, 1.9]."""

_Factor = Annotated[float, Field(ge=MIN_FACTOR, le=MAX_FACTOR, allow_inf_nan=False,
                                 strict=True)]




class UniformFactor(Strict):
    """A factor uniform on ``[1 - half_width, 1 + half_width]``."""

    dist: Literal["uniform"]
    half_width: Annotated[float, Field(ge=0.0, le=MAX_HALF_WIDTH, strict=True)]

    def bounds(self) -> tuple[float, float]:
        """Smallest and largest factor."""
        return 1.0 - self.half_width, 1.0 + self.half_width

    def factor(self, u: float) -> float:
        """The factor at the uniform number ``u`` in [0, 1)."""
        return 1.0 + self.half_width * (2.0 * u - 1.0)


class NormalFactor(Strict):
    """A factor ``1 + sd Z``, ``Z`` standard normal cut at ``+-truncate``."""

    dist: Literal["normal"]
    sd: Annotated[float, Field(ge=0.0, le=MAX_SD, strict=True)]
    truncate: Annotated[float, Field(ge=0.5, le=5.0, strict=True)] = 3.0

    @model_validator(mode="after")
    def _positive(self) -> NormalFactor:
        if self.sd * self.truncate > MAX_NORMAL_SPREAD * (1 + 1e-12):
            raise ValueError(f"sd * truncate = {self.sd * self.truncate:g} lets the factor "
                             f"reach {1 - self.sd * self.truncate:g}; allowed sd * truncate "
                             f"<= {MAX_NORMAL_SPREAD:g} (factors in [0.1, 1.9])")
        return self

    def bounds(self) -> tuple[float, float]:
        """Smallest and largest factor."""
        return 1.0 - self.sd * self.truncate, 1.0 + self.sd * self.truncate

    def factor(self, u: float) -> float:
        """The factor at the uniform number ``u`` in [0, 1) (inverse of the cut CDF)."""
        lo = float(ndtr(-self.truncate))
        z = float(ndtri(lo + u * (1.0 - 2.0 * lo)))
        z = min(max(z, -self.truncate), self.truncate)
        return 1.0 + self.sd * z


_TAGS = {"uniform": "uniform-factor", "normal": "normal-factor"}


def _entry_kind(v: Any) -> str | None:
    """The union member of an entry: a number, or a table by its ``dist``."""
    if isinstance(v, Mapping):
        return _TAGS.get(v.get("dist"))  # type: ignore[arg-type]
    if isinstance(v, (UniformFactor, NormalFactor)):
        return _TAGS[v.dist]
    return "number-factor"


_Entry = Annotated[
    Annotated[_Factor, Tag("number-factor")]
    | Annotated[UniformFactor, Tag("uniform-factor")]
    | Annotated[NormalFactor, Tag("normal-factor")],
    Discriminator(_entry_kind, custom_error_type="perturb_entry",
                  custom_error_message='a factor is a number in [0.01, 10], {dist = "uniform", '
                                       'half_width = h} or {dist = "normal", sd = s}')]


class PerturbSpec(Strict):
    """The ``[plant.perturb]`` table: one optional factor per key of :data:`PERTURB_KEYS`.

    Each value is a fixed factor in [0.01, 10], ``{dist = "uniform", half_width = h}``
    (``h`` in [0, 0.9]) or ``{dist = "normal", sd = s, truncate = t}`` (``s`` in [0, 0.5],
    ``t`` in [0.5, 5], default 3, ``s t <= 0.9``). Unknown keys are rejected. See the module
    docstring for the draw order and ``docs/model.md`` for what each key scales.
    """

    hull_resistance: _Entry | None = None
    sail_lift: _Entry | None = None
    sail_drag: _Entry | None = None
    rudder_lift: _Entry | None = None
    rudder_drag: _Entry | None = None
    keel_lift: _Entry | None = None
    keel_drag: _Entry | None = None
    mass: _Entry | None = None
    inertia_xx: _Entry | None = None
    inertia_zz: _Entry | None = None
    inertia_xz: _Entry | None = None
    added_mass: _Entry | None = None
    roll_damping: _Entry | None = None
    yaw_damping: _Entry | None = None
    righting_moment: _Entry | None = None

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], source: str) -> PerturbSpec:
        """Validate a ``[plant.perturb]`` mapping; errors name ``plant.perturb.<key>``."""
        return validate_mapping(_PlantOnly, {"plant": {"perturb": dict(data)}},
                                source).plant.perturb

    def entries(self) -> dict[str, float | UniformFactor | NormalFactor]:
        """The stated keys, in draw order."""
        return {k: getattr(self, k) for k in PERTURB_KEYS if getattr(self, k) is not None}

    @property
    def is_random(self) -> bool:
        """Whether any factor is drawn (otherwise every seed meets the same boat)."""
        return any(not isinstance(v, float) for v in self.entries().values())

    def bounds(self) -> dict[str, tuple[float, float]]:
        """Smallest and largest factor of each stated key."""
        return {k: (v, v) if isinstance(v, float) else v.bounds()
                for k, v in self.entries().items()}

    def draw(self, rng: np.random.Generator) -> dict[str, float]:
        """The factors of one run: fixed ones as given, random ones drawn from ``rng``.

        Takes ``rng.random(len(PERTURB_KEYS))`` once, whatever is stated (module docstring);
        give the perturbation its own child of the run's ``SeedSequence`` so that the
        controllers of a pair meet the same boat.
        """
        u = rng.random(len(PERTURB_KEYS))
        out: dict[str, float] = {}
        for i, k in enumerate(PERTURB_KEYS):
            v = getattr(self, k)
            if v is not None:
                out[k] = float(v) if isinstance(v, float) else v.factor(float(u[i]))
        return out

    def check(self, boat: BoatParams, source: str) -> None:
        """Raise a ``ConfigError`` now if some draw could make ``boat`` non-physical.

        Each key is applied alone at both ends of its range (tables and single values), and
        the keys of the mass matrix at every corner of their ranges together (the matrix is
        linear in each factor, so positive definite at the corners means everywhere).
        """
        bounds = self.bounds()
        for k, (lo, hi) in bounds.items():
            for f in {lo, hi}:
                apply_factors(boat, {k: f}, source)
        mm = [k for k in MASS_MATRIX_KEYS if k in bounds and bounds[k][0] != bounds[k][1]]
        if len(mm) < 2:
            return
        for corner in itertools.product(*(sorted(set(bounds[k])) for k in mm)):
            factors = dict(zip(mm, corner, strict=True))
            data = _scaled(boat, factors)
            try:
                BoatParams.model_validate(data)
            except ValidationError as exc:
                named = ", ".join(f"{k} = {f:g}" for k, f in factors.items())
                raise ConfigError(
                    f"{source}: keys {', '.join('plant.perturb.' + k for k in mm)}: with "
                    f"{named} (a corner of their ranges) the boat is not physical: "
                    f"{_first_error(exc)}; narrow these ranges", source=source,
                    key=f"plant.perturb.{mm[0]}") from None


class _PerturbOnly(Strict):
    perturb: PerturbSpec


class _PlantOnly(Strict):
    plant: _PerturbOnly


def _first_error(exc: ValidationError) -> str:
    e = exc.errors()[0]
    loc = ".".join(str(p) for p in e["loc"])
    return f"{loc}: {e['msg']}"


def _scaled(boat: BoatParams, factors: Mapping[str, float]) -> dict[str, Any]:
    data = boat.model_dump()
    for k, f in factors.items():
        for section, name in PERTURB_TARGETS[k]:
            v = data[section][name]
            data[section][name] = [x * f for x in v] if isinstance(v, list) else v * f
    return data


def apply_factors(boat: BoatParams, factors: Mapping[str, float], source: str) -> BoatParams:
    """The boat with its parameters multiplied by ``factors``, validated again.

    Parameters
    ----------
    boat
        The nominal boat.
    factors
        Factor per key of :data:`PERTURB_KEYS` (missing keys: 1), e.g. from
        :meth:`PerturbSpec.draw`.
    source
        The file the perturbation comes from (named in errors).

    Returns
    -------
    BoatParams
        A new boat (same ``name`` and ``source``); with every factor 1 it equals ``boat``.

    Raises
    ------
    sailnav.errors.ConfigError
        Key ``plant.perturb.<name>``: an unknown key, a factor that is not a finite number
        in [0.01, 10], or one that makes the boat non-physical (a value out of its range, a
        table that becomes invalid, a total mass matrix that is not positive definite). The
        keys are applied in draw order; the first one after which the boat is invalid is
        named.
    """
    for k, f in factors.items():
        if k not in PERTURB_TARGETS:
            raise ConfigError(f"{source}: key 'plant.perturb.{k}': unknown key; allowed: "
                              f"{', '.join(PERTURB_KEYS)}", source=source,
                              key=f"plant.perturb.{k}")
        if isinstance(f, bool) or not isinstance(f, (int, float)) or not math.isfinite(f) \
                or not MIN_FACTOR <= f <= MAX_FACTOR:
            raise ConfigError(f"{source}: key 'plant.perturb.{k}': factor {f!r} is not a "
                              f"number in [{MIN_FACTOR:g}, {MAX_FACTOR:g}] (a factor <= 0 "
                              "would remove or reverse what it scales)", source=source,
                              key=f"plant.perturb.{k}")
    applied: dict[str, float] = {}
    result = boat
    for k in PERTURB_KEYS:
        if k not in factors:
            continue
        applied[k] = float(factors[k])
        try:
            result = BoatParams.model_validate(_scaled(boat, applied))
        except ValidationError as exc:
            raise ConfigError(f"{source}: key 'plant.perturb.{k}': factor {applied[k]:g} "
                              f"makes the boat non-physical: {_first_error(exc)}; allowed "
                              "factors keep every boat value in its documented range "
                              "(docs/model.md)", source=source,
                              key=f"plant.perturb.{k}") from None
    return result.model_copy(update={"source": boat.source})


def perturbed_boat(boat: BoatParams, spec: PerturbSpec, rng: np.random.Generator,
                   source: str) -> tuple[BoatParams, dict[str, float]]:
    """Draw the factors of one run and apply them: ``(plant boat, factors)``."""
    factors = spec.draw(rng)
    return apply_factors(boat, factors, source), factors
