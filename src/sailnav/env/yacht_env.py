"""``sailnav/Yacht-v0``: one closed-loop run of a scenario, with the agent as the controller.

An episode is the run :func:`sailnav.loop.run` would make of ``(scenario, seed)`` with the
controller replaced by the agent: the same environment (wind, then waves), the same plant
(perturbed from the plant generator), the same sensing and wind measurement, the same
reference (the planner's plan, re-planned at each waypoint of a mission), all drawn from
``numpy.random.SeedSequence(seed).spawn(4)`` in the loop's order. ``reset(seed=s)`` is the
run with seed ``s``; a reset without a seed draws the run's seed from the environment's
``np_random`` (so a seeded first reset makes the whole sequence of episodes reproducible).
See ``docs/env.md``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any, Literal

import gymnasium as gym
import numpy as np
from pydantic import Field

from sailnav.env.plant import StepPlant
from sailnav.env.reward import MarginShaping, RewardSpec
from sailnav.env.spaces import ActionMap, observation_space
from sailnav.errors import ConfigError, validate_mapping
from sailnav.loop.environment import Environment
from sailnav.loop.measurement import WindMeter
from sailnav.loop.run import Legs, check_seed, initial_state
from sailnav.schema import Strict, bounded
from sailnav.sensing import Sensors
from sailnav.sim.simulate import Limits, Status, wind_sampler
from sailnav.study import cache
from sailnav.study.scenario import MAX_SEED, Scenario, load_scenario

__all__ = ["ENV_SOURCE", "EnvSettings", "YachtEnv", "resolve_scenario"]

ENV_SOURCE = "sailnav/Yacht-v0"
"""The name bad keyword arguments of the environment are reported under."""


class EnvSettings(Strict):
    """The environment's keyword arguments besides ``scenario`` and ``render_mode``.

    Parameters
    ----------
    action
        ``"continuous"`` (``Box(-1, 1, (2,))``) or ``"discrete"`` (a grid of levels).
    rudder_levels, sheet_levels
        Levels of the discrete grid (2 to 41 each).
    observe_reference
        Append the reference at the current time to the observation.
    reward
        The reward's weights (:class:`sailnav.env.reward.RewardSpec`).
    domain_radius
        The episode ends (``left_domain``) when the boat is farther than this (m) from the
        current leg's goal; default the scenario's ``planner.r_max`` (the plan's extent).
    reference_steps
        Reference samples (at ``sim.dt_control`` spacing, from the current time) put in
        ``info["reference"]``; default enough for the scenario's NMPC horizon and its sign
        look-ahead.
    expert_info
        Put what the NMPC expert reads (the estimate, the measured wind, the reference and
        the forecast) in ``info``; ``false`` keeps ``info`` to the clock, the seed, the leg,
        the distance and the status (less to copy between processes in a vector env).
    compile_plant
        Compile the plant's interval function to C (cached on disk); ``false``: the CasADi
        virtual machine. A plant drawn at random per episode is never compiled.
    """

    action: Literal["continuous", "discrete"] = "continuous"
    rudder_levels: Annotated[int, Field(ge=2, le=41)] = 5
    sheet_levels: Annotated[int, Field(ge=2, le=41)] = 5
    observe_reference: bool = False
    reward: RewardSpec = RewardSpec()
    domain_radius: bounded(0.0, 1.0e5, lo_open=True) | None = None
    reference_steps: Annotated[int, Field(ge=2, le=10000)] | None = None
    expert_info: bool = True
    compile_plant: bool = True


def resolve_scenario(scenario: str | Path | Scenario) -> Scenario:
    """A :class:`Scenario`, a shipped scenario's name or a scenario file, as a scenario.

    Raises
    ------
    sailnav.errors.ConfigError
        Naming the key ``scenario`` when no such file or shipped scenario exists.
    """
    if isinstance(scenario, Scenario):
        return scenario
    if not isinstance(scenario, (str, Path)) or not str(scenario):
        raise ConfigError(f"{ENV_SOURCE}: key 'scenario': {scenario!r} is not a scenario; give "
                          "a shipped scenario's name, a scenario file or a Scenario",
                          source=ENV_SOURCE, key="scenario")
    from sailnav.study.commands import scenario_path

    path = scenario_path(str(scenario))
    if not path.is_file():
        raise ConfigError(f"{ENV_SOURCE}: key 'scenario': {scenario!r} is neither a scenario "
                          "file nor a shipped scenario (see scenarios/*.toml)",
                          source=ENV_SOURCE, key="scenario")
    return load_scenario(path)


def _reference_steps(sc: Scenario) -> int:
    st = sc.controller.nmpc_settings() if sc.controller.kind != "los" else sc.controller.nmpc
    lookahead = st.constraints.sign_lookahead if st.constraints is not None else 0.0
    return st.horizon + 2 + math.ceil(lookahead / sc.sim.dt_control - 1e-9)


def _check_domain(sc: Scenario, radius: float) -> None:
    """Refuse a domain that a leg starts outside of (the episode would end at once)."""
    a = (sc.start.x, sc.start.y)
    for i, g in enumerate(sc.legs):
        d = math.hypot(g.x - a[0], g.y - a[1])
        if d >= radius:
            raise ConfigError(f"{ENV_SOURCE}: key 'domain_radius': {radius:g} m; it must exceed "
                              f"the length of every leg (leg {i}: {d:.1f} m)",
                              source=ENV_SOURCE, key="domain_radius")
        a = (g.x, g.y)


def _switching(ref: Any, times: np.ndarray, pad: float) -> np.ndarray:
    """The reference's planned-switch flags near ``times`` (none: all false)."""
    flags = getattr(ref, "switching", None)
    if flags is None or not flags.any():
        return np.zeros(len(times), dtype=bool)
    ts = ref.t[flags]
    lo, hi = np.searchsorted(ts, [times[0] - pad, times[-1] + pad])
    if lo == hi:
        return np.zeros(len(times), dtype=bool)
    return np.asarray(ref.switching_near(times, pad), dtype=bool)


class YachtEnv(gym.Env):
    """The validated yacht in a scenario's wind and waves, steered by the agent.

    Parameters
    ----------
    scenario
        A shipped scenario's name (``"tacking_deterministic"``), a scenario file or a
        :class:`~sailnav.study.scenario.Scenario` (missions included).
    render_mode
        ``None`` or ``"rgb_array"`` (the run's plan view, drawn by
        :func:`sailnav.viz.run_plots.trajectory_axes`).
    **settings
        :class:`EnvSettings`.

    Raises
    ------
    sailnav.errors.ConfigError
        On an unknown keyword, a value out of range or an unknown scenario, naming
        ``sailnav/Yacht-v0`` and the key, before anything is built.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 5}

    def __init__(self, scenario: str | Path | Scenario = "tacking_deterministic",
                 render_mode: str | None = None, **settings: Any):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ConfigError(f"{ENV_SOURCE}: key 'render_mode': {render_mode!r}; allowed: "
                              "None or 'rgb_array'", source=ENV_SOURCE, key="render_mode")
        self.settings = validate_mapping(EnvSettings, settings, ENV_SOURCE)
        self.scenario = sc = resolve_scenario(scenario)
        self.render_mode = render_mode
        self.dt = sc.sim.dt_control
        self.n_steps = int(round(sc.duration / self.dt))
        nm = sc.controller.nmpc
        s = self.settings
        self.actions = ActionMap(nm.delta_r_max, nm.delta_s_bar_min, nm.delta_s_bar_max,
                                 discrete=s.action == "discrete",
                                 rudder_levels=s.rudder_levels, sheet_levels=s.sheet_levels)
        self.action_space = self.actions.space
        self.observation_space, self.observation_names = observation_space(s.observe_reference)
        self._obs_low = self.observation_space.low.astype(float)
        self._obs_high = self.observation_space.high.astype(float)
        self.limits = Limits(max_heel_deg=sc.sim.max_heel_deg)
        self.domain_radius = s.domain_radius or sc.planner.r_max
        _check_domain(sc, self.domain_radius)
        self.reference_steps = s.reference_steps or _reference_steps(sc)
        self._ref_offsets = self.dt * np.arange(self.reference_steps)
        self._horizon = nm.horizon
        self._forecast = sc.controller.kind != "los" and nm.wind == "forecast"
        self.nominal = cache.nominal_model(sc)
        self._compile = s.compile_plant and not sc.plant.perturb.is_random
        self._perfect = sc.sensing.is_perfect
        # the reference is read only by the observation's reference entries and the info
        self._wants_reference = s.observe_reference or s.expert_info
        self._shaping = (MarginShaping(self.nominal, s.reward.margin_families)
                         if s.reward.margin > 0 else None)
        self._plant: StepPlant | None = None
        self._k = 0
        self._done = True
        self._figure: Any = None
        self._track: list[tuple[float, float, float]] = []

    # ------------------------------------------------------------------ episode
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start the run of ``seed`` (see the module docstring); ``options`` is unused."""
        if seed is not None:
            check_seed(seed, ENV_SOURCE)
        super().reset(seed=seed)
        sc = self.scenario
        run_seed = int(seed) if seed is not None else int(
            self.np_random.integers(0, MAX_SEED, endpoint=True))
        env_rng, noise_rng, plant_rng, sensor_rng = (
            np.random.default_rng(s) for s in np.random.SeedSequence(run_seed).spawn(4))
        env = Environment.realise(sc, env_rng)
        model, plant_info = cache.plant(sc, plant_rng)
        if self._plant is None or self._plant.model is not model:
            self._plant = StepPlant(model, sc.sim.dt, self.dt, self.limits, self._compile)
        self._plant.bind(env.wind, env.waves, self.n_steps + 1)
        self._wind = wind_sampler(env.wind)
        self._environment = env
        # perfect sensing hands over the truth: no instruments to build (none draws noise)
        self._sensors = None if self._perfect else Sensors(
            sc.sensing, model, sensor_rng, self.dt,
            estimator_model=self.nominal if self.nominal is not model else None)
        self._legs = Legs(sc, env, self._horizon)
        self._meter = WindMeter(sc.measurement.wind_speed_noise,
                                np.deg2rad(sc.measurement.wind_direction_noise_deg), noise_rng)
        self._x = initial_state(sc, model, env.w0)
        self._u = np.zeros(2)
        self._k = 0
        self._done = False
        self._seed = run_seed
        self._plant_info = plant_info
        self._status = "running"
        self._dist = self._distance()
        self._track = [(0.0, float(self._x[0]), float(self._x[1]))]
        return self._observe()

    def step(self, action: object) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Hold the action's inputs for one control interval; see ``docs/env.md``."""
        if self._done:
            raise RuntimeError("the episode has ended: call reset() first")
        w = self.settings.reward
        u = self.actions.to_inputs(self.actions.normalised(action))
        goal = self._legs.goal
        x, status, _msg, _t_stop = self._plant.advance(self._x, u, self._k)
        self._x, self._u = x, u
        self._k += 1
        t = self._k * self.dt
        reward = w.progress * (self._dist - math.hypot(x[0] - goal[0], x[1] - goal[1])) \
            - w.time * self.dt
        terminated = False
        if status is not None:
            terminated = True
            self._status = status.value
            reward -= w.capsize if status is Status.CAPSIZED else w.left_domain
        else:
            arrival = self._legs.arrive(t, x, lambda tt: self._wind(np.atleast_1d(tt))[0])
            if arrival is not None:
                reward += w.arrival
            if arrival in ("stop", "continue"):
                terminated = True
                self._status = Status.ARRIVED.value
            elif self._distance() > self.domain_radius:
                terminated = True
                self._status = Status.LEFT_DOMAIN.value
                reward -= w.left_domain
        if self._shaping is not None:
            reward += w.margin * self._shaping(x, u, self._plant.wind0[self._k])
        truncated = not terminated and self._k >= self.n_steps
        if terminated or truncated:
            self._done = True
            if truncated:
                self._status = Status.COMPLETED.value
        self._dist = self._distance()
        if self.render_mode is not None:
            self._track.append((t, float(x[0]), float(x[1])))
        obs, info = self._observe()
        return obs, float(reward), terminated, truncated, info

    # ------------------------------------------------------------------ helpers
    def _distance(self) -> float:
        g = self._legs.goal
        return math.hypot(self._x[0] - g[0], self._x[1] - g[1])

    def _observe(self) -> tuple[np.ndarray, dict[str, Any]]:
        """Sense at the current step; the observation and the info (as the loop's step)."""
        k, t = self._k, self._k * self.dt
        w_true = self._plant.wind0[k]
        if self._perfect:
            # perfect sensing hands over copies of the truth and draws nothing
            x_est, wind_est = self._x.copy(), w_true.copy()
        else:
            obs = self._sensors.observe(t, self._x, self._u, w_true)
            x_est, wind_est = obs.x_est, obs.wind_est
        w_meas = self._meter.measure(wind_est)
        full = self.settings.expert_info
        if self._wants_reference:
            ref = self._legs.provider.at(t, x_est[:2], x_est[3], w_meas)
            times = t + self._ref_offsets if full else np.array([t])
            ref_values = ref.sample(times)
        goal = self._legs.goal
        psi, wto = x_est[3], w_meas[1]
        vec = [goal[0] - x_est[0], goal[1] - x_est[1], x_est[2], math.sin(psi), math.cos(psi),
               x_est[4], x_est[5], x_est[6], x_est[7], w_meas[0], math.sin(wto), math.cos(wto)]
        if self.settings.observe_reference:
            r0 = ref_values[0]
            vec += [r0[0] - x_est[0], r0[1] - x_est[1], math.sin(r0[2]), math.cos(r0[2]),
                    r0[3]]
        o = np.clip(np.array(vec), self._obs_low, self._obs_high).astype(np.float32)
        info: dict[str, Any] = {
            "t": t, "seed": self._seed, "leg": self._legs.index, "distance": self._dist,
            "status": self._status}
        if not full:
            return o, info
        info.update(x_est=np.array(x_est, dtype=float), wind_est=np.array(w_meas, dtype=float),
                    reference=ref_values,
                    reference_switching=_switching(ref, times, 0.5 * self.dt))
        if self._forecast:
            f = self._environment.wind.forecast(t, t + self.dt * np.arange(self._horizon))
            info["wind_forecast"] = np.column_stack([np.ravel(f.speed),
                                                     np.ravel(f.direction_to)])
        return o, info

    @property
    def state(self) -> np.ndarray:
        """The plant's true state ``[x, y, phi, psi, u, v, p, r]`` (a copy)."""
        return np.array(self._x, dtype=float)

    @property
    def time(self) -> float:
        """The episode's clock (s)."""
        return self._k * self.dt

    # ------------------------------------------------------------------ render
    def render(self) -> np.ndarray | None:
        """The plan view so far as an RGB array (``render_mode="rgb_array"``), else None."""
        if self.render_mode != "rgb_array" or self._plant is None:
            return None
        from sailnav.env.render import draw

        self._figure, image = draw(self._figure, self.scenario, self._track,
                                   self._legs.nominal(), self._plant.wind0, self.dt,
                                   self._seed)
        return image

    def close(self) -> None:
        """Release the render figure."""
        if self._figure is not None:
            from sailnav.viz._mpl import pyplot

            pyplot().close(self._figure)
            self._figure = None
