"""Closed loop: scenarios validate, runs are pure functions of (scenario, seed), files are safe."""

import shutil

import numpy as np
import pytest

from sailnav.control.base import ReferenceWindow
from sailnav.errors import ConfigError
from sailnav.study.closedloop import run
from sailnav.study.commands import PAPER_CASES, scenario_path
from sailnav.study.result import RunResult, path_distance
from sailnav.study.scenario import load_scenario

FAST = {"controller": {"nmpc": {"jit": False}}}


@pytest.fixture(scope="module")
def side_wind():
    sc = load_scenario(scenario_path("side_wind_deterministic"))
    return sc.with_changes(duration=6.0, **FAST)


@pytest.fixture(scope="module")
def side_run(side_wind):
    return run(side_wind.with_changes(controller={"kind": "baseline"}))


@pytest.mark.parametrize("name", PAPER_CASES)
def test_every_shipped_scenario_validates(name):
    sc = load_scenario(scenario_path(name))
    assert sc.name == name
    assert sc.wind.speed == 4.0
    assert sc.controller.nmpc.dt == 0.2 and sc.controller.nmpc.horizon == 10


@pytest.mark.parametrize(
    ("old", "new", "key"),
    [('kind = "aware"', 'kind = "clever"', "controller.kind"),
     ("duration = 25.0", "duration = -1.0", "duration"),
     ("radius = 3.0", "radius = 3.0\nradiuss = 2.0", "goal.radiuss"),
     ('kind = "constant"', 'kind = "steady"', "wind")],
)
def test_corrupted_scenario_gives_clear_error(tmp_path, old, new, key):
    src = scenario_path("side_wind_deterministic")
    text = src.read_text()
    assert old in text
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace(old, new, 1))
    with pytest.raises(ConfigError) as exc:
        load_scenario(bad)
    assert str(bad) in str(exc.value)
    assert f"'{key}" in str(exc.value)


def test_start_inside_goal_is_rejected(side_wind):
    with pytest.raises(ConfigError, match="inside the goal"):
        side_wind.with_changes(goal={"x": 0.5, "y": 0.5})


def test_short_side_wind_run_tracks_its_reference(side_run):
    m = side_run.metrics
    assert side_run.status == "completed"
    assert m["rmse_path"] < 0.5  # m, over 6 s of a beam reach
    assert m["fallbacks"] == 0
    assert m["time_low_controllability"] == 0.0
    assert set(side_run.data.data_vars) >= {"x", "delta_r", "aw_angle", "margin_surge",
                                           "solve_time", "ref_x"}


def test_same_seed_bit_identical_and_other_seed_differs():
    sc = load_scenario(scenario_path("side_wind_stochastic")).with_changes(
        duration=3.0, controller={"kind": "baseline", "nmpc": {"jit": False}})
    a, b = run(sc, 5), run(sc, 5)
    c = run(sc, 6)
    for v in ("x", "y", "psi", "delta_r", "delta_s_bar", "wind_direction_to"):
        np.testing.assert_array_equal(a.data[v].values, b.data[v].values)
    assert not np.array_equal(a.data.wind_direction_to.values, c.data.wind_direction_to.values)


def test_result_roundtrip(tmp_path, side_run):
    files = side_run.save(tmp_path)
    back = RunResult.load(files["netcdf"])
    np.testing.assert_array_equal(back.data.x.values, side_run.data.x.values)
    assert back.metrics["rmse_path"] == pytest.approx(side_run.metrics["rmse_path"])
    assert back.scenario["name"] == "side_wind_deterministic"
    assert "versions" in files["json"].read_text()
    assert files["csv"].read_text().startswith("time,")


def test_interrupted_save_leaves_no_partial_file(tmp_path, side_run, monkeypatch):
    import xarray as xr

    def boom(self, path, *a, **k):
        with open(path, "wb") as fh:
            fh.write(b"partial")
        raise KeyboardInterrupt

    monkeypatch.setattr(xr.Dataset, "to_netcdf", boom)
    with pytest.raises(KeyboardInterrupt):
        side_run.save(tmp_path, "interrupted")
    assert list(tmp_path.iterdir()) == []


