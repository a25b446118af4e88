"""Options of the one model definition, in code (:class:`ModelOptions`) and in files.

:class:`ModelOptions` is what :class:`sailnav.model.yacht.YachtModel` is built with.
:class:`ModelOptionsSpec` is its validated file form: the optional ``[model]`` table of a
boat file (and, through the same class, of a scenario). Every key of the spec is optional;
a key that is given replaces the default, one that is not keeps it, an unknown key is an
error. ``ModelOptionsSpec.apply(base)`` layers a spec over a base: defaults, then the boat
file's ``[model]``, then a scenario's ``[model]``.

Who uses what: every consumer of a boat (plant, controllers, polar, analysis) starts from
the boat's options. ``hull_inflow``, ``moving_mass``, ``righting_asymmetry`` and the
smoothing widths apply to all of them. ``tables`` and ``smooth`` are the defaults of the
exact model (the plant); the NMPC predicts with ``YachtModel.smooth_variant``, which always
sets ``tables = "bspline"`` and ``smooth = True`` and keeps every other option, so a boat
file cannot put the NMPC on the C1 pchip tables.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field

__all__ = [
    "HULL_INFLOWS",
    "MAX_EPS_ANGLE",
    "MAX_EPS_RATE",
    "MAX_EPS_SPEED",
    "HullInflow",
    "ModelOptions",
    "ModelOptionsSpec",
    "TableKind",
]

TableKind = Literal["pchip", "bspline"]
HullInflow = Literal["keel", "hull"]
HULL_INFLOWS = ("keel", "hull")

MAX_EPS_ANGLE = 0.5
"""Largest smoothing width of the luffing saturation (rad)."""
MAX_EPS_RATE = 1.0
"""Largest smoothing width of the quadratic damping (rad/s)."""
MAX_EPS_SPEED = 1.0
"""Largest smoothing width of the speeds (m/s)."""


@dataclass(frozen=True)
class ModelOptions:
    """Variants of the one model definition.

    Parameters
    ----------
    tables
        Coefficient-table interpolant: ``"pchip"`` (exact, the plant) or ``"bspline"``
        (C2, for NLP solvers).
    smooth
        Replace the non-smooth pieces by smooth approximations for the NMPC's internal use:
        the luffing saturation ``sat(alpha_aw, +-delta_s_bar)`` by a smooth clamp of width
        ``eps_angle``; ``x|x|`` in the damping by ``x sqrt(x^2 + eps_rate^2)``; speeds
        ``sqrt(.)`` by ``sqrt(. + eps_speed^2)``.
    eps_angle, eps_rate, eps_speed
        Smoothing widths (rad, rad/s, m/s).
    hull_inflow
        The speed fed to the hull-resistance table: ``"keel"`` (default) the keel's
        apparent speed ``|v_ak|``, as the model authors' code does; ``"hull"`` the hull's
        own apparent speed of eq 28, whose sway component is divided by ``cos(phi)``. The
        direction of the resistance is the hull's flow angle (eq 28) in both.
    moving_mass
        Add the moving-mass input ``y_w`` as a third input.
    righting_asymmetry
        Keep the ``a phi_deg^2`` term of the righting moment (it makes the heel slightly
        asymmetric between tacks); ``False`` is used for the mirror-symmetry check.
    log_profile
        Override the boat file's log wind profile switch (``None``: use the file).
    """

    tables: TableKind = "pchip"
    smooth: bool = False
    eps_angle: float = 0.02
    eps_rate: float = 0.01
    eps_speed: float = 0.05
    hull_inflow: HullInflow = "keel"
    moving_mass: bool = False
    righting_asymmetry: bool = True
    log_profile: bool | None = None

    def __post_init__(self) -> None:
        if self.tables not in ("pchip", "bspline"):
            raise ValueError(f"ModelOptions.tables must be 'pchip' or 'bspline', got "
                             f"{self.tables!r}")
        if self.hull_inflow not in HULL_INFLOWS:
            raise ValueError(f"ModelOptions.hull_inflow must be 'keel' or 'hull', got "
                             f"{self.hull_inflow!r}")
        for k in ("eps_angle", "eps_rate", "eps_speed"):
            if not getattr(self, k) > 0:
                raise ValueError(f"ModelOptions.{k} must be > 0, got {getattr(self, k)}")

    def as_dict(self) -> dict[str, Any]:
        """The options as a plain mapping (for records and cache keys)."""
        return asdict(self)


def _width(hi: float) -> Any:
    return Annotated[float, Field(gt=0.0, le=hi, allow_inf_nan=False)]


class ModelOptionsSpec(BaseModel):
    """The ``[model]`` table of a boat file or a scenario: model options, all optional.

    Keys (each optional, unknown keys rejected): ``tables`` (``"pchip"`` | ``"bspline"``),
    ``smooth`` (bool), ``eps_angle`` (0, 0.5] rad, ``eps_rate`` (0, 1] rad/s,
    ``eps_speed`` (0, 1] m/s, ``hull_inflow`` (``"keel"`` | ``"hull"``), ``moving_mass``
    (bool), ``righting_asymmetry`` (bool), ``log_profile`` (bool; scenarios only: in a boat
    file the switch is ``environment.log_profile``). See :class:`ModelOptions`.
    """

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    tables: TableKind | None = None
    smooth: bool | None = None
    eps_angle: _width(MAX_EPS_ANGLE) | None = None
    eps_rate: _width(MAX_EPS_RATE) | None = None
    eps_speed: _width(MAX_EPS_SPEED) | None = None
    hull_inflow: HullInflow | None = None
    moving_mass: bool | None = None
    righting_asymmetry: bool | None = None
    log_profile: bool | None = None

    def overrides(self) -> dict[str, Any]:
        """The keys that were given, with their values."""
        return {k: v for k, v in self.model_dump().items() if v is not None}

    def apply(self, base: ModelOptions | None = None) -> ModelOptions:
        """``base`` (default: :class:`ModelOptions` defaults) with the given keys replaced."""
        return replace(base if base is not None else ModelOptions(), **self.overrides())
