"""The controllability constraints are honoured by the predictions, and they are active.

Case: a beam reach whose reference is slower (3.4 m/s) than the boat's steady 3.89 m/s, so
tracking it needs the boat to shed speed. The baseline NMPC brakes (sail stalled or luffed,
thrust below the resistance: the surge family of eq 20 violated along its prediction) and
sails straight (``r = 0``: the yaw-rate family violated). The aware NMPC keeps every active
margin of its prediction at or above minus the reported slack.
"""

import functools

import numpy as np
import pytest
from nmpc_helpers import beam_leg, closed_loop, model

from sailnav.analysis.margins import Margins
from sailnav.control.constraints import controllability_margins, margin_settings
from sailnav.control.nmpc import NMPC
from sailnav.control.settings import ConstraintSettings

N_STEPS_S = 4.0  # simulated seconds of each closed loop


@pytest.fixture(scope="module")
def slow_leg():
    return beam_leg(offset=0.0, speed=3.4)


def margins_along(prediction, plan_u, wind, sign):
    """Normalised margins of all four families (default settings) at the N + 1 nodes."""
    fn = controllability_margins(model().smooth_variant, ConstraintSettings())
    n = len(plan_u)
    u = np.vstack([plan_u, plan_u[-1:]])
    return np.asarray(fn.map(n + 1)(prediction.T, u.T, np.tile(wind[:, None], (1, n + 1)),
                                    sign)).T


def test_aware_predictions_respect_the_margins_up_to_the_slack(slow_leg):
    # The paper's rows (the relaxed surge row asks less where no sheet suffices; its own
    # known answers are in test_nmpc_surge_gate.py).
    ctrl = NMPC(model(), {"constraints": {"surge_gate": "always"}})
    rec = closed_loop(ctrl, slow_leg, N_STEPS_S)
    assert ctrl.n_failed == 0
    for info in rec["info"]:
        m, active = info.margins, info.extra["margin_active"]
        assert m.shape == (ctrl.horizon + 1, 4) and active.shape == m.shape
        assert not active[0, :3].any() and active[0, 3]  # stage 0: only the surge row
        assert active[1:, 2:].all()  # roll and surge rows on at every predicted stage
        # up to the solver's primal tolerance (settings.tol), or the constraint violation
        # of an iterate accepted at the iteration cap (at most settings.accept_tol)
        tol = max(ctrl.settings.tol, info.extra["constraint_violation"])
        assert tol <= ctrl.settings.accept_tol
        assert np.all(m[active] >= -info.max_slack - tol)
        # the reported margins are those of the analysis' expressions along the prediction
        again = margins_along(info.predicted, info.extra["plan_u"], slow_leg.wind,
                              info.extra["signs"])
        np.testing.assert_allclose(m, again, atol=1e-9)
    # the roll and surge margins, unnormalised, from the analysis' own Margins class
    info = rec["info"][-1]
    raw = Margins(ctrl.prediction_model, margin_settings(ConstraintSettings())).trajectory(
        info.predicted, np.vstack([info.extra["plan_u"], info.extra["plan_u"][-1:]]),
        np.tile(slow_leg.wind, (ctrl.horizon + 1, 1)))
    np.testing.assert_allclose(raw[:, 2], info.margins[:, 2], atol=1e-9)  # roll: 1 m/s
    np.testing.assert_allclose(raw[:, 3] / 100.0, info.margins[:, 3], atol=1e-9)


def test_without_constraints_the_prediction_enters_the_degraded_region(slow_leg):
    base = NMPC(model(), {"constraints": None})
    aware = NMPC(model(), {"constraints": {}})
    rec_b = closed_loop(base, slow_leg, N_STEPS_S)
    rec_a = closed_loop(aware, slow_leg, N_STEPS_S)
    worst_b = np.min([margins_along(i.predicted, i.extra["plan_u"], slow_leg.wind,
                                    np.ones((2, base.horizon + 1)))[1:].min(axis=0)
                      for i in rec_b["info"]], axis=0)
    worst_a = np.min([np.where(i.extra["margin_active"], i.margins, np.inf)[1:].min(axis=0)
                      + max(aware.settings.tol, i.extra["constraint_violation"])
                      for i in rec_a["info"]], axis=0)
    slack_a = max(i.max_slack for i in rec_a["info"])
    # baseline: thrust below resistance (surge, units of 100 N) and no yaw rate
    assert worst_b[3] < -1.0
    assert worst_b[1] < -0.5
    # aware: every family kept (up to its small slack)
    assert slack_a < 0.05
    assert np.all(worst_a >= -slack_a)  # (each step's own primal tolerance added above)
    # the aware boat therefore sheds speed more slowly than the baseline
    speed_b = np.array(rec_b["x"])[-1, 4]
    speed_a = np.array(rec_a["x"])[-1, 4]
    assert speed_b < speed_a - 0.1


