"""surge_gate: the surge rows only where a sheet can still give surge authority ("attainable"),
or lowered by what no sheet can give ("relaxed").

Known answers: head to wind no sheet gives thrust, so the margin at the best sheet is below 0
(the rows are gated off at every stage); on a beam reach below the polar speed it is above 0
(the rows stay on); gating only switches surge rows, never another family's. Relaxed, head to
wind, the row is met by the best sheet with nothing to spare (``tau - F_rh >= tau_best -
F_rh``) and violated by every other; on the reach it is the paper's row.
"""

import numpy as np
import pytest

from sailnav.control.constraints import surge_attainable
from sailnav.control.nmpc import NMPC
from sailnav.control.settings import ConstraintSettings, NMPCSettings
from sailnav.model.vpp import steady_state
from sailnav.model.yacht import YachtModel

TWS = 4.0
WIND = np.array([TWS, np.pi])  # from the North (blowing to the South)


@pytest.fixture(scope="module")
def model():
    return YachtModel()


def _state(model, twa_deg: float, speed_factor: float) -> np.ndarray:
    ss = steady_state(model.smooth_variant, TWS, twa_deg)
    return np.array([0, 0, ss["phi"], ss["psi"], speed_factor * ss["u"], ss["v"], 0, 0])


def test_the_gate_margin_is_negative_head_to_wind_and_positive_reaching(model):
    f = surge_attainable(model.smooth_variant, ConstraintSettings())
    head = np.array([0, 0, 0.0, 0.0, 2.0, 0.0, 0, 0])  # heading North, into the wind
    assert float(f(head, [0.0, 0.3], WIND)) < 0.0
    reach = _state(model, 90.0, 0.7)
    assert float(f(reach, [0.0, 0.3], WIND)) > 0.0
    # The sheet applied does not matter: the margin is taken at the best one.
    assert float(f(reach, [0.0, 0.0], WIND)) == pytest.approx(
        float(f(reach, [0.0, np.pi / 2], WIND)), abs=15.0)


@pytest.fixture(scope="module")
def controller(model):
    c = ConstraintSettings(surge_gate="attainable")
    return NMPC(model, NMPCSettings(constraints=c, jit=False))


def test_gate_switches_only_the_surge_rows(controller, model):
    n = controller.horizon
    wind_h = np.tile(WIND, (n, 1))
    surge = controller.families.index("surge")
    controller.reset()
    gate = np.ones((len(controller.families), n + 1))
    off = controller._gate_surge(np.array([0, 0, 0.0, 0.0, 2.0, 0.0, 0, 0]), gate, wind_h)
    assert off == n + 1
    assert np.all(gate[surge] == 0.0)
    assert np.all(np.delete(gate, surge, axis=0) == 1.0)
    gate = np.ones((len(controller.families), n + 1))
    assert controller._gate_surge(_state(model, 90.0, 0.7), gate, wind_h) == 0
    assert np.all(gate == 1.0)


@pytest.fixture(scope="module")
def relaxed(model):
    c = ConstraintSettings(surge_gate="relaxed", surge_relax_at="stage")
    return NMPC(model, NMPCSettings(constraints=c, jit=False))


def _surge_rows(ctrl, x, sheets, gate_k):
    """The gated surge row ``gate g + 1 - gate`` at each sheet (rudder 0)."""
    surge = ctrl.families.index("surge")
    g = np.array([float(ctrl.margin_fn(x, [0.0, s], WIND, [1.0, 1.0])[surge])
                  for s in sheets])
    return gate_k * g + 1.0 - gate_k


@pytest.mark.parametrize("where", ["head to wind", "close reach above the polar speed"])
def test_relaxed_rows_ask_for_the_best_sheet_where_no_sheet_suffices(relaxed, model, where):
    n = relaxed.horizon
    wind_h = np.tile(WIND, (n, 1))
    surge = relaxed.families.index("surge")
    x = (np.array([0, 0, 0.0, 0.0, 2.0, 0.0, 0, 0]) if where == "head to wind"
         else _state(model, 60.0, 1.3))
    relaxed.reset()
    gate = np.ones((len(relaxed.families), n + 1))
    assert relaxed._gate_surge(x, gate, wind_h) == n + 1
    assert np.all(np.delete(gate, surge, axis=0) == 1.0)
    shortfall = -float(surge_attainable(model.smooth_variant, ConstraintSettings())(
        x, [0.0, 0.3], WIND))
    assert shortfall > 0.0
    np.testing.assert_allclose(gate[surge], 1.0 / (1.0 + shortfall / 100.0), rtol=1e-12)
    sheets = np.linspace(0.0, np.pi / 2, 361)
    rows = _surge_rows(relaxed, x, sheets, gate[surge, 1])
    # The best sheet meets the row with nothing to spare: the gate's smooth maximum over
    # its 8 sheets lies above the true one by a fraction of a newton.
    assert rows.max() == pytest.approx(0.0, abs=0.02)
    if where != "head to wind":  # luffing head to wind, every sheet gives the same
        assert rows.min() < -0.5  # an eased sheet does not meet it


def test_relaxed_rows_are_the_paper_rows_where_a_sheet_suffices(relaxed, model):
    n = relaxed.horizon
    gate = np.ones((len(relaxed.families), n + 1))
    relaxed.reset()
    assert relaxed._gate_surge(_state(model, 90.0, 0.7), gate, np.tile(WIND, (n, 1))) == 0
    assert np.all(gate == 1.0)


