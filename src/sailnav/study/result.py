"""The result of one closed-loop run: data, metrics, events; saves and plots itself."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from sailnav.control.base import RETRY_KINDS
from sailnav.errors import OutputError
from sailnav.exitcodes import FALLBACK_WARN_FRACTION, ExitCode
from sailnav.io import (
    RunFiles,
    atomic_path,
    atomic_write_text,
    config_hash,
    dumps_json,
    package_versions,
    verify_manifest,
)
from sailnav.io.runset import MANIFEST_SUFFIX
from sailnav.model.yacht import STATE_NAMES, YachtModel

__all__ = ["LOW_CONTROLLABILITY_DEG", "MARGIN_NAMES", "STALL_SPEED", "RunResult", "path_distance",
           "run_id_of"]

LOW_CONTROLLABILITY_DEG = 30.0
"""Half-width of the low-controllability zone around head to wind (the paper: +-30 deg)."""
STALL_SPEED = 0.5
"""Surge speed (m/s) below which time in the low-controllability zone counts as stalled: a
quarter of the 12 m yacht's close-hauled speed in 4 m/s (2 m/s), where the rudder's
authority goes with the flow (metric ``time_low_controllability_stalled``; the rest of the
zone time, ``..._sailing``, is mostly close-hauled sailing at |AWA| 26-28 deg)."""

MARGIN_NAMES = ("sway", "yaw_rate", "roll", "surge")

_NOT_IN_HASH = ("seed", "seeds", "description", "paper")
"""Scenario keys that do not change a run's result, left out of its configuration hash."""


def run_id_of(scenario: dict[str, Any], seed: int) -> tuple[str, dict[str, Any]]:
    """A run's identity: ``<name>_<controller>_seed<seed>_<hash>`` and what it stands for.

    ``scenario`` is the resolved scenario (``Scenario.resolved()``); the hash is taken over
    it without the keys that do not change the result (the default seed and seed count, the
    description and the paper's figures).
    """
    h = config_hash({k: v for k, v in scenario.items() if k not in _NOT_IN_HASH})
    kind = scenario["controller"]["kind"]
    run_id = f"{scenario['name']}_{kind}_seed{int(seed)}_{h}"
    return run_id, {"scenario": scenario["name"], "controller": kind, "seed": int(seed),
                    "config_hash": h}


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


def goals_of(scenario: dict[str, Any]) -> list[dict[str, Any]]:
    """The goals of a resolved scenario in order: the mission's waypoints, or the goal."""
    mission = scenario.get("mission")
    return list(mission["waypoints"]) if mission else [scenario["goal"]]


def leg_samples(leg: np.ndarray, i: int) -> np.ndarray:
    """Sample indices of leg ``i``: the samples sailed on it and the one it ended at."""
    idx = np.nonzero(leg == i)[0]
    if idx.size and idx[-1] + 1 < len(leg) and leg[idx[-1] + 1] != i:
        idx = np.append(idx, idx[-1] + 1)
    return idx


def _arrivals(t: np.ndarray, x: np.ndarray, leg: np.ndarray, goals: list[dict]
              ) -> list[float]:
    """First sample time within each goal's radius, on its own leg (NaN: not reached)."""
    out = []
    for i, g in enumerate(goals):
        idx = leg_samples(leg, i)
        d = np.hypot(x[idx, 0] - g["x"], x[idx, 1] - g["y"])
        inside = np.nonzero(d <= g["radius"])[0]
        out.append(float(t[idx[inside[0]]]) if inside.size else float("nan"))
    return out


