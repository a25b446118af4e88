"""The Gymnasium environment: the checker, the run it reproduces, reward, ends, spaces."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

import sailnav.env  # noqa: E402
from sailnav.env import NMPCExpert, YachtEnv  # noqa: E402
from sailnav.errors import ConfigError  # noqa: E402
from sailnav.loop.environment import Environment  # noqa: E402
from sailnav.sim.simulate import Limits, Plant  # noqa: E402
from sailnav.study import cache  # noqa: E402
from sailnav.study.commands import scenario_path  # noqa: E402
from sailnav.study.scenario import load_scenario  # noqa: E402

STATE = ("x", "y", "phi", "psi", "u", "v", "p", "r")


@pytest.fixture(scope="module")
def tacking():
    return load_scenario(scenario_path("tacking_deterministic"))


@pytest.fixture(scope="module")
def reach(tacking):
    """A beam reach: wind from the East, the boat heads North to a goal 12 m ahead."""
    return tacking.with_changes(
        name="reach", duration=20.0, wind={"kind": "constant", "speed": 4.0, "from_deg": 90.0},
        start={"x": 0.0, "y": 0.0, "heading_deg": 0.0, "speed": 2.3},
        goal={"x": 12.0, "y": 0.0, "radius": 3.0, "on_arrival": "stop"})


def _rollout(env, actions, seed):
    obs, info = env.reset(seed=seed)
    out = [(obs, 0.0, False, False, info)]
    for a in actions:
        out.append(env.step(a))
        if out[-1][2] or out[-1][3]:
            break
    return out


# ------------------------------------------------------------------ registration, checker
def test_registered_ids_make_the_env():
    env = gym.make("sailnav/Yacht-v0", scenario="tacking_deterministic")
    assert isinstance(env.unwrapped, YachtEnv)
    assert env.action_space == gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
    disc = gym.make("sailnav/YachtDiscrete-v0", scenario="tacking_deterministic")
    assert disc.action_space == gym.spaces.Discrete(25)


@pytest.mark.parametrize("kwargs", [{}, {"action": "discrete", "rudder_levels": 3},
                                    {"observe_reference": True,
                                     "reward": {"margin": 1.0}}])
def test_passes_the_gymnasium_env_checker(kwargs):
    from gymnasium.utils.env_checker import check_env

    env = YachtEnv("tacking_deterministic", **kwargs)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env, skip_render_check=True)


def test_observation_layout(tacking):
    env = YachtEnv(tacking, observe_reference=True)
    obs, info = env.reset(seed=1)
    assert env.observation_names == sailnav.env.OBS_NAMES + sailnav.env.REFERENCE_OBS_NAMES
    o = dict(zip(env.observation_names, obs.astype(float), strict=True))
    psi = math.radians(tacking.start.heading_deg)
    assert o["goal_dx"] == pytest.approx(60.0) and o["goal_dy"] == pytest.approx(0.0)
    assert o["sin_psi"] == pytest.approx(math.sin(psi), abs=1e-7)
    assert o["cos_psi"] == pytest.approx(math.cos(psi), abs=1e-7)
    assert o["u"] == pytest.approx(2.3, abs=1e-6) and o["phi"] == 0.0
    # 4 m/s from the North: it blows TO the South (pi)
    assert o["wind_speed"] == pytest.approx(4.0)
    assert o["cos_wind_to"] == pytest.approx(-1.0) and abs(o["sin_wind_to"]) < 1e-6
    # the reference at t = 0 is the plan's start: the boat's own position
    assert abs(o["ref_dx"]) < 1e-6 and abs(o["ref_dy"]) < 1e-6
    assert info["reference"].shape == (env.reference_steps, 4)


# ------------------------------------------------------------------ the run it reproduces
def test_plant_is_the_loops_plant_with_waves_and_random_wind():
    """The compiled one-call step gives the sailnav.sim plant's states."""
    sc = load_scenario(scenario_path("tacking_stochastic_waves")).with_changes(duration=10.0)
    env = YachtEnv(sc)
    env.reset(seed=7)
    env_rng, _, plant_rng, _ = (np.random.default_rng(s)
                                for s in np.random.SeedSequence(7).spawn(4))
    world = Environment.realise(sc, env_rng)
    model, _ = cache.plant(sc, plant_rng)
    plant = Plant(model, world.wind, disturbance=world.waves, dt=sc.sim.dt,
                  limits=Limits(max_heel_deg=sc.sim.max_heel_deg))
    x = env.state
    rng = np.random.default_rng(0)
    for k in range(env.n_steps):
        a = rng.uniform(-0.4, 0.4, 2)
        env.step(a)
        x, status, _, _ = plant.advance(x, env.actions.to_inputs(a), k * sc.sim.dt_control,
                                        sc.sim.dt_control)
        assert status is None
        np.testing.assert_allclose(env.state, x, rtol=0, atol=1e-9)
    assert env.state[0] != 0.0


