"""Wind and wave specifications as they appear in scenario files, and their one conversion.

Scenario TOML gives the wind direction it comes FROM, in degrees clockwise from North; the
models here convert it once, in ``build``, with
:func:`~sailnav.wind.base.direction_to_from_deg`, and return the process objects. Rates
keep the planner's units: ``drift`` in rad/s, ``sigma`` in rad/sqrt(s).

Example (the paper's side-wind stochastic case)::

    [wind]
    kind = "shift"            # "constant" | "sde" | "shift"
    speed = 4.0               # m/s
    from_deg_start = 180.0
    from_deg_end = 240.0
    t_start = 0.0
    shift_duration = 10.0
    shape = "cosine"
    sigma = 0.01              # rad/sqrt(s)
    correlation_time = 2.0    # s; omit for a Brownian fluctuation
    gusts = { intensity = 0.1, correlation_time = 3.0 }   # optional

    [waves]
    fractions = [0.10, 0.10, 1.00, 1.00]   # RMS / nominal, X Y K N
    nominal = "auto"                        # or [X_N, Y_N, K_Nm, N_Nm]
    band_hz = [0.0833, 0.3333]
    n_components = 64
    sail = { rho_air = 1.2, sail_area = 170.0, sail_height = 11.58, yaw_lever = 0.9 }

Random draws happen in a fixed order: the wind direction, then the gusts, then the waves.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal, NamedTuple

import numpy as np
from pydantic import (
    Field,
    PlainValidator,
    SerializeAsAny,
    field_validator,
)
from pydantic_core import PydanticCustomError

from sailnav.errors import ConfigError, validate_mapping
from sailnav.schema import Strict
from sailnav.wind._checks import check_positive
from sailnav.wind.base import Wind, direction_to_from_deg
from sailnav.wind.direction import ConstantWind, ScriptedShiftWind, SDEDirectionWind
from sailnav.wind.speed import GustySpeed
from sailnav.wind.waves import DEFAULT_BAND_HZ, DEFAULT_FRACTIONS, Waves, nominal_wave_magnitudes

__all__ = [
    "MAX_WAVE_FRACTION",
    "MAX_WIND_SPEED",
    "WIND_KINDS",
    "ConstantWindSpec",
    "Environment",
    "EnvironmentSpec",
    "GustSpec",
    "SDEWindSpec",
    "SailNominalSpec",
    "ShiftWindSpec",
    "WaveSpec",
    "WindSpec",
    "WindSpecBase",
    "parse_environment_spec",
    "parse_wave_spec",
    "parse_wind_spec",
]

MAX_WIND_SPEED = 40.0
"""Largest true wind speed (m/s, about 78 kn: a hurricane; no sailing model applies beyond)."""
MAX_DIRECTION_DEG = 3600.0
"""Largest ``|from_deg|`` (ten turns; directions are taken modulo 360 deg anyway)."""
MAX_DRIFT = 10.0
"""Largest ``|drift|`` of the wind direction (rad/s), as for the planner."""
MAX_SIGMA = 10.0
"""Largest volatility of the wind direction (rad/sqrt(s)), as for the planner."""
MAX_TIME = 1.0e6
"""Largest time (s) of a shift start, a shift length or a correlation time (11.6 days)."""
MIN_GRID_DT, MAX_GRID_DT = 1.0e-3, 10.0
"""Range of ``grid_dt`` (s): finer grids cost memory over long runs without changing the
sampled process of a 0.05 s integrator; coarser ones miss the fluctuations."""
MAX_GUST_INTENSITY = 1.0
"""Largest gust intensity (std / mean speed); beyond, the speed is negative most of the time."""
MAX_WAVE_FRACTION = 10.0
"""Largest wave fraction (RMS / nominal): ten times the sail's own force; the paper uses 1."""
MAX_WAVE_FORCE = 1.0e7
"""Largest given nominal wave force or moment (N, N m)."""
MAX_WAVE_HZ = 5.0
"""Largest frequency of the wave band (Hz); the 0.05 s RK4 step resolves up to 10 Hz."""
MAX_WAVE_COMPONENTS = 10_000
"""Largest number of sinusoids of the wave force."""