def _events(t: np.ndarray, aw: np.ndarray, fallback: np.ndarray, arrivals: list[float],
            goals: list[dict], status: str, message: str, t_final: float) -> list[dict]:
    ev: list[dict] = []
    side = np.sign(aw)
    for k in np.nonzero(side[1:] * side[:-1] < 0)[0]:
        kind = "tack" if abs(aw[k]) < np.pi / 2 else "gybe"
        ev.append({"t": float(t[k + 1]), "kind": kind,
                   "detail": "wind to starboard" if side[k + 1] < 0 else "wind to port"})
    for i, (ta, g) in enumerate(zip(arrivals, goals, strict=True)):
        if np.isfinite(ta):
            what = "the goal" if len(goals) == 1 else f"waypoint {i}"
            ev.append({"t": ta, "kind": "arrival", "leg": i,
                       "detail": f"within {g['radius']} m of {what}"})
    for k in np.nonzero(fallback)[0]:
        ev.append({"t": float(t[k]), "kind": "solver_fallback", "detail": "failed solve"})
    if status not in ("completed", "arrived"):
        ev.append({"t": float(t_final), "kind": status, "detail": message})
    return sorted(ev, key=lambda e: e["t"])


def _by_deadline(scenario: dict, arrival: float) -> float:
    """1.0 if the final goal was reached by ``planner.deadline`` (s), 0.0 if not, else NaN."""
    deadline = (scenario.get("planner") or {}).get("deadline")
    if deadline is None:
        return float("nan")
    return float(bool(np.isfinite(arrival) and arrival <= float(deadline)))


def _retry(ds: xr.Dataset) -> np.ndarray:
    """The per-step ``retry`` record (0 where a run saved before it existed)."""
    return ds["retry"].values if "retry" in ds else np.zeros(ds.sizes.get("time", 0))


def _timing(prefix: str, ms: np.ndarray, with_min: bool = False) -> dict[str, float]:
    """Median, 95th percentile and maximum (and minimum) of step times in ms (NaN: none)."""
    ms = ms[np.isfinite(ms)]
    out = {"min": float(ms.min()) if ms.size else np.nan} if with_min else {}
    out.update(median=float(np.median(ms)) if ms.size else np.nan,
               p95=float(np.percentile(ms, 95)) if ms.size else np.nan,
               max=float(ms.max()) if ms.size else np.nan)
    return {f"{prefix}_{k}": v for k, v in out.items()}


