"""The sign schedule of the sign-locked rows and the row gates (``control/signs.py``).

Known answers from the geometry: wind from North (``direction_to = pi``), the boat at the
origin heading East at 2 m/s. The wind is then over port, the leeway to starboard
(``v > 0``); a target to the North-East is a turn to port (``r < 0``, heading up), one to
the South-East a turn to starboard (``r > 0``), bearing away.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from nmpc_helpers import beam_leg, closed_loop, model

from sailnav.control.base import ReferenceWindow
from sailnav.control.nmpc import NMPC, SolveResult
from sailnav.control.settings import ConstraintSettings
from sailnav.control.signs import SignSchedule

N = 10
DT = 0.2
FAMILIES = ("sway", "yaw_rate", "roll", "surge")
EAST = np.pi / 2


def schedule(**changes: object) -> SignSchedule:
    return SignSchedule(ConstraintSettings(**changes), N, DT, FAMILIES, len(FAMILIES))


def state(v: float = 0.0, r: float = 0.0) -> np.ndarray:
    """At the origin, heading East at 2 m/s, sway ``v`` and yaw rate ``r``."""
    return np.array([0.0, 0.0, 0.0, EAST, 2.0, v, 0.0, r])


REF = np.tile([0.0, 0.0, EAST, 2.0], (N + 1, 1))
WIND = np.tile([4.0, np.pi], (N, 1))  # from North
NORTH_EAST = np.array([10.0, 10.0])
SOUTH_EAST = np.array([-10.0, 10.0])


def test_the_baseline_has_positive_signs_and_no_rows():
    s = SignSchedule(None, N, DT)
    np.testing.assert_array_equal(s.signs(state(-0.1, -0.1), REF, WIND), np.ones((2, N + 1)))
    gate, suspended = s.gates(np.ones((2, N + 1)))
    assert gate.shape == (0, N + 1) and not suspended
    assert s.lookahead(REF, 0.0, REF) is None


@pytest.mark.parametrize(("target", "expected"), [
    (NORTH_EAST, (1.0, -1.0)),   # heads up to port: the leeway side, a turn to port
    (SOUTH_EAST, (-1.0, 1.0)),   # bears away 45 deg to starboard: the windward side
])
def test_end_signs_follow_the_tack_and_the_turn(target, expected):
    s = schedule()
    np.testing.assert_array_equal(s.end_signs(state(), REF, WIND, target), expected)


def test_end_signs_read_the_previous_plans_last_state():
    # the plan ends heading North: the target to the North-East is now a turn to starboard
    pred = np.tile(state(), (N + 1, 1))
    pred[-1, 3] = 0.0
    s = schedule()
    assert s.end_signs(state(), REF, WIND, NORTH_EAST, pred)[1] == 1.0
    assert s.end_signs(state(), REF, WIND, NORTH_EAST)[1] == -1.0


def test_inside_the_dead_band_the_end_signs_keep_their_last_value():
    s = schedule(sign_band_deg=2.0)
    s.end = np.array([-1.0, -1.0])
    ahead = np.array([0.1, 10.0])  # 0.6 deg to port of the course: inside the band
    wind_along = np.tile([4.0, EAST], (N, 1))  # from the West: the reference runs downwind
    np.testing.assert_array_equal(s.end_signs(state(), REF, wind_along, ahead), [-1.0, -1.0])


def test_the_measured_rule_changes_sign_only_beyond_the_margin():
    s = schedule(sign_rule="measured", eps_v=0.005, eps_r=0.002)
    seq = [(-0.004, 0.0015), (-0.006, -0.001), (0.004, -0.003), (0.006, 0.0)]
    expected = [(1, 1), (-1, 1), (-1, -1), (1, -1)]
    for (v, r), want in zip(seq, expected, strict=True):
        signs = s.signs(state(v, r), REF, WIND)
        np.testing.assert_array_equal(signs, np.tile(np.array(want, float)[:, None],
                                                     (1, N + 1)))
    s.reset()
    np.testing.assert_array_equal(s.signs(state(), REF, WIND), np.ones((2, N + 1)))


def test_the_first_receding_schedule():
    # yaw rate clearly negative: every stage but the last turns to port; sway unclear:
    # every stage takes the reference's side; the last stage asks for the turn to starboard.
    s = schedule()
    signs = s.signs(state(0.001, -0.01), REF, WIND, SOUTH_EAST)
    np.testing.assert_array_equal(signs[0], [-1.0] * (N + 1))
    np.testing.assert_array_equal(signs[1], [-1.0] * N + [1.0])


def test_the_schedule_recedes_one_stage_per_step():
    s = schedule()
    first = s.signs(state(), REF, WIND, NORTH_EAST)       # r: -1 everywhere
    second = s.signs(state(), REF, WIND, SOUTH_EAST)      # the newest stage turns to starboard
    third = s.signs(state(), REF, WIND, SOUTH_EAST)
    np.testing.assert_array_equal(first[1], [-1.0] * (N + 1))
    np.testing.assert_array_equal(second[1], [-1.0] * N + [1.0])
    np.testing.assert_array_equal(third[1], [-1.0] * (N - 1) + [1.0, 1.0])
    # stage 0 is the measurement: a clear yaw rate to starboard takes it over
    fourth = s.signs(state(r=0.01), REF, WIND, SOUTH_EAST)
    np.testing.assert_array_equal(fourth[1], [1.0] + [-1.0] * (N - 3) + [1.0] * 3)


def test_a_stage_predicted_clearly_on_the_other_side_adopts_it():
    s = schedule()
    s.signs(state(), REF, WIND, NORTH_EAST)  # r: -1 everywhere
    pred = np.tile(state(), (N + 1, 1))
    pred[4, 7] = 0.01  # stage 4 of the plan turned to starboard (it paid slack for it)
    signs = s.signs(state(), REF, WIND, NORTH_EAST, pred)
    want = -np.ones(N + 1)
    want[3] = 1.0  # stage 4 of the previous step is stage 3 now
    np.testing.assert_array_equal(signs[1], want)


def test_gates_at_stage_zero_and_at_a_reversal():
    s = schedule()
    signs = np.ones((2, N + 1))
    signs[1, 6:] = -1.0  # the yaw rate reverses at stage 6
    gate, suspended = s.gates(signs)
    want = np.ones((4, N + 1))
    want[:3, 0] = 0.0    # the state-only families are off at the measurement
    want[1, 6] = 0.0     # the first stage with the new sign gets no row
    np.testing.assert_array_equal(gate, want)
    assert not suspended
    # without sign-locking no reversal is gated
    gate_sq, _ = schedule(form="squared").gates(signs)
    want[1, 6] = 1.0
    np.testing.assert_array_equal(gate_sq, want)


def test_gates_suspend_every_row_near_a_planned_switch():
    t = np.arange(0.0, 10.0, 0.1)
    ref = ReferenceWindow(t, np.tile([0.0, 0.0, EAST, 2.0], (len(t), 1)),
                          switching=np.isclose(t, 2.0))
    signs = np.ones((2, N + 1))
    gate, suspended = schedule(tack_pad=0.2).gates(signs, ref, t=1.0)
    # nodes at 1.0 + 0.2 k; the switch at 2.0: k = 4, 5, 6 lie within 0.2 s
    assert suspended
    np.testing.assert_array_equal(np.nonzero(gate.sum(axis=0) == 0)[0], [4, 5, 6])
    gate_keep, kept = schedule(tack_pad=0.2, during_tack="keep").gates(signs, ref, t=1.0)
    assert not kept and gate_keep[:, 4:7].all()
    _, far = schedule(tack_pad=0.2).gates(signs, ref, t=5.0)
    assert not far


def test_the_lookahead_point():
    s = schedule(sign_lookahead=2.0)
    # an array: 2 s on along its last heading (East) at its last speed (2 m/s)
    np.testing.assert_allclose(s.lookahead(REF, 0.0, REF), [0.0, 4.0], atol=1e-12)
    # a callable is read at t + N dt + look-ahead
    seen = []

    def ref_fn(times):
        seen.append(np.asarray(times).copy())
        return np.tile([1.0, 2.0, 0.0, 1.0], (len(times), 1))

    np.testing.assert_array_equal(s.lookahead(ref_fn, 3.0, REF), [1.0, 2.0])
    np.testing.assert_allclose(seen[0], [3.0 + N * DT + 2.0])
    assert schedule(sign_rule="measured").lookahead(REF, 0.0, REF) is None


def test_a_solve_returns_a_frozen_result():
    ctrl = NMPC(model(), {"constraints": {}})
    results = []
    solve = ctrl._solve

    def spy(*args):
        results.append(solve(*args))
        return results[-1]

    ctrl._solve = spy
    rec = closed_loop(ctrl, beam_leg(offset=0.5), 2 * ctrl.dt)
    res, info = results[-1], rec["info"][-1]
    assert isinstance(res, SolveResult)
    with pytest.raises(dataclasses.FrozenInstanceError):
        res.ok = False
    assert res.ok == info.success and res.iterations == info.iterations >= 1
    assert res.cost == info.cost
    np.testing.assert_array_equal(res.w[ctrl.ocp.u_idx[0]], rec["u"][-1])
    assert res.lam_x.shape == (ctrl.ocp.n_w,) and res.lam_g.shape == (ctrl.ocp.n_g,)
    # a step that never reaches the solver
    u, bad = ctrl.step(np.full(8, np.nan), 0.0, beam_leg().reference, np.array([4.0, np.pi]))
    assert bad.fallback and bad.iterations == 0 and "exception" in bad.status
    assert np.isnan(bad.extra["constraint_violation"])
    assert np.all(np.isfinite(u))


NORTH_WEST_ASTERN = np.array([5.0, -10.0])   # behind, over the bow's port side of the wind
SOUTH_WEST_ASTERN = np.array([-5.0, -10.0])  # behind, downwind


@pytest.mark.parametrize(("target", "gybe", "expected"), [
    # The shorter way to the North-West (153 deg to port) passes head to wind: the rule
    # sends the boat round to starboard, bearing away (the windward sway side).
    (NORTH_WEST_ASTERN, None, (1.0, -1.0)),
    (NORTH_WEST_ASTERN, 90.0, (-1.0, 1.0)),
    (NORTH_WEST_ASTERN, 160.0, (1.0, -1.0)),   # a turn below the threshold: as before
    # The shorter way to the South-West (153 deg to starboard) already bears away.
    (SOUTH_WEST_ASTERN, None, (-1.0, 1.0)),
    (SOUTH_WEST_ASTERN, 90.0, (-1.0, 1.0)),
])
def test_a_large_turn_through_the_wind_goes_round_the_other_way(target, gybe, expected):
    s = schedule(gybe_turn_deg=gybe)
    np.testing.assert_array_equal(s.end_signs(state(), REF, WIND, target), expected)


def test_a_small_turn_through_the_wind_stays_the_shorter_way():
    # Heading North-East, a target 17 deg west of North: 62 deg to port, through the wind.
    x = state()
    x[3] = np.pi / 4
    ref = np.tile([0.0, 0.0, np.pi / 4, 2.0], (N + 1, 1))
    target = np.array([10.0, -3.0])
    for gybe in (None, 90.0):
        assert schedule(gybe_turn_deg=gybe).end_signs(x, ref, WIND, target)[1] == -1.0


@pytest.mark.parametrize("gybe", [None, 90.0])
def test_a_point_astern_to_windward_is_reached_by_gybing_not_by_luffing(gybe):
    # Beam reach East in 4 m/s from North; the reference holds a point 10 m astern and 5 m
    # to windward. The shorter turn (153 deg to port) passes head to wind, where the
    # sign-locked rows cannot be met: the shorter-way rule luffs to close-hauled on the same
    # tack and sails away; the gybe rule comes round through the wind astern, onto the
    # other tack, and closes on the point.
    from sailnav.control.settings import NMPCSettings

    leg = beam_leg(0.0)
    point = np.array([5.0, -10.0])
    leg.reference = ReferenceWindow(np.array([0.0, 60.0]),
                                    np.array([[*point, EAST, 0.0]] * 2))
    # The paper's surge row: the shorter way's luff is the behaviour the rule is checked on.
    c = ConstraintSettings(gybe_turn_deg=gybe, surge_gate="always")
    ctrl = NMPC(model(), NMPCSettings(constraints=c, jit=False))
    rec = closed_loop(ctrl, leg, 25.0)
    x = np.array(rec["x"])
    off_wind = np.abs(np.angle(np.exp(1j * x[:, 3])))  # the wind comes from psi = 0
    dist = np.hypot(*(x[:, :2] - point).T)
    assert not any(i.fallback for i in rec["info"])
    if gybe is None:
        assert off_wind.max() < np.deg2rad(100.0)      # never bears away
        assert dist[-1] > dist[-26] > dist[0]           # sails away
    else:
        assert off_wind.max() > np.deg2rad(175.0)      # through the wind astern
        assert off_wind.min() > np.deg2rad(30.0)       # never into the no-go zone
        assert dist[-1] < dist[-26] - 3.0               # closing, the last 5 s
