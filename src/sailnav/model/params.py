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
from pydantic import BaseModel, ConfigDict, Field, model_validator

from sailnav.errors import load_toml, validate_mapping

__all__ = [
    "DEFAULT_BOAT",
    "BoatParams",
    "FoilTable",
    "load_boat",
]

Pos = Annotated[float, Field(gt=0, allow_inf_nan=False)]
Real = Annotated[float, Field(allow_inf_nan=False)]
Vec3 = Annotated[list[Real], Field(min_length=3, max_length=3)]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class RigidBody(_Strict):
    """Rigid-body mass and inertia (kg, kg m^2)."""

    m: Pos
    Ixx: Pos
    Izz: Pos
    Ixz: Real


class AddedMass(_Strict):
    """Hydrodynamic derivatives (SNAME notation): diagonal terms must be negative."""

    X_udot: Annotated[float, Field(le=0, allow_inf_nan=False)]
    Y_vdot: Annotated[float, Field(le=0, allow_inf_nan=False)]
    K_pdot: Annotated[float, Field(le=0, allow_inf_nan=False)]
    N_rdot: Annotated[float, Field(le=0, allow_inf_nan=False)]
    Y_pdot: Real
    Y_rdot: Real
    K_rdot: Real


class Environment(_Strict):
    """Fluid densities and the log wind profile."""

    rho_air: Pos
    rho_water: Pos
    log_profile: bool
    h0: Pos
    h1: Pos


class FoilTable(_Strict):
    """Lift and drag coefficients over angle of attack (degrees).

    The sail table spans [0, 180] deg (C_L odd, C_D even); the rudder and keel tables span
    [0, 90] deg and are mirrored about 90 deg (C_L(180 - a) = -C_L(a), C_D(180 - a) = C_D(a)).
    """

    angles_deg: Annotated[list[Real], Field(min_length=3)]
    cl: Annotated[list[Real], Field(min_length=3)]
    cd: Annotated[list[Annotated[float, Field(ge=0, allow_inf_nan=False)]],
                  Field(min_length=3)]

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

    area: Pos
    position: Vec3
    x_sm: Real
    x_m: Real

    @model_validator(mode="after")
    def _span(self) -> SailParams:
        if self.angles_deg[-1] != 180:
            raise ValueError(f"sail angles_deg must end at 180 deg, got {self.angles_deg[-1]}")
        if self.position[2] >= 0:
            raise ValueError("sail position z_s must be negative (above the CG, z down)")
        return self


class FinParams(FoilTable):
    """Rudder or keel: area, geometry, induced-drag data, table over [0, 90] deg."""

    area: Pos
    position: Vec3
    span: Pos
    efficiency: Annotated[float, Field(gt=0, le=1.5)]

    @model_validator(mode="after")
    def _span(self) -> FinParams:
        if self.angles_deg[-1] != 90:
            raise ValueError(f"angles_deg must end at 90 deg, got {self.angles_deg[-1]}")
        if self.cl[-1] != 0:
            raise ValueError("cl at 90 deg must be 0 (mirror symmetry about 90 deg)")
        return self


class RudderParams(FinParams):
    """Rudder, with its angle limit."""

    max_angle_deg: Annotated[float, Field(gt=0, le=90)]


class HullParams(_Strict):
    """Hull position and resistance table (kN over m/s)."""

    position: Vec3
    speeds: Annotated[list[Annotated[float, Field(ge=0)]], Field(min_length=3)]
    resistance_kN: Annotated[list[Annotated[float, Field(ge=0)]], Field(min_length=3)]

    @model_validator(mode="after")
    def _check(self) -> HullParams:
        if len(self.speeds) != len(self.resistance_kN):
            raise ValueError("speeds and resistance_kN must have equal lengths")
        if np.any(np.diff(self.speeds) <= 0) or self.speeds[0] != 0:
            raise ValueError("speeds must start at 0 and strictly increase")
        if self.resistance_kN[0] != 0:
            raise ValueError("resistance at zero speed must be 0")
        return self


class Damping(_Strict):
    """Quadratic roll and yaw damping coefficients."""

    roll: Annotated[float, Field(ge=0)]
    yaw: Annotated[float, Field(ge=0)]


class Righting(_Strict):
    """Righting moment a phi_deg^2 + b phi_deg (phi in degrees)."""

    a: Real
    b: Pos


class MovingMass(_Strict):
    """Moving-mass actuator (optional third input y_w in [-1, 1])."""

    weight: Annotated[float, Field(ge=0)]
    y_max: Annotated[float, Field(ge=0)]
    x: Real


class BoatParams(_Strict):
    """A complete, validated boat parameter set (see the shipped 12 m yacht file)."""

    name: str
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
    source: str = Field(default="<memory>", exclude=True)

    def mass_matrix(self) -> np.ndarray:
        """Total (rigid body + added) mass matrix of the 4-DOF model, in (u, v, p, r)."""
        rb, am = self.rigid_body, self.added_mass
        a11, a22, a44, a66 = -am.X_udot, -am.Y_vdot, -am.K_pdot, -am.N_rdot
        a24, a26, a46 = -am.Y_pdot, -am.Y_rdot, -am.K_rdot
        m_rb = np.array([[rb.m, 0, 0, 0], [0, rb.m, 0, 0],
                         [0, 0, rb.Ixx, -rb.Ixz], [0, 0, -rb.Ixz, rb.Izz]])
        m_a = np.array([[a11, 0, 0, 0], [0, a22, a24, a26],
                        [0, a24, a44, a46], [0, a26, a46, a66]])
        return m_rb + m_a

    @model_validator(mode="after")
    def _positive_definite(self) -> BoatParams:
        ev = np.linalg.eigvalsh(self.mass_matrix())
        if ev.min() <= 0:
            raise ValueError("the total mass matrix (rigid body + added mass) must be positive "
                             f"definite; smallest eigenvalue {ev.min():.4g}")
        return self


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