def test_path_distance_closed_form():
    path = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]])
    pts = np.array([[5.0, 2.0], [12.0, 5.0], [-3.0, 4.0]])
    np.testing.assert_allclose(path_distance(pts, path), [2.0, 2.0, 5.0])


def test_scenario_files_are_copied_with_results(tmp_path, side_run):
    shutil.rmtree(tmp_path, ignore_errors=True)
    files = side_run.save(tmp_path)
    import json

    js = json.loads(files["json"].read_text())
    assert js["scenario"]["controller"]["kind"] == "baseline"
    assert js["seed"] == side_run.seed


def test_animation_writes_a_gif(tmp_path, side_run):
    from PIL import Image

    path = side_run.animate(tmp_path / "run.gif", every=10)
    with Image.open(path) as im:
        assert im.n_frames >= 3
    assert not list(tmp_path.glob(".*"))


def test_reference_switching_flags_and_window():
    from sailnav.control.base import ReferenceWindow

    t = np.arange(0.0, 10.0, 0.2)
    vals = np.zeros((t.size, 4))
    sw = (t > 4.0) & (t < 5.0)
    ref = ReferenceWindow(t, vals, switching=sw)
    near = ref.switching_near(np.array([2.0, 3.5, 4.4, 6.2]), pad=1.0)
    assert near.tolist() == [False, True, True, False]
    assert not ReferenceWindow(t, vals).switching_near(t).any()


def test_aware_controller_follows_a_planned_tack():
    """With the margins suspended around the plan's tack, the aware NMPC tacks with it."""
    sc = load_scenario(scenario_path("tacking_deterministic")).with_changes(
        duration=32.0, controller={"kind": "aware", "nmpc": {"jit": False}})
    res = run(sc)
    assert res.metrics["n_tacks"] >= 1
    assert res.metrics["rmse_path"] < 3.0


def test_nearest_time_and_retimed_window_on_a_straight_line():
    # A line East at 2 m/s: the nearest point of (x, 9) is at t = 4.5 s (closed form).
    ref = ReferenceWindow.straight_line(np.zeros(2), np.pi / 2, 2.0, 20.0)
    assert ref.nearest_time(np.array([1.3, 9.0]), around=4.0) == pytest.approx(4.5)
    # Only the window around the guess is searched.
    assert ref.nearest_time(np.array([0.0, 30.0]), around=4.0, ahead=4.0) == \
        pytest.approx(8.0)
    shifted = ref.retimed(1.5)
    np.testing.assert_allclose(shifted.sample([2.0, 3.0]), ref.sample([3.5, 4.5]))


def test_progress_timing_reads_the_reference_beside_the_boat(side_wind):
    # The boat starts slower than the polar speed; with the clock it falls behind the
    # reference point, with progress timing the recorded reference stays beside it.
    res = run(side_wind.with_changes(controller={"kind": "baseline"},
                                     planner={"timing": "progress"}))
    d = res.data
    lag = np.hypot(d.x - d.ref_x, d.y - d.ref_y).values[:-1]
    assert lag.max() < 0.5
    assert res.metrics["rmse_time"] > 2 * lag.max()


def test_steady_start_is_an_equilibrium_on_the_course():
    from sailnav.model.vpp import steady_sailing_state
    from sailnav.study import cache

    model = cache.plant_model("xiao_jouffroy_12m")
    for course_deg in (90.0, -60.0):
        x, u = steady_sailing_state(model, 4.0, np.pi, np.deg2rad(course_deg))
        xdot = np.asarray(model.f(x, u, [4.0, np.pi], np.zeros(4))).ravel()
        np.testing.assert_allclose(xdot[2:] / np.r_[1, 1, x[4], x[4], 1, 1], 0, atol=1e-7)
        assert np.rad2deg(np.arctan2(xdot[1], xdot[0])) == pytest.approx(course_deg, abs=0.1)
    with pytest.raises(RuntimeError, match="no steady sailing state"):
        steady_sailing_state(model, 4.0, np.pi, 0.0)