NonNegative = Annotated[float, Field(ge=0.0)]
Positive = Annotated[float, Field(gt=0.0)]
WindSpeed = Annotated[float, Field(gt=0.0, le=MAX_WIND_SPEED)]
Direction = Annotated[float, Field(ge=-MAX_DIRECTION_DEG, le=MAX_DIRECTION_DEG)]
Drift = Annotated[float, Field(ge=-MAX_DRIFT, le=MAX_DRIFT)]
Sigma = Annotated[float, Field(ge=0.0, le=MAX_SIGMA)]
Duration = Annotated[float, Field(gt=0.0, le=MAX_TIME)]
Fraction = Annotated[float, Field(ge=0.0, le=MAX_WAVE_FRACTION)]




class GustSpec(Strict):
    """Speed gusts (:class:`~sailnav.wind.speed.GustySpeed`)."""

    intensity: Annotated[float, Field(ge=0.0, le=MAX_GUST_INTENSITY)] = Field(
        description="turbulence intensity, std / mean speed, in [0, 1]")
    correlation_time: Duration = Field(description="gust correlation time, s, in (0, 1e6]")


class WindSpecBase(Strict):
    """Keys common to every wind table, and :meth:`build`."""

    speed: WindSpeed = Field(description="true wind speed, m/s, in (0, 40]")
    gusts: GustSpec | None = Field(None, description="optional speed gusts")
    grid_dt: Annotated[float, Field(ge=MIN_GRID_DT, le=MAX_GRID_DT)] = Field(
        0.01, description="realisation grid step, s, in [0.001, 10]")

    def _direction_wind(self, rng: np.random.Generator, duration: float) -> Wind:
        raise NotImplementedError

    def build(self, rng: np.random.Generator, duration: float) -> Wind:
        """Build the wind process.

        Parameters
        ----------
        rng
            Source of randomness (direction first, then gusts).
        duration
            Range realised up front, s (> 0); later times extend the realisation.

        Returns
        -------
        Wind
            The process, with ``direction_to`` in rad (converted from ``from_deg`` here).
        """
        duration = check_positive(type(self).__name__, "duration", duration, "s")
        wind = self._direction_wind(rng, duration)
        if self.gusts is not None:
            wind = GustySpeed(
                wind,
                self.gusts.intensity,
                self.gusts.correlation_time,
                rng=rng,
                dt=self.grid_dt,
                duration=duration,
            )
        return wind


class ConstantWindSpec(WindSpecBase):
    """``kind = "constant"``: constant speed and direction."""

    kind: Literal["constant"] = "constant"
    from_deg: Direction = Field(description="direction the wind comes from, deg clockwise "
                                "from N, in [-3600, 3600]")

    def _direction_wind(self, rng: np.random.Generator, duration: float) -> Wind:
        return ConstantWind(self.speed, float(direction_to_from_deg(self.from_deg)))


class SDEWindSpec(WindSpecBase):
    """``kind = "sde"``: direction ``d beta = drift dt + sigma dW`` (the planner's model)."""

    kind: Literal["sde"] = "sde"
    from_deg: Direction = Field(description="initial direction the wind comes from, deg")
    drift: Drift = Field(0.0, description="a, rad/s, in [-10, 10] (positive: the "
                         "from-bearing increases)")
    sigma: Sigma = Field(0.0, description="volatility, rad/sqrt(s), in [0, 10]")

    def _direction_wind(self, rng: np.random.Generator, duration: float) -> Wind:
        return SDEDirectionWind(
            self.speed,
            float(direction_to_from_deg(self.from_deg)),
            self.drift,
            self.sigma,
            rng=rng,
            dt=self.grid_dt,
            duration=duration,
        )


class ShiftWindSpec(WindSpecBase):
    """``kind = "shift"``: scripted shift of the direction plus a random fluctuation."""

    kind: Literal["shift"] = "shift"
    from_deg_start: Direction = Field(description="direction the wind comes from before, deg")
    from_deg_end: Direction = Field(description="after the shift, deg (end - start, not "
                                    "wrapped)")
    t_start: Annotated[float, Field(ge=0.0, le=MAX_TIME)] = Field(
        0.0, description="start of the shift, s, in [0, 1e6]")
    shift_duration: Duration = Field(description="length of the shift, s, in (0, 1e6]")
    shape: Literal["linear", "cosine"] = "linear"
    sigma: Sigma = Field(0.0, description="fluctuation volatility, rad/sqrt(s), in [0, 10]")
    correlation_time: Duration | None = Field(
        None, description="OU correlation time of the fluctuation, s; omit for Brownian"
    )

    def _direction_wind(self, rng: np.random.Generator, duration: float) -> Wind:
        return ScriptedShiftWind(
            self.speed,
            float(direction_to_from_deg(self.from_deg_start)),
            float(direction_to_from_deg(self.from_deg_end)),
            self.t_start,
            self.shift_duration,
            self.shape,
            self.sigma,
            self.correlation_time,
            rng=rng,
            dt=self.grid_dt,
            duration=duration,
        )


