"""The ``[sensing]`` table of a scenario: what the boat's instruments measure, and how well.

A preset (``"perfect"``, the default, or ``"realistic"``) gives every value; explicit keys in
the sub-tables override it one by one::

    [sensing]
    preset = "realistic"        # "perfect" | "realistic"

    [sensing.gnss]              # position, NED x and y
    sd = 2.0                    # m, 1-sigma per axis
    correlation_time = 60.0     # s, first-order Gauss-Markov error; 0 = white
    rate_hz = 5.0               # Hz, or "control" (a fresh sample every control step)
    delay = 0.2                 # s

    [sensing.attitude]          # compass / AHRS: heading psi and heel phi
    heading_sd_deg = 1.5
    heading_bias_deg = 0.0
    heel_sd_deg = 1.0
    rate_hz = 10.0
    delay = 0.05

    [sensing.gyro]              # roll rate p and yaw rate r
    roll_rate_sd_deg_s = 0.3
    yaw_rate_sd_deg_s = 0.3

    [sensing.speed]             # body surge u and sway v
    surge_sd = 0.1
    sway_sd = 0.1

    [sensing.anemometer]        # apparent wind at the sensor: speed and angle
    speed_sd = 0.1              # m/s
    speed_sd_fraction = 0.03    # of the reading; combined with speed_sd in quadrature
    speed_bias = 0.0            # m/s
    angle_sd_deg = 2.5
    angle_bias_deg = 1.0
    height = "sail"             # or m above the waterline (a masthead unit, at the mast)

    [sensing.estimator]
    kind = "ekf"                   # or "complementary" (GNSS and dead reckoning)
    position_time_constant = 2.0   # s, the complementary filter's GNSS correction
    wind_window = 10.0             # s, filter window of the true-wind vector
    wind_filter = "linear"         # or "mean" (moving average)

Every sub-table also takes ``rate_hz`` and ``delay``. The values of each preset, their
sources and the models of the sensors are in ``docs/sensing.md``. Sampling and delay run on
the control clock: see :mod:`sailnav.sensing.channel`.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import Field

from sailnav.errors import validate_mapping
from sailnav.schema import StrictNumbers

__all__ = [
    "MAX_ANGLE_DEG",
    "MAX_DELAY",
    "MAX_HEIGHT",
    "MAX_POSITION_SD",
    "MAX_RATE_HZ",
    "MAX_RATE_SD_DEG_S",
    "MAX_SPEED_SD",
    "MAX_TIME_CONSTANT",
    "PRESETS",
    "AnemometerSpec",
    "AttitudeSpec",
    "EstimatorSpec",
    "GnssSpec",
    "GyroSpec",
    "SensingSpec",
    "SpeedSpec",
    "parse_sensing_spec",
]

MAX_POSITION_SD = 100.0
"""Largest GNSS position noise (m, 1-sigma): an autonomous fix without any augmentation is
~5 m; beyond 100 m no positioning is usable for a 3 m goal radius."""
MAX_CORRELATION_TIME = 1.0e4
"""Largest correlation time of the GNSS error (s, ~3 h)."""
MAX_RATE_HZ = 1000.0
"""Largest sampling rate (Hz); any rate at or above the control rate gives one fresh sample
per control step."""
MAX_DELAY = 10.0
"""Largest delay of a sensor (s)."""
MAX_ANGLE_DEG = 45.0
"""Largest angle noise or bias (deg): heading, heel, apparent wind angle."""
MAX_RATE_SD_DEG_S = 45.0
"""Largest roll or yaw rate noise (deg/s)."""
MAX_SPEED_SD = 5.0
"""Largest speed noise or bias (m/s): surge, sway, apparent wind speed."""
MAX_FRACTION = 1.0
"""Largest noise fraction of the apparent wind speed."""
MAX_HEIGHT = 100.0
"""Largest anemometer height above the waterline (m)."""
MAX_TIME_CONSTANT = 600.0
"""Largest filter time constant or window (s)."""

Rate = Literal["control"] | Annotated[float, Field(gt=0.0, le=MAX_RATE_HZ)]
Delay = Annotated[float, Field(ge=0.0, le=MAX_DELAY)]
AngleSd = Annotated[float, Field(ge=0.0, le=MAX_ANGLE_DEG)]
AngleBias = Annotated[float, Field(ge=-MAX_ANGLE_DEG, le=MAX_ANGLE_DEG)]
SpeedSd = Annotated[float, Field(ge=0.0, le=MAX_SPEED_SD)]
SpeedBias = Annotated[float, Field(ge=-MAX_SPEED_SD, le=MAX_SPEED_SD)]
RateSd = Annotated[float, Field(ge=0.0, le=MAX_RATE_SD_DEG_S)]
TimeConstant = Annotated[float, Field(ge=0.0, le=MAX_TIME_CONSTANT)]

_RATE_DOC = (f'sampling rate, Hz, in (0, {MAX_RATE_HZ:g}], or "control" (every control step); '
             "default from the preset")
_DELAY_DOC = f"delay from the measurement to its use, s, in [0, {MAX_DELAY:g}]"



class _Table(StrictNumbers):
    def _merged(self, base: _Table) -> _Table:
        """``base`` with every key given here (not ``None``) replacing its value."""
        given = {k: v for k, v in self.model_dump().items() if v is not None}
        return base.model_copy(update=given)


class GnssSpec(_Table):
    """GNSS position: NED x and y with a first-order Gauss-Markov error."""

    sd: Annotated[float, Field(ge=0.0, le=MAX_POSITION_SD)] | None = Field(
        None, description=f"position error per axis, m, 1-sigma, in [0, {MAX_POSITION_SD:g}]")
    correlation_time: Annotated[float, Field(ge=0.0, le=MAX_CORRELATION_TIME)] | None = Field(
        None, description="correlation time of the position error, s; 0: white noise")
    rate_hz: Rate | None = Field(None, description=_RATE_DOC)
    delay: Delay | None = Field(None, description=_DELAY_DOC)


class AttitudeSpec(_Table):
    """Compass / attitude sensor: heading ``psi`` and heel ``phi``."""

    heading_sd_deg: AngleSd | None = Field(None, description="heading noise, deg, 1-sigma")
    heading_bias_deg: AngleBias | None = Field(
        None, description="heading bias (residual deviation), deg")
    heel_sd_deg: AngleSd | None = Field(None, description="heel noise, deg, 1-sigma")
    rate_hz: Rate | None = Field(None, description=_RATE_DOC)
    delay: Delay | None = Field(None, description=_DELAY_DOC)


class GyroSpec(_Table):
    """Rate gyros: roll rate ``p`` and yaw rate ``r``."""

    roll_rate_sd_deg_s: RateSd | None = Field(None, description="roll rate noise, deg/s")
    yaw_rate_sd_deg_s: RateSd | None = Field(None, description="yaw rate noise, deg/s")
    rate_hz: Rate | None = Field(None, description=_RATE_DOC)
    delay: Delay | None = Field(None, description=_DELAY_DOC)


class SpeedSpec(_Table):
    """Body speeds: surge ``u`` and sway ``v`` (m/s)."""

    surge_sd: SpeedSd | None = Field(None, description="surge speed noise, m/s, 1-sigma")
    sway_sd: SpeedSd | None = Field(None, description="sway speed noise, m/s, 1-sigma")
    rate_hz: Rate | None = Field(None, description=_RATE_DOC)
    delay: Delay | None = Field(None, description=_DELAY_DOC)


class AnemometerSpec(_Table):
    """Apparent wind anemometer: speed (m/s) and angle (deg) of the model's apparent wind."""

    speed_sd: SpeedSd | None = Field(None, description="speed noise, m/s, 1-sigma")
    speed_sd_fraction: Annotated[float, Field(ge=0.0, le=MAX_FRACTION)] | None = Field(
        None, description="speed noise as a fraction of the reading (quadrature with speed_sd)")
    speed_bias: SpeedBias | None = Field(None, description="speed bias, m/s")
    angle_sd_deg: AngleSd | None = Field(None, description="angle noise, deg, 1-sigma")
    angle_bias_deg: AngleBias | None = Field(
        None, description="angle bias (alignment, residual upwash), deg")
    height: Literal["sail"] | Annotated[float, Field(gt=0.0, le=MAX_HEIGHT)] | None = Field(
        None, description='"sail" (at the sail\'s centre of effort) or the height of a '
                          f"masthead unit above the waterline, m, in (0, {MAX_HEIGHT:g}]")
    rate_hz: Rate | None = Field(None, description=_RATE_DOC)
    delay: Delay | None = Field(None, description=_DELAY_DOC)


