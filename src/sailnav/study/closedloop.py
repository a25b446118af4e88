"""The closed loop: planner reference, controller and plant under wind and waves.

:func:`run` is a pure function of ``(scenario, seed)``: every random number comes from
generators spawned from ``numpy.random.SeedSequence(seed)`` (wind and waves first, then the
measurement noise), so the same pair gives bit-identical results. Expensive, deterministic
pieces (the model, its polar, the planner's value function, the NMPC solver) are built once
per process and reused across runs (:mod:`sailnav.study.cache`).
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from sailnav.control.base import ReferenceWindow
from sailnav.errors import ConfigError
from sailnav.model.vpp import steady_sailing_state
from sailnav.planner import OnlinePlanner, rollout, tack_from_heading
from sailnav.sim.simulate import Limits, Plant, Status
from sailnav.study import cache
from sailnav.study.result import MARGIN_NAMES, RunResult
from sailnav.study.scenario import MAX_SEED, Scenario
from sailnav.wind.base import ForecastView
from sailnav.wind.direction import ScriptedShiftWind

__all__ = ["check_seed", "run"]


def _reference_window(ref: object) -> ReferenceWindow:
    return ReferenceWindow(ref.t, np.column_stack([ref.x, ref.y, ref.psi, ref.speed]),
                           switching=ref.switching)


def _reference_wind(sc: Scenario, wind: object, w0: tuple[float, float]) -> object:
    """The wind the nominal plan is rolled out in (``planner.reference_wind``).

    ``w0``: the wind's speed and direction at t = 0.
    """
    kind = sc.planner.reference_wind
    if kind == "realised":
        return wind
    if kind == "forecast":
        return ForecastView(wind, 0.0)
    span = sc.duration + 10.0
    drift = cache.planner_problem(sc)["drift"]
    return ScriptedShiftWind(w0[0], w0[1], w0[1] + drift * span, 0.0, span)


def _margin_minima(margins: np.ndarray | None, families: tuple[str, ...]) -> np.ndarray:
    """Smallest predicted margin of each of the four families (NaN: family off)."""
    out = np.full(len(MARGIN_NAMES), np.nan)
    if margins is not None and margins.size:
        mins = np.min(np.asarray(margins), axis=0)
        for j, f in enumerate(families[: len(mins)]):
            out[MARGIN_NAMES.index(f)] = mins[j]
    return out


def _initial_state(sc: Scenario, model: object, w0: tuple[float, float]) -> np.ndarray:
    psi0 = np.deg2rad(sc.start.heading_deg)
    if sc.start.steady:
        try:
            return steady_sailing_state(model, w0[0], w0[1], psi0, sc.start.x,
                                        sc.start.y)[0]
        except RuntimeError as err:
            raise ConfigError(f"{sc.source}: start.steady: {err}; give a course outside "
                              "the no-go zone or set start.steady = false",
                              source=sc.source) from err
    return np.array([sc.start.x, sc.start.y, 0.0, psi0, sc.start.speed, 0.0, 0.0, 0.0])


def check_seed(seed: object, source: str = "seed") -> int:
    """``seed`` as an int in ``[0, MAX_SEED]``, else a :class:`ConfigError` naming it."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) \
            or not 0 <= int(seed) <= MAX_SEED:
        raise ConfigError(f"{source}: key 'seed': {seed!r} is not a seed; give an integer "
                          f"from 0 to 2**63 - 1", source=source, key="seed")
    return int(seed)