def _leg_metrics(i: int, goal: dict, t: np.ndarray, p: np.ndarray, p_est: np.ndarray,
                 leg: np.ndarray, dt: np.ndarray, low: np.ndarray, dist_path: np.ndarray,
                 fb: np.ndarray, solve_ms: np.ndarray, step_ms: np.ndarray) -> dict[str, Any]:
    """Metrics of leg ``i`` (its samples, and its steps: the intervals that start on it).

    ``p_est``: the estimated positions (the true ones with perfect sensing), for the closest
    approach the boat itself saw and whether that came inside the goal's radius.
    """
    idx = leg_samples(leg, i)
    steps = np.nonzero(leg[:-1] == i)[0]
    out: dict[str, Any] = {"leg": i, "goal_x": goal["x"], "goal_y": goal["y"],
                           "radius": goal["radius"], "started": bool(idx.size)}
    if not idx.size:
        out.update(arrival_time=np.nan, min_distance=np.nan, final_distance=np.nan,
                   min_distance_estimated=np.nan, arrived_estimated=np.nan,
                   time_low_controllability=np.nan, rmse_path=np.nan, fallbacks=0)
        return out
    d = np.hypot(p[idx, 0] - goal["x"], p[idx, 1] - goal["y"])
    inside = np.nonzero(d <= goal["radius"])[0]
    d_est = np.hypot(p_est[idx, 0] - goal["x"], p_est[idx, 1] - goal["y"])
    d_est = d_est[np.isfinite(d_est)]  # the estimate's last sample is a pad
    closest_est = float(d_est.min()) if d_est.size else np.nan
    out.update(
        start_time=float(t[idx[0]]),
        arrival_time=float(t[idx[inside[0]]]) if inside.size else np.nan,
        min_distance=float(d.min()), final_distance=float(d[-1]),
        min_distance_estimated=closest_est,
        arrived_estimated=float(closest_est <= goal["radius"]) if d_est.size else np.nan,
        time_low_controllability=float(np.sum(dt[steps][low[steps]])),
        rmse_path=float(np.sqrt(np.mean(dist_path[steps] ** 2))) if steps.size else np.nan,
        fallbacks=int(np.sum(fb[steps])),
        **_timing("solve_ms", solve_ms[steps]), **_timing("step_ms", step_ms[steps]))
    return out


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
    legs: list[dict[str, Any]] = field(default_factory=list)
    plant: dict[str, Any] = field(default_factory=dict)

    # -------------------------------------------------------------- building
    @classmethod
    def from_records(cls, *, scenario: Any, seed: int, records: dict, x_final: np.ndarray,
                     t_final: float, status: str, message: str, nominal: Any,
                     model: YachtModel, wall_time: float, controller_name: str,
                     pred_margins: np.ndarray, leg_final: int = 0,
                     plant: dict[str, Any] | None = None) -> RunResult:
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
            solver_time=("time", pad(records.get("solver_time", np.full(n, np.nan)))),
            step_time=("time", pad(records.get("step_time", np.full(n, np.nan)))),
            cpu_time=("time", pad(records.get("cpu_time", np.full(n, np.nan)))),
            leg=("time", np.append(np.asarray(records.get("leg", np.zeros(n)), dtype=int),
                                   int(leg_final))),
            iterations=("time", pad(records["iterations"])),
            solve_success=("time", pad(np.asarray(records["success"], dtype=float))),
            fallback=("time", pad(np.asarray(records["fallback"], dtype=float))),
            retry=("time", pad(np.asarray(records.get("retry", np.zeros(n)), dtype=float))),
            max_slack=("time", pad(records["max_slack"])),
            cost=("time", pad(records["cost"])),
        )
        if "x_est" in records and n:
            est = np.asarray(records["x_est"], dtype=float).reshape(n, 8)
            for i, name in enumerate(STATE_NAMES):
                data[f"est_{name}"] = ("time", pad(est[:, i]))
        for j, name in enumerate(MARGIN_NAMES):
            data[f"margin_{name}"] = ("time", margins[:, j])
            data[f"pred_margin_{name}"] = ("time", pad(pred_margins[:, j] if n else []))
        ds = xr.Dataset(data, coords={"time": t})
        ds["time"].attrs["units"] = "s"
        ds["retry"].attrs.update(
            description="how the step's solve ended", flag_values=[0, 1, 2],
            flag_meanings=" ".join(RETRY_KINDS))
        pred = np.asarray(records.get("predicted", []), dtype=float)
        if pred.size:
            pred = np.concatenate([pred, np.full((1, *pred.shape[1:]), np.nan)])
            ds["pred_x"] = (("time", "horizon"), pred[:, :, 0])
            ds["pred_y"] = (("time", "horizon"), pred[:, :, 1])
            ds["pred_x"].attrs["description"] = "controller's predicted North position"
        resolved = scenario.resolved()
        goals = goals_of(resolved)
        arrivals = _arrivals(t, x, ds.leg.values, goals)
        fb = np.asarray(records["fallback"], dtype=bool)
        events = _events(t, aw, np.append(fb, False), arrivals, goals, status, message,
                         t_final)
        if records.get("decisions"):
            events = sorted(events + list(records["decisions"]), key=lambda e: e["t"])
        res = cls(data=ds, metrics={}, events=events, scenario=resolved, seed=seed,
                  status=status, message=message, nominal=nom, plant=dict(plant or {}))
        res.metrics = res.compute_metrics(wall_time=wall_time, controller=controller_name)
        return res

    # --------------------------------------------------------------- metrics
    def compute_metrics(self, wall_time: float = float("nan"),
                        controller: str = "") -> dict[str, Any]:
        """Scalar metrics of the run (and, in :attr:`legs`, of each leg of a mission).

        ``rmse_path``: RMS over the control steps of the distance from the realised position
        to the nearest point of the nominal reference path (the polyline of the planned
        path); ``rmse_time``: RMS of the distance to the reference point of the same time.
        Arrival refers to the final goal; ``min_distance`` (closest approach) to the goal of
        the leg sailed at the end (the final goal, unless a mission ended on an earlier leg);
        ``final_distance`` to the final goal; ``elapsed_time`` is the arrival time at the
        final goal; ``legs_completed`` counts goals reached; ``arrived_by_deadline`` is 1 if
        the final goal was reached by ``planner.deadline`` (NaN without one).
        """
        ds = self.data
        t = ds.time.values
        p = np.column_stack([ds.x.values, ds.y.values])
        nom = self.nominal
        dist_path = path_distance(p[:-1], nom[:, 1:3]) if len(nom) else np.full(len(p) - 1,
                                                                              np.nan)
        ref_t = np.column_stack([np.interp(t[:-1], nom[:, 0], nom[:, 1]),
                                 np.interp(t[:-1], nom[:, 0], nom[:, 2])]) if len(nom) else p[:-1]
        d_time = np.hypot(*(p[:-1] - ref_t).T)
        dt = np.diff(t)
        low = np.abs(np.rad2deg(ds.aw_angle.values[:-1])) < LOW_CONTROLLABILITY_DEG
        stalled = ds.u.values[:-1] < STALL_SPEED
        retry = _retry(ds)
        st = ds.solve_time.values[:-1] * 1e3
        sp = ds.step_time.values[:-1] * 1e3 if "step_time" in ds else np.full(len(dt), np.nan)
        fb = np.nan_to_num(ds.fallback.values[:-1]).astype(bool)
        leg = ds.leg.values if "leg" in ds else np.zeros(len(t), dtype=int)
        goals = goals_of(self.scenario)
        p_est = np.column_stack([ds.est_x.values, ds.est_y.values]) if "est_x" in ds else p
        self.legs = [_leg_metrics(i, g, t, p, p_est, leg, dt, low, dist_path, fb, st, sp)
                     for i, g in enumerate(goals)]
        last = self.legs[-1]
        current = self.legs[int(leg[-1])] if len(leg) else last  # the leg sailed at the end
        st, sp = st[np.isfinite(st)], sp[np.isfinite(sp)]
        nl = ds.solver_time.values[:-1] * 1e3 if "solver_time" in ds else np.full(len(dt), np.nan)
        nl = nl[np.isfinite(nl)]
        cp = ds.cpu_time.values[:-1] * 1e3 if "cpu_time" in ds else np.full(len(dt), np.nan)
        m: dict[str, Any] = {
            "controller": controller,
            "status": self.status,
            "duration": float(t[-1]),
            "rmse_path": float(np.sqrt(np.mean(dist_path**2))) if len(dist_path) else np.nan,
            "rmse_time": float(np.sqrt(np.mean(d_time**2))) if len(d_time) else np.nan,
            "final_distance": float(np.hypot(*(p[-1] - [goals[-1]["x"], goals[-1]["y"]]))),
            "final_x": float(p[-1, 0]),
            "final_y": float(p[-1, 1]),
            "min_distance": current["min_distance"],
            "arrival_time": last["arrival_time"],
            "arrived": float(np.isfinite(last["arrival_time"])),
            # the boat's own view of the final goal: its estimated position
            "min_distance_estimated": last["min_distance_estimated"],
            "arrived_estimated": last["arrived_estimated"],
            "elapsed_time": last["arrival_time"],
            "arrived_by_deadline": _by_deadline(self.scenario, last["arrival_time"]),
            "legs_total": len(goals),
            "legs_completed": int(sum(np.isfinite(g["arrival_time"]) for g in self.legs)),
            "n_tacks": sum(e["kind"] == "tack" for e in self.events),
            "n_gybes": sum(e["kind"] == "gybe" for e in self.events),
            "n_decisions": sum(e["kind"].startswith("decision_") for e in self.events),
            "n_replans": sum(e["kind"] == "replan" for e in self.events),
            "n_turn_choices": sum(e["kind"] == "turn_choice" for e in self.events),
            "time_low_controllability": float(np.sum(dt[low])),
            # The zone time split: stalled (surge speed below STALL_SPEED) and sailing
            # (close-hauled at |AWA| 26-28 deg is inside the zone for this boat).
            "time_low_controllability_stalled": float(np.sum(dt[low & stalled])),
            "time_low_controllability_sailing": float(np.sum(dt[low & ~stalled])),
            "fallbacks": int(np.nansum(ds.fallback.values)),
            # solves whose multipliers were not carried on (NMPCSettings.multiplier_limit)
            "multiplier_resets": sum(e["kind"] == "solver_multipliers_reset"
                                     for e in self.events),
            # the solves that were not applied at once (RETRY_KINDS: 1 continued, 2 cold)
            "continuations": int(np.sum(retry == 1)),
            "cold_retries": int(np.sum(retry == 2)),
            "fallback_share": float(np.nansum(ds.fallback.values)) / max(len(dt), 1),
            "success_rate": float(np.nanmean(ds.solve_success.values[:-1])) if len(dt) else 1.0,
            "max_slack": float(np.nanmax(ds.max_slack.values)) if len(dt) else 0.0,
            **_timing("solve_ms", st, with_min=True),
            **_timing("step_ms", sp),
            **_timing("nlp_ms", nl),
            **_timing("cpu_ms", cp),
            "wall_time": float(wall_time),
        }
        for name in MARGIN_NAMES:
            g = ds[f"margin_{name}"].values[:-1]
            m[f"time_violating_{name}"] = float(np.sum(dt[g < 0]))
        stated = (self.scenario.get("plant") or {}).get("perturb") or {}
        for k, f in (self.plant.get("factors") or {}).items():
            if k in stated:
                m[f"plant_{k}"] = float(f)
        return m

    # ----------------------------------------------------------------- files
    @property
    def run_id(self) -> str:
        """The run's identity, the stem of its files (see :func:`run_id_of`)."""
        return run_id_of(self.scenario, self.seed)[0]

    @property
    def identity(self) -> dict[str, Any]:
        """Scenario name, controller, seed and configuration hash of the run."""
        return run_id_of(self.scenario, self.seed)[1]

    def to_dataset(self) -> xr.Dataset:
        """The per-step data with the scenario, seed, metrics, events and versions attached."""
        ds = self.data.copy()
        ds.attrs.update(
            run_id=self.run_id, identity=dumps_json(self.identity),
            scenario=dumps_json(self.scenario), seed=str(int(self.seed)), status=self.status,
            message=self.message, metrics=dumps_json(self.metrics), legs=dumps_json(self.legs),
            plant=dumps_json(self.plant),
            events=dumps_json(self.events), versions=dumps_json(package_versions()))
        ds["nominal"] = (("nominal_step", "nominal_field"), self.nominal)
        ds = ds.assign_coords(nominal_field=["t", "x", "y", "psi", "speed"])
        return ds

    def _write_netcdf(self, path: Path) -> Path:
        with atomic_path(path) as tmp:
            self.to_dataset().to_netcdf(tmp)
        return path

    def _write_csv(self, path: Path) -> Path:
        with atomic_path(path) as tmp:
            per_step = self.data.drop_vars([v for v in self.data.data_vars
                                            if "horizon" in self.data[v].dims])
            per_step.drop_dims("horizon", errors="ignore").to_dataframe().to_csv(tmp)
        return path

    def _write_json(self, path: Path) -> Path:
        return atomic_write_text(path, dumps_json({
            "run_id": self.run_id, "identity": self.identity, "scenario": self.scenario,
            "seed": self.seed, "status": self.status, "message": self.message,
            "metrics": self.metrics, "legs": self.legs, "plant": self.plant,
            "events": self.events,
            "versions": package_versions()},
            indent=2))

    def output_files(self, folder: str | Path, stem: str | None = None) -> RunFiles:
        """The :class:`~sailnav.io.RunFiles` this run writes into ``folder``."""
        return RunFiles(Path(folder), stem or self.run_id, identity=self.identity)

    def save(self, folder: str | Path, stem: str | None = None, *, overwrite: bool = False,
             figures: bool = False, animation: bool = False) -> dict[str, Path]:
        """Write the run's files into ``folder``, the manifest last.

        ``<stem>.nc`` (everything), ``<stem>.csv`` (per step), ``<stem>.json`` (scenario,
        seed, status, metrics, events, versions), with ``figures`` the PNG/SVG figures and
        with ``animation`` a GIF, then ``<stem>.manifest.json`` listing them with sizes and
        SHA-256. ``stem`` defaults to the run's identity (:attr:`run_id`).

        Raises
        ------
        sailnav.errors.OutputError
            A complete set of this run exists and ``overwrite`` is off; another process is
            writing it; or a file could not be written. In the last case the files written
            completely are kept and named (``kept``) and no manifest is written, so the set
            reads as partial.
        """
        files = self.output_files(folder, stem)
        files.overwrite = overwrite
        folder = files.folder
        with files.claimed():
            files.begin()
            written: dict[str, Path] = {}
            failed: dict[str, str] = {}
            jobs = [("netcdf", lambda: self._write_netcdf(files.path(".nc"))),
                    ("csv", lambda: self._write_csv(files.path(".csv"))),
                    ("json", lambda: self._write_json(files.path(".json")))]
            if figures:
                jobs.append(("figures", lambda: self._write_figures(folder, files.run_id)))
            if animation:
                jobs.append(("animation", lambda: self.animate(files.path(".gif"), every=2)))
            for kind, job in jobs:
                try:
                    got = job()
                except OSError as exc:
                    failed[kind] = exc.strerror or str(exc)
                    continue
                if isinstance(got, dict):
                    written.update(got)
                else:
                    written[kind] = got
            if failed:
                what = "; ".join(f"{k}: {v}" for k, v in failed.items())
                raise OutputError(f"{folder}: run {files.run_id}: could not write {what}",
                                  path=folder, kept=list(written.values()))
            written["manifest"] = files.finish(written, self.status)
        return written

    def _write_figures(self, folder: Path, stem: str) -> dict[str, Path]:
        figs = self.plot(folder, stem)
        out: dict[str, Path] = {}
        for k in figs:
            for ext in (".png", ".svg"):
                p = folder / f"{stem}_{k}{ext}"
                if p.exists():
                    out[f"figure_{k}{ext}"] = p
        return out

    @classmethod
    def load(cls, path: str | Path, verify: bool = True) -> RunResult:
        """Read a result written by :meth:`save` (the ``.nc`` file).

        With ``verify`` the set's manifest must exist and match the files (a partial or
        mixed set is refused with ``ValueError``).
        """
        path = Path(path)
        if verify:
            man = path.with_name(path.name.removesuffix(".nc") + MANIFEST_SUFFIX)
            problems = verify_manifest(man)
            if problems:
                raise ValueError(f"{path}: not a complete run set: " + "; ".join(problems)
                                 + " (pass verify=False to read it anyway)")
        with xr.open_dataset(path) as ds:
            ds = ds.load()
        nominal = ds["nominal"].values
        data = ds.drop_vars(["nominal", "nominal_field"]).drop_dims("nominal_step",
                                                                   errors="ignore")
        attrs = dict(data.attrs)
        data.attrs = {}

        def nan_for_null(d: dict) -> dict:
            return {k: (float("nan") if v is None else v) for k, v in d.items()}

        return cls(data=data, metrics=nan_for_null(json.loads(attrs["metrics"])),
                   events=json.loads(attrs["events"]), scenario=json.loads(attrs["scenario"]),
                   seed=int(attrs["seed"]), status=attrs["status"],
                   message=attrs.get("message", ""), nominal=nominal,
                   legs=[nan_for_null(g) for g in json.loads(attrs.get("legs", "[]"))],
                   plant=json.loads(attrs.get("plant", "{}")))

    # ------------------------------------------------------------- outcome
    @property
    def fallback_share(self) -> float:
        """Share of the control steps on which the controller fell back (0 to 1)."""
        n = max(len(self.data.time) - 1, 1)
        return float(self.metrics.get("fallbacks", 0)) / n

    def warnings(self) -> list[str]:
        """What a user must not miss about this run (abnormal end, failing controller)."""
        out = []
        if self.status not in ("completed", "arrived"):
            out.append(f"run ended abnormally: {self.status}"
                       + (f" ({self.message})" if self.message else ""))
        share = self.fallback_share
        if share > FALLBACK_WARN_FRACTION:
            out.append(f"the controller fell back on {self.metrics.get('fallbacks', 0)} of "
                       f"{len(self.data.time) - 1} control steps ({share:.0%}, above "
                       f"{FALLBACK_WARN_FRACTION:.0%}): its solver failed, the inputs are "
                       "not the NMPC's")
        return out

    def exit_code(self) -> ExitCode:
        """How the run ended, as a process exit status (see :mod:`sailnav.exitcodes`)."""
        if self.status not in ("completed", "arrived"):
            return ExitCode.ABNORMAL
        if self.fallback_share > FALLBACK_WARN_FRACTION:
            return ExitCode.CONTROLLER
        return ExitCode.OK

    # ---------------------------------------------------------------- output
    def summary(self) -> str:
        """A few lines for the terminal (for a mission: elapsed time and legs completed)."""
        m = self.metrics
        arr = "not reached" if not np.isfinite(m["arrival_time"]) else \
            f"{m['arrival_time']:.1f} s"
        mission = ""
        if m.get("legs_total", 1) > 1:
            el = "not finished" if not np.isfinite(m["elapsed_time"]) else \
                f"elapsed {m['elapsed_time']:.1f} s"
            mission = f"mission {m['legs_completed']}/{m['legs_total']} legs, {el}; "
        return (f"{self.scenario['name']} [{m['controller']}] seed {self.seed}: {m['status']}; "
                f"{mission}path RMSE {m['rmse_path']:.3f} m (time-synchronous "
                f"{m['rmse_time']:.3f} m), final distance {m['final_distance']:.2f} m, "
                f"arrival {arr}, {m['n_tacks']} tacks, {m['time_low_controllability']:.1f} s "
                f"with |AWA| < {LOW_CONTROLLABILITY_DEG:.0f} deg; step ms median "
                f"{m.get('step_ms_median', float('nan')):.1f} (solve median "
                f"{m['solve_ms_median']:.1f} / p95 {m['solve_ms_p95']:.1f} / max "
                f"{m['solve_ms_max']:.1f}); {m['fallbacks']} fallbacks")

    def plot(self, folder: str | Path | None = None, stem: str | None = None) -> dict:
        """Trajectory, inputs, upwind angle and margins figures (PNG + SVG in ``folder``)."""
        from sailnav.viz.run_plots import plot_run

        return plot_run(self, folder, stem)

    def animate(self, path: str | Path, fps: int = 10, every: int = 1) -> Path:
        """GIF (or MP4, by the suffix) of boat, sail, rudder, wind and predicted horizon."""
        from sailnav.viz.animation import animate_run

        return animate_run(self, path, fps=fps, every=every)