def test_the_sign_schedule_recedes_with_the_horizon():
    leg = beam_leg(offset=2.0)
    ctrl = NMPC(model(), {"constraints": {}})
    rec = closed_loop(ctrl, leg, 12.0)
    signs = [i.extra["signs"][1] for i in rec["info"]]  # yaw-rate signs, stages 0..N
    changes = 0
    for prev, cur in zip(signs[:-1], signs[1:], strict=True):
        # each stage takes the next stage's previous sign (measurement and plan aside)
        same = np.mean(cur[1:-1] == prev[2:])
        assert same >= 0.8
        changes += int(cur[-1] != prev[-1])
    assert changes >= 1  # the boat turns towards the line, then back: the schedule flips


@functools.lru_cache
def _aware(turn_deg: float | None) -> NMPC:
    return NMPC(model(), {"constraints": {"sway_turn_deg": turn_deg}})


@pytest.mark.parametrize(("target_deg", "turn_deg", "expected"), [
    (-45.0, 5.0, 1.0),    # bears away 20 deg: the hull sideslips to windward
    (-45.0, None, -1.0),  # the rule off: always the leeway side
    (-27.0, 5.0, -1.0),   # bears away 2 deg only: the leeway side
    (-5.0, 5.0, -1.0),    # heads up 20 deg: the leeway side
])
def test_the_sway_sign_follows_a_bear_away(target_deg, turn_deg, expected):
    # Heading -25 deg, wind from 95 deg: the wind is over starboard, leeway to port (v < 0).
    ctrl = _aware(turn_deg)
    n = ctrl.settings.horizon
    psi = np.deg2rad(-25.0)
    x = np.array([0.0, 0.0, 0.0, psi, 2.0, -0.02, 0.0, 0.0])
    ref = np.tile([0.0, 0.0, psi, 2.0], (n + 1, 1))
    wind = np.tile([4.0, np.deg2rad(95.0) + np.pi], (n, 1))
    b = np.deg2rad(target_deg)
    target = 20.0 * np.array([np.cos(b), np.sin(b)])
    signs = ctrl._end_signs(x, ref, wind, target)
    assert signs[0] == expected
    assert signs[1] == np.sign(target_deg + 25.0)  # the turn towards the target


def test_forms_and_rules_build_and_solve():
    leg = beam_leg(offset=0.5)
    for cons in ({"form": "squared"}, {"form": "abs"}, {"sign_rule": "measured"},
                 {"sway": False, "yaw_rate": False}, {"resistance": "cubic"}):
        ctrl = NMPC(model(), {"constraints": cons})
        rec = closed_loop(ctrl, leg, 1.0)
        assert all(np.all(np.isfinite(u)) for u in rec["u"])
        assert rec["info"][-1].margins.shape[1] == len(
            [f for f in ("sway", "yaw_rate", "roll", "surge") if cons.get(f, True)])


def test_margins_are_a_report_evaluated_when_read_not_inside_the_step(slow_leg):
    """The margins along the plan are evaluated on first read (once), not in ``step``."""
    ctrl = NMPC(model(), {"constraints": {}})
    calls = []
    mapped = ctrl._margin_map

    def counting(*args):
        calls.append(1)
        return mapped(*args)

    ctrl._margin_map = counting
    ctrl.set_previous_input(slow_leg.u0)
    _, info = ctrl.step(slow_leg.x0, 0.0, slow_leg.reference, slow_leg.wind)
    assert info.success and not calls
    first = info.margins
    assert len(calls) == 1 and first.shape == (ctrl.horizon + 1, 4)
    assert info.margins is first and len(calls) == 1  # kept, not evaluated again
    again = margins_along(info.predicted, info.extra["plan_u"], slow_leg.wind,
                          info.extra["signs"])
    np.testing.assert_allclose(first, again, atol=1e-9)
    info.margins = None  # an assigned value replaces a deferred one
    assert info.margins is None and len(calls) == 1
