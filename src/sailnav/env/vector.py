"""``YachtVectorEnv``: N boats of one scenario stepped together in one process.

A :class:`gymnasium.vector.VectorEnv` whose sub-environment ``i`` is the episode
:class:`~sailnav.env.yacht_env.YachtEnv` would sail with the same seed and actions: the
same observation and action spaces, reward, termination, truncation, info keys and
autoreset semantics as ``SyncVectorEnv`` of ``YachtEnv`` (``tests/test_env_vector.py``
compares them step by step). What changes is how a step is computed:

- the plant's interval (the model's RK4 over the sub-steps) for all boats is one mapped
  CasADi call (:class:`sailnav.env.batch_plant.BatchPlant`), the limits checked for all
  boats at once;
- the reward, the ends of the episodes, the wind measurement and, with perfect sensing
  and the lean info, the observation are computed over the boats at once by compiled loops
  (:mod:`sailnav.env.kernels`); a boat that stops, arrives or leaves the domain is then
  handled on its own.

Each boat keeps a :class:`YachtEnv` for what belongs to its episode (the seed, the
realised wind and waves, the legs and their plans, the sensors, the measurement noise);
resets are that environment's own ``reset``. What is not vectorised runs per boat with the
environment's own code: realistic sensing, the reference and the expert's info
(``observe_reference``, ``expert_info``), the margin shaping, a mission's arrival at a
waypoint (re-planning), a limit violation, and the plant when it is drawn at random per
episode (no two boats share a model then). See ``docs/env.md``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from sailnav.env.batch_plant import BatchPlant
from sailnav.env.kernels import action_inputs, perfect_observation, step_progress
from sailnav.env.yacht_env import ENV_SOURCE, YachtEnv, resolve_scenario
from sailnav.errors import ConfigError
from sailnav.sim.simulate import Status

__all__ = ["MAX_ENVS", "YachtVectorEnv", "check_count", "reset_arguments"]

MAX_ENVS = 4096
"""The largest ``num_envs``."""

_RUNNING = "running"
_KERNEL_FLOATS = (np.dtype(np.float32), np.dtype(np.float64))


def _autoreset_mode(mode: object) -> AutoresetMode:
    try:
        return AutoresetMode(mode)
    except ValueError:
        allowed = ", ".join(repr(m.value) for m in AutoresetMode)
        raise ConfigError(f"{ENV_SOURCE}: key 'autoreset_mode': {mode!r}; allowed: {allowed}",
                          source=ENV_SOURCE, key="autoreset_mode") from None


def check_count(key: str, value: object, hi: int, hi_text: str) -> int:
    """``value`` as an int in ``[1, hi]``, else a :class:`ConfigError` naming ``key``."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) \
            or not 1 <= int(value) <= hi:
        raise ConfigError(f"{ENV_SOURCE}: key {key!r}: {value!r}; allowed: an integer from "
                          f"1 to {hi_text}", source=ENV_SOURCE, key=key)
    return int(value)


def reset_arguments(n: int, seed: int | list[int | None] | None,
                    options: dict[str, Any] | None
                    ) -> tuple[list[int | None], np.ndarray | None, dict[str, Any]]:
    """The per-boat seeds, the reset mask (``None``: every boat) and the other options.

    ``seed``: ``None`` (each boat draws its own), an int ``s`` (boat ``i`` sails ``s + i``)
    or one seed (or ``None``) per boat; ``options["reset_mask"]``: a boolean array of shape
    ``(n,)`` with at least one True (Gymnasium's vector reset of some boats).
    """
    if seed is None:
        seeds: list[int | None] = [None] * n
    elif isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
        seeds = [int(seed) + i for i in range(n)]
    else:
        seeds = list(seed)  # type: ignore[arg-type]
        if len(seeds) != n:
            raise ValueError(f"{len(seeds)} seeds for num_envs={n}; give one per boat")
    options = dict(options or {})
    mask = options.pop("reset_mask", None)
    if mask is not None and not (isinstance(mask, np.ndarray) and mask.dtype == np.bool_
                                 and mask.shape == (n,) and mask.any()):
        raise ValueError(f"options['reset_mask'] must be a boolean array of shape ({n},) "
                         "with at least one True")
    return seeds, mask, options


