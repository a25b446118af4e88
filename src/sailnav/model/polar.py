"""Boat-speed polars: a container, validation and the common ``.pol`` text format.

A polar gives the steady boat speed as a function of the true wind angle (TWA, degrees off
the wind, 0 = head to wind, 180 = dead downwind) and the true wind speed (TWS). Internally
speeds are in m/s. The ``.pol`` format (tab- or semicolon-separated, a ``TWA\\TWS`` header
cell, one row per angle) conventionally carries knots; the unit is a parameter.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sailnav.errors import ConfigError
from sailnav.io import atomic_write_text

__all__ = ["KNOT", "MAX_POL_BYTES", "MAX_POL_SIZE", "MAX_POL_SPEED", "Polar"]

KNOT = 1852.0 / 3600.0
"""One knot in m/s."""

_UNITS = {"kn": KNOT, "m/s": 1.0}

MAX_POL_SIZE = 1000
"""Largest number of angles and of wind speeds of a polar."""

MAX_POL_SPEED = 100.0
"""Largest boat speed and true wind speed of a polar (m/s, about 194 kn)."""

MAX_POL_BYTES = 10_000_000
"""Largest ``.pol`` file read (bytes)."""


def _unit_factor(unit: str) -> float:
    try:
        return _UNITS[unit]
    except KeyError:
        raise ConfigError(f"unknown speed unit {unit!r}; allowed: {sorted(_UNITS)}") from None


def _read_text(path: Path) -> str:
    """The text of a ``.pol`` file; a ConfigError for a missing, binary or odd file."""
    src = str(path)
    try:
        if not path.exists():
            raise ConfigError(f"{src}: polar file not found", source=src)
        if not path.is_file():
            raise ConfigError(f"{src}: not a file (a .pol polar file is expected)", source=src)
        if path.stat().st_size > MAX_POL_BYTES:
            raise ConfigError(f"{src}: {path.stat().st_size} bytes, too large for a polar "
                              f"(at most {MAX_POL_BYTES} bytes)", source=src)
        data = path.read_bytes()
    except OSError as exc:
        raise ConfigError(f"{src}: cannot read polar: {exc.strerror or exc}",
                          source=src) from None
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise ConfigError(f"{src}: not a text file (a .pol polar is UTF-8 text)",
                          source=src) from None
    if "\x00" in text:
        raise ConfigError(f"{src}: not a text file (it contains NUL bytes)", source=src)
    return text


def _number(src: str, line: int, column: int, cell: str) -> float:
    """A finite number from a cell of a ``.pol`` file (ConfigError naming line and column)."""
    try:
        val = float(cell)
    except ValueError:
        val = math.nan
    if not math.isfinite(val):
        raise ConfigError(f"{src}: line {line}, column {column}: not a finite number: "
                          f"{cell[:40]!r}", source=src)
    return val


@dataclass(frozen=True)
class Polar:
    """Steady boat speed over true wind angle and true wind speed.

    Parameters
    ----------
    twa_deg
        True wind angles in degrees, strictly increasing, within [0, 180].
    tws
        True wind speeds in m/s, strictly increasing, positive.
    speed
        Boat speed in m/s, shape ``(len(twa_deg), len(tws))``, finite and non-negative.
    heel_deg, leeway_deg
        Optional steady heel and leeway, same shape as ``speed`` (a model's polar has them).
    source
        Where the polar came from (a file name or a description), used in error messages.
    """

    twa_deg: np.ndarray
    tws: np.ndarray
    speed: np.ndarray
    heel_deg: np.ndarray | None = None
    leeway_deg: np.ndarray | None = None
    source: str = field(default="<polar>", compare=False)

    def __post_init__(self) -> None:
        try:
            twa = np.atleast_1d(np.asarray(self.twa_deg, dtype=float))
            tws = np.atleast_1d(np.asarray(self.tws, dtype=float))
            spd = np.asarray(self.speed, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"{self.source}: polar angles, wind speeds and speeds must be "
                              f"numbers: {exc}", source=self.source) from None
        if spd.ndim == 1:
            spd = spd[:, None]
        src = self.source
        if twa.ndim != 1 or tws.ndim != 1:
            raise ConfigError(f"{src}: angles and wind speeds must be 1-D", source=src)
        if twa.size > MAX_POL_SIZE or tws.size > MAX_POL_SIZE:
            raise ConfigError(f"{src}: polar has {twa.size} angles and {tws.size} wind "
                              f"speeds; allowed at most {MAX_POL_SIZE} each", source=src)
        if not np.all(np.isfinite(twa)):
            raise ConfigError(f"{src}: key 'TWA': angles must be finite numbers", source=src,
                              key="TWA")
        if not np.all(np.isfinite(tws)) or np.any(tws > MAX_POL_SPEED):
            raise ConfigError(f"{src}: key 'TWS': wind speeds must be finite and at most "
                              f"{MAX_POL_SPEED:g} m/s", source=src, key="TWS")
        if twa.size == 0 or tws.size == 0:
            raise ConfigError(f"{src}: polar is empty (no angles or no wind speeds)", source=src)
        if twa.size < 2:
            raise ConfigError(f"{src}: polar needs at least 2 angles, got {twa.size}", source=src)
        if np.any(np.diff(twa) <= 0):
            raise ConfigError(f"{src}: key 'TWA': angles must strictly increase", source=src,
                              key="TWA")
        if twa[0] < 0 or twa[-1] > 180:
            raise ConfigError(f"{src}: key 'TWA': angles must lie in [0, 180] deg, got "
                              f"[{twa[0]}, {twa[-1]}]", source=src, key="TWA")
        if np.any(np.diff(tws) <= 0) or tws[0] <= 0:
            raise ConfigError(f"{src}: key 'TWS': wind speeds must be positive and strictly "
                              "increase", source=src, key="TWS")
        if spd.shape != (twa.size, tws.size):
            raise ConfigError(f"{src}: speed table has shape {spd.shape}, expected "
                              f"({twa.size}, {tws.size})", source=src)
        bad = ~np.isfinite(spd) | (spd < 0) | (spd > MAX_POL_SPEED)
        if np.any(bad):
            i, j = (int(k) for k in np.argwhere(bad)[0])
            raise ConfigError(f"{src}: speeds must be finite and in [0, {MAX_POL_SPEED:g}] m/s; "
                              f"got {spd[i, j]!r} at TWA {twa[i]:g} deg, TWS {tws[j]:g} m/s",
                              source=src)
        object.__setattr__(self, "twa_deg", twa)
        object.__setattr__(self, "tws", tws)
        object.__setattr__(self, "speed", spd)

    # ------------------------------------------------------------------ queries
    def at_tws(self, tws: float) -> tuple[np.ndarray, np.ndarray]:
        """Angles (deg) and speeds (m/s) for one wind speed, linear in TWS, clamped at the ends.

        Parameters
        ----------
        tws
            True wind speed in m/s.

        Returns
        -------
        twa_deg, speed
            1-D arrays of equal length.
        """
        if self.tws.size == 1:
            return self.twa_deg.copy(), self.speed[:, 0].copy()
        col = np.array([np.interp(tws, self.tws, row) for row in self.speed])
        return self.twa_deg.copy(), col

    def speed_at(self, twa_deg: np.ndarray | float, tws: float) -> np.ndarray:
        """Boat speed at arbitrary angles (deg, folded into [0, 180]) by linear interpolation."""
        ang, spd = self.at_tws(tws)
        a = np.abs((np.asarray(twa_deg, dtype=float) + 180.0) % 360.0 - 180.0)
        return np.interp(a, ang, spd)

    def best_vmg(self, tws: float, upwind: bool = True) -> tuple[float, float]:
        """Best velocity made good (m/s) and its angle (deg) among the table angles."""
        ang, spd = self.at_tws(tws)
        vmg = spd * np.cos(np.deg2rad(ang)) * (1.0 if upwind else -1.0)
        i = int(np.argmax(vmg))
        return float(vmg[i]), float(ang[i])

    def scaled(self, max_speed: float) -> Polar:
        """A copy with all speeds scaled so that the largest equals ``max_speed``."""
        return Polar(self.twa_deg, self.tws, self.speed * (max_speed / self.speed.max()),
                     source=f"{self.source} (scaled to max {max_speed})")

    # ---------------------------------------------------------------------- I/O
    @classmethod
    def read_pol(cls, path: str | Path, speed_unit: str = "kn", tws_unit: str = "kn") -> Polar:
        """Read a ``.pol`` file (tab- or semicolon-separated, ``TWA\\TWS`` header).

        Parameters
        ----------
        path
            The file.
        speed_unit, tws_unit
            Units of the boat speeds and of the header's wind speeds: ``"kn"`` or ``"m/s"``.
        """
        path = Path(path)
        src = str(path)
        fs, fw = _unit_factor(speed_unit), _unit_factor(tws_unit)
        text = _read_text(path)
        lines = [(k, ln) for k, ln in enumerate(text.splitlines(), start=1)
                 if ln.strip() and not ln.lstrip().startswith("#")]
        if not lines:
            raise ConfigError(f"{src}: polar file is empty (no header line 'TWA\\TWS ...')",
                              source=src)
        sep = ";" if ";" in lines[0][1] else "\t"
        split = [(k, [c.strip() for c in ln.split(sep)]) for k, ln in lines]
        if sep == "\t" and len(split[0][1]) == 1:
            split = [(k, ln.split()) for k, ln in lines]
        k_head, head = split[0]
        if not head[0].lower().replace("/", "\\").startswith("twa"):
            raise ConfigError(f"{src}: line {k_head}: first cell must be 'TWA\\TWS', got "
                              f"{head[0][:40]!r}", source=src)
        cells = [c for c in head[1:] if c != ""]
        if not cells:
            raise ConfigError(f"{src}: line {k_head}: the header names no wind speeds",
                              source=src)
        if len(cells) > MAX_POL_SIZE or len(split) - 1 > MAX_POL_SIZE:
            raise ConfigError(f"{src}: {len(cells)} wind speeds and {len(split) - 1} angles; "
                              f"allowed at most {MAX_POL_SIZE} each", source=src)
        tws = np.array([_number(src, k_head, j, c) for j, c in enumerate(cells, start=2)])
        if len(split) < 2:
            raise ConfigError(f"{src}: no angle rows after the header (line {k_head})",
                              source=src)
        twa, spd = [], []
        for k, r in split[1:]:
            if r and r[-1] == "" and len(r) == tws.size + 2:
                r = r[:-1]  # a trailing separator
            if len(r) != tws.size + 1:
                raise ConfigError(f"{src}: line {k} has {len(r) - 1} speeds, header has "
                                  f"{tws.size} wind speeds", source=src)
            vals = [_number(src, k, j, c) for j, c in enumerate(r, start=1)]
            if twa and not vals[0] > twa[-1]:
                raise ConfigError(f"{src}: line {k}: angles must strictly increase, got "
                                  f"{vals[0]:g} after {twa[-1]:g}", source=src, key="TWA")
            for j, v in enumerate(vals[1:], start=2):
                if not 0.0 <= v * fs <= MAX_POL_SPEED:
                    raise ConfigError(f"{src}: line {k}, column {j}: boat speed must be >= 0 "
                                      f"and <= {MAX_POL_SPEED / fs:.4g} {speed_unit}, got {v:g}",
                                      source=src)
            twa.append(vals[0])
            spd.append(vals[1:])
        return cls(np.array(twa), tws * fw, np.array(spd).reshape(len(twa), tws.size) * fs,
                   source=src)

    def write_pol(self, path: str | Path, speed_unit: str = "kn", tws_unit: str = "kn",
                  sep: str = "\t") -> Path:
        """Write the polar as a ``.pol`` file, atomically; returns the path."""
        fs, fw = _unit_factor(speed_unit), _unit_factor(tws_unit)
        path = Path(path)
        lines = [sep.join(["TWA\\TWS", *(f"{w / fw:.6g}" for w in self.tws)])]
        for a, row in zip(self.twa_deg, self.speed, strict=True):
            lines.append(sep.join([f"{a:g}", *(f"{s / fs:.4f}" for s in row)]))
        atomic_write_text(path, "\n".join(lines) + "\n")
        return path

