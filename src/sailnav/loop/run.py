"""One closed-loop run: environment, reference, measurement, controller, plant, recorder.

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

from sailnav.errors import ConfigError
from sailnav.loop.environment import Environment, reference_wind
from sailnav.loop.measurement import WindMeter
from sailnav.loop.recorder import Recorder
from sailnav.loop.references import (
    OnlineReference,
    ReferenceProvider,
    RolloutReference,
    window_of,
)
from sailnav.model.vpp import steady_sailing_state
from sailnav.planner import OnlinePlanner, rollout, tack_from_heading
from sailnav.sim.simulate import Limits, Plant, Status
from sailnav.study import cache
from sailnav.study.result import RunResult
from sailnav.study.scenario import MAX_SEED, Scenario

__all__ = ["check_seed", "initial_state", "run"]


def check_seed(seed: object, source: str = "seed") -> int:
    """``seed`` as an int in ``[0, MAX_SEED]``, else a :class:`ConfigError` naming it."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) \
            or not 0 <= int(seed) <= MAX_SEED:
        raise ConfigError(f"{source}: key 'seed': {seed!r} is not a seed; give an integer "
                          f"from 0 to 2**63 - 1", source=source, key="seed")
    return int(seed)


def initial_state(sc: Scenario, model: object, w0: tuple[float, float]) -> np.ndarray:
    """The start state: upright with the given surge, or steady sailing (``start.steady``)."""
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


def _reference(sc: Scenario, env: Environment, horizon: int
               ) -> tuple[ReferenceProvider, object]:
    """The reference provider and the nominal path (the plan rolled out from the start).

    The nominal path is rolled out open-loop in the wind ``planner.reference_wind`` names,
    starting on the tack the boat is on; it is what path RMSE is measured against.
    """
    plan = cache.plan(sc)
    dtc = sc.sim.dt_control
    start = np.array([sc.start.x, sc.start.y])
    goal = np.array([sc.goal.x, sc.goal.y])
    tack0 = int(tack_from_heading(np.deg2rad(sc.start.heading_deg), env.w0[1]))
    nominal = rollout(plan, start, goal, reference_wind(sc, env.wind, env.w0), tack=tack0,
                      dt=dtc, t_max=sc.duration + 20 * dtc, rule=sc.planner.rule,
                      switch_motion=sc.planner.switch_motion)
    if sc.planner.mode == "online":
        online = OnlinePlanner(plan, goal, dt=dtc, horizon=horizon, rule=sc.planner.rule,
                               switch_motion=sc.planner.switch_motion)
        return OnlineReference(online), nominal
    return RolloutReference(window_of(nominal), sc.planner.timing, dtc), nominal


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
    env_rng, noise_rng = (np.random.default_rng(s)
                          for s in np.random.SeedSequence(seed).spawn(2))
    env = Environment.realise(sc, env_rng)
    model = cache.plant_model(sc.boat)
    controller = cache.controller(sc)
    controller.reset()
    references, nominal = _reference(sc, env, controller.horizon)
    meter = WindMeter(sc.measurement.wind_speed_noise,
                      np.deg2rad(sc.measurement.wind_direction_noise_deg), noise_rng)
    plant = Plant(model, env.wind, disturbance=env.waves, dt=sc.sim.dt,
                  limits=Limits(max_heel_deg=sc.sim.max_heel_deg))

    dtc = sc.sim.dt_control
    n_steps = int(round(sc.duration / dtc))
    n_h = controller.horizon
    goal = np.array([sc.goal.x, sc.goal.y])
    rec = Recorder(n_steps, n_h, controller.families)
    x = initial_state(sc, model, env.w0)
    status, message, t = Status.COMPLETED, "", 0.0
    wall0 = time.perf_counter()
    for k in range(n_steps):
        t = k * dtc
        step0 = time.perf_counter()
        w_true = plant.wind_at(t)[0]
        w_meas = meter.measure(w_true)
        ref = references.at(t, x[:2], x[3], w_meas)
        forecast = None
        if controller.wants_forecast:
            f = env.wind.forecast(t, t + dtc * np.arange(n_h))
            forecast = np.column_stack([np.ravel(f.speed), np.ravel(f.direction_to)])
        u, info = controller.step(x, t, ref, w_meas, forecast)
        rec.add(t, x, u, w_true, w_meas, ref.sample([t])[0], info,
                step_time=time.perf_counter() - step0)
        x, st, msg, t_stop = plant.advance(x, u, t, dtc)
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
    records = rec.records()
    return RunResult.from_records(
        scenario=sc, seed=seed, records=records, x_final=x, t_final=t, status=status.value,
        message=message, nominal=nominal, model=model, wall_time=wall,
        controller_name=sc.controller.kind, pred_margins=records["pred_margin_min"])
