"""One closed-loop run: environment, reference, measurement, controller, plant, recorder.

:func:`run` is a pure function of ``(scenario, seed)``: every random number comes from
generators spawned from ``numpy.random.SeedSequence(seed)``: the environment (wind, then
waves), the measurement noise, the plant's perturbation factors and the sensors' noise, in
that order; the same
pair gives bit-identical results, and paired controllers (same seed) meet the same wind and
the same boat. Expensive, deterministic
pieces (the model, its polar, the planner's value function, the NMPC solver) are built once
per process and reused across runs (:mod:`sailnav.study.cache`).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from types import SimpleNamespace
from typing import Any

import numpy as np

from sailnav.control.base import ReferenceWindow
from sailnav.errors import ConfigError
from sailnav.loop.environment import Environment, reference_wind
from sailnav.loop.measurement import WindMeter
from sailnav.loop.recorder import Recorder
from sailnav.loop.references import (
    OnlineReference,
    ReferenceProvider,
    RolloutReference,
    nominal_reference,
    online_planner,
)
from sailnav.model.vpp import steady_sailing_state
from sailnav.planner import tack_from_heading
from sailnav.sensing import Sensors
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


class Legs:
    """The goals of a run in order, and the reference of the leg being sailed.

    A leg's reference is planned when the leg starts: for the first leg from the scenario's
    start at t = 0, for a mission's next leg from the boat at the sample it arrived at the
    previous waypoint, on the tack the boat is on. Each leg's nominal path (the plan rolled
    out open-loop in the wind ``planner.reference_wind`` names) is kept, up to the start of
    the next leg: together they are the path RMSE is measured against.

    With ``planner.at_end = "replan"`` (or ``"go_around"``) a rolled-out reference that
    runs out before the leg is arrived (its last time inside the controller's horizon) is
    planned again from the boat, as a leg is (:meth:`reference`); that path joins the
    nominal path from then on.
    """

    def __init__(self, sc: Scenario, env: Environment, horizon: int):
        self.sc, self.env, self.horizon = sc, env, horizon
        self.goals = sc.legs
        self.index = 0
        self.arrival_times = [float("nan")] * len(self.goals)
        self._nominal: list[object] = []
        self._starts: list[float] = []
        self.replans: list[dict[str, Any]] = []
        self._last_replan = -np.inf
        self._last_distance = np.inf
        self._leg_replans = 0
        start = np.array([sc.start.x, sc.start.y])
        self.provider = self._plan(start, np.deg2rad(sc.start.heading_deg), 0.0, env.w0)

    @property
    def goal(self) -> np.ndarray:
        """The NED position of the current leg's goal."""
        g = self.goals[self.index]
        return np.array([g.x, g.y])

    def _plan(self, position: np.ndarray, heading: float, t0: float,
              wind: Any, replan: bool = False) -> ReferenceProvider:
        """The current leg's reference from the boat at ``t0``.

        ``position``: its first two entries are used (copied); ``heading`` gives the tack;
        ``wind``: the ``(speed, direction)`` at ``t0``; ``replan``: a run-out replan, read
        with ``planner.replan_timing`` (when given) instead of ``planner.timing``.
        """
        sc, dtc = self.sc, self.sc.sim.dt_control
        position = np.array(position[:2], dtype=float)
        w0 = (float(wind[0]), float(wind[1]))
        plan = cache.leg_plan(sc, self.index)
        tack = int(tack_from_heading(heading, w0[1]))
        nominal = nominal_reference(plan, position, self.goal,
                                    reference_wind(sc, self.env.wind, w0, t0),
                                    deadline=sc.planner.deadline, tack=tack, t0=t0, dt=dtc,
                                    t_max=sc.duration - t0 + 20 * dtc, rule=sc.planner.rule,
                                    switch_motion=sc.planner.switch_motion)
        self._nominal.append(nominal)
        self._starts.append(t0)
        if sc.planner.mode == "online":
            online = online_planner(plan, self.goal, deadline=sc.planner.deadline, dt=dtc,
                                    horizon=self.horizon, rule=sc.planner.rule,
                                    switch_motion=sc.planner.switch_motion)
            if self.index > 0:
                online.reset(tack)
            return OnlineReference(online)
        timing = sc.planner.timing
        if replan and sc.planner.replan_timing is not None:
            timing = sc.planner.replan_timing
        return RolloutReference(nominal, timing, dtc)

    def reference(self, t: float, position: np.ndarray, heading: float,
                  wind: np.ndarray) -> ReferenceWindow:
        """The reference to track from ``t``, from the (estimated) position and heading.

        Re-plans first (``planner.at_end`` ``"replan"`` or ``"go_around"``) when the current
        leg's reference ends within the controller's horizon, the leg is not arrived, the
        last replan is at least ``planner.replan_interval`` seconds old and the boat is
        within ``planner.replan_within`` of the goal (with ``replan_within_scope = "first"``
        only for the leg's first replan); with ``"go_around"`` only once the boat no longer
        closes on the goal (its distance grew since the last step: it missed the disc).
        ``wind`` (the measured speed and direction) is the new plan's wind at ``t``.
        """
        ref = self.provider.at(t, position, heading, wind)
        p = self.sc.planner
        if p.at_end == "hold" or np.isfinite(self.arrival_times[self.index]):
            return ref
        distance = float(np.hypot(*(np.asarray(position)[:2] - self.goal)))
        closing = distance < self._last_distance
        self._last_distance = distance
        lead = self.horizon * self.sc.sim.dt_control
        if ref.t[-1] > t + lead or t - self._last_replan < p.replan_interval - 1e-9:
            return ref
        gated = p.replan_within_scope == "every" or self._leg_replans == 0
        if gated and p.replan_within is not None and distance > p.replan_within:
            return ref
        if p.at_end == "go_around" and closing:
            return ref
        self._last_replan = t
        self._leg_replans += 1
        self.provider = self._plan(position, float(heading), t, wind, replan=True)
        self.replans.append({"t": float(t), "kind": "replan",
                             "detail": f"leg {self.index}: reference ran out"})
        return self.provider.at(t, position, heading, wind)

    def arrive(self, t: float, x: np.ndarray,
               wind_at: Callable[[float], np.ndarray]) -> str | None:
        """Record an arrival at ``t`` if ``x`` is inside the current goal; the action taken.

        Returns ``None`` (not inside, or already arrived and continuing), ``"stop"``,
        ``"continue"`` or ``"next"`` (the reference of the next leg is then planned, in the
        wind ``wind_at(t)``).
        """
        g = self.goals[self.index]
        if np.isfinite(self.arrival_times[self.index]) or np.hypot(*(x[:2] - self.goal)) \
                > g.radius:
            return None
        self.arrival_times[self.index] = t
        if g.on_arrival == "next":
            self.index += 1
            self._last_distance = np.inf
            self._leg_replans = 0
            self.provider = self._plan(x, float(x[3]), t, wind_at(t))
        return g.on_arrival

    def nominal(self) -> SimpleNamespace:
        """The legs' nominal paths joined: each up to the start of the next."""
        cols = {k: [] for k in ("t", "x", "y", "psi", "speed")}
        for i, ref in enumerate(self._nominal):
            t_end = self._starts[i + 1] if i + 1 < len(self._starts) else np.inf
            keep = np.asarray(ref.t) < t_end
            for k in cols:
                cols[k].append(np.asarray(getattr(ref, k))[keep])
        return SimpleNamespace(**{k: np.concatenate(v) for k, v in cols.items()})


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
    env_rng, noise_rng, plant_rng, sensor_rng = (
        np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(4))
    env = Environment.realise(sc, env_rng)
    model, plant_info = cache.plant(sc, plant_rng)
    nominal = cache.nominal_model(sc)
    controller = cache.controller(sc)
    sensors = Sensors(sc.sensing, model, sensor_rng, sc.sim.dt_control,
                      estimator_model=nominal if nominal is not model else None)
    controller.reset()
    legs = Legs(sc, env, controller.horizon)
    meter = WindMeter(sc.measurement.wind_speed_noise,
                      np.deg2rad(sc.measurement.wind_direction_noise_deg), noise_rng)
    plant = Plant(model, env.wind, disturbance=env.waves, dt=sc.sim.dt,
                  limits=Limits(max_heel_deg=sc.sim.max_heel_deg))

    dtc = sc.sim.dt_control
    n_steps = int(round(sc.duration / dtc))
    n_h = controller.horizon
    rec = Recorder(n_steps, n_h, controller.families)
    x = initial_state(sc, model, env.w0)
    u = np.zeros(2)
    status, message, t = Status.COMPLETED, "", 0.0
    wall0 = time.perf_counter()
    for k in range(n_steps):
        t = k * dtc
        step0 = time.perf_counter()
        w_true = plant.wind_at(t)[0]
        obs = sensors.observe(t, x, u, w_true)
        x_est = obs.x_est
        w_meas = meter.measure(obs.wind_est)
        ref = legs.reference(t, x_est[:2], x_est[3], w_meas)
        forecast = None
        if controller.wants_forecast:
            f = env.wind.forecast(t, t + dtc * np.arange(n_h))
            forecast = np.column_stack([np.ravel(f.speed), np.ravel(f.direction_to)])
        cpu0 = time.thread_time()
        u, info = controller.step(x_est, t, ref, w_meas, forecast)
        cpu = time.thread_time() - cpu0
        u = np.asarray(u, dtype=float)
        rec.add(t, x, u, w_true, w_meas, ref.sample([t])[0], info,
                step_time=time.perf_counter() - step0, leg=legs.index, x_est=x_est,
                cpu_time=cpu)
        x, st, msg, t_stop = plant.advance(x, u, t, dtc)
        if progress is not None:
            progress(k + 1, n_steps)
        if st is not None:
            status, message, t = st, msg, t_stop
            break
        t = (k + 1) * dtc
        action = legs.arrive(t, x, lambda tt: plant.wind_at(tt)[0])
        if action == "stop":
            status, message = Status.ARRIVED, "reached the goal radius"
            break
    wall = time.perf_counter() - wall0
    records = rec.records()
    records["decisions"] = records["decisions"] + legs.replans
    return RunResult.from_records(
        scenario=sc, seed=seed, records=records, x_final=x, t_final=t, status=status.value,
        message=message, nominal=legs.nominal(), model=model, wall_time=wall,
        controller_name=sc.controller.kind, pred_margins=records["pred_margin_min"],
        leg_final=legs.index, plant=plant_info)
