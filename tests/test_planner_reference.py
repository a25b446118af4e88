"""The bridge to the controller: frames, NED rollouts against the value, the online mode."""

import numpy as np
import pytest

from sailnav.errors import ConfigError
from sailnav.planner import (
    OnlinePlanner,
    PlannerProblem,
    heading_of,
    monte_carlo,
    relative_state,
    rollout,
    solve,
    tack_from_heading,
    tack_side,
)
from sailnav.wind import ConstantWind, SDEDirectionWind, wrap_pi


@pytest.fixture(scope="module")
def plan():
    return solve(PlannerProblem.reference(g=4))


@pytest.fixture(scope="module")
def stochastic():
    return solve(PlannerProblem.reference(g=4, volatility=0.05, drift=0.1))


@pytest.mark.parametrize("tack", [1, 2])
@pytest.mark.parametrize("direction_to", [0.4, 2.5, -1.9])
def test_ned_velocity_reproduces_the_relative_dynamics(tack, direction_to):
    """Moving along heading_of(u, q) changes (r, theta) as the planner's equations say."""
    pos, goal, s, h = np.array([3.0, -2.0]), np.array([5.0, 1.5]), 0.7, 1e-6
    r, th = relative_state(pos, goal, direction_to)
    for u in (0.3, 1.2, 2.6):
        psi = heading_of(direction_to, u, tack)
        r2, th2 = relative_state(pos + h * s * np.array([np.cos(psi), np.sin(psi)]), goal,
                                 direction_to)
        sign = (-1.0) ** tack
        assert (r2 - r) / h == pytest.approx(-s * np.cos(th - sign * u), abs=1e-5)
        assert wrap_pi(th2 - th) / h == pytest.approx(s * np.sin(th - sign * u) / r, abs=1e-5)
        assert tack_from_heading(psi, direction_to) == tack


def test_frame_conventions():
    # wind from the North (blows to the South), goal to the North: target dead upwind
    assert relative_state((0, 0), (10, 0), np.pi)[1] == pytest.approx(0.0)
    # goal to the West of a North wind: counter-clockwise of upwind, theta = +pi/2
    assert relative_state((0, 0), (0, -10), np.pi)[1] == pytest.approx(np.pi / 2)
    # tack 1 turns clockwise from the wind-from bearing: wind over the port side
    assert heading_of(np.pi, np.deg2rad(40), 1) == pytest.approx(np.deg2rad(40))
    assert tack_side(1) == "port" and tack_side(2) == "starboard"
    # a > 0 veers the wind-from bearing clockwise and makes theta grow
    wind = SDEDirectionWind(4.0, np.pi, drift=0.1)
    th0 = relative_state((0, 0), (10, 0), wind.at(0.0).direction_to)[1]
    th1 = relative_state((0, 0), (10, 0), wind.at(2.0).direction_to)[1]
    assert th1 - th0 == pytest.approx(0.2)


@pytest.mark.parametrize(("from_deg", "goal"), [
    (0.0, (1.8, 0.0)), (35.0, (1.0, 0.7)), (200.0, (-1.2, 0.4)), (290.0, (0.3, -1.5)),
])
def test_constant_wind_rollout_arrives_when_the_value_says(plan, from_deg, goal):
    direction_to = np.deg2rad(from_deg) + np.pi
    wind = ConstantWind(4.0, direction_to)
    ref = rollout(plan, (0.0, 0.0), goal, wind, dt=0.2, substeps=20, switch_motion="hold")
    r, th = relative_state((0.0, 0.0), goal, direction_to)
    v = plan.value_at(r, th, [1, 2]).min()
    assert ref.arrived and ref.arrival_time == pytest.approx(v, rel=0.015)
    assert np.hypot(ref.x[-1] - goal[0], ref.y[-1] - goal[1]) == pytest.approx(0.1, abs=1e-9)
    assert np.allclose(np.diff(ref.t), 0.2)
    moving = ~ref.switching[:-1]
    step = np.hypot(np.diff(ref.x), np.diff(ref.y))[moving]
    assert np.all(step <= 0.2 * plan.controls.max_speed + 1e-12)
    assert np.all(np.isin(ref.speed[:-1][moving], plan.controls.speed))


def _ned_arrivals(plan, drift, start, n=120, dt=0.02):
    """Arrival times of NED rollouts in rotating-wind realisations (wind from the North)."""
    r0, th0, tack = start
    goal = (r0 * np.cos(-th0), r0 * np.sin(-th0))  # bearing beta_from - theta
    times = []
    for rng in np.random.default_rng(42).spawn(n):
        wind = SDEDirectionWind(4.0, np.pi, drift=drift, sigma=plan.problem.volatility,
                                rng=rng, dt=dt, duration=300.0)
        ref = rollout(plan, (0.0, 0.0), goal, wind, tack=tack, dt=0.2, substeps=10,
                      switch_motion="hold")
        times.append(ref.arrival_time)
    return np.array(times)