def _assert_expert_episode_is_the_run(env, expert, res, seed: int, n_samples: int) -> None:
    """One episode of ``expert`` on ``env`` sails the states and inputs of the run ``res``."""
    obs, info = env.reset(seed=seed)
    states, inputs = [env.unwrapped.state], []
    done = False
    while not done:
        a = expert(obs, info)
        assert env.action_space.contains(a)
        inputs.append(expert.inputs)
        obs, _, terminated, truncated, info = env.step(a)
        states.append(env.unwrapped.state)
        done = terminated or truncated
    ref_x = np.column_stack([res.data[k].values for k in STATE])
    ref_u = np.column_stack([res.data["delta_r"].values, res.data["delta_s_bar"].values])
    assert len(states) == len(ref_x) == n_samples
    np.testing.assert_allclose(np.array(states), ref_x, atol=1e-6)
    np.testing.assert_allclose(np.array(inputs), ref_u[:len(inputs)], atol=1e-6)


def test_expert_reproduces_the_closed_loop_run(tacking):
    """NMPC expert in the env = ``sailnav.loop.run`` of the same scenario and seed."""
    from sailnav.loop import run

    sc = tacking.with_changes(duration=4.0)
    res = run(sc, 3)
    env = gym.make("sailnav/Yacht-v0", scenario=sc)
    expert = NMPCExpert.from_env(env)
    _assert_expert_episode_is_the_run(env, expert, res, 3, 21)


def test_seeds_follow_the_loops_seedsequence():
    sc = load_scenario(scenario_path("tacking_stochastic_waves"))
    env = YachtEnv(sc)
    _, info = env.reset(seed=11)
    world = Environment.realise(sc, np.random.default_rng(np.random.SeedSequence(11).spawn(4)[0]))
    np.testing.assert_array_equal(info["wind_est"], np.array(world.w0))
    assert info["seed"] == 11


def test_reset_with_a_seed_is_reproducible_and_seeds_differ():
    env = YachtEnv("tacking_stochastic_waves")
    actions = np.random.default_rng(5).uniform(-1, 1, (15, 2))
    a = _rollout(env, actions, 4)
    b = _rollout(env, actions, 4)
    c = _rollout(env, actions, 5)
    for ra, rb in zip(a, b, strict=True):
        np.testing.assert_array_equal(ra[0], rb[0])
        assert ra[1] == rb[1]
    assert not np.array_equal(a[-1][0], c[-1][0])
    # unseeded resets continue the seeded sequence reproducibly
    env.reset(seed=9)
    s1 = [env.reset()[1]["seed"] for _ in range(3)]
    env.reset(seed=9)
    assert [env.reset()[1]["seed"] for _ in range(3)] == s1 and len(set(s1)) == 3


def test_realistic_sensing_observes_estimates(tacking):
    sc = tacking.with_changes(sensing={"preset": "realistic"})
    env = YachtEnv(sc)
    obs, info = env.reset(seed=2)
    for _ in range(10):
        obs, _, _, _, info = env.step(np.array([0.0, 0.2]))
    x = env.state
    assert not np.array_equal(info["x_est"], x)
    assert np.abs(info["x_est"][:2] - x[:2]).max() < 10.0
    goal = np.array([tacking.goal.x, tacking.goal.y])
    np.testing.assert_allclose(obs[:2], goal - info["x_est"][:2], rtol=1e-6)


