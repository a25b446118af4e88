"""Line-of-sight guidance (Jaulin & Le Bars): the law's geometry and its closed loop."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sailnav.control.base import Controller, ReferenceWindow
from sailnav.control.los import LOSController, LOSParams, LOSSettings, los_law
from sailnav.model.yacht import YachtModel
from sailnav.sim.simulate import Plant
from sailnav.wind.base import direction_to_from_deg
from sailnav.wind.direction import ConstantWind

P = LOSParams()
NORTH_LINE = (np.zeros(2), np.array([100.0, 0.0]))


@pytest.fixture(scope="module")
def model() -> YachtModel:
    return YachtModel()


def test_settings_conversion_and_interface(model):
    s = LOSSettings(corridor=5.0, zeta_deg=50.0, delta_r_max_deg=80.0)
    c = LOSController(model, s, line="lookahead", lookahead=4.0)
    assert isinstance(c, Controller)
    assert c.params.corridor == 5.0
    assert c.params.zeta == pytest.approx(math.radians(50.0))
    # Clipped to the boat's rudder limit (60 deg).
    assert c.params.delta_r_max == pytest.approx(math.radians(60.0))
    assert c.params.line == "lookahead" and c.horizon >= 20
    assert LOSParams.from_settings(LOSSettings(corridor=3.0, line="lookahead")).line == \
        "lookahead"
    assert LOSParams.from_settings(None, corridor=3.0).corridor == 3.0
    with pytest.raises(TypeError, match="LOSSettings"):
        LOSController(model, {"corridor": 3.0})
    with pytest.raises(ValueError, match="line"):
        LOSParams(line="nope")
    with pytest.raises(ValueError, match="corridor"):
        LOSParams(corridor=-1.0)


def test_beam_reach_on_the_line_steers_along_it():
    # Wind from the East blows to the West (-pi/2); the line points North.
    psi_w = -math.pi / 2
    dr, ds, q, d = los_law(np.zeros(2), 0.0, psi_w, *NORTH_LINE, 0.0, P)
    assert d["e"] == 0.0 and not d["close_hauled"]
    assert d["theta_bar"] == pytest.approx(0.0)
    assert dr == pytest.approx(0.0, abs=1e-12)
    # beta = 45 deg: the sheet on a beam reach is exactly beta.
    assert ds == pytest.approx(math.radians(45.0))


def test_cross_track_sign_and_rudder_convention():
    psi_w = -math.pi / 2
    # NED: a boat East of a northbound line is to its starboard: e > 0, and it must turn
    # to port (decreasing psi), i.e. a negative rudder in our convention.
    dr, _, q, d = los_law(np.array([0.0, 4.0]), 0.0, psi_w, *NORTH_LINE, 0.0, P)
    assert d["e"] == pytest.approx(4.0)
    assert d["theta_bar"] < 0 and dr < 0 and q == 1.0
    expected = -(2 * P.gamma_inf / math.pi) * math.atan(4.0 / P.corridor)
    assert d["theta_bar"] == pytest.approx(expected)
    # Far away the approach angle tends to gamma_inf.
    _, _, _, d = los_law(np.array([0.0, 1e6]), 0.0, psi_w, *NORTH_LINE, 0.0, P)
    assert d["theta_bar"] == pytest.approx(-P.gamma_inf, abs=1e-4)
    # Large heading errors saturate the rudder at delta_r_max with the right sign.
    dr, _, _, _ = los_law(np.zeros(2), math.radians(150.0), psi_w, *NORTH_LINE, 0.0, P)
    assert dr == pytest.approx(-P.delta_r_max)
    dr, _, _, _ = los_law(np.zeros(2), math.radians(-150.0), psi_w, *NORTH_LINE, 0.0, P)
    assert dr == pytest.approx(P.delta_r_max)


def test_mirror_symmetry():
    # Reflecting the world about the line (y -> -y, angles -> -angles) mirrors the inputs.
    rng = np.random.default_rng(3)
    for _ in range(50):
        m = rng.uniform(-20, 20, 2)
        psi, psi_w = rng.uniform(-math.pi, math.pi, 2)
        dr1, ds1, q1, d1 = los_law(m, psi, psi_w, *NORTH_LINE, 0.0, P)
        dr2, ds2, q2, d2 = los_law(m * [1, -1], -psi, -psi_w, *NORTH_LINE, 0.0, P)
        assert dr2 == pytest.approx(-dr1, abs=1e-12)
        assert ds2 == pytest.approx(ds1, abs=1e-12)
        assert q2 == -q1


def test_upwind_line_is_close_hauled_with_hysteresis():
    psi_w = math.pi  # wind from the North: the line points dead upwind
    # Inside the corridor the tack side is kept ...
    for q in (1.0, -1.0):
        _, _, q_out, d = los_law(np.array([0.0, 0.5 * q * -1]), 0.0, psi_w, *NORTH_LINE, q, P)
        assert d["close_hauled"] and q_out == q
        assert math.cos(d["theta_bar"]) == pytest.approx(math.cos(P.zeta))
        assert math.sin(d["theta_bar"]) == pytest.approx(-q * math.sin(P.zeta))
    # ... beyond it the boat switches to the tack that brings it back.
    _, _, q_out, d = los_law(np.array([0.0, P.corridor + 0.1]), 0.0, psi_w, *NORTH_LINE,
                             -1.0, P)
    assert q_out == 1.0 and d["theta_bar"] == pytest.approx(-P.zeta)
    # Head to wind: the sheet is fully in; dead downwind fully out.
    _, ds, _, _ = los_law(np.zeros(2), 0.0, math.pi, np.zeros(2), np.array([0.0, 1.0]), 0, P)
    _, ds_run, _, _ = los_law(np.zeros(2), 0.0, 0.0, *NORTH_LINE, 0, P)
    assert ds_run == pytest.approx(math.pi / 2)
    assert ds < ds_run


def test_target_heading_never_in_the_no_go_zone():
    rng = np.random.default_rng(11)
    for _ in range(2000):
        m = rng.uniform(-30, 30, 2)
        b = rng.uniform(-100, 100, 2)
        psi, psi_w = rng.uniform(-math.pi, math.pi, 2)
        q = float(rng.choice([-1.0, 0.0, 1.0]))
        _, ds, _, d = los_law(m, psi, psi_w, np.zeros(2), b, q, P)
        assert math.cos(psi_w - d["theta_bar"]) + math.cos(P.zeta) >= -1e-9
        assert 0.0 <= ds <= math.pi / 2


def _sail(model, from_deg: float, x0, t_end: float, ref, settings=None):
    wind = ConstantWind(4.0, float(direction_to_from_deg(from_deg)))
    plant = Plant(model, wind, dt=0.05)
    ctl = LOSController(model, settings)
    x = np.asarray(x0, dtype=float)
    rows = []
    for k in range(int(round(t_end / 0.2))):
        t = 0.2 * k
        w = plant.wind_at(t)[0]
        u, info = ctl.step(x, t, ref, w)
        aw = float(model.evaluate(x, u, w, np.zeros(4))["aw_angle"])
        rows.append((t, x[0], x[1], x[3], x[4], info.extra["e"], aw))
        x, status, msg, _ = plant.advance(x, u, t, 0.2)
        assert status is None, msg
    return np.array(rows), ctl


def _longest_run(mask: np.ndarray) -> int:
    best = cur = 0
    for v in mask:
        cur = cur + 1 if v else 0
        best = max(best, cur)
    return best


def test_beam_reach_converges_to_the_line(model):
    ref = ReferenceWindow.straight_line(np.zeros(2), 0.0, 2.0, 200.0)
    rows, _ = _sail(model, 90.0, [0, 6.0, 0, 0.0, 2.0, 0, 0, 0], 60.0, ref)
    e = rows[:, 5]
    assert abs(e[0]) == pytest.approx(6.0)
    late = rows[:, 0] >= 30.0
    assert np.max(np.abs(e[late])) < 1.0
    assert abs(e[-1]) < 0.25
    assert np.max(np.abs(np.rad2deg(rows[late, 3]))) < 5.0  # heading along the line
    assert rows[-1, 1] > 100.0  # and it makes way along it


@pytest.mark.parametrize(("settings", "max_stretch"), [(None, 35.0),
                                                       (LOSSettings(delta_r_max_deg=57.3), 20.0)])
def test_upwind_tacks_in_the_corridor_and_never_stays_head_to_wind(model, settings,
                                                                   max_stretch):
    # Goal dead upwind: the line points into the wind (from the North).
    ref = ReferenceWindow.straight_line(np.zeros(2), 0.0, 1.5, 400.0)
    rows, ctl = _sail(model, 0.0, [0, 0, 0, math.radians(50.0), 2.0, 0, 0, 0], 150.0, ref,
                      settings)
    r = ctl.params.corridor
    e, aw, surge = rows[:, 5], np.rad2deg(rows[:, 6]), rows[:, 4]
    tacks = int(np.sum(np.sign(aw[1:]) * np.sign(aw[:-1]) < 0))
    assert tacks >= 2 and ctl.n_tack_switches >= 2
    # Tacks happen at the corridor's edges; the overshoot of a tack stays below r.
    assert np.max(np.abs(e)) < 2 * r
    # Never stuck head to wind: each pass through |AWA| < 30 deg is one tack (the 12 m yacht
    # needs 10-30 s for it at these speeds), the boat keeps way and gains ground upwind.
    low = np.abs(aw) < 30.0
    assert 0.2 * _longest_run(low) <= max_stretch
    assert abs(aw[-1]) > 30.0
    assert surge.min() > 0.1
    assert rows[-1, 1] / rows[-1, 0] > 0.3  # upwind VMG, m/s


def test_scenario_los_settings_reach_the_controller():
    from sailnav.study import cache
    from sailnav.study.commands import scenario_path
    from sailnav.study.scenario import load_scenario

    sc = load_scenario(scenario_path("comparison")).with_changes(
        controller={"kind": "los", "los": {"line": "lookahead", "lookahead": 3.0}})
    ctrl = cache.controller(sc)
    assert ctrl.params.line == "lookahead" and ctrl.params.lookahead == 3.0
    assert ctrl.horizon == 15 and not ctrl.wants_forecast and ctrl.families == ()


def test_controller_cache_is_keyed_by_the_typed_settings():
    from sailnav.control.los import LOSSettings as Settings
    from sailnav.study import cache
    from sailnav.study import scenario as scenario_mod
    from sailnav.study.commands import scenario_path
    from sailnav.study.scenario import load_scenario

    assert scenario_mod.LOSSettings is Settings  # the scenario's table is the controller's
    sc = load_scenario(scenario_path("comparison")).with_changes(
        controller={"kind": "los", "los": {"corridor": 6.0}})
    ctrl = cache.controller(sc)
    assert isinstance(ctrl.settings, Settings) and ctrl.settings == sc.controller.los
    assert ctrl.params.corridor == 6.0
    # settings a LoS controller does not read do not make another one
    other_nmpc = sc.with_changes(controller={"nmpc": {"horizon": 12}})
    assert cache.controller(other_nmpc) is ctrl
    assert cache.controller(sc.with_changes(controller={"los": {"corridor": 7.0}})) is not ctrl


def test_settings_key_of_every_controller_kind_is_hashable_and_by_value():
    from sailnav.study.cache import settings_key
    from sailnav.study.commands import scenario_path
    from sailnav.study.scenario import load_scenario

    sc = load_scenario(scenario_path("comparison"))
    for kind in ("aware", "baseline"):  # the aware settings hold a mapping (scales)
        spec = sc.with_changes(controller={"kind": kind}).controller
        key = settings_key(spec.nmpc_settings())
        assert hash(key) == hash(settings_key(spec.model_copy().nmpc_settings()))
    aware = settings_key(sc.with_changes(controller={"kind": "aware"}).controller
                         .nmpc_settings())
    base = settings_key(sc.with_changes(controller={"kind": "baseline"}).controller
                        .nmpc_settings())
    longer = settings_key(sc.with_changes(controller={"kind": "aware", "nmpc": {
        "horizon": 12}}).controller.nmpc_settings())
    assert len({aware, base, longer}) == 3
    assert settings_key({"b": [1, 2], "a": 1.0}) == (("a", 1.0), ("b", (1, 2)))