class YachtVectorEnv(VectorEnv):
    """``num_envs`` boats of one scenario, stepped together (see the module docstring).

    Parameters
    ----------
    num_envs
        Number of boats (1 to :data:`MAX_ENVS`).
    scenario
        As :class:`YachtEnv`: a shipped scenario's name, a scenario file or a ``Scenario``.
    autoreset_mode
        Gymnasium's autoreset mode: ``"NextStep"`` (default, as ``SyncVectorEnv``),
        ``"SameStep"`` (``info["final_obs"]``, ``info["final_info"]``) or ``"Disabled"``
        (reset ended boats with ``reset(options={"reset_mask": mask})``).
    **settings
        :class:`~sailnav.env.yacht_env.EnvSettings`, the same for every boat. Unlike the
        single environment, ``expert_info`` defaults to ``False`` here (the lean info,
        which keeps the observation vectorised; see ``docs/env.md``).

    Attributes
    ----------
    envs
        Boat ``i``'s :class:`YachtEnv` (its seed, legs, sensors, measurement noise); the
        vector steps it, stepping it directly would desynchronise the two.

    Raises
    ------
    sailnav.errors.ConfigError
        On a bad ``num_envs``, ``autoreset_mode`` or setting, naming the key.
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(self, num_envs: int = 1, scenario: Any = "tacking_deterministic", *,
                 autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP,
                 **settings: Any):
        check_count("num_envs", num_envs, MAX_ENVS, str(MAX_ENVS))
        if settings.get("render_mode") is not None:
            raise ConfigError(f"{ENV_SOURCE}: key 'render_mode': the vector environment does "
                              "not render; render a single environment", source=ENV_SOURCE,
                              key="render_mode")
        settings.pop("render_mode", None)
        settings.setdefault("expert_info", False)
        self.autoreset_mode = _autoreset_mode(autoreset_mode)
        self.metadata = {**type(self).metadata, "autoreset_mode": self.autoreset_mode}
        sc = resolve_scenario(scenario)
        self.num_envs = n = int(num_envs)
        self.envs = [YachtEnv(sc, **settings) for _ in range(n)]
        first = self.envs[0]
        self.scenario, self.settings = sc, first.settings
        self.dt, self.n_steps = first.dt, first.n_steps
        self.single_observation_space = first.observation_space
        self.single_action_space = first.action_space
        self.observation_space = batch_space(self.single_observation_space, n)
        self.action_space = batch_space(self.single_action_space, n)
        self.observation_names = first.observation_names
        self.render_mode = None
        acts = first.actions
        self._discrete = acts.discrete
        self._levels = acts.levels
        self._u_scale = np.array([acts.delta_r_max, 0.5 * (acts.sheet_max - acts.sheet_min)])
        self._sheet_min = acts.sheet_min
        self._u_offset = np.array([0.0, 1.0])
        self._obs_low, self._obs_high = first._obs_low, first._obs_high
        self._sd = np.array([sc.measurement.wind_speed_noise,
                             np.deg2rad(sc.measurement.wind_direction_noise_deg)])
        self._domain_radius = first.domain_radius
        self._fast_obs = (sc.sensing.is_perfect and not self.settings.observe_reference
                          and not self.settings.expert_info)
        self._batch: BatchPlant | None = None
        self._batchable = not sc.plant.perturb.is_random
        self._x = np.zeros((n, 8))
        self._u = np.zeros((n, 2))
        self._k = np.zeros(n, dtype=np.int64)
        self._dist = np.zeros(n)
        self._goal = np.zeros((n, 2))
        self._radius = np.zeros(n)
        self._seed = np.zeros(n, dtype=np.int64)
        self._leg = np.zeros(n, dtype=np.int64)
        self._status = np.full(n, _RUNNING, dtype=object)
        self._ended = np.ones(n, dtype=bool)
        self._autoreset = np.zeros(n, dtype=bool)
        self._forcing: np.ndarray | None = None
        self._wind0: np.ndarray | None = None
        self._noise: np.ndarray | None = None
        self._obs = np.zeros((n, *self.single_observation_space.shape), dtype=np.float32)
        self._boats = np.arange(n)
        self._no_rows = np.zeros(0, dtype=np.int64)
        self._info_masks = np.ones((5, n), dtype=bool)  # the lean info's five keys
        # (t, seed, leg, distance, status) -> None: where a lean info goes instead of a dict
        self._info_sink: Callable[..., None] | None = None

    # ------------------------------------------------------------------ episodes
    def reset(self, *, seed: int | list[int | None] | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset the boats: every one, or those of ``options["reset_mask"]``.

        ``seed``: ``None`` (each boat draws its run's seed from its own generator), an int
        ``s`` (boat ``i`` sails seed ``s + i``) or one seed (or ``None``) per boat, as
        Gymnasium's vector environments.
        """
        n = self.num_envs
        seeds, mask, options = reset_arguments(n, seed, options)
        rows = np.flatnonzero(np.ones(n, dtype=bool) if mask is None else mask)
        infos: dict[str, Any] = {}
        for i in rows:
            obs, info = self._reset_boat(int(i), seeds[i], options or None)
            self._obs[i] = obs
            infos = self._add_info(infos, info, int(i))
        self._autoreset[rows] = False
        return self._obs.copy(), infos

    def _reset_boat(self, i: int, seed: int | None, options: dict[str, Any] | None
                    ) -> tuple[np.ndarray, dict[str, Any]]:
        env = self.envs[i]
        obs, info = env.reset(seed=seed, options=options)
        plant = env._plant
        if self._forcing is None:
            n, steps = self.num_envs, self.n_steps + 1
            self._forcing = np.zeros((n, steps, plant.forcing.shape[1]))
            self._wind0 = np.zeros((n, steps, 2))
            self._noise = np.zeros((n, steps, 2))
        if self._batchable and self._batch is None:
            self._batch = BatchPlant(plant.model, self.scenario.sim.dt, self.dt, env.limits,
                                     self.num_envs, env._compile)
        elif self._batch is not None and plant.model is not self._batch.model:
            # boats on different models (a plant drawn per episode): one call per boat
            self._batch, self._batchable = None, False
        self._forcing[i] = plant.forcing
        self._wind0[i] = plant.wind0
        if self._fast_obs:
            # the meter's draws of the episode, in the order it would take them step by step
            self._noise[i, 1:] = env._meter.rng.standard_normal((self.n_steps, 2))
        self._x[i] = env._x
        self._u[i] = 0.0
        self._k[i] = 0
        self._dist[i] = env._dist
        self._seed[i] = env._seed
        self._status[i] = _RUNNING
        self._ended[i] = False
        self._sync_leg(i)
        return obs, info

    def _sync_leg(self, i: int) -> None:
        legs = self.envs[i]._legs
        self._leg[i] = legs.index
        self._goal[i] = legs.goal
        self._radius[i] = legs.goals[legs.index].radius

    # ------------------------------------------------------------------ step
    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                                          dict[str, Any]]:
        """Step every boat with its action (autoreset as ``autoreset_mode``)."""
        if self._forcing is None:
            raise RuntimeError("call reset() before step()")
        n = self.num_envs
        rewards = np.zeros(n)
        terminated = np.zeros(n, dtype=bool)
        truncated = np.zeros(n, dtype=bool)
        reset_rows = np.flatnonzero(self._autoreset) \
            if self.autoreset_mode is AutoresetMode.NEXT_STEP and self._autoreset.any() \
            else self._no_rows
        if self.autoreset_mode is AutoresetMode.DISABLED and self._ended.any():
            raise RuntimeError(f"boats {np.flatnonzero(self._ended).tolist()} have ended: "
                               "reset them (options={'reset_mask': ...}) first")
        if reset_rows.size:
            stepped = np.ones(n, dtype=bool)
            stepped[reset_rows] = False
            rows = np.flatnonzero(stepped)
        else:
            rows = self._boats
        if rows.size:
            self._advance(rows, self._inputs(actions, rows), rewards, terminated, truncated)
        # with a sink (YachtAsyncVectorEnv's shared memory) a lean info is written there,
        # not built as a dict; only a step that resets or reports final infos builds one
        sink = self._info_sink if self._fast_obs and not reset_rows.size else None
        obs, infos = self._observe(rows, info=sink is None)
        for i in reset_rows:
            obs[i], info = self._reset_boat(int(i), None, None)
            infos = self._add_info(infos, info, int(i))
        ended = terminated | truncated
        if self.autoreset_mode is AutoresetMode.SAME_STEP and ended.any():
            if infos is None:
                sink, infos = None, self._lean_info()
            final = np.flatnonzero(ended)
            infos["final_obs"] = np.full(n, None, dtype=object)
            infos["_final_obs"] = ended.copy()
            final_info: dict[str, Any] = {}
            for i in final:
                infos["final_obs"][i] = obs[i].copy()
                final_info = self._add_info(final_info, self._info_row(infos, i), int(i))
                obs[i], info = self._reset_boat(int(i), None, None)
                infos = self._add_info(infos, info, int(i))
            infos["final_info"] = final_info
            infos["_final_info"] = ended.copy()
        elif self.autoreset_mode is AutoresetMode.NEXT_STEP:
            self._autoreset = ended
        self._obs = obs
        if sink is not None:
            sink(self._k * self.dt, self._seed, self._leg, self._dist, self._status)
        return obs.copy(), rewards, terminated, truncated, infos

    def _inputs(self, actions: Any, rows: np.ndarray) -> np.ndarray:
        """The boats' inputs ``[delta_r, delta_s_bar]`` (rad), as ``ActionMap`` maps one."""
        n = self.num_envs
        if self._discrete:
            a = self._levels[np.asarray(actions).astype(np.int64).reshape(n)]
        else:
            a = np.asarray(actions).reshape(n, 2)
            if a.dtype not in _KERNEL_FLOATS:
                a = a.astype(float)
        if rows.size != n:
            a = a[rows]
        # rudder a0 delta_r_max; sheet lo + (a1 + 1) (hi - lo) / 2, as ActionMap.to_inputs
        u = np.empty((rows.size, 2))
        action_inputs(a, self._u_scale, self._u_offset, self._sheet_min, u)
        return u

    def _advance(self, rows: np.ndarray, u: np.ndarray, rewards: np.ndarray,
                 terminated: np.ndarray, truncated: np.ndarray) -> None:
        """One control interval of the boats ``rows``: plant, reward, ends.

        The distance, the base reward and the truncation come from one compiled loop
        (:func:`~sailnav.env.kernels.step_progress`); a step in which no boat violated a
        limit, came within its goal's radius or left the domain ends there.
        """
        w = self.settings.reward
        sel = slice(None) if rows.size == self.num_envs else rows
        k = self._k[sel]
        goal = self._goal[sel]
        if self._batch is not None:
            x, stops = self._batch_advance(rows, u, k)
        else:
            x, stops = np.empty((rows.size, 8)), []
            for j, i in enumerate(rows):
                x[j], status, msg, t_stop = self.envs[i]._plant.advance(self._x[i], u[j],
                                                                        int(k[j]))
                if status is not None:
                    stops.append((j, status, msg, t_stop))
        # distance to the goal of the leg sailed at the start of the step
        dist, r = np.empty(rows.size), np.empty(rows.size)
        trunc = np.empty(rows.size, dtype=bool)
        special = step_progress(x, goal, self._dist[sel], self._radius[sel],
                                self._domain_radius, k, self.n_steps, w.progress,
                                w.time * self.dt, dist, r, trunc)
        self._x[sel], self._u[sel] = x, u
        k = k + 1
        self._k[sel] = k
        term = np.zeros(rows.size, dtype=bool)
        if stops or special or w.margin > 0:
            self._ends(rows, sel, x, u, k, stops, dist, r, term, trunc)
        if trunc.any():
            self._status[rows[trunc]] = Status.COMPLETED.value
        self._ended[sel] = term | trunc
        self._dist[sel] = dist
        rewards[sel], terminated[sel], truncated[sel] = r, term, trunc

    def _ends(self, rows: np.ndarray, sel: slice | np.ndarray, x: np.ndarray, u: np.ndarray,
              k: np.ndarray, stops: list[tuple[int, Status, str, float]], dist: np.ndarray,
              r: np.ndarray, term: np.ndarray, trunc: np.ndarray) -> None:
        """A step's limits, arrivals, departures and shaping.

        Updates ``dist``, ``r``, ``term`` and ``trunc`` in place.
        """
        w = self.settings.reward
        for j, status, _msg, _t in stops:
            term[j] = True
            self._status[rows[j]] = status.value
            r[j] -= w.capsize if status is Status.CAPSIZED else w.left_domain
        # arrival: only a boat inside its goal's circle can arrive (Legs.arrive decides)
        near = dist <= self._radius[sel]
        if near.any():
            for j in np.flatnonzero(near & ~term):
                i = int(rows[j])
                env = self.envs[i]
                leg = env._legs.index
                arrival = env._legs.arrive(float(k[j]) * self.dt, x[j],
                                           lambda tt, env=env: env._wind(np.atleast_1d(tt))[0])
                if arrival is not None:
                    r[j] += w.arrival
                if arrival in ("stop", "continue"):
                    term[j] = True
                    self._status[i] = Status.ARRIVED.value
                if env._legs.index != leg:  # on to the next leg: its goal from now on
                    self._sync_leg(i)
                    dist[j] = np.hypot(x[j, 0] - self._goal[i, 0], x[j, 1] - self._goal[i, 1])
        left = dist > self._domain_radius
        if left.any():
            left &= ~term
            term |= left
            self._status[rows[left]] = Status.LEFT_DOMAIN.value
            r[left] -= w.left_domain
        if w.margin > 0:
            for j, i in enumerate(rows):
                env = self.envs[i]
                r[j] += w.margin * env._shaping(x[j], u[j], self._wind0[i, k[j]])
        trunc &= ~term

    def _batch_advance(self, rows: np.ndarray, u: np.ndarray, k: np.ndarray
                       ) -> tuple[np.ndarray, list[tuple[int, Status, str, float]]]:
        """The mapped plant over every boat; the rows' results."""
        assert self._batch is not None and self._forcing is not None
        n = self.num_envs
        if rows.size == n:
            all_u, all_k = u, k
        else:
            all_u, all_k = self._u.copy(), self._k.copy()
            all_u[rows], all_k[rows] = u, k
        x, stops = self._batch.advance(self._x, all_u, self._forcing, all_k, self.n_steps)
        if rows.size == n:
            return x, stops
        where = {int(i): j for j, i in enumerate(rows)}
        return x[rows], [(where[i], *rest) for i, *rest in stops if i in where]

    # ------------------------------------------------------------------ observation
    def _observe(self, rows: np.ndarray, info: bool = True
                 ) -> tuple[np.ndarray, dict[str, Any] | None]:
        """Observations and infos of every boat; the rows stepped are observed anew.

        ``info=False`` (perfect sensing only) skips the lean info and returns ``None``.
        """
        n = self.num_envs
        if self._fast_obs:
            assert self._wind0 is not None and self._noise is not None
            if rows.size == n:
                obs = np.empty((n, 12), dtype=np.float32)
                target = obs
            else:
                obs = self._obs.copy()
                target = np.empty((rows.size, 12), dtype=np.float32)
            perfect_observation(rows, self._goal, self._x, self._k, self._wind0, self._noise,
                                self._sd, self._obs_low, self._obs_high, target)
            if target is not obs:
                obs[rows] = target
            return obs, self._lean_info() if info else None
        obs = self._obs.copy()
        infos: dict[str, Any] = {}
        for i in rows:
            self._sync_boat(int(i))
            obs[i], info = self.envs[i]._observe()
            infos = self._add_info(infos, info, int(i))
        return obs, infos

    def _lean_info(self) -> dict[str, Any]:
        """The lean info of every boat (``docs/env.md``), each key with its mask."""
        infos = {"t": self._k * self.dt, "seed": self._seed.copy(), "leg": self._leg.copy(),
                 "distance": self._dist.copy(), "status": self._status.copy()}
        masks = self._info_masks.copy()  # one allocation, a row per key
        for j, key in enumerate(list(infos)):
            infos["_" + key] = masks[j]
        return infos

    def _sync_boat(self, i: int) -> None:
        """Hand the vector's state of boat ``i`` to its environment (for its own code)."""
        env = self.envs[i]
        env._x, env._u = self._x[i].copy(), self._u[i].copy()
        env._k = int(self._k[i])
        env._dist = float(self._dist[i])
        env._status = str(self._status[i])
        env._done = bool(self._ended[i])

    @staticmethod
    def _info_row(infos: dict[str, Any], i: int) -> dict[str, Any]:
        return {key: value[i] for key, value in infos.items()
                if not key.startswith("_") and key not in ("final_obs", "final_info")}

    # ------------------------------------------------------------------ misc
    @property
    def states(self) -> np.ndarray:
        """The boats' true states ``[x, y, phi, psi, u, v, p, r]``, (num_envs, 8), a copy."""
        return self._x.copy()

    def close_extras(self, **kwargs: Any) -> None:
        """Close the boats' environments."""
        for env in self.envs:
            env.close()