_WIND_MODELS: dict[str, type[WindSpecBase]] = {
    "constant": ConstantWindSpec,
    "sde": SDEWindSpec,
    "shift": ShiftWindSpec,
}
WIND_KINDS = tuple(_WIND_MODELS)
"""Allowed values of the ``kind`` key of a wind table."""


def _select_wind(value: Any) -> WindSpecBase:
    # Dispatch on ``kind`` here (rather than a tagged union) so that error locations read
    # like the file's keys ('wind.sigma', not 'wind.sde.sigma').
    if isinstance(value, WindSpecBase):
        return value
    allowed = ", ".join(repr(k) for k in WIND_KINDS)
    if not isinstance(value, dict):
        raise PydanticCustomError(
            "wind_table", "must be a table with a 'kind' key ({allowed})", {"allowed": allowed}
        )
    if "kind" not in value:
        raise PydanticCustomError(
            "wind_kind_missing",
            "missing required key 'kind' (one of {allowed})",
            {"allowed": allowed},
        )
    model = _WIND_MODELS.get(value["kind"]) if isinstance(value["kind"], str) else None
    if model is None:
        raise PydanticCustomError(
            "wind_kind",
            "unknown wind kind '{kind}'; allowed: {allowed}",
            {"kind": value["kind"], "allowed": allowed},
        )
    return model.model_validate(value)


WindSpec = Annotated[SerializeAsAny[WindSpecBase], PlainValidator(_select_wind)]
"""A wind table: a :class:`ConstantWindSpec`, :class:`SDEWindSpec` or :class:`ShiftWindSpec`
chosen by its ``kind`` key."""


_FOUR_MSG = "4 numbers >= 0 (X, Y, K, N: N, N, N m, N m)"
_FRACTIONS_MSG = f"4 numbers >= 0 and <= {MAX_WAVE_FRACTION:g} (X, Y, K, N: RMS / nominal)"
_NOMINAL_MSG = f"4 numbers >= 0 and <= {MAX_WAVE_FORCE:g} (X, Y, K, N: N, N, N m, N m)"


def _is_four_nonnegative(value: Any, upper: float = math.inf) -> bool:
    if not isinstance(value, list | tuple) or len(value) != 4:
        return False
    return all(
        isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)
        and 0 <= x <= upper
        for x in value
    )


class SailNominalSpec(Strict):
    """Inputs of :func:`~sailnav.wind.waves.nominal_wave_magnitudes` for ``nominal = "auto"``."""

    rho_air: Annotated[float, Field(ge=0.5, le=2.0)] = Field(
        1.2, description="air density, kg/m^3, in [0.5, 2]")
    sail_area: Annotated[float, Field(gt=0.0, le=1.0e4)] = Field(
        170.0, description="sail area, m^2, in (0, 1e4]")
    sail_height: Annotated[float, Field(gt=0.0, le=100.0)] = Field(
        11.58, description="|z_s|, m, in (0, 100]")
    yaw_lever: Annotated[float, Field(ge=0.0, le=100.0)] = Field(
        0.9, description="yaw lever arm, m, in [0, 100]")
    wind_speed: Annotated[float, Field(ge=0.0, le=MAX_WIND_SPEED)] | None = Field(
        None, description="true wind speed, m/s; default: the scenario wind's speed"
    )


