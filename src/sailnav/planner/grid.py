"""The planner's state grid: distance to the goal ``r`` and wind-relative angle ``theta``.

Rows start at the target boundary: ``r_i = R_B + i dr`` for ``i = 0 .. n_r - 1`` with
``r_{n_r - 1} = r_max`` exactly; row 0 is the boundary itself (value 0). The angle grid is
exactly periodic: ``theta_j = j dtheta``, ``j = 0 .. n_theta - 1``, ``n_theta dtheta = 2 pi``.
Requested spacings are adjusted (rounded to the nearest whole number of cells) so that both
ends fit exactly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Grid"]

TWO_PI = 2.0 * np.pi


@dataclass(frozen=True)
class Grid:
    """Tensor grid over ``(r, theta)``; the value and the policy live on ``(tack, r, theta)``.

    Parameters
    ----------
    r_min
        Radius of row 0, the target boundary ``R_B`` (m).
    dr
        Row spacing (m).
    n_r
        Number of rows, including the boundary row.
    n_theta
        Number of angle nodes on the periodic circle.
    """

    r_min: float
    dr: float
    n_r: int
    n_theta: int

    @classmethod
    def from_spacing(cls, target_radius: float, r_max: float, dr: float, dtheta: float) -> Grid:
        """Grid over ``[target_radius, r_max] x [0, 2 pi)`` with spacings close to the requested.

        Parameters
        ----------
        target_radius, r_max
            Radii of the first and last rows (m).
        dr, dtheta
            Requested spacings (m, rad); rounded so that the ends fit exactly.
        """
        n_cells = max(1, round((r_max - target_radius) / dr))
        n_theta = max(4, round(TWO_PI / dtheta))
        return cls(float(target_radius), (r_max - target_radius) / n_cells, n_cells + 1, n_theta)

    @property
    def dtheta(self) -> float:
        """Angle spacing (rad)."""
        return TWO_PI / self.n_theta

    @property
    def r_max(self) -> float:
        """Radius of the last row (m)."""
        return self.r_min + (self.n_r - 1) * self.dr

    @property
    def r(self) -> np.ndarray:
        """Row radii (m), shape ``(n_r,)``."""
        return self.r_min + self.dr * np.arange(self.n_r)

    @property
    def theta(self) -> np.ndarray:
        """Angle nodes (rad) in ``[0, 2 pi)``, shape ``(n_theta,)``."""
        return self.dtheta * np.arange(self.n_theta)

    @property
    def shape(self) -> tuple[int, int, int]:
        """Shape of the solver's arrays: ``(n_r, 2, n_theta)`` (row, tack, angle)."""
        return (self.n_r, 2, self.n_theta)

    @property
    def n_nodes(self) -> int:
        """Number of unknowns (both tacks, boundary row included)."""
        return 2 * self.n_r * self.n_theta
