"""What the controller measures: the true wind at the boat plus optional Gaussian noise."""

from __future__ import annotations

import numpy as np

__all__ = ["WindMeter"]


class WindMeter:
    """True wind plus independent Gaussian noise on speed (m/s) and direction (rad).

    Two normal draws are taken every step, whether the noise is on or not, so that the
    noise generator's stream does not depend on the settings.

    Parameters
    ----------
    speed_noise
        Standard deviation of the speed noise (m/s).
    direction_noise
        Standard deviation of the direction noise (rad).
    rng
        The measurement-noise generator.
    """

    def __init__(self, speed_noise: float, direction_noise: float, rng: np.random.Generator):
        self.sd = np.array([speed_noise, direction_noise], dtype=float)
        self.rng = rng

    def measure(self, w_true: np.ndarray) -> np.ndarray:
        """The measured ``[V_tw, alpha_tw]`` (speed floored at 0)."""
        z = np.array([self.rng.standard_normal(), self.rng.standard_normal()])
        w = np.asarray(w_true, dtype=float) + self.sd * z
        w[0] = max(w[0], 0.0)
        return w