def test_rotating_wind_rollouts_match_the_relative_monte_carlo(stochastic):
    plan, start = stochastic, (1.93, 0.39, 2)
    assert relative_state((0, 0), (1.93 * np.cos(0.39), -1.93 * np.sin(0.39)), np.pi)[1] \
        == pytest.approx(0.39)
    mc = monte_carlo(plan, start, 2000, np.random.default_rng(1), dt=0.02)
    assert abs(mc.mean / mc.value - 1.0) < 0.01
    ned = _ned_arrivals(plan, plan.problem.drift, start)
    se = np.hypot(ned.std(ddof=1) / np.sqrt(ned.size), mc.std_error)
    assert abs(ned.mean() - mc.mean) < 3.0 * se + 0.005 * mc.mean, (ned.mean(), mc.mean, se)
    # the check has teeth: a wind veering the other way is far slower under this policy
    wrong = _ned_arrivals(plan, -plan.problem.drift, start, n=40)
    assert wrong.mean() > 1.1 * mc.mean


def test_coast_mode_turns_through_the_wind(plan):
    wind = ConstantWind(4.0, np.pi)  # from the North, goal dead upwind: one tack
    ref = rollout(plan, (0.0, 0.0), (1.8, 0.0), wind, dt=0.1, substeps=5)
    sw = np.flatnonzero(ref.switching)
    assert sw.size == round(plan.problem.tack_time / 0.1)
    zeta = wrap_pi(0.0 - ref.psi[sw])  # signed angle off the wind-from bearing (North)
    assert np.all(np.diff(zeta) > 0)  # from port (-40 deg) through 0 to starboard (+40 deg)
    assert np.abs(zeta).min() < np.deg2rad(5.0)
    assert ref.speed[sw].min() < 0.01 and ref.speed[sw].max() < plan.controls.max_speed
    rate = np.diff(zeta)
    assert np.ptp(rate) < 1e-9  # constant turn rate
    assert zeta[-1] - zeta[0] + rate[0] < np.deg2rad(100.0)
    hold = rollout(plan, (0.0, 0.0), (1.8, 0.0), wind, dt=0.1, substeps=5, switch_motion="hold")
    assert np.all(hold.speed[hold.switching] == 0.0)
    assert abs(ref.arrival_time - hold.arrival_time) < 0.05 * hold.arrival_time


def test_online_planner_follows_the_open_loop_reference(plan):
    wind = ConstantWind(4.0, np.deg2rad(20.0) + np.pi)
    goal = (1.6, 0.5)
    ol = rollout(plan, (0.0, 0.0), goal, wind, tack=1, dt=0.2, substeps=5, switch_motion="hold")
    online = OnlinePlanner(plan, goal, dt=0.2, horizon=10, substeps=5, switch_motion="hold")
    pos, t, track = (0.0, 0.0), 0.0, []
    for _ in range(len(ol) + 5):
        ref = online.step(t, pos, 4.0, float(wind.at(t).direction_to),
                          heading=np.deg2rad(60.0))
        assert len(ref) == 11 and ref.t[0] == pytest.approx(t)
        track.append((ref.x[0], ref.y[0], ref.switching[0]))
        pos, t = (ref.x[1], ref.y[1]), t + 0.2
        if np.hypot(pos[0] - goal[0], pos[1] - goal[1]) <= plan.grid.r_min + 1e-9:
            break
    track = np.array(track)
    m = min(len(track), len(ol)) - 1
    assert np.allclose(track[:m, 0], ol.x[:m], atol=1e-9)
    assert np.allclose(track[:m, 1], ol.y[:m], atol=1e-9)
    assert np.array_equal(track[:m, 2].astype(bool), ol.switching[:m])
    assert abs(len(track) - len(ol)) <= 1


def test_committed_switch_runs_to_its_end(plan):
    online = OnlinePlanner(plan, (1.8, 0.0), dt=0.2, horizon=10, substeps=5)
    x, y, t = 0.0, 0.0, 0.0
    while not online.switching:  # sail the first leg until the plan starts its tack
        ref = online.step(t, (x, y), 4.0, np.pi)
        x, y, t = ref.x[1], ref.y[1], t + 0.2
        assert t < 200.0
    steps = round(plan.problem.tack_time / 0.2)
    flags = []
    for _ in range(steps + 2):
        # the wind backs by 30 deg during the tack: the switch still completes
        ref = online.step(t, (x, y), 4.0, np.pi - np.deg2rad(30.0))
        flags.append(bool(ref.switching[0]))
        x, y, t = ref.x[1], ref.y[1], t + 0.2
    assert all(flags[: steps - 1]) and not flags[-1]


def test_start_inside_the_target_arrives_at_once(plan):
    ref = rollout(plan, (0.0, 0.0), (0.05, 0.0), ConstantWind(4.0, np.pi), t0=3.0)
    assert ref.arrival_time == 3.0 and len(ref) == 2 and ref.x[-1] == 0.0


def test_bad_reference_arguments(plan):
    wind = ConstantWind(4.0, np.pi)
    with pytest.raises(ConfigError, match="switch_motion"):
        rollout(plan, (0, 0), (1, 0), wind, switch_motion="drift")
    with pytest.raises(ConfigError, match="horizon"):
        OnlinePlanner(plan, (1, 0), horizon=0)