def test_the_default_relaxes_the_row_and_the_paper_form_is_an_option():
    c = ConstraintSettings()
    assert (c.surge_gate, c.surge_relax_at, c.surge_relax_pad) == ("relaxed", "tack", 3.0)
    assert ConstraintSettings(surge_gate="always").surge_gate == "always"
    with pytest.raises(ValueError, match="surge_gate"):
        ConstraintSettings(surge_gate="never")


def test_headings_closer_than_the_beat_angle_are_turned_onto_it():
    from sailnav.control.nmpc import _no_closer_than

    beat = np.deg2rad(55.0)
    psi = np.array([0.0, 0.3, -0.3, 1.2, -2.0, 2 * np.pi + 0.1])
    xs = np.zeros((psi.size, 8))
    xs[:, 3] = psi
    ws = np.tile(WIND, (psi.size, 1))  # from the North: wind_from = 0 (mod 2 pi)
    out = _no_closer_than(xs, ws, beat)
    np.testing.assert_allclose(out[:, 3], [beat, beat, -beat, 1.2, -2.0, 2 * np.pi + beat])
    np.testing.assert_array_equal(np.delete(out, 3, axis=1), np.delete(xs, 3, axis=1))


@pytest.fixture(scope="module")
def relaxed_ch(model):
    c = ConstraintSettings(surge_gate="relaxed", surge_relax_at="close_hauled")
    return NMPC(model, NMPCSettings(constraints=c, jit=False))


def test_close_hauled_relaxation_keeps_the_row_for_a_pinch_and_relaxes_a_lull(
        relaxed_ch, relaxed, model):
    n = relaxed_ch.horizon
    surge = relaxed_ch.families.index("surge")
    ss = steady_state(model.smooth_variant, TWS, 45.0)
    # Pinched: 20 deg off the wind at the close-hauled speed. Its own best sheet falls short
    # (the stage relaxation lowers the row); on the close-hauled course it would not.
    pinch = np.array([0, 0, ss["phi"], np.deg2rad(20.0), ss["u"], ss["v"], 0, 0])
    wind_h = np.tile(WIND, (n, 1))
    for ctrl, relaxed_rows in ((relaxed, n + 1), (relaxed_ch, 0)):
        ctrl.reset()
        gate = np.ones((len(ctrl.families), n + 1))
        assert ctrl._gate_surge(pinch, gate, wind_h) == relaxed_rows
    assert np.all(gate == 1.0)
    # A lull: 2 m/s close-hauled in 1.5 m/s of wind; no course gives that thrust.
    lull_wind = np.tile([1.5, np.pi], (n, 1))
    lull = np.array([0, 0, 0.0, np.deg2rad(45.0), 2.0, 0.0, 0, 0])
    relaxed_ch.reset()
    gate = np.ones((len(relaxed_ch.families), n + 1))
    assert relaxed_ch._gate_surge(lull, gate, lull_wind) == n + 1
    assert np.all(gate[surge] < 1.0)


def test_the_pinch_rule_leaves_headings_inside_the_no_go_zone():
    from sailnav.control.nmpc import _no_closer_than

    beat, no_go = np.deg2rad(55.0), np.deg2rad(42.5)
    psi = np.deg2rad([0.0, 17.0, -40.0, 50.0, -45.0, 70.0])
    xs = np.zeros((psi.size, 8))
    xs[:, 3] = psi
    out = _no_closer_than(xs, np.tile(WIND, (psi.size, 1)), beat, no_go)
    np.testing.assert_allclose(out[:, 3], [0.0, psi[1], psi[2], beat, -beat, psi[5]])
    assert ConstraintSettings(surge_relax_at="pinch").tacking.enter_deg == 42.5


@pytest.mark.parametrize("switch_at, stage_rows", [(1.0, 11), (4.0, 6), (10.0, 0)])
def test_the_tack_rule_takes_the_stages_near_a_planned_switch_as_they_are(
        model, switch_at, stage_rows):
    from sailnav.control.base import ReferenceWindow

    c = ConstraintSettings(surge_gate="relaxed", surge_relax_at="tack")
    assert c.surge_relax_pad == 3.0
    ctrl = NMPC(model, NMPCSettings(constraints=c, jit=False))
    n = ctrl.horizon
    assert n == 10 and ctrl.dt == pytest.approx(0.2)
    ss = steady_state(model.smooth_variant, TWS, 45.0)
    pinch = np.array([0, 0, ss["phi"], np.deg2rad(20.0), ss["u"], ss["v"], 0, 0])
    ts = np.arange(0.0, 12.01, 0.2)
    ref = ReferenceWindow(ts, np.zeros((ts.size, 4)),
                          switching=np.isclose(ts, switch_at))
    # Stage k (at 0.2 k s) is within 3 s of the switch: all 11 stages for a switch at 1 s,
    # stages 5-10 (1.0-2.0 s) for one at 4 s, none for one at 10 s. Those are relaxed at
    # their own heading (pinched: the best sheet falls short), the others are evaluated
    # close-hauled (the row kept).
    ctrl.reset()
    gate = np.ones((len(ctrl.families), n + 1))
    assert ctrl._gate_surge(pinch, gate, np.tile(WIND, (n, 1)), ref, 0.0) == stage_rows
    surge = ctrl.families.index("surge")
    assert np.all(gate[surge, n + 1 - stage_rows:] < 1.0)
    assert np.all(gate[surge, :n + 1 - stage_rows] == 1.0)
    # Without a window that marks switches the rule is the close-hauled one.
    gate = np.ones((len(ctrl.families), n + 1))
    assert ctrl._gate_surge(pinch, gate, np.tile(WIND, (n, 1))) == 0