# ------------------------------------------------------------------ reward and ends
def test_step_reward_is_progress_minus_time(tacking):
    env = YachtEnv(tacking, reward={"progress": 2.0, "time": 0.5})
    env.reset(seed=1)
    d0 = math.hypot(*(env.state[:2] - [60.0, 0.0]))
    _, r, terminated, truncated, info = env.step(np.array([0.0, 0.0]))
    d1 = math.hypot(*(env.state[:2] - [60.0, 0.0]))
    assert not terminated and not truncated
    assert d1 < d0
    assert r == pytest.approx(2.0 * (d0 - d1) - 0.5 * 0.2, rel=1e-12)
    assert info["distance"] == pytest.approx(d1)


def test_arrival_terminates_with_the_bonus(reach):
    env = YachtEnv(reach, reward={"arrival": 50.0, "time": 0.0, "progress": 1.0})
    env.reset(seed=0)
    total, d_start = 0.0, 12.0
    for _ in range(reach_steps := 100):
        _, r, terminated, truncated, info = env.step(np.array([0.0, -0.2]))
        total += r
        if terminated or truncated:
            break
    assert reach_steps and terminated and not truncated
    assert info["status"] == "arrived"
    d_end = math.hypot(*(env.state[:2] - [12.0, 0.0]))
    assert d_end <= 3.0
    assert total == pytest.approx(50.0 + d_start - d_end, rel=1e-9)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(2))


def test_capsize_terminates_with_the_penalty(reach):
    sc = reach.with_changes(sim={"max_heel_deg": 2.0})
    env = YachtEnv(sc, reward={"capsize": 77.0, "time": 0.0, "progress": 0.0})
    env.reset(seed=0)
    for _ in range(100):  # sheeted hard in on the reach: the heel passes 2 deg
        _, r, terminated, truncated, info = env.step(np.array([0.0, -1.0]))
        if terminated or truncated:
            break
    assert terminated and info["status"] == "capsized"
    assert r == -77.0
    assert abs(env.state[2]) <= math.radians(2.0)  # the last state within the limits


def test_leaving_the_domain_terminates(reach):
    away = reach.with_changes(start={"heading_deg": 180.0})  # sailing South, the goal North
    env = YachtEnv(away, domain_radius=13.0, reward={"left_domain": 5.0, "time": 0.0,
                                                     "progress": 0.0})
    env.reset(seed=0)
    for _ in range(100):
        _, r, terminated, truncated, info = env.step(np.array([0.0, -0.2]))
        if terminated or truncated:
            break
    assert terminated and info["status"] == "left_domain" and r == -5.0
    assert math.hypot(*(env.state[:2] - [12.0, 0.0])) > 13.0


def test_truncated_at_the_scenarios_duration(tacking):
    env = YachtEnv(tacking.with_changes(duration=3.0))
    env.reset(seed=0)
    n = 0
    while True:
        _, _, terminated, truncated, info = env.step(np.array([0.0, 0.0]))
        n += 1
        if terminated or truncated:
            break
    assert (n, terminated, truncated, info["t"]) == (15, False, True, pytest.approx(3.0))
    assert info["status"] == "completed"


def test_margin_shaping_adds_the_clipped_margins(tacking):
    from sailnav.analysis.margins import Margins

    plain = YachtEnv(tacking, reward={"margin": 0.0})
    shaped = YachtEnv(tacking, reward={"margin": 3.0, "margin_families": ["surge", "roll"]})
    plain.reset(seed=1)
    shaped.reset(seed=1)
    a = np.array([0.2, -0.5])
    _, r0, *_ = plain.step(a)
    _, r1, *_ = shaped.step(a)
    m = Margins(cache.nominal_model(tacking).smooth_variant)
    g = np.asarray(m.all_function(("surge", "roll"), normalized=True)(
        shaped.state, shaped.actions.to_inputs(a), [4.0, math.pi])).ravel()
    assert r1 - r0 == pytest.approx(3.0 * np.clip(g, -1, 0).sum(), abs=1e-9)


