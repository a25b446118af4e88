"""Boat parameter files: the pydantic schema and the validated loader.

A boat file is TOML with the sections of ``data/xiao_jouffroy_12m.toml`` (the shipped 12 m
yacht). Every key is required, unknown keys are rejected, and physical ranges are enforced
(masses and areas positive, tables with increasing angles on the right domain, ...). Errors
name the file, the dotted key and the allowed range.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Annotated

import numpy as np
from pydantic import (
    Field,
    ValidationInfo,
    field_validator,
    model_validator,
)

from sailnav.errors import ConfigError, load_toml, validate_mapping
from sailnav.model.options import ModelOptions, ModelOptionsSpec
from sailnav.schema import Strict, bounded

__all__ = [
    "DEFAULT_BOAT",
    "MAX_AREA",
    "MAX_COEFFICIENT",
    "MAX_INERTIA",
    "MAX_LENGTH",
    "MAX_MASS",
    "MAX_TABLE",
    "BoatParams",
    "FoilTable",
    "load_boat",
]




MAX_MASS = 1.0e7
"""Largest mass or added mass (kg): a 10 000 t ship is no sailing yacht."""
MAX_INERTIA = 1.0e10
"""Largest moment or product of inertia, rigid body or added (kg m^2)."""
MAX_LENGTH = 100.0
"""Largest position coordinate, span or height (m)."""
MAX_AREA = 1.0e4
"""Largest sail or fin area (m^2)."""
MAX_COEFFICIENT = 5.0
"""Largest ``|C_L|`` and ``C_D`` of a table (real foils stay below about 2.5)."""
MAX_TABLE = 1000
"""Largest number of rows of a table."""

Pos = bounded(0.0, 1.0e9, lo_open=True)
Real = bounded(-1.0e9, 1.0e9)
Coord = bounded(-MAX_LENGTH, MAX_LENGTH)
Length = bounded(0.0, MAX_LENGTH, lo_open=True)
Area = bounded(0.0, MAX_AREA, lo_open=True)
Vec3 = Annotated[list[Coord], Field(min_length=3, max_length=3)]


def _table(item: type[float]) -> type[list[float]]:
    return Annotated[list[item], Field(min_length=3, max_length=MAX_TABLE)]  # type: ignore




class RigidBody(Strict):
    """Rigid-body mass and inertia (kg, kg m^2)."""

    m: bounded(0.0, MAX_MASS, lo_open=True)
    Ixx: bounded(0.0, MAX_INERTIA, lo_open=True)
    Izz: bounded(0.0, MAX_INERTIA, lo_open=True)
    Ixz: bounded(-MAX_INERTIA, MAX_INERTIA)


class AddedMass(Strict):
    """Hydrodynamic derivatives (SNAME notation): diagonal terms must be negative."""

    X_udot: bounded(-MAX_MASS, 0.0)
    Y_vdot: bounded(-MAX_MASS, 0.0)
    K_pdot: bounded(-MAX_INERTIA, 0.0)
    N_rdot: bounded(-MAX_INERTIA, 0.0)
    Y_pdot: bounded(-MAX_INERTIA, MAX_INERTIA)
    Y_rdot: bounded(-MAX_INERTIA, MAX_INERTIA)
    K_rdot: bounded(-MAX_INERTIA, MAX_INERTIA)


class Environment(Strict):
    """Fluid densities and the log wind profile."""

    rho_air: bounded(0.5, 2.0)
    rho_water: bounded(900.0, 1100.0)
    log_profile: bool
    h0: Length
    h1: Length

    @field_validator("h1")
    @classmethod
    def _heights_ordered(cls, h1: float, info: ValidationInfo) -> float:
        # the log profile divides by ln(h1 / h0)
        h0 = info.data.get("h0")
        if h0 is not None and not h1 > h0 * (1.0 + 1e-6):
            raise ValueError(f"the reference height h1 must be above the roughness height "
                             f"h0 = {h0:g} m (the log profile divides by ln(h1 / h0)); "
                             f"allowed ({h0:g}, {MAX_LENGTH:g}] m")
        return h1


class FoilTable(Strict):
    """Lift and drag coefficients over angle of attack (degrees).

    The sail table spans [0, 180] deg (C_L odd, C_D even); the rudder and keel tables span
    [0, 90] deg and are mirrored about 90 deg (C_L(180 - a) = -C_L(a), C_D(180 - a) = C_D(a)).
    """

    angles_deg: _table(bounded(0.0, 180.0))
    cl: _table(bounded(-MAX_COEFFICIENT, MAX_COEFFICIENT))
    cd: _table(bounded(0.0, MAX_COEFFICIENT))

    @model_validator(mode="after")
    def _check(self) -> FoilTable:
        a = np.asarray(self.angles_deg)
        if len(self.cl) != a.size or len(self.cd) != a.size:
            raise ValueError(f"angles_deg, cl and cd must have equal lengths, got {a.size}, "
                             f"{len(self.cl)}, {len(self.cd)}")
        if np.any(np.diff(a) <= 0):
            raise ValueError("angles_deg must strictly increase")
        if a[0] != 0:
            raise ValueError(f"angles_deg must start at 0 deg, got {a[0]}")
        if self.cl[0] != 0:
            raise ValueError("cl at 0 deg must be 0 (lift is odd in the angle of attack)")
        return self


class SailParams(FoilTable):
    """Sail area, geometry and coefficient table over [0, 180] deg."""

    area: Area
    position: Vec3
    x_sm: Coord
    x_m: Coord

    @model_validator(mode="after")
    def _span(self) -> SailParams:
        if self.angles_deg[-1] != 180:
            raise ValueError(f"sail angles_deg must end at 180 deg, got {self.angles_deg[-1]}")
        if self.position[2] >= 0:
            raise ValueError("sail position z_s must be negative (above the CG, z down)")
        return self


class FinParams(FoilTable):
    """Rudder or keel: area, geometry, induced-drag data, table over [0, 90] deg."""

    area: Area
    position: Vec3
    span: Length
    efficiency: bounded(0.0, 1.5, lo_open=True)

    @model_validator(mode="after")
    def _span(self) -> FinParams:
        if self.angles_deg[-1] != 90:
            raise ValueError(f"angles_deg must end at 90 deg, got {self.angles_deg[-1]}")
        if self.cl[-1] != 0:
            raise ValueError("cl at 90 deg must be 0 (mirror symmetry about 90 deg)")
        return self


class RudderParams(FinParams):
    """Rudder, with its angle limit."""

    max_angle_deg: bounded(0.0, 90.0, lo_open=True)


class HullParams(Strict):
    """Hull position and resistance table (kN over m/s)."""

    position: Vec3
    speeds: _table(bounded(0.0, 50.0))
    resistance_kN: _table(bounded(0.0, 1.0e5))

    @model_validator(mode="after")
    def _check(self) -> HullParams:
        if len(self.speeds) != len(self.resistance_kN):
            raise ValueError("speeds and resistance_kN must have equal lengths")
        if np.any(np.diff(self.speeds) <= 0) or self.speeds[0] != 0:
            raise ValueError("speeds must start at 0 and strictly increase")
        if self.resistance_kN[0] != 0:
            raise ValueError("resistance at zero speed must be 0")
        return self


class Damping(Strict):
    """Quadratic roll and yaw damping coefficients."""

    roll: bounded(0.0, 1.0e9)
    yaw: bounded(0.0, 1.0e9)


class Righting(Strict):
    """Righting moment a phi_deg^2 + b phi_deg (phi in degrees)."""

    a: Real
    b: Pos


class MovingMass(Strict):
    """Moving-mass actuator (optional third input y_w in [-1, 1])."""

    weight: bounded(0.0, 1.0e8)
    y_max: bounded(0.0, MAX_LENGTH)
    x: Coord


class BoatParams(Strict):
    """A complete, validated boat parameter set (see the shipped 12 m yacht file)."""

    name: Annotated[str, Field(min_length=1, max_length=200)]
    rigid_body: RigidBody
    added_mass: AddedMass
    environment: Environment
    sail: SailParams
    rudder: RudderParams
    keel: FinParams
    hull: HullParams
    damping: Damping
    righting: Righting
    moving_mass: MovingMass
    model: ModelOptionsSpec = ModelOptionsSpec()
    source: str = Field(default="<memory>", exclude=True)

    def mass_matrix(self) -> np.ndarray:
        """Total (rigid body + added) mass matrix of the 4-DOF model, in (u, v, p, r)."""
        return _mass_matrix(self.rigid_body, self.added_mass)

    def model_options(self, base: ModelOptions | None = None) -> ModelOptions:
        """The model options of this boat.

        ``base`` (default: the :class:`ModelOptions` defaults) with the file's optional
        ``[model]`` table over it.
        """
        return self.model.apply(base)

    @field_validator("model")
    @classmethod
    def _no_log_profile(cls, spec: ModelOptionsSpec) -> ModelOptionsSpec:
        if spec.log_profile is not None:
            raise ValueError("log_profile is not a [model] key of a boat file: set "
                             "environment.log_profile instead")
        return spec

    @field_validator("added_mass")
    @classmethod
    def _positive_definite(cls, am: AddedMass, info: ValidationInfo) -> AddedMass:
        rb = info.data.get("rigid_body")
        if rb is None:
            return am
        ev = np.linalg.eigvalsh(_mass_matrix(rb, am))
        if ev.min() <= 1e-9 * ev.max():
            raise ValueError("the total mass matrix (rigid body + added mass) must be positive "
                             f"definite; smallest eigenvalue {ev.min():.4g} (largest "
                             f"{ev.max():.4g}): reduce the off-diagonal terms Y_pdot, Y_rdot, "
                             "K_rdot or rigid_body.Ixz")
        return am


def _mass_matrix(rb: RigidBody, am: AddedMass) -> np.ndarray:
    a11, a22, a44, a66 = -am.X_udot, -am.Y_vdot, -am.K_pdot, -am.N_rdot
    a24, a26, a46 = -am.Y_pdot, -am.Y_rdot, -am.K_rdot
    m_rb = np.array([[rb.m, 0, 0, 0], [0, rb.m, 0, 0],
                     [0, 0, rb.Ixx, -rb.Ixz], [0, 0, -rb.Ixz, rb.Izz]])
    m_a = np.array([[a11, 0, 0, 0], [0, a22, a24, a26],
                    [0, a24, a44, a46], [0, a26, a46, a66]])
    return m_rb + m_a


DEFAULT_BOAT = "xiao_jouffroy_12m"


def load_boat(path: str | Path | None = None) -> BoatParams:
    """Load and validate a boat parameter file.

    Parameters
    ----------
    path
        A TOML file, or the name of a shipped boat (``"xiao_jouffroy_12m"``); ``None`` loads
        the shipped 12 m yacht.

    Returns
    -------
    BoatParams
        The validated parameters.

    Raises
    ------
    sailnav.errors.ConfigError
        When the file is missing, not TOML, or a key is missing, unknown or out of range.
    """
    if path is not None and ("\x00" in str(path) or str(path).strip() == ""):
        raise ConfigError(f"key 'boat': not a file name: {str(path)[:60]!r}", key="boat")
    if path is None or (isinstance(path, str) and not path.endswith(".toml")
                        and "/" not in path):
        name = DEFAULT_BOAT if path is None else path
        res = resources.files("sailnav.model") / "data" / f"{name}.toml"
        with resources.as_file(res) as p:
            data = load_toml(p)
            src = str(p)
    else:
        src = str(path)
        data = load_toml(path)
    boat = validate_mapping(BoatParams, data, src)
    return boat.model_copy(update={"source": src})
