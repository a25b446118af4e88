"""The aware controller's own tack decision (sailnav.control.tacking)."""

import numpy as np
import pytest

from sailnav.control.base import ReferenceWindow
from sailnav.control.settings import TackSettings
from sailnav.control.tacking import TackPilot

WIND_FROM = 0.0  # from North: the wind blows to the South
WIND = np.array([4.0, np.pi])  # [speed, direction it blows to]
GOAL = np.array([80.0, 0.0])  # 80 m dead upwind


def _state(x: float, y: float, psi: float, u: float = 2.0) -> np.ndarray:
    return np.array([x, y, 0.0, psi, u, 0.0, 0.0, 0.0])


def _pilot(**kw) -> TackPilot:
    return TackPilot(TackSettings(**kw), dt=0.2, span=4.2, horizon_span=2.0)


def _sail(pilot: TackPilot, ref: ReferenceWindow, x0: np.ndarray, t_end: float,
          speed: float = 1.5, wind=lambda t: WIND):
    """A point mass that sails the shaped reference's first heading at ``speed``."""
    x = x0.copy()
    track = [x[:2].copy()]
    for k in range(int(round(t_end / 0.2))):
        t = 0.2 * k
        win = pilot.shape(t, x, ref, wind(t))
        psi = float(win.sample([t])[0, 2])
        x[3] = psi
        x[:2] += 0.2 * speed * np.array([np.cos(psi), np.sin(psi)])
        track.append(x[:2].copy())
        if np.hypot(*(x[:2] - GOAL)) < 3.0:
            break
    return np.array(track)


def test_a_sailable_reference_passes_unchanged_and_triggers_nothing():
    # 60 deg off the wind: sailable (the model's polar speed is 2.9 m/s there).
    ref = ReferenceWindow.straight_line(np.zeros(2), np.deg2rad(60.0), 2.8, 90.0)
    pilot = _pilot()
    x = _state(0.0, 0.0, np.deg2rad(60.0))
    for k in range(300):
        t = 0.2 * k
        assert pilot.shape(t, x, ref, WIND) is ref
    assert pilot.events == [] and not pilot.active


def test_a_reference_into_the_wind_starts_a_beat_on_the_boats_tack_after_the_dwell():
    ref = ReferenceWindow(np.array([0.0, 90.0]), np.array([[0, 0, 0, 2.0], [180, 0, 0, 2.0]]),
                          goal=GOAL)
    pilot = _pilot(dwell=2.0)
    x = _state(0.0, 0.0, np.deg2rad(-50.0))  # heading North-West: the wind over starboard
    for k in range(10):  # 0 .. 1.8 s: still within the dwell
        assert pilot.shape(0.2 * k, x, ref, WIND) is ref
    win = pilot.shape(2.0, x, ref, WIND)
    assert pilot.active and pilot.side == -1
    assert [e.kind for e in pilot.events] == ["beat"]
    # the close-hauled course of that tack, from the boat, at the reference's speed
    np.testing.assert_allclose(win.sample([2.0])[0], [0.0, 0.0, np.deg2rad(-55.0), 2.0],
                               atol=1e-12)
    assert win.goal is None and win.switching is None


def test_the_beat_reaches_an_upwind_goal_with_few_tacks_and_no_dithering():
    ref = ReferenceWindow(np.array([0.0, 200.0]), np.array([[0, 0, 0, 2.0], [400, 0, 0, 2.0]]),
                          goal=GOAL)
    pilot = _pilot(min_interval=8.0)
    track = _sail(pilot, ref, _state(0.0, 0.0, np.deg2rad(50.0)), 200.0)
    assert np.hypot(*(track[-1] - GOAL)) < 3.0
    tacks = [e.t for e in pilot.events if e.kind == "tack"]
    assert 1 <= len(tacks) <= 3
    assert np.all(np.diff([e.t for e in pilot.events]) >= 8.0 - 1e-9)
    # the corridor: never farther than band + one tack's drift from the wind axis
    assert np.abs(track[:, 1]).max() < 60.0 + 10.0


