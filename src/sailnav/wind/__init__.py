"""True-wind processes (constant, stochastic direction, scripted shifts, gusts) and waves.

Every process is deterministic once constructed: randomness comes from the
``numpy.random.Generator`` passed in, is realised on a fixed time grid, and is sampled by
interpolation, so the values do not depend on the sampling step. See ``docs/wind.md``.
"""

from sailnav.wind.base import (
    Wind,
    WindSample,
    direction_to_from_deg,
    from_deg_from_direction_to,
    wrap_pi,
)
from sailnav.wind.direction import ConstantWind, ScriptedShiftWind, SDEDirectionWind
from sailnav.wind.estimator import (
    RollingWindEstimator,
    WindStatistics,
    estimate_wind_statistics,
)
from sailnav.wind.processes import (
    BrownianMotion,
    GridProcess,
    OrnsteinUhlenbeck,
    RealisationRangeError,
)
from sailnav.wind.spec import (
    ConstantWindSpec,
    Environment,
    EnvironmentSpec,
    GustSpec,
    SailNominalSpec,
    SDEWindSpec,
    ShiftWindSpec,
    WaveSpec,
    WindSpec,
    parse_environment_spec,
    parse_wave_spec,
    parse_wind_spec,
)
from sailnav.wind.speed import CombinedWind, GustySpeed
from sailnav.wind.waves import (
    DEFAULT_BAND_HZ,
    DEFAULT_FRACTIONS,
    DOF_NAMES,
    Waves,
    nominal_wave_magnitudes,
)

__all__ = [
    "DEFAULT_BAND_HZ",
    "DEFAULT_FRACTIONS",
    "DOF_NAMES",
    "BrownianMotion",
    "CombinedWind",
    "ConstantWind",
    "ConstantWindSpec",
    "Environment",
    "EnvironmentSpec",
    "GridProcess",
    "GustSpec",
    "GustySpeed",
    "OrnsteinUhlenbeck",
    "RealisationRangeError",
    "RollingWindEstimator",
    "SDEDirectionWind",
    "SDEWindSpec",
    "SailNominalSpec",
    "ScriptedShiftWind",
    "ShiftWindSpec",
    "WaveSpec",
    "Waves",
    "Wind",
    "WindSample",
    "WindSpec",
    "WindStatistics",
    "direction_to_from_deg",
    "estimate_wind_statistics",
    "from_deg_from_direction_to",
    "nominal_wave_magnitudes",
    "parse_environment_spec",
    "parse_wave_spec",
    "parse_wind_spec",
    "wrap_pi",
]
