"""Margins along a trajectory: the monitor and its result object.

:func:`monitor_margins` evaluates every margin family of :class:`Margins` (plus the surge
terms ``tau_x``, ``F_rh``, ``k_x`` and the apparent wind angle) at the samples of a
trajectory and returns a :class:`MarginTrace`, which holds an :class:`xarray.Dataset` over
time, the time spent with each margin negative, the smallest margin per family, and plots
itself.

Time in a set is integrated with the trapezoidal rule over the indicator of the samples
(an interval with one end inside counts half).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import xarray as xr

from sailnav.analysis.margins import FAMILIES, Margins

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["MarginTrace", "monitor_margins"]


def _time_in(t: np.ndarray, inside: np.ndarray) -> float:
    if t.size < 2:
        return 0.0
    ind = inside.astype(float)
    return float(np.sum(np.diff(t) * 0.5 * (ind[1:] + ind[:-1])))


@dataclass(frozen=True)
class MarginTrace:
    """Margins evaluated along a trajectory.

    Attributes
    ----------
    dataset
        ``xarray.Dataset`` over ``time`` with variables ``margin_sway``,
        ``margin_yaw_rate``, ``margin_roll``, ``margin_surge`` (each ``>= 0`` when
        satisfied), ``tau_x``, ``F_rh`` (N), ``k_x`` and ``aw_angle`` (rad); its attributes
        record the settings (``eps_v``, ``eps_r``, forms, resistance kind, cubic
        coefficients).
    """

    dataset: xr.Dataset

    @property
    def time(self) -> np.ndarray:
        """Sample times (s)."""
        return np.asarray(self.dataset["time"].values, dtype=float)

    def margin(self, family: str) -> np.ndarray:
        """The margin of one family over time."""
        return np.asarray(self.dataset[f"margin_{family}"].values)

    @property
    def min_margin(self) -> dict[str, float]:
        """Smallest margin of each family over the trajectory."""
        return {f: float(np.min(self.margin(f))) for f in FAMILIES}

    @property
    def violated(self) -> dict[str, np.ndarray]:
        """Per family, and ``"any"`` / ``"all"``: boolean samples with a negative margin.

        ``"any"`` is the complement of the constraint set of eq 20 (low controllability);
        ``"all"`` marks samples where all four margins are negative at once (the
        neighbourhood of the surge-degenerate set).
        """
        per = {f: self.margin(f) < 0 for f in FAMILIES}
        stack = np.vstack(list(per.values()))
        return {**per, "any": stack.any(axis=0), "all": stack.all(axis=0)}

    @property
    def time_violated(self) -> dict[str, float]:
        """Time (s) with the margin negative, per family and for ``"any"`` / ``"all"``."""
        t = self.time
        return {k: _time_in(t, v) for k, v in self.violated.items()}

    @property
    def duration(self) -> float:
        """Length of the trajectory (s)."""
        t = self.time
        return float(t[-1] - t[0]) if t.size else 0.0

    def summary(self) -> dict[str, Any]:
        """Plain numbers for reports: min margins, violated times and fractions."""
        tv = self.time_violated
        dur = self.duration
        return {
            "duration_s": dur,
            "min_margin": self.min_margin,
            "time_violated_s": tv,
            "fraction_violated": {k: (v / dur if dur > 0 else 0.0) for k, v in tv.items()},
        }

    def to_markdown(self) -> str:
        """A small Markdown table of the summary."""
        tv = self.time_violated
        lines = ["| family | min margin | time violated (s) |", "|---|---|---|"]
        for f in FAMILIES:
            lines.append(f"| {f} | {self.min_margin[f]:.4g} | {tv[f]:.3g} |")
        lines.append(f"| any | | {tv['any']:.3g} |")
        lines.append(f"| all | | {tv['all']:.3g} |")
        return "\n".join(lines)

    def plot(self, **kwargs: Any) -> Figure:
        """Plot the margins over time (see :func:`sailnav.viz.margins_plots.plot_margins`)."""
        from sailnav.viz.margins_plots import plot_margins

        return plot_margins(self, **kwargs)


def monitor_margins(t: Sequence[float], X: np.ndarray, U: np.ndarray, W: np.ndarray,
                    margins: Margins | None = None,
                    sign: Sequence[float] | None = None) -> MarginTrace:
    """Evaluate all margins along a trajectory.

    Parameters
    ----------
    t
        Sample times (s), increasing, length T.
    X, U, W
        States (T x 8), inputs (T x 2) and true wind ``[V_tw, alpha_tw]`` (T x 2).
    margins
        The margins to evaluate (``None``: :class:`Margins` with default settings on the
        smooth variant of the shipped yacht). To monitor a plant run, pass margins built
        on the model of interest.
    sign
        ``[s_v, s_r]`` for ``signed`` forms.

    Returns
    -------
    MarginTrace
        The margins over time.

    Raises
    ------
    ValueError
        For inconsistent lengths or non-increasing times.
    """
    margins = margins if margins is not None else Margins()
    t = np.asarray(t, dtype=float).ravel()
    X, U, W = (np.atleast_2d(np.asarray(a, dtype=float)) for a in (X, U, W))
    if not (X.shape[0] == U.shape[0] == W.shape[0] == t.size):
        raise ValueError(f"t, X, U, W need equal lengths, got {t.size}, {X.shape[0]}, "
                         f"{U.shape[0]}, {W.shape[0]}")
    if X.shape[1] != 8 or W.shape[1] != 2:
        raise ValueError(f"X must be T x 8 and W T x 2, got {X.shape} and {W.shape}")
    if t.size > 1 and np.any(np.diff(t) <= 0):
        raise ValueError("t must be strictly increasing")
    g = margins.trajectory(X, U, W, sign)
    Uf = U if U.shape[1] == margins.model.nu else np.hstack([U, np.zeros((t.size, 1))])
    aux = margins.auxiliary_function.map(t.size)(X.T, Uf.T, W.T)
    aux = [np.asarray(a).ravel() for a in aux]
    s = margins.settings
    data = {f"margin_{f}": ("time", g[:, i]) for i, f in enumerate(FAMILIES)}
    data.update(tau_x=("time", aux[0]), F_rh=("time", aux[1]), k_x=("time", aux[2]),
                aw_angle=("time", aux[3]))
    ds = xr.Dataset(data, coords={"time": t})
    ds.attrs.update(eps_v=s.eps_v, eps_r=s.eps_r, sway_form=s.sway_form,
                    yaw_form=s.yaw_form, resistance=s.resistance,
                    kappa_scale=s.kappa_scale,
                    cubic_coefficients=list(margins.fit.coefficients),
                    cubic_speed_range=list(margins.fit.speed_range),
                    model=margins.model.describe())
    units = {"tau_x": "N", "F_rh": "N", "aw_angle": "rad", "margin_sway": "m/s",
             "margin_yaw_rate": "rad/s", "margin_roll": "m/s - rad/s (as in the paper)",
             "margin_surge": "N"}
    if s.sway_form == "squared":
        units["margin_sway"] = "m^2/s^2"
    if s.yaw_form == "squared":
        units["margin_yaw_rate"] = "rad^2/s^2"
    for k, v in units.items():
        ds[k].attrs["units"] = v
    return MarginTrace(ds)