def test_a_tack_is_a_planned_switch_of_the_shaped_reference():
    ref = ReferenceWindow(np.array([0.0, 200.0]), np.array([[0, 0, 0, 2.0], [400, 0, 0, 2.0]]),
                          goal=GOAL)
    pilot = _pilot(band=5.0, dwell=0.0, min_interval=0.0, turn_time=3.0)
    pilot.shape(0.0, _state(0.0, 0.0, np.deg2rad(50.0)), ref, WIND)
    win = pilot.shape(0.2, _state(5.0, 6.0, np.deg2rad(55.0)), ref, WIND)  # 6 m > band
    assert pilot.events[-1].kind == "tack" and pilot.side == -1
    assert win.switching_near([0.2], 0.0)[0]
    # the turn passes through the wind: from +55 deg to -55 deg over turn_time
    psi = win.sample([0.2, 0.2 + pilot.settings.turn_time])[:, 2]
    np.testing.assert_allclose(np.rad2deg(psi), [55.0, -55.0], atol=1e-9)


def test_no_beat_in_a_fast_turning_wind_or_near_a_planned_switch():
    ref = ReferenceWindow(np.array([0.0, 90.0]), np.array([[0, 0, 0, 2.0], [180, 0, 0, 2.0]]),
                          goal=GOAL)
    pilot = _pilot()
    x = _state(0.0, 0.0, np.deg2rad(50.0))
    rate = np.deg2rad(5.0)  # 5 deg/s, above the 3 deg/s limit
    for k in range(100):
        t = 0.2 * k
        pilot.shape(t, x, ref, np.array([4.0, np.pi + rate * t]))
    assert not pilot.active
    # a planned tack of the reference is followed, not second-guessed
    sw = ReferenceWindow(np.array([0.0, 5.0, 10.0]),
                         np.array([[0, 0, 0, 2.0], [5, 0, 0, 2.0], [10, 0, 0, 2.0]]),
                         switching=np.array([False, True, False]), goal=GOAL)
    pilot = _pilot(dwell=0.0)
    for k in range(30):
        assert pilot.shape(0.2 * k, x, sw, WIND) is sw


def test_settings_are_validated():
    from sailnav.control.settings import parse_nmpc_settings
    from sailnav.errors import ConfigError

    with pytest.raises(ConfigError, match="beat_angle_deg"):
        parse_nmpc_settings({"constraints": {"tacking": {"beat_angle_deg": 95.0}}})
    with pytest.raises(ConfigError, match="mode"):
        parse_nmpc_settings({"constraints": {"tacking": {"mode": "always"}}})


def test_closed_loop_a_reference_into_the_wind_is_beaten_to_the_goal():
    """The paper's failure mode: the plan expects a backing wind that does not come."""
    from sailnav.study.closedloop import run
    from sailnav.study.commands import scenario_path
    from sailnav.study.scenario import load_scenario

    base = load_scenario(scenario_path("comparison")).with_changes(
        duration=90.0, goal={"on_arrival": "stop"}, wind={"drift": 0.0},
        planner={"reference_wind": "planner", "drift": -0.11906})
    beat = run(base.with_changes(controller={"kind": "aware"}), 1)
    held = run(base.with_changes(controller={
        "kind": "aware", "nmpc": {"constraints": {"tacking": {"mode": "reference"}}}}), 1)
    assert beat.metrics["arrived"] == 1.0 and beat.metrics["min_distance"] <= 3.0
    assert held.metrics["arrived"] == 0.0 and held.metrics["min_distance"] > 20.0
    kinds = [e["kind"] for e in beat.events]
    assert "decision_beat" in kinds and beat.metrics["n_decisions"] >= 1
    assert beat.metrics["fallbacks"] == 0
    assert held.metrics["n_decisions"] == 0
    # the zone time splits into stalled and sailing time; the beat never stalls in it
    for res in (beat, held):
        m = res.metrics
        assert m["time_low_controllability_stalled"] + m[
            "time_low_controllability_sailing"] == pytest.approx(m["time_low_controllability"])
    assert beat.metrics["time_low_controllability_stalled"] == 0.0
    assert held.metrics["time_low_controllability"] > 60.0