def test_mission_goes_on_to_the_next_waypoint(reach):
    sc = reach.with_changes(mission={"waypoints": [{"x": 8.0, "y": 0.0, "radius": 3.0},
                                                   {"x": 16.0, "y": 0.0, "radius": 3.0}]},
                            goal={"x": 16.0, "y": 0.0, "radius": 3.0, "on_arrival": "stop"},
                            planner={"r_max": 60.0})
    env = YachtEnv(sc, reward={"arrival": 10.0, "time": 0.0, "progress": 0.0})
    obs, info = env.reset(seed=0)
    assert obs[0] == pytest.approx(8.0)
    legs, bonus = [info["leg"]], 0.0
    for _ in range(100):
        obs, r, terminated, truncated, info = env.step(np.array([0.0, -0.2]))
        legs.append(info["leg"])
        bonus += r
        if terminated or truncated:
            break
    assert terminated and info["status"] == "arrived"
    assert sorted(set(legs)) == [0, 1] and bonus == 20.0


# ------------------------------------------------------------------ spaces, expert, render
def test_discrete_actions_are_a_grid_of_levels(tacking):
    env = YachtEnv(tacking, action="discrete", rudder_levels=3, sheet_levels=2)
    assert env.action_space == gym.spaces.Discrete(6)
    nm = tacking.controller.nmpc
    np.testing.assert_allclose(env.actions.to_inputs(env.actions.normalised(0)),
                               [-nm.delta_r_max, nm.delta_s_bar_min])
    np.testing.assert_allclose(env.actions.to_inputs(env.actions.normalised(5)),
                               [nm.delta_r_max, nm.delta_s_bar_max])
    np.testing.assert_allclose(env.actions.to_inputs(env.actions.normalised(2)),
                               [0.0, nm.delta_s_bar_min])


def test_continuous_actions_map_to_the_input_bounds_and_back(tacking):
    amap = YachtEnv(tacking).actions
    nm = tacking.controller.nmpc
    np.testing.assert_allclose(amap.to_inputs(np.array([1.0, -1.0])),
                               [nm.delta_r_max, nm.delta_s_bar_min])
    np.testing.assert_allclose(amap.to_inputs(np.array([-0.5, 0.0])),
                               [-0.5 * nm.delta_r_max, 0.5 * nm.delta_s_bar_max])
    a = np.array([0.3, -0.7])
    np.testing.assert_allclose(amap.from_inputs(amap.to_inputs(a)), a, atol=1e-15)
    np.testing.assert_array_equal(amap.normalised([3.0, -4.0]), [1.0, -1.0])


def test_discrete_expert_returns_a_grid_action(tacking):
    env = YachtEnv(tacking.with_changes(duration=1.0), action="discrete")
    expert = NMPCExpert.from_env(env)
    obs, info = env.reset(seed=1)
    a = expert(obs, info)
    assert isinstance(a, int) and env.action_space.contains(a)


def test_render_draws_the_run_figure(tacking):
    env = YachtEnv(tacking, render_mode="rgb_array")
    env.reset(seed=1)
    for _ in range(5):
        env.step(np.array([0.0, 0.0]))
    img = env.render()
    assert img.dtype == np.uint8 and img.ndim == 3 and img.shape[2] == 3
    assert img.std() > 0
    env.close()
    assert YachtEnv(tacking).render() is None


# ------------------------------------------------------------------ vector envs
@pytest.mark.parametrize("mode", ["sync", "async"])
def test_vector_envs_step_like_single_envs(mode):
    vec = gym.make_vec("sailnav/Yacht-v0", num_envs=2, vectorization_mode=mode,
                       scenario="tacking_stochastic_waves")
    try:
        obs, info = vec.reset(seed=[3, 4])
        assert obs.shape == (2, 12) and list(info["seed"]) == [3, 4]
        actions = np.random.default_rng(0).uniform(-1, 1, (5, 2, 2)).astype(np.float32)
        for a in actions:
            obs, rew, term, trunc, info = vec.step(a)
        assert rew.shape == (2,)
    finally:
        vec.close()
    single = YachtEnv("tacking_stochastic_waves")
    out = _rollout(single, actions[:, 1], 4)
    np.testing.assert_array_equal(out[-1][0], obs[1])