def run(scenario: Scenario, seed: int | None = None, *,
        progress: Callable[[int, int], None] | None = None) -> RunResult:
    """Simulate one closed-loop run.

    Parameters
    ----------
    scenario
        The validated scenario.
    seed
        Seed of the wind, wave and noise realisations (default: ``scenario.seed``).
    progress
        Called as ``progress(step, n_steps)`` after every control step.

    Returns
    -------
    RunResult
        States, inputs, reference, wind, margins, solver statistics, events and metrics.
    """
    sc = scenario
    seed = check_seed(sc.seed if seed is None else seed, sc.source)
    ss = np.random.SeedSequence(seed)
    env_rng, noise_rng = (np.random.default_rng(s) for s in ss.spawn(2))
    wind_spec = sc.wind
    wind = wind_spec.build(env_rng, sc.duration + 10.0)
    waves = sc.waves.build(env_rng, sc.duration, wind_speed=wind_spec.speed) \
        if sc.waves is not None else None

    model = cache.plant_model(sc.boat)
    plan = cache.plan(sc)
    controller = cache.controller(sc)
    controller.reset()

    dtc = sc.sim.dt_control
    n_steps = int(round(sc.duration / dtc))
    start = np.array([sc.start.x, sc.start.y])
    goal = np.array([sc.goal.x, sc.goal.y])
    # The nominal reference path: the plan rolled out open-loop in the realised wind (or the
    # forecast or the planner's own wind, planner.reference_wind), starting on the tack the
    # boat is on.
    at0 = wind.at(np.array([0.0]))
    w0 = (float(np.ravel(at0.speed)[0]), float(np.ravel(at0.direction_to)[0]))
    tack0 = int(tack_from_heading(np.deg2rad(sc.start.heading_deg), w0[1]))
    ref_wind = _reference_wind(sc, wind, w0)
    nominal = rollout(plan, start, goal, ref_wind, tack=tack0, dt=dtc,
                      t_max=sc.duration + 20 * dtc, rule=sc.planner.rule,
                      switch_motion=sc.planner.switch_motion)
    nominal_window = _reference_window(nominal)
    online = None
    if sc.planner.mode == "online":
        online = OnlinePlanner(plan, goal, dt=dtc, horizon=controller.horizon,
                               rule=sc.planner.rule, switch_motion=sc.planner.switch_motion)

    plant = Plant(model, wind, disturbance=waves, dt=sc.sim.dt,
                  limits=Limits(max_heel_deg=sc.sim.max_heel_deg))
    x = _initial_state(sc, model, w0)
    progress_t = 0.0
    meas = sc.measurement
    n_h = controller.horizon
    families = controller.families
    rec: dict[str, list] = {k: [] for k in (
        "t", "x", "u", "wind", "wind_meas", "ref", "solve_time", "iterations", "success",
        "fallback", "max_slack", "cost", "pred_margin_min", "predicted")}
    status, message, t = Status.COMPLETED, "", 0.0
    wall0 = time.perf_counter()
    for k in range(n_steps):
        t = k * dtc
        w_true = plant.wind_at(t)[0]
        w_meas = w_true + np.array([
            meas.wind_speed_noise * noise_rng.standard_normal(),
            np.deg2rad(meas.wind_direction_noise_deg) * noise_rng.standard_normal()])
        w_meas[0] = max(w_meas[0], 0.0)
        if online is not None:
            ref_win = _reference_window(online.step(t, x[:2], w_meas[0], w_meas[1],
                                                    heading=x[3]))
        elif sc.planner.timing == "progress":
            progress_t = nominal_window.nearest_time(x[:2], progress_t + dtc)
            ref_win = nominal_window.retimed(progress_t - t)
        else:
            ref_win = nominal_window
        forecast = None
        if controller.wants_forecast:
            tf = t + dtc * np.arange(n_h)
            f = wind.forecast(t, tf)
            forecast = np.column_stack([np.ravel(f.speed), np.ravel(f.direction_to)])
        u, info = controller.step(x, t, ref_win, w_meas, forecast)
        rec["t"].append(t)
        rec["x"].append(x.copy())
        rec["u"].append(np.asarray(u, dtype=float)[:2])
        rec["wind"].append(w_true)
        rec["wind_meas"].append(w_meas)
        rec["ref"].append(ref_win.sample([t])[0])
        rec["solve_time"].append(info.solve_time)
        rec["iterations"].append(info.iterations)
        rec["success"].append(info.success)
        rec["fallback"].append(info.fallback)
        rec["max_slack"].append(info.max_slack)
        rec["cost"].append(info.cost)
        pred = np.full((n_h + 1, 2), np.nan)
        if info.predicted is not None:
            p_xy = np.asarray(info.predicted)[: n_h + 1, :2]
            pred[: len(p_xy)] = p_xy
        rec["predicted"].append(pred)
        rec["pred_margin_min"].append(_margin_minima(info.margins, families))
        x_next, st, msg, t_stop = plant.advance(x, u, t, dtc)
        x = x_next
        if progress is not None:
            progress(k + 1, n_steps)
        if st is not None:
            status, message, t = st, msg, t_stop
            break
        t = (k + 1) * dtc
        if sc.sim.stop_at_goal and np.hypot(*(x[:2] - goal)) <= sc.goal.radius:
            status, message = Status.ARRIVED, "reached the goal radius"
            break
    wall = time.perf_counter() - wall0
    return RunResult.from_records(
        scenario=sc, seed=seed, records=rec, x_final=x, t_final=t, status=status.value,
        message=message, nominal=nominal, model=model, wall_time=wall,
        controller_name=sc.controller.kind, pred_margins=np.array(rec["pred_margin_min"]))
