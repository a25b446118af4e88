"""Wave disturbance: a seeded, band-limited random generalized force per degree of freedom.

The paper states only that waves are "10 % perturbations in surge and sway and 100 % in roll
and yaw". The reading implemented here: a generalized force ``tau_w(t) = [X, Y, K, N]``
(surge N, sway N, roll N m, yaw N m, body axes, added to the model's generalized forces),
each component an independent sum of ``n`` cosines

    ``F_d(t) = sum_i a_d cos(2 pi f_i t + phi_{d,i})``,

with frequencies ``f_i`` drawn one per equal sub-band of ``[f_min, f_max]`` (uniform within
it), phases ``phi_{d,i}`` uniform on ``[0, 2 pi)``, and equal amplitudes
``a_d = rms_d sqrt(2 / n)`` so that the long-time RMS of ``F_d`` is exactly
``rms_d = fraction_d * nominal_d``. The fraction sets the RMS, not the peak (the peak of a
sum of many random-phase cosines is typically about 3 times the RMS). All DOFs share the
frequencies; their phases are independent.

The nominal magnitudes are parameters. :func:`nominal_wave_magnitudes` derives one
documented default from the sail: force ``F = 0.5 rho_a A_s V^2`` (the dynamic pressure of
the true wind on the sail area), roll moment ``F |z_s|``, yaw moment ``F l_N``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from sailnav.errors import ConfigError
from sailnav.wind._checks import check_nonnegative, check_positive

__all__ = [
    "DEFAULT_BAND_HZ",
    "DEFAULT_FRACTIONS",
    "DOF_NAMES",
    "Waves",
    "nominal_wave_magnitudes",
]

DOF_NAMES = ("X", "Y", "K", "N")
"""The generalized-force components: surge (N), sway (N), roll (N m), yaw (N m)."""

DEFAULT_FRACTIONS = (0.10, 0.10, 1.00, 1.00)
"""RMS as a fraction of the nominal magnitude per DOF, as the paper states."""

DEFAULT_BAND_HZ = (1.0 / 12.0, 1.0 / 3.0)
"""Frequency band, Hz: wave periods from 3 s to 12 s."""

_CHUNK = 4096  # times evaluated at once (bounds memory for long arrays)


def nominal_wave_magnitudes(
    wind_speed: float,
    *,
    rho_air: float = 1.2,
    sail_area: float = 170.0,
    sail_height: float = 11.58,
    yaw_lever: float = 0.9,
) -> np.ndarray:
    """Default nominal magnitudes ``[X, Y, K, N]`` from the sail and the true wind speed.

    ``F = 0.5 rho_air sail_area wind_speed^2`` for surge and sway, ``F sail_height`` for roll
    and ``F yaw_lever`` for yaw. The defaults are the 12 m yacht's: ``rho_a = 1.2 kg/m^3``,
    ``A_s = 170 m^2``, ``|z_s| = 11.58 m``, and ``yaw_lever = x_m + x_sm = 0.9 m``, the
    largest lever of the sail force about the yaw axis in the model's sail yaw moment
    ``N_s = -F_xs x_sm sin(delta_s) + F_ys (x_m - x_sm cos(delta_s))``.

    Parameters
    ----------
    wind_speed
        True wind speed, m/s (>= 0).
    rho_air
        Air density, kg/m^3 (> 0).
    sail_area
        Sail area, m^2 (> 0).
    sail_height
        Height of the sail's centre of effort above the roll axis ``|z_s|``, m (> 0).
    yaw_lever
        Lever arm of the nominal force about the yaw axis, m (>= 0).

    Returns
    -------
    numpy.ndarray
        Shape (4,): N, N, N m, N m.

    Examples
    --------
    >>> nominal_wave_magnitudes(4.0).round(1).tolist()
    [1632.0, 1632.0, 18898.6, 1468.8]
    """
    o = "nominal_wave_magnitudes"
    v = check_nonnegative(o, "wind_speed", wind_speed, "m/s")
    force = (
        0.5
        * check_positive(o, "rho_air", rho_air, "kg/m^3")
        * check_positive(o, "sail_area", sail_area, "m^2")
        * v
        * v
    )
    height = check_positive(o, "sail_height", sail_height, "m")
    lever = check_nonnegative(o, "yaw_lever", yaw_lever, "m")
    return np.array([force, force, force * height, force * lever])


def _four(owner: str, name: str, values: Sequence[float], unit: str) -> np.ndarray:
    try:
        arr = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        arr = np.empty(0)
    if arr.shape != (4,):
        raise ConfigError(
            f"{owner}: parameter '{name}' must be 4 numbers (X, Y, K, N); got {values!r}",
            key=name,
        )
    for dof, x in zip(DOF_NAMES, arr, strict=True):
        check_nonnegative(owner, f"{name}[{dof}]", x, unit)
    return arr


class Waves:
    """Band-limited random generalized wave force ``[X, Y, K, N]``, fixed at construction.

    Parameters
    ----------
    nominal
        Nominal magnitude per DOF: N, N, N m, N m (each >= 0); see
        :func:`nominal_wave_magnitudes`.
    fractions
        RMS of each DOF as a fraction of its nominal magnitude (each >= 0); default
        ``(0.10, 0.10, 1.00, 1.00)``.
    rng
        Source of randomness (frequencies and phases are drawn here, once).
    f_min, f_max
        Frequency band, Hz (``0 < f_min < f_max``); default periods 3-12 s.
    n_components
        Number of cosines per DOF (>= 1).

    Notes
    -----
    The draws from ``rng`` do not depend on ``nominal`` or ``fractions``: a DOF with
    fraction 0 is exactly zero and the others keep their realisation.
    """

    _owner = "Waves"

    def __init__(
        self,
        nominal: Sequence[float],
        fractions: Sequence[float] = DEFAULT_FRACTIONS,
        *,
        rng: np.random.Generator,
        f_min: float = DEFAULT_BAND_HZ[0],
        f_max: float = DEFAULT_BAND_HZ[1],
        n_components: int = 64,
    ) -> None:
        o = self._owner
        self.nominal = _four(o, "nominal", nominal, "(N or N m)")
        self.fractions = _four(o, "fractions", fractions, "")
        self.f_min = check_positive(o, "f_min", f_min, "Hz")
        self.f_max = check_positive(o, "f_max", f_max, "Hz")
        if not self.f_min < self.f_max:
            raise ConfigError(
                f"{o}: parameters 'f_min' = {f_min!r} and 'f_max' = {f_max!r} give an empty "
                "band; allowed range: 0 < f_min < f_max (Hz)",
                key="f_min",
            )
        if (
            isinstance(n_components, bool)
            or not isinstance(n_components, int | np.integer)
            or n_components < 1
        ):
            raise ConfigError(
                f"{o}: parameter 'n_components' = {n_components!r} is not allowed; "
                "allowed range: an integer >= 1",
                key="n_components",
            )
        if not isinstance(rng, np.random.Generator):
            raise ConfigError(
                f"{o}: parameter 'rng' must be a numpy.random.Generator; got {type(rng).__name__}",
                key="rng",
            )
        n = int(n_components)
        self.n_components = n
        width = (self.f_max - self.f_min) / n
        self.frequencies = self.f_min + width * (np.arange(n) + rng.random(n))
        self.phases = rng.uniform(0.0, 2.0 * np.pi, size=(4, n))
        self.rms = self.fractions * self.nominal
        self.amplitudes = self.rms * math.sqrt(2.0 / n)
        self._omega = 2.0 * np.pi * self.frequencies
        # cos(w t + phi) = cos(w t) cos(phi) - sin(w t) sin(phi): two matrix products.
        self._cos_w = (self.amplitudes[:, None] * np.cos(self.phases)).T  # (n, 4)
        self._sin_w = (self.amplitudes[:, None] * np.sin(self.phases)).T

    def at(self, t: ArrayLike) -> np.ndarray:
        """Generalized wave force at time(s) ``t`` (s).

        Parameters
        ----------
        t
            Time or array of times, s (any real values).

        Returns
        -------
        numpy.ndarray
            Shape ``t.shape + (4,)``: X (N), Y (N), K (N m), N (N m).
        """
        ta = np.asarray(t, dtype=float)
        flat = ta.reshape(-1)
        out = np.empty((flat.size, 4))
        for i in range(0, flat.size, _CHUNK):
            ph = np.multiply.outer(flat[i : i + _CHUNK], self._omega)
            out[i : i + _CHUNK] = np.cos(ph) @ self._cos_w - np.sin(ph) @ self._sin_w
        return out.reshape(ta.shape + (4,))

    __call__ = at

    def __repr__(self) -> str:
        return (
            f"Waves(rms={self.rms.tolist()}, band=({self.f_min:.4g}, {self.f_max:.4g}) Hz, "
            f"n_components={self.n_components})"
        )
