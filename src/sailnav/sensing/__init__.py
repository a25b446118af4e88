"""What the boat measures and what its controller is told: sensors and the estimator.

- :mod:`~sailnav.sensing.spec`: the ``[sensing]`` table (presets ``"perfect"`` and
  ``"realistic"``, keys that override them);
- :mod:`~sailnav.sensing.channel`: sampling, hold and delay on the control clock;
- :mod:`~sailnav.sensing.triangle`: the model's apparent wind and the inverse triangle;
- :mod:`~sailnav.sensing.estimator`: the state estimate and the true-wind filter;
- :mod:`~sailnav.sensing.sensors`: :class:`Sensors`, called once per control step.

See ``docs/sensing.md``.
"""

from sailnav.sensing.channel import Channel, Reading, Timing, timing
from sailnav.sensing.estimator import PositionFilter, StateEstimator, WindFilter
from sailnav.sensing.sensors import DRAWS_PER_STEP, Observation, Sensors
from sailnav.sensing.spec import PRESETS, SensingSpec, parse_sensing_spec
from sailnav.sensing.triangle import WindTriangle

__all__ = [
    "DRAWS_PER_STEP",
    "PRESETS",
    "Channel",
    "Observation",
    "PositionFilter",
    "Reading",
    "SensingSpec",
    "Sensors",
    "StateEstimator",
    "Timing",
    "WindFilter",
    "WindTriangle",
    "parse_sensing_spec",
    "timing",
]