class EstimatorSpec(_Table):
    """The estimator: the state filter and the true-wind averaging window."""

    kind: Literal["complementary", "ekf"] | None = Field(
        None, description='state filter: "complementary" (GNSS and dead reckoning) or "ekf" '
                          "(extended Kalman filter on the yacht model)")
    position_time_constant: TimeConstant | None = Field(
        None, description="time constant of the complementary filter's GNSS correction, s; "
                          "0: take each fix")
    wind_window: TimeConstant | None = Field(
        None, description="window of the true-wind vector's filter, s; 0: no filtering")
    wind_filter: Literal["mean", "linear"] | None = Field(
        None, description='"mean" (moving average) or "linear" (least-squares line through '
                          "the window, read at its newest end)")


class SensingSpec(_Table):
    """The ``[sensing]`` table: a preset and the keys that override it.

    Use :meth:`resolved` for the values in force (every key filled from the preset).
    """

    preset: Literal["perfect", "realistic"] = "perfect"
    gnss: GnssSpec = GnssSpec()
    attitude: AttitudeSpec = AttitudeSpec()
    gyro: GyroSpec = GyroSpec()
    speed: SpeedSpec = SpeedSpec()
    anemometer: AnemometerSpec = AnemometerSpec()
    estimator: EstimatorSpec = EstimatorSpec()

    def resolved(self) -> SensingSpec:
        """The spec with every key filled: the preset's value unless given here."""
        base = PRESETS[self.preset]
        return self.model_copy(update={name: getattr(self, name)._merged(getattr(base, name))
                                       for name in _TABLES})

    @property
    def is_perfect(self) -> bool:
        """Whether the values in force are the perfect preset's (the controller gets the truth)."""
        r = self.resolved()
        p = PRESETS["perfect"]
        return all(getattr(r, n) == getattr(p, n) for n in _TABLES)