class WaveSpec(Strict):
    """Wave disturbance (:class:`~sailnav.wind.waves.Waves`)."""

    fractions: tuple[Fraction, Fraction, Fraction, Fraction] = DEFAULT_FRACTIONS
    nominal: Literal["auto"] | tuple[NonNegative, NonNegative, NonNegative, NonNegative] = "auto"
    sail: SailNominalSpec = SailNominalSpec()
    band_hz: tuple[Annotated[float, Field(gt=0.0, le=MAX_WAVE_HZ)],
                   Annotated[float, Field(gt=0.0, le=MAX_WAVE_HZ)]] = DEFAULT_BAND_HZ
    n_components: int = Field(64, ge=1, le=MAX_WAVE_COMPONENTS)

    @field_validator("fractions", mode="before")
    @classmethod
    def _four_fractions(cls, v: Any) -> Any:
        if not _is_four_nonnegative(v, MAX_WAVE_FRACTION):
            raise PydanticCustomError("four_numbers", "must be " + _FRACTIONS_MSG)
        return v

    @field_validator("nominal", mode="before")
    @classmethod
    def _auto_or_four(cls, v: Any) -> Any:
        if v != "auto" and not _is_four_nonnegative(v, MAX_WAVE_FORCE):
            raise PydanticCustomError("wave_nominal", 'must be "auto" or ' + _NOMINAL_MSG)
        return v

    @field_validator("band_hz")
    @classmethod
    def _band_not_empty(cls, v: tuple[float, float]) -> tuple[float, float]:
        if not v[0] < v[1]:
            raise ValueError("empty band: need 0 < f_min < f_max (Hz)")
        return v

    def nominal_magnitudes(self, wind_speed: float | None = None) -> np.ndarray:
        """Nominal ``[X, Y, K, N]``: the given ones, or derived from ``sail`` for "auto".

        Parameters
        ----------
        wind_speed
            Used for "auto" when ``sail.wind_speed`` is not set (the scenario wind's speed).
        """
        if self.nominal != "auto":
            return np.asarray(self.nominal, dtype=float)
        v = self.sail.wind_speed if self.sail.wind_speed is not None else wind_speed
        if v is None:
            raise ConfigError(
                "waves: key 'sail.wind_speed' is needed for nominal = \"auto\" when no "
                "scenario wind speed is given; allowed range: >= 0 m/s",
                key="waves.sail.wind_speed",
            )
        s = self.sail
        return nominal_wave_magnitudes(
            v,
            rho_air=s.rho_air,
            sail_area=s.sail_area,
            sail_height=s.sail_height,
            yaw_lever=s.yaw_lever,
        )

    def build(
        self,
        rng: np.random.Generator,
        duration: float | None = None,
        *,
        wind_speed: float | None = None,
    ) -> Waves:
        """Build the wave force (defined for all times; ``duration`` is not needed).

        Parameters
        ----------
        rng
            Source of randomness.
        duration
            Accepted for symmetry with the wind specs; unused.
        wind_speed
            Wind speed for ``nominal = "auto"``, see :meth:`nominal_magnitudes`.
        """
        return Waves(
            self.nominal_magnitudes(wind_speed),
            self.fractions,
            rng=rng,
            f_min=self.band_hz[0],
            f_max=self.band_hz[1],
            n_components=self.n_components,
        )


class Environment(NamedTuple):
    """The built processes of an :class:`EnvironmentSpec`."""

    wind: Wind
    waves: Waves | None


class EnvironmentSpec(Strict):
    """A scenario's ``[wind]`` and optional ``[waves]`` tables."""

    wind: WindSpec
    waves: WaveSpec | None = None

    def build(self, rng: np.random.Generator, duration: float) -> Environment:
        """Build wind then waves from ``rng``; "auto" waves use the wind's speed."""
        wind = self.wind.build(rng, duration)
        waves = None
        if self.waves is not None:
            waves = self.waves.build(rng, duration, wind_speed=self.wind.speed)
        return Environment(wind, waves)


class _WindHolder(Strict):
    wind: WindSpec


class _WaveHolder(Strict):
    waves: WaveSpec


def parse_wind_spec(data: dict[str, Any], source: str) -> WindSpecBase:
    """Validate a ``[wind]`` table; errors name ``source`` and the key (``wind.<key>``)."""
    return validate_mapping(_WindHolder, {"wind": data}, source).wind


def parse_wave_spec(data: dict[str, Any], source: str) -> WaveSpec:
    """Validate a ``[waves]`` table; errors name ``source`` and the key (``waves.<key>``)."""
    return validate_mapping(_WaveHolder, {"waves": data}, source).waves


def parse_environment_spec(data: dict[str, Any], source: str) -> EnvironmentSpec:
    """Validate a mapping with ``wind`` and optional ``waves`` tables."""
    return validate_mapping(EnvironmentSpec, data, source)
