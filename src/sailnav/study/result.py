"""The result of one closed-loop run: data, metrics, events; saves and plots itself."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from sailnav.io import atomic_path, atomic_write_text, package_versions
from sailnav.model.yacht import STATE_NAMES, YachtModel

__all__ = ["LOW_CONTROLLABILITY_DEG", "MARGIN_NAMES", "RunResult", "path_distance"]

LOW_CONTROLLABILITY_DEG = 30.0
"""Half-width of the low-controllability zone around head to wind (the paper: +-30 deg)."""

MARGIN_NAMES = ("sway", "yaw_rate", "roll", "surge")


def path_distance(points: np.ndarray, path: np.ndarray) -> np.ndarray:
    """Distance from each point (n, 2) to the polyline ``path`` (m, 2): nearest segment."""
    points = np.atleast_2d(points)
    if len(path) < 2:
        return np.hypot(*(points - path[0]).T)
    a, b = path[:-1], path[1:]
    ab = b - a
    L2 = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-12)
    ap = points[:, None, :] - a[None, :, :]
    s = np.clip(np.einsum("nij,ij->ni", ap, ab) / L2, 0.0, 1.0)
    proj = a[None] + s[..., None] * ab[None]
    return np.min(np.linalg.norm(points[:, None, :] - proj, axis=2), axis=1)


def _events(t: np.ndarray, aw: np.ndarray, fallback: np.ndarray, dist: np.ndarray,
            radius: float, status: str, message: str, t_final: float) -> list[dict]:
    ev: list[dict] = []
    side = np.sign(aw)
    for k in np.nonzero(side[1:] * side[:-1] < 0)[0]:
        kind = "tack" if abs(aw[k]) < np.pi / 2 else "gybe"
        ev.append({"t": float(t[k + 1]), "kind": kind,
                   "detail": "wind to starboard" if side[k + 1] < 0 else "wind to port"})
    inside = np.nonzero(dist <= radius)[0]
    if inside.size:
        ev.append({"t": float(t[inside[0]]), "kind": "arrival",
                   "detail": f"within {radius} m of the goal"})
    for k in np.nonzero(fallback)[0]:
        ev.append({"t": float(t[k]), "kind": "solver_fallback", "detail": "failed solve"})
    if status not in ("completed", "arrived"):
        ev.append({"t": float(t_final), "kind": status, "detail": message})
    return sorted(ev, key=lambda e: e["t"])


@dataclass
class RunResult:
    """One closed-loop run.

    Attributes
    ----------
    data
        Per-step xarray Dataset (dim ``time``): states, inputs, true and measured wind,
        reference, apparent wind angle, margins of the four families, solver statistics.
    metrics
        Scalar metrics (see :meth:`compute_metrics`).
    events
        Tacks, gybes, arrival, solver fallbacks and abnormal ends, in time order.
    scenario
        The resolved scenario (every default filled in).
    seed
        The seed of the run.
    status
        How the run ended (``completed``, ``arrived``, ``capsized``, ...).
    nominal
        The nominal reference path (open-loop plan rollout in the realised wind): columns
        ``t, x, y, psi, speed``.
    """

    data: xr.Dataset
    metrics: dict[str, Any]
    events: list[dict]
    scenario: dict[str, Any]
    seed: int
    status: str
    message: str = ""
    nominal: np.ndarray = field(default_factory=lambda: np.zeros((0, 5)))

    # -------------------------------------------------------------- building
    @classmethod
    def from_records(cls, *, scenario: Any, seed: int, records: dict, x_final: np.ndarray,
                     t_final: float, status: str, message: str, nominal: Any,
                     model: YachtModel, wall_time: float, controller_name: str,
                     pred_margins: np.ndarray) -> RunResult:
        """Assemble the dataset, margins, events and metrics of a finished loop."""
        from sailnav.analysis.margins import Margins, MarginSettings
        from sailnav.control.settings import ConstraintSettings

        t = np.append(np.asarray(records["t"], dtype=float), t_final)
        x = np.vstack([np.asarray(records["x"]).reshape(-1, 8), x_final])
        n = len(records["t"])
        u = np.asarray(records["u"], dtype=float).reshape(n, 2)
        u_pad = np.vstack([u, u[-1:] if n else np.zeros((1, 2))])
        wind = np.asarray(records["wind"], dtype=float).reshape(n, 2)
        w_pad = np.vstack([wind, wind[-1:] if n else np.zeros((1, 2))])
        wm = np.asarray(records["wind_meas"], dtype=float).reshape(n, 2)
        ref = np.asarray(records["ref"], dtype=float).reshape(n, 4)
        nom = np.column_stack([nominal.t, nominal.x, nominal.y, nominal.psi, nominal.speed])

        out = model.outputs.map(len(t))(x.T, u_pad.T, w_pad.T, np.zeros((4, len(t))))
        names = model.outputs.name_out()
        aw = np.asarray(out[names.index("aw_angle")]).ravel()
        sail_angle = np.asarray(out[names.index("sail_angle")]).ravel()
        # One yardstick for every controller: the aware controller's margin parameters (its
        # own, or the defaults for the others), with |v| and |r| as measured.
        c = scenario.controller.nmpc.constraints or ConstraintSettings()
        ms = MarginSettings(eps_v=c.eps_v, eps_r=c.eps_r, sway_form="abs", yaw_form="abs",
                            resistance=c.resistance, scales=dict(c.scales))
        margins = Margins(model, ms).trajectory(x, u_pad, w_pad)

        def pad(a: np.ndarray, fill: float = np.nan) -> np.ndarray:
            a = np.asarray(a, dtype=float)
            return np.append(a, fill) if a.ndim == 1 else np.vstack(
                [a, np.full((1, a.shape[1]), fill)])

        data = {name: ("time", x[:, i]) for i, name in enumerate(STATE_NAMES)}
        data.update(
            delta_r=("time", u_pad[:, 0]), delta_s_bar=("time", u_pad[:, 1]),
            wind_speed=("time", w_pad[:, 0]), wind_direction_to=("time", w_pad[:, 1]),
            wind_speed_measured=("time", pad(wm[:, 0] if n else [])),
            wind_direction_measured=("time", pad(wm[:, 1] if n else [])),
            ref_x=("time", pad(ref[:, 0])), ref_y=("time", pad(ref[:, 1])),
            ref_psi=("time", pad(ref[:, 2])), ref_speed=("time", pad(ref[:, 3])),
            aw_angle=("time", aw), sail_angle=("time", sail_angle),
            solve_time=("time", pad(records["solve_time"])),
            iterations=("time", pad(records["iterations"])),
            solve_success=("time", pad(np.asarray(records["success"], dtype=float))),
            fallback=("time", pad(np.asarray(records["fallback"], dtype=float))),
            max_slack=("time", pad(records["max_slack"])),
            cost=("time", pad(records["cost"])),
        )
        for j, name in enumerate(MARGIN_NAMES):
            data[f"margin_{name}"] = ("time", margins[:, j])
            data[f"pred_margin_{name}"] = ("time", pad(pred_margins[:, j] if n else []))
        ds = xr.Dataset(data, coords={"time": t})
        ds["time"].attrs["units"] = "s"
        pred = np.asarray(records.get("predicted", []), dtype=float)
        if pred.size:
            pred = np.concatenate([pred, np.full((1, *pred.shape[1:]), np.nan)])
            ds["pred_x"] = (("time", "horizon"), pred[:, :, 0])
            ds["pred_y"] = (("time", "horizon"), pred[:, :, 1])
            ds["pred_x"].attrs["description"] = "controller's predicted North position"
        goal = np.array([scenario.goal.x, scenario.goal.y])
        dist = np.hypot(*(x[:, :2] - goal).T)
        fb = np.asarray(records["fallback"], dtype=bool)
        events = _events(t, aw, np.append(fb, False), dist, scenario.goal.radius, status,
                         message, t_final)
        res = cls(data=ds, metrics={}, events=events, scenario=scenario.resolved(), seed=seed,
                  status=status, message=message, nominal=nom)
        res.metrics = res.compute_metrics(wall_time=wall_time, controller=controller_name)
        return res

    # --------------------------------------------------------------- metrics
    def compute_metrics(self, wall_time: float = float("nan"),
                        controller: str = "") -> dict[str, Any]:
        """Scalar metrics of the run.

        ``rmse_path``: RMS over the control steps of the distance from the realised position
        to the nearest point of the nominal reference path (the polyline of the planned
        path); ``rmse_time``: RMS of the distance to the reference point of the same time.
        """
        ds = self.data
        t = ds.time.values
        p = np.column_stack([ds.x.values, ds.y.values])
        goal = np.array([self.scenario["goal"]["x"], self.scenario["goal"]["y"]])
        nom = self.nominal
        dist_path = path_distance(p[:-1], nom[:, 1:3]) if len(nom) else np.full(len(p) - 1,
                                                                              np.nan)
        ref_t = np.column_stack([np.interp(t[:-1], nom[:, 0], nom[:, 1]),
                                 np.interp(t[:-1], nom[:, 0], nom[:, 2])]) if len(nom) else p[:-1]
        d_time = np.hypot(*(p[:-1] - ref_t).T)
        dist_goal = np.hypot(*(p - goal).T)
        radius = self.scenario["goal"]["radius"]
        inside = np.nonzero(dist_goal <= radius)[0]
        dt = np.diff(t)
        low = np.abs(np.rad2deg(ds.aw_angle.values[:-1])) < LOW_CONTROLLABILITY_DEG
        st = ds.solve_time.values[:-1] * 1e3
        st = st[np.isfinite(st)]
        m: dict[str, Any] = {
            "controller": controller,
            "status": self.status,
            "duration": float(t[-1]),
            "rmse_path": float(np.sqrt(np.mean(dist_path**2))) if len(dist_path) else np.nan,
            "rmse_time": float(np.sqrt(np.mean(d_time**2))) if len(d_time) else np.nan,
            "final_distance": float(dist_goal[-1]),
            "final_x": float(p[-1, 0]),
            "final_y": float(p[-1, 1]),
            "min_distance": float(dist_goal.min()),
            "arrival_time": float(t[inside[0]]) if inside.size else float("nan"),
            "n_tacks": sum(e["kind"] == "tack" for e in self.events),
            "n_gybes": sum(e["kind"] == "gybe" for e in self.events),
            "time_low_controllability": float(np.sum(dt[low])),
            "fallbacks": int(np.nansum(ds.fallback.values)),
            "success_rate": float(np.nanmean(ds.solve_success.values[:-1])) if len(dt) else 1.0,
            "max_slack": float(np.nanmax(ds.max_slack.values)) if len(dt) else 0.0,
            "solve_ms_min": float(st.min()) if st.size else np.nan,
            "solve_ms_median": float(np.median(st)) if st.size else np.nan,
            "solve_ms_p95": float(np.percentile(st, 95)) if st.size else np.nan,
            "solve_ms_max": float(st.max()) if st.size else np.nan,
            "wall_time": float(wall_time),
        }
        for name in MARGIN_NAMES:
            g = ds[f"margin_{name}"].values[:-1]
            m[f"time_violating_{name}"] = float(np.sum(dt[g < 0]))
        return m

    # ----------------------------------------------------------------- files
    def to_dataset(self) -> xr.Dataset:
        """The per-step data with the scenario, seed, metrics, events and versions attached."""
        ds = self.data.copy()
        ds.attrs.update(
            scenario=json.dumps(self.scenario), seed=int(self.seed), status=self.status,
            message=self.message, metrics=json.dumps(self.metrics, default=float),
            events=json.dumps(self.events), versions=json.dumps(package_versions()))
        ds["nominal"] = (("nominal_step", "nominal_field"), self.nominal)
        ds = ds.assign_coords(nominal_field=["t", "x", "y", "psi", "speed"])
        return ds

    def save(self, folder: str | Path, stem: str | None = None) -> dict[str, Path]:
        """Write ``<stem>.nc``, ``<stem>.csv`` (per step) and ``<stem>.json`` atomically."""
        folder = Path(folder)
        stem = stem or f"{self.scenario['name']}_seed{self.seed}"
        nc, csv, js = (folder / f"{stem}{ext}" for ext in (".nc", ".csv", ".json"))
        with atomic_path(nc) as tmp:
            self.to_dataset().to_netcdf(tmp)
        with atomic_path(csv) as tmp:
            per_step = self.data.drop_vars([v for v in self.data.data_vars
                                            if "horizon" in self.data[v].dims])
            per_step.drop_dims("horizon", errors="ignore").to_dataframe().to_csv(tmp)
        atomic_write_text(js, json.dumps({"scenario": self.scenario, "seed": self.seed,
                                          "status": self.status, "metrics": self.metrics,
                                          "events": self.events,
                                          "versions": package_versions()},
                                         indent=2, default=float))
        return {"netcdf": nc, "csv": csv, "json": js}

    @classmethod
    def load(cls, path: str | Path) -> RunResult:
        """Read a result written by :meth:`save` (the ``.nc`` file)."""
        with xr.open_dataset(path) as ds:
            ds = ds.load()
        nominal = ds["nominal"].values
        data = ds.drop_vars(["nominal", "nominal_field"]).drop_dims("nominal_step",
                                                                   errors="ignore")
        attrs = dict(data.attrs)
        data.attrs = {}
        return cls(data=data, metrics=json.loads(attrs["metrics"]),
                   events=json.loads(attrs["events"]), scenario=json.loads(attrs["scenario"]),
                   seed=int(attrs["seed"]), status=attrs["status"],
                   message=attrs.get("message", ""), nominal=nominal)

    # ---------------------------------------------------------------- output
    def summary(self) -> str:
        """A few lines for the terminal."""
        m = self.metrics
        arr = "not reached" if not np.isfinite(m["arrival_time"]) else \
            f"{m['arrival_time']:.1f} s"
        return (f"{self.scenario['name']} [{m['controller']}] seed {self.seed}: {m['status']}; "
                f"path RMSE {m['rmse_path']:.3f} m (time-synchronous {m['rmse_time']:.3f} m), "
                f"final distance {m['final_distance']:.2f} m, arrival {arr}, "
                f"{m['n_tacks']} tacks, {m['time_low_controllability']:.1f} s with "
                f"|AWA| < {LOW_CONTROLLABILITY_DEG:.0f} deg; solve ms median "
                f"{m['solve_ms_median']:.1f} / p95 {m['solve_ms_p95']:.1f} / max "
                f"{m['solve_ms_max']:.1f}; {m['fallbacks']} fallbacks")

    def plot(self, folder: str | Path | None = None, stem: str | None = None) -> dict:
        """Trajectory, inputs, upwind angle and margins figures (PNG + SVG in ``folder``)."""
        from sailnav.viz.run_plots import plot_run

        return plot_run(self, folder, stem)

    def animate(self, path: str | Path, fps: int = 10, every: int = 1) -> Path:
        """GIF (or MP4, by the suffix) of boat, sail, rudder, wind and predicted horizon."""
        from sailnav.viz.animation import animate_run

        return animate_run(self, path, fps=fps, every=every)