_TABLES = ("gnss", "attitude", "gyro", "speed", "anemometer", "estimator")

_PERFECT = SensingSpec.model_construct(
    preset="perfect",
    gnss=GnssSpec(sd=0.0, correlation_time=0.0, rate_hz="control", delay=0.0),
    attitude=AttitudeSpec(heading_sd_deg=0.0, heading_bias_deg=0.0, heel_sd_deg=0.0,
                          rate_hz="control", delay=0.0),
    gyro=GyroSpec(roll_rate_sd_deg_s=0.0, yaw_rate_sd_deg_s=0.0, rate_hz="control", delay=0.0),
    speed=SpeedSpec(surge_sd=0.0, sway_sd=0.0, rate_hz="control", delay=0.0),
    anemometer=AnemometerSpec(speed_sd=0.0, speed_sd_fraction=0.0, speed_bias=0.0,
                              angle_sd_deg=0.0, angle_bias_deg=0.0, height="sail",
                              rate_hz="control", delay=0.0),
    estimator=EstimatorSpec(kind="complementary", position_time_constant=0.0, wind_window=0.0,
                            wind_filter="mean"),
)

# Sources and reasoning for each value: docs/sensing.md ("The realistic preset").
_REALISTIC = SensingSpec.model_construct(
    preset="realistic",
    gnss=GnssSpec(sd=2.0, correlation_time=60.0, rate_hz=5.0, delay=0.2),
    attitude=AttitudeSpec(heading_sd_deg=1.5, heading_bias_deg=0.0, heel_sd_deg=1.0,
                          rate_hz=10.0, delay=0.05),
    gyro=GyroSpec(roll_rate_sd_deg_s=0.3, yaw_rate_sd_deg_s=0.3, rate_hz=10.0, delay=0.05),
    speed=SpeedSpec(surge_sd=0.1, sway_sd=0.1, rate_hz=4.0, delay=0.2),
    anemometer=AnemometerSpec(speed_sd=0.1, speed_sd_fraction=0.03, speed_bias=0.0,
                              angle_sd_deg=2.5, angle_bias_deg=1.0, height="sail",
                              rate_hz=10.0, delay=0.25),
    # The EKF: on the robustness matrix it pays for the aware NMPC and costs the baseline
    # nothing (docs/sensing.md, "Which state filter").
    estimator=EstimatorSpec(kind="ekf", position_time_constant=2.0,
                            wind_window=10.0, wind_filter="linear"),
)

PRESETS: dict[str, SensingSpec] = {"perfect": _PERFECT, "realistic": _REALISTIC}
"""Every value of each preset (sources: ``docs/sensing.md``)."""


def parse_sensing_spec(data: dict[str, Any] | None, source: str = "[sensing]") -> SensingSpec:
    """Validate a ``[sensing]`` table; bad keys raise a ConfigError naming them.

    Parameters
    ----------
    data
        The table's contents (``None``: the perfect default).
    source
        The file it came from, for the error messages.

    Returns
    -------
    SensingSpec
        The validated spec as given (call :meth:`SensingSpec.resolved` for the values in force).
    """
    return validate_mapping(SensingSpec, {} if data is None else data, source)