def test_reference_rolled_out_in_the_forecast_wind_is_seed_independent():
    # The planner's SDE wind: the realised-wind reference changes with the seed, the
    # forecast one (the plan made at t = 0 in the drift's wind) does not.
    sc = load_scenario(scenario_path("comparison")).with_changes(
        duration=4.0, controller={"kind": "baseline", "nmpc": {"jit": False}},
        planner={"reference_wind": "forecast"})
    a, b = run(sc, 1), run(sc, 2)
    np.testing.assert_array_equal(a.nominal, b.nominal)
    real = sc.with_changes(planner={"reference_wind": "realised"})
    assert not np.array_equal(run(real, 1).nominal, run(real, 2).nominal)


def test_planner_reference_wind_turns_at_the_planners_drift():
    from sailnav.loop.environment import reference_wind as _reference_wind

    sc = load_scenario(scenario_path("comparison"))
    sc = sc.with_changes(wind={"drift": 0.0}, planner={"reference_wind": "planner",
                                                       "drift": -0.1})
    wind = sc.wind.build(np.random.default_rng(0), sc.duration + 10.0)
    t = np.array([0.0, 10.0, 30.0])
    w0 = wind.at(0.0)
    ref = _reference_wind(sc, wind, (float(w0.speed), float(w0.direction_to))).at(t)
    np.testing.assert_allclose(ref.direction_to, np.pi - 0.1 * t, atol=1e-12)
    np.testing.assert_allclose(ref.speed, 4.0)


def test_scenarios_track_the_course_unless_told_otherwise():
    sc = load_scenario(scenario_path("comparison"))
    assert sc.controller.nmpc_settings().angle_term == "course"
    for kind in ("baseline", "aware"):  # survives the changes a study makes
        changed = sc.with_changes(controller={"kind": kind})
        assert changed.controller.nmpc_settings().angle_term == "course"
    heading = sc.with_changes(controller={"nmpc": {"angle_term": "heading"}})
    assert heading.with_changes(controller={"kind": "baseline"}).controller \
        .nmpc_settings().angle_term == "heading"


def test_rollout_options_with_an_online_plan_are_rejected(tmp_path):
    text = scenario_path("side_wind_stochastic").read_text()  # timing = "progress"
    bad = tmp_path / "online.toml"
    bad.write_text(text.replace('mode = "rollout"', 'mode = "online"', 1))
    with pytest.raises(ConfigError) as exc:
        load_scenario(bad)
    assert str(bad) in str(exc.value) and "planner" in str(exc.value)
    assert "timing = 'progress'" in str(exc.value) and "mode = 'rollout'" in str(exc.value)


def test_online_replanning_run_tracks_the_reach(side_wind):
    res = run(side_wind.with_changes(controller={"kind": "baseline"},
                                     planner={"mode": "online", "timing": "time"}))
    assert res.status == "completed" and res.metrics["fallbacks"] == 0
    # re-planned from the boat every step: the reference point starts at the boat
    d = res.data
    lag = np.hypot(d.x - d.ref_x, d.y - d.ref_y).values[:-1]
    assert lag.max() < 0.05
    assert res.metrics["rmse_path"] < 0.5


def test_controller_cpu_time_is_recorded_and_bounded_by_the_loops_wall_time(side_run):
    """The step's processor time in its thread never exceeds the wall time around it."""
    d = side_run.data
    cpu, wall = d.cpu_time.values[:-1], d.step_time.values[:-1]
    assert np.all(np.isfinite(cpu)) and np.all(cpu > 0.0)
    assert np.all(cpu <= wall + 1e-4)  # the loop's window encloses the controller's step
    m = side_run.metrics
    assert m["cpu_ms_median"] == pytest.approx(1e3 * np.median(cpu))
