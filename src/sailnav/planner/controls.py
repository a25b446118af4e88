"""The planner's control set: angles off the wind and the boat speed at each, from a polar.

A control ``u`` in ``(0, pi]`` is the angle between the boat's course and the upwind
direction; the tack picks the side. Controls are either the polar table's own angles
(``"table"``) or ``n`` uniform angles in ``[0, pi]`` with the speed interpolated linearly in
the table. Controls of zero speed are dropped (they never move the boat).
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from sailnav.errors import ConfigError
from sailnav.model.polar import Polar

__all__ = ["REFERENCE_POLAR", "ControlSet", "load_polar", "packaged_polar_path"]

REFERENCE_POLAR = "sun_odyssey_40_8kn"
"""Name of the packaged Sun Odyssey 40 table (TWS 8 kn) of the authors' reference problem."""


def packaged_polar_path(name: str) -> Path:
    """Path of a polar shipped in ``sailnav/model/data`` (``name`` without ``.pol``)."""
    return Path(str(resources.files("sailnav.model") / "data" / f"{name}.pol"))


def load_polar(source: str | Path, speed_unit: str = "kn", tws_unit: str = "kn") -> Polar:
    """Read a polar from a ``.pol`` file or by the name of a packaged table.

    Parameters
    ----------
    source
        A path to a ``.pol`` file, or the name of a table in ``sailnav/model/data``
        (e.g. :data:`REFERENCE_POLAR`).
    speed_unit, tws_unit
        Units of the file's boat speeds and wind speeds (``"kn"`` or ``"m/s"``).
    """
    if "\x00" in str(source) or str(source).strip() == "":
        raise ConfigError(f"key 'polar.source': not a file name: {str(source)[:60]!r}",
                          key="polar.source")
    path = Path(source)
    if not path.exists() and path.suffix == "" and len(path.parts) == 1:
        path = packaged_polar_path(str(source))
    if not path.exists():
        raise ConfigError(f"key 'polar.source': no polar file or packaged table {str(source)!r}",
                          key="polar.source")
    return Polar.read_pol(path, speed_unit=speed_unit, tws_unit=tws_unit)


@dataclass(frozen=True)
class ControlSet:
    """Controls of the planner and the polar column they come from.

    Parameters
    ----------
    angle
        Angles off the wind (rad) in ``(0, pi]``, increasing; every one has positive speed.
    speed
        Boat speed at each angle (m/s, or the problem's speed unit).
    table_angle, table_speed
        The full polar column (rad, speed) at the planning wind speed, used to interpolate
        the speed at any angle (e.g. while the heading turns through a tack).
    """

    angle: np.ndarray
    speed: np.ndarray
    table_angle: np.ndarray
    table_speed: np.ndarray

    @classmethod
    def from_polar(cls, polar: Polar, wind_speed: float | None = None,
                   controls: str | int = "table", max_speed: float | None = None) -> ControlSet:
        """Build the control set from one wind speed of a polar.

        Parameters
        ----------
        polar
            The polar (speeds in m/s).
        wind_speed
            True wind speed (m/s) at which the polar is read (linear in TWS, clamped); ``None``
            requires a single-column polar.
        controls
            ``"table"`` (the table's angles) or the number of uniform angles in ``[0, pi]``.
        max_speed
            If given, all speeds are scaled so that the largest equals it.
        """
        if wind_speed is None:
            if polar.tws.size != 1:
                raise ConfigError(f"{polar.source}: key 'polar.wind_speed': required for a "
                                  f"polar with {polar.tws.size} wind speeds "
                                  f"({polar.tws.min():g}..{polar.tws.max():g} m/s)",
                                  key="polar.wind_speed")
            wind_speed = float(polar.tws[0])
        twa, spd = polar.at_tws(float(wind_speed))
        if spd.max() <= 0.0:
            raise ConfigError(f"{polar.source}: polar has no positive speed at TWS "
                              f"{wind_speed:g} m/s", source=polar.source)
        if max_speed is not None:
            spd = spd * (max_speed / spd.max())
        tab_a = np.deg2rad(twa)
        if isinstance(controls, str):
            if controls != "table":
                raise ConfigError(f"key 'grid.controls': must be 'table' or an integer >= 3, "
                                  f"got {controls!r}", key="grid.controls")
            ang, sp = tab_a, spd
        else:
            ang = np.linspace(0.0, np.pi, int(controls))
            sp = np.interp(ang, tab_a, spd, left=0.0, right=0.0)
        keep = sp > 0.0
        return cls(ang[keep].copy(), sp[keep].copy(), tab_a, spd)

    @property
    def max_speed(self) -> float:
        """Largest control speed."""
        return float(self.speed.max())

    def best_vmg(self) -> tuple[float, float]:
        """Best upwind velocity made good among the controls and its angle (rad)."""
        vmg = self.speed * np.cos(self.angle)
        k = int(np.argmax(vmg))
        return float(vmg[k]), float(self.angle[k])

    def speed_at(self, angle: np.ndarray | float) -> np.ndarray:
        """Polar speed at any angle off the wind (rad, folded into ``[0, pi]``)."""
        a = np.abs((np.asarray(angle, dtype=float) + np.pi) % (2.0 * np.pi) - np.pi)
        return np.interp(a, self.table_angle, self.table_speed)
