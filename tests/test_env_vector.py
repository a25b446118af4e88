"""The vector environments: the single environment's episodes, Gymnasium's vector semantics.

The reference is ``gymnasium.vector.SyncVectorEnv`` of :class:`YachtEnv` (which passes
Gymnasium's ``check_env``): the batched environment must give every boat the same states
(bit for bit: the same compiled plant), observations, rewards, ends, infos and autoresets.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

from gymnasium.vector import AutoresetMode, SyncVectorEnv  # noqa: E402

import sailnav.env  # noqa: E402, F401
from sailnav.env import YachtEnv  # noqa: E402
from sailnav.env.vector import YachtVectorEnv  # noqa: E402
from sailnav.env.vector_async import YachtAsyncVectorEnv  # noqa: E402
from sailnav.errors import ConfigError  # noqa: E402
from sailnav.study.commands import scenario_path  # noqa: E402
from sailnav.study.scenario import load_scenario  # noqa: E402

LEAN_KEYS = {"t", "seed", "leg", "distance", "status"}


@pytest.fixture(scope="module")
def short():
    """The tacking case cut to 8 s (40 steps): random actions end episodes often."""
    return load_scenario(scenario_path("tacking_deterministic")).with_changes(duration=8.0)


@pytest.fixture(scope="module")
def reach(short):
    """A beam reach: wind from the East, the boat heads North to a goal 12 m ahead."""
    return short.with_changes(
        name="reach", duration=20.0, wind={"kind": "constant", "speed": 4.0, "from_deg": 90.0},
        start={"x": 0.0, "y": 0.0, "heading_deg": 0.0, "speed": 2.3},
        goal={"x": 12.0, "y": 0.0, "radius": 3.0, "on_arrival": "stop"})


def _same_info(a: dict, b: dict) -> None:
    assert set(a) == set(b)
    for key in a:
        if isinstance(a[key], dict):
            _same_info(a[key], b[key])
        elif key == "final_obs":
            for x, y in zip(a[key], b[key], strict=True):
                assert (x is None) == (y is None)
                if x is not None:
                    np.testing.assert_allclose(x, y, rtol=1e-6, atol=1e-6)
        elif a[key].dtype == object:
            assert list(a[key]) == list(b[key]), key
        else:
            np.testing.assert_allclose(a[key], b[key], rtol=1e-12, atol=1e-12, err_msg=key)


def _compare(vec, sync, actions, seed):
    """Step both with the same actions; states equal bit for bit, the rest to rounding."""
    o1, i1 = vec.reset(seed=seed)
    o2, i2 = sync.reset(seed=seed)
    np.testing.assert_array_equal(o1, o2)
    _same_info(i1, i2)
    ends = 0
    for a in actions:
        r1, r2 = vec.step(a), sync.step(a)
        np.testing.assert_array_equal(vec.states, [e.state for e in sync.envs])
        np.testing.assert_allclose(r1[0], r2[0], rtol=1e-6, atol=1e-6)
        np.testing.assert_allclose(r1[1], r2[1], rtol=1e-12, atol=1e-12)
        np.testing.assert_array_equal(r1[2], r2[2])
        np.testing.assert_array_equal(r1[3], r2[3])
        _same_info(r1[4], r2[4])
        ends += int(np.sum(r1[2] | r1[3]))
    return ends


def _pair(sc, n, mode="NextStep", **kw):
    vec = YachtVectorEnv(n, sc, autoreset_mode=mode, **kw)
    sync = SyncVectorEnv([lambda: YachtEnv(sc, **{"expert_info": False, **kw})
                          for _ in range(n)], autoreset_mode=AutoresetMode(mode))
    return vec, sync


# ------------------------------------------------------------------ the single env's episodes
@pytest.mark.parametrize("mode", ["NextStep", "SameStep"])
@pytest.mark.parametrize("kw", [{}, {"expert_info": True, "observe_reference": True},
                                {"action": "discrete", "reward": {"margin": 1.0}}])
def test_batched_boats_sail_the_single_envs_episodes(short, mode, kw):
    vec, sync = _pair(short, 3, mode, **kw)
    rng = np.random.default_rng(0)
    if kw.get("action") == "discrete":
        actions = rng.integers(0, 25, (130, 3))
    else:
        actions = rng.uniform(-1.2, 1.2, (130, 3, 2)).astype(np.float32)
    ends = _compare(vec, sync, actions, seed=11)
    assert ends >= 6  # 40-step episodes: every boat was autoreset at least twice


@pytest.mark.parametrize("changes", [
    {"sensing": {"preset": "realistic"}},
    {"plant": {"perturb": {"mass": {"dist": "uniform", "half_width": 0.1}}}},
    {"measurement": {"wind_speed_noise": 0.3, "wind_direction_noise_deg": 5.0}},
    {"wind": {"kind": "sde", "speed": 4.0, "from_deg": 0.0, "drift": 0.0, "sigma": 0.03},
     "waves": {"fractions": [0.1, 0.1, 1.0, 1.0]}},
], ids=["realistic-sensing", "random-plant", "measurement-noise", "random-wind-waves"])
def test_per_boat_parts_follow_the_single_env(short, changes):
    sc = short.with_changes(**changes)
    vec, sync = _pair(sc, 2)
    actions = np.random.default_rng(1).uniform(-1, 1, (60, 2, 2)).astype(np.float32)
    assert _compare(vec, sync, actions, seed=[5, 6]) >= 2


def test_a_mission_replans_at_each_waypoint_as_the_single_env(reach):
    mission = reach.with_changes(
        mission={"waypoints": [{"x": 8.0, "y": 0.0, "radius": 3.0},
                               {"x": 16.0, "y": 0.0, "radius": 3.0}]},
        goal={"x": 16.0, "y": 0.0, "radius": 3.0, "on_arrival": "stop"},
        planner={"r_max": 60.0})
    vec, sync = _pair(mission, 2)
    actions = np.tile(np.array([0.0, -0.2], dtype=np.float32), (60, 2, 1))
    _compare(vec, sync, actions, seed=0)
    vec.reset(seed=0)
    infos = [vec.step(a)[4] for a in actions[:40]]
    legs = [int(i["leg"][0]) for i in infos]
    assert legs[0] == 0 and 1 in legs  # the first mark reached, the second leg sailed
    assert "arrived" in [i["status"][0] for i in infos]


def test_seedless_resets_draw_from_each_boats_generator(short):
    vec, sync = _pair(short, 2)
    actions = np.random.default_rng(2).uniform(-1, 1, (90, 2, 2)).astype(np.float32)
    _compare(vec, sync, actions[:50], seed=21)
    o1, i1 = vec.reset()  # the runs' seeds from the generators the seeded reset seeded
    o2, i2 = sync.reset()
    np.testing.assert_array_equal(o1, o2)
    _same_info(i1, i2)
    assert set(i1["seed"]) & {21, 22} == set()
    vec.reset(seed=3)
    seeds = {int(s) for a in actions for s in vec.step(a)[4]["seed"]}
    assert {3, 4} < seeds  # the autoresets drew new runs' seeds


# ------------------------------------------------------------------ Gymnasium's vector API
def test_spaces_shapes_and_dtypes(short):
    vec = YachtVectorEnv(4, short)
    single = YachtEnv(short)
    assert vec.single_observation_space == single.observation_space
    assert vec.single_action_space == single.action_space
    assert vec.observation_space == gym.vector.utils.batch_space(single.observation_space, 4)
    assert vec.action_space.shape == (4, 2)
    obs, info = vec.reset(seed=0)
    assert obs.dtype == np.float32 and obs.shape == (4, 12) and obs in vec.observation_space
    assert set(info) == LEAN_KEYS | {"_" + k for k in LEAN_KEYS}
    obs, rew, term, trunc, info = vec.step(vec.action_space.sample())
    assert obs in vec.observation_space
    assert (rew.dtype, term.dtype, trunc.dtype) == (np.float64, np.bool_, np.bool_)
    assert rew.shape == term.shape == trunc.shape == (4,)
    assert info["t"] == pytest.approx([0.2] * 4) and info["_t"].all()
    assert list(info["seed"]) == [0, 1, 2, 3]
    disc = YachtVectorEnv(3, short, action="discrete")
    assert disc.action_space == gym.spaces.MultiDiscrete([25, 25, 25])


def test_next_step_autoreset_ignores_the_action_and_starts_a_new_run(short):
    vec = YachtVectorEnv(2, short.with_changes(duration=1.0))  # 5 steps
    obs0, _ = vec.reset(seed=[7, 8])
    for _ in range(5):
        _, _, term, trunc, info = vec.step(np.zeros((2, 2), dtype=np.float32))
    assert trunc.all() and not term.any() and list(info["status"]) == ["completed"] * 2
    obs, rew, term, trunc, info = vec.step(np.ones((2, 2), dtype=np.float32))
    assert (rew == 0.0).all() and not (term | trunc).any()
    assert list(info["t"]) == [0.0, 0.0] and list(info["status"]) == ["running"] * 2
    assert set(info["seed"]) & {7, 8} == set()  # new runs, drawn from the boats' generators
    assert obs[:, 0] == pytest.approx(obs0[:, 0])  # back at the start: the goal 60 m North


def test_disabled_autoreset_needs_a_masked_reset(short):
    vec = YachtVectorEnv(2, short.with_changes(duration=1.0), autoreset_mode="Disabled")
    vec.reset(seed=[1, 2])
    for _ in range(5):
        vec.step(np.zeros((2, 2), dtype=np.float32))
    with pytest.raises(RuntimeError, match="reset"):
        vec.step(np.zeros((2, 2), dtype=np.float32))
    obs, info = vec.reset(seed=[9, 9], options={"reset_mask": np.array([True, False])})
    assert list(info["_seed"]) == [True, False] and info["seed"][0] == 9
    with pytest.raises(RuntimeError, match=r"\[1\]"):
        vec.step(np.zeros((2, 2), dtype=np.float32))
    vec.reset(options={"reset_mask": np.array([False, True])})
    assert vec.step(np.zeros((2, 2), dtype=np.float32))[4]["t"] == pytest.approx([0.2, 0.2])


def test_make_vec_uses_the_batched_env_by_default():
    vec = gym.make_vec("sailnav/Yacht-v0", num_envs=3, scenario="tacking_deterministic")
    assert isinstance(vec.unwrapped, YachtVectorEnv)
    assert vec.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP
    disc = gym.make_vec("sailnav/YachtDiscrete-v0", num_envs=2,
                        scenario="tacking_deterministic")
    assert disc.action_space == gym.spaces.MultiDiscrete([25, 25])
    sync = gym.make_vec("sailnav/Yacht-v0", num_envs=2, vectorization_mode="sync",
                        scenario="tacking_deterministic")
    assert isinstance(sync, SyncVectorEnv)


# ------------------------------------------------------------------ ends, per boat
def test_arrival_and_capsize_end_their_boats_only(reach):
    sc = reach.with_changes(sim={"max_heel_deg": 4.0})
    vec = YachtVectorEnv(3, sc, reward={"arrival": 50.0, "capsize": 77.0, "time": 0.0,
                                        "progress": 0.0})
    vec.reset(seed=0)
    # boat 0 reaches the goal heeling 3 deg at most; boat 1 sheets hard in and heels past
    # 4 deg; boat 2, hard-over rudder and the sheet eased, turns away and sails on
    a = np.array([[0.0, -0.2], [0.0, -1.0], [1.0, 1.0]], dtype=np.float32)
    seen: dict[int, tuple[str, float]] = {}
    for _ in range(100):
        _, rew, term, trunc, info = vec.step(a)
        for i in np.flatnonzero(term | trunc):
            seen.setdefault(int(i), (info["status"][i], float(rew[i])))
        if 0 in seen and 1 in seen:
            break
    assert seen[0] == ("arrived", 50.0)
    assert seen[1] == ("capsized", -77.0)
    assert 2 not in seen


# ------------------------------------------------------------------ the worker processes
@pytest.mark.parametrize("mode", ["NextStep", "SameStep"])
def test_worker_batches_sail_what_one_batched_env_sails(short, mode):
    one = YachtVectorEnv(5, short, autoreset_mode=mode)
    split = YachtAsyncVectorEnv(5, short, workers=2, autoreset_mode=mode)
    try:
        assert split.observation_space == one.observation_space
        o1, i1 = one.reset(seed=4)
        o2, i2 = split.reset(seed=4)
        np.testing.assert_array_equal(o1, o2)
        _same_info(i1, i2)
        for a in np.random.default_rng(3).uniform(-1, 1, (90, 5, 2)).astype(np.float32):
            r1, r2 = one.step(a), split.step(a)
            for x, y in zip(r1[:4], r2[:4], strict=True):
                np.testing.assert_array_equal(x, y)
            _same_info(r1[4], r2[4])
    finally:
        split.close()


# ------------------------------------------------------------------ bad input
@pytest.mark.parametrize(("kwargs", "key"), [
    ({"num_envs": 0}, "num_envs"), ({"num_envs": 2.5}, "num_envs"),
    ({"autoreset_mode": "Later"}, "autoreset_mode"), ({"render_mode": "rgb_array"},
                                                      "render_mode"),
    ({"rudder_levels": 1}, "rudder_levels"),
])
def test_bad_arguments_name_the_key(kwargs, key):
    kwargs = {"num_envs": 2, "scenario": "tacking_deterministic", **kwargs}
    with pytest.raises(ConfigError) as err:
        YachtVectorEnv(**kwargs)
    assert err.value.key.startswith(key) and "sailnav/Yacht-v0" in str(err.value)


def test_bad_worker_count_names_the_key():
    with pytest.raises(ConfigError) as err:
        YachtAsyncVectorEnv(2, "tacking_deterministic", workers=3)
    assert err.value.key == "workers"


def test_seed_count_must_match():
    vec = YachtVectorEnv(2, "tacking_deterministic")
    with pytest.raises(ValueError, match="one per boat"):
        vec.reset(seed=[1, 2, 3])
    assert math.isfinite(vec.reset(seed=[1, None])[1]["distance"][1])


# ------------------------------------------------------------------ the batched plant's check
def test_fast_limit_check_agrees_with_the_plants_limits():
    from sailnav.env.plant import first_violation, within_limits
    from sailnav.sim.simulate import Limits, Status

    lim = Limits(max_heel_deg=30.0)
    rng = np.random.default_rng(0)
    xs = rng.normal(0.0, 1.0, (400, 4, 8)) * [3000, 3000, 0.4, 3, 12, 12, 4, 4]
    xs[::37, 2, 5] = np.nan
    xs[::41, 1, 6] = np.inf
    expected = [all(lim.check(s)[0] is None for s in boat) for boat in xs]
    got = within_limits(lim, xs)
    assert 50 < got.sum() < 350  # both outcomes exercised
    assert list(got) == expected
    # heeled past the limit at the third sub-step: the interval stops at the second's state
    sub = np.zeros((4, 8))
    sub[:, 2] = np.radians([10.0, 20.0, 31.0, 40.0])
    x, status, _msg, t_stop = first_violation(lim, np.zeros(8), sub, 1.0, 0.05, 1.2)
    assert status is Status.CAPSIZED and t_stop == pytest.approx(1.1)
    np.testing.assert_array_equal(x, sub[1])


def test_the_batched_plants_screen_passes_only_boats_within_the_limits():
    from sailnav.env.batch_plant import screen_thresholds
    from sailnav.env.kernels import clear_of_limits_rows
    from sailnav.env.plant import within_limits
    from sailnav.sim.simulate import Limits

    lim = Limits(max_heel_deg=30.0)
    thr, thr2 = screen_thresholds(lim)

    def screen(xs):
        ok = np.empty(xs.shape[0], dtype=bool)
        clear_of_limits_rows(np.ascontiguousarray(xs, dtype=float), thr, thr2, ok)
        return ok
    rng = np.random.default_rng(1)
    xs = rng.normal(0.0, 1.0, (2000, 4, 8)) * [3000, 3000, 0.3, 3, 8, 8, 3, 3]
    xs[::37, 2, 5] = np.nan
    xs[::41, 1, 6] = -np.inf
    xs[::43, 3, 3] = np.inf  # the heading has no limit, but must be finite
    exact = within_limits(lim, xs)
    passed = screen(xs)
    assert not (passed & ~exact).any()  # never passes a boat outside a limit
    assert passed.sum() >= 0.9 * exact.sum() > 200  # and lets most of the others through
    # on a limit's edge: a heel of 30 deg is within (Limits.check: heel > 30 fails), a
    # speed just above 25 m/s is not; the screen leaves both to the exact check
    edge = np.zeros((2, 4, 8))
    edge[0, :, 2] = np.radians(30.0)
    edge[1, :, 4], edge[1, :, 5] = 15.0, 20.0 * (1 + 1e-15)
    assert list(within_limits(lim, edge)) == [True, False]
    assert not screen(edge).any()


def test_the_compiled_step_loops_compute_the_numpy_expressions():
    from sailnav.env.kernels import action_inputs, perfect_observation, step_progress

    rng = np.random.default_rng(3)
    n = 64
    # actions: float32 and float64, outside [-1, 1], NaN and infinities
    a = rng.uniform(-2.0, 2.0, (n, 2)).astype(np.float32)
    a[3, 0], a[5, 1], a[7, 0] = np.nan, np.inf, -np.inf
    scale, offset, sheet_min = np.array([1.05, 0.7]), np.array([0.0, 1.0]), 0.1
    for arr in (a, a.astype(np.float64)):
        u = np.empty((n, 2))
        action_inputs(arr, scale, offset, sheet_min, u)
        want = (np.clip(arr.astype(float), -1.0, 1.0) + offset) * scale
        want[:, 1] += sheet_min
        np.testing.assert_array_equal(u, want)  # NaN where NaN
    # distance, reward, truncation; the count of boats at the goal or out of the domain
    x = rng.normal(0.0, 50.0, (n, 8))
    goal = rng.normal(0.0, 50.0, (n, 2))
    prev = rng.uniform(0.0, 100.0, n)
    radius = np.full(n, 20.0)
    k = rng.integers(0, 10, n)
    dist, rew, trunc = np.empty(n), np.empty(n), np.empty(n, dtype=bool)
    special = step_progress(x, goal, prev, radius, 90.0, k, 9, 2.0, 0.05, dist, rew, trunc)
    d = np.hypot(x[:, 0] - goal[:, 0], x[:, 1] - goal[:, 1])
    np.testing.assert_allclose(dist, d, rtol=1e-15)
    np.testing.assert_allclose(rew, 2.0 * (prev - d) - 0.05, rtol=1e-13, atol=1e-13)
    np.testing.assert_array_equal(trunc, k + 1 >= 9)
    assert special == int(((d <= 20.0) | (d > 90.0)).sum()) > 0
    # the observation of perfect sensing: the measured wind's speed at least 0, clipped
    wind0 = rng.normal([3.0, 0.0], [2.0, 3.0], (n, 10, 2))
    noise = rng.normal(0.0, 1.0, (n, 10, 2))
    sd = np.array([0.5, 0.1])
    low, high = np.full(12, -40.0), np.full(12, 40.0)
    out = np.empty((n, 12), dtype=np.float32)
    perfect_observation(np.arange(n), goal, x, k, wind0, noise, sd, low, high, out)
    w = wind0[np.arange(n), k] + sd * noise[np.arange(n), k]
    v = np.column_stack([goal - x[:, :2], x[:, 2], np.sin(x[:, 3]), np.cos(x[:, 3]),
                         x[:, 4:8], np.maximum(w[:, 0], 0.0), np.sin(w[:, 1]),
                         np.cos(w[:, 1])])
    want = np.clip(v, low, high).astype(np.float32)
    np.testing.assert_allclose(out, want, rtol=1e-6, atol=1e-6)
    assert (out[:, 9] >= 0).all() and (np.abs(out) <= 40.0).all()