# ------------------------------------------------------------------ bad input
@pytest.mark.parametrize(("kwargs", "key"), [
    ({"colour": 1}, "colour"),
    ({"reward": {"progress": -1.0}}, "reward.progress"),
    ({"reward": {"margin_families": ["keel"]}}, "reward.margin_families"),
    ({"rudder_levels": 1}, "rudder_levels"),
    ({"action": "both"}, "action"),
    ({"domain_radius": 30.0}, "domain_radius"),
    ({"scenario": "no_such_case"}, "scenario"),
    ({"render_mode": "human"}, "render_mode"),
])
def test_bad_arguments_name_the_key(kwargs, key):
    kwargs = {"scenario": "tacking_deterministic", **kwargs}
    with pytest.raises(ConfigError) as err:
        YachtEnv(**kwargs)
    assert err.value.key.startswith(key)
    assert "sailnav/Yacht-v0" in str(err.value)


@pytest.mark.parametrize("seed", [-1, 2**63, 1.5])
def test_bad_seed_is_bad_input(seed):
    env = YachtEnv("tacking_deterministic")
    with pytest.raises(ConfigError, match="seed"):
        env.reset(seed=seed)


def test_lean_info_keeps_the_episode_and_the_expert_says_why_it_cannot_act(tacking):
    full, lean = YachtEnv(tacking), YachtEnv(tacking, expert_info=False)
    a = np.array([0.1, -0.3])
    ra, rb = _rollout(full, [a] * 5, 2), _rollout(lean, [a] * 5, 2)
    for x, y in zip(ra, rb, strict=True):
        np.testing.assert_array_equal(x[0], y[0])
        assert x[1] == y[1]
    assert set(rb[-1][4]) == {"t", "seed", "leg", "distance", "status"}
    expert = NMPCExpert(tacking)
    with pytest.raises(ValueError, match="expert_info"):
        expert(rb[-1][0], rb[-1][4])


def test_multistage_expert_acts_with_the_scenario_tree(tacking):
    """The scenario-tree NMPC as the expert: a valid action, the tree's first inputs equal."""
    sc = tacking.with_changes(duration=1.0, controller={
        "kind": "multistage", "nmpc": {"jit": False}, "multistage": {"statistics": "scenario"}})
    env = gym.make("sailnav/Yacht-v0", scenario=sc)
    expert = NMPCExpert.from_env(env)
    assert expert.controller.__class__.__name__ == "MultistageNMPC"
    obs, info = env.reset(seed=3)
    for _ in range(3):
        a = expert(obs, info)
        assert env.action_space.contains(a)
        assert expert.last_info.success
        # equal up to the violation an applied iterate may have (settings.accept_tol)
        assert expert.last_info.extra["non_anticipativity"] <= \
            expert.controller.settings.accept_tol
        obs, *_, info = env.step(a)


def test_expert_kind_outside_the_nmpcs_is_refused(tacking):
    with pytest.raises(ValueError, match="'baseline', 'aware', 'multistage'"):
        NMPCExpert(tacking, kind="los")


def test_multistage_expert_reproduces_the_closed_loop_run():
    """The scenario tree as the expert = ``sailnav.loop.run`` of the same scenario and seed.

    ``tacking_stochastic`` (the branches differ), seed 1. The expert steps the controller the
    loop has just run (``cache.controller``): a run must not depend on the one before. (With
    seed 3 the tree's first cold solves end with multipliers of 1e38 and amplify the ~1e-9
    the float32 action moves the state by 1e10-fold a step: see docs/multistage.md.)
    """
    from sailnav.loop import run

    sc = load_scenario(scenario_path("tacking_stochastic")).with_changes(
        duration=2.0, controller={"kind": "multistage", "nmpc": {"jit": False},
                                  "multistage": {"statistics": "scenario"}})
    res = run(sc, 1)
    env = gym.make("sailnav/Yacht-v0", scenario=sc)
    expert = NMPCExpert.from_env(env)
    assert expert.controller is cache.controller(sc)
    _assert_expert_episode_is_the_run(env, expert, res, 1, 11)
