"""cold_slacks = "feasible": a cold start whose slacks meet the soft rows on the roll-out.

Known answers: each soft row holds its slack with coefficient 1 (``row + s >= 0``), so
raising each slack by its row's shortfall makes the rows read ``max(row, 0)`` exactly, and
nothing but the slacks moves; head to wind the roll-out violates the surge rows, so some
slack must rise. With ``"zero"`` (default) the guess is the roll-out as it was.
"""

import casadi as ca
import numpy as np
import pytest

from sailnav.control.nmpc import NMPC
from sailnav.control.settings import ConstraintSettings, NMPCSettings
from sailnav.model.yacht import YachtModel


@pytest.fixture(scope="module")
def controllers():
    model = YachtModel()
    return {v: NMPC(model, NMPCSettings(constraints=ConstraintSettings(), cold_slacks=v,
                                        jit=False))
            for v in ("zero", "feasible")}


def _problem(ctrl):
    n = ctrl.horizon
    x = np.array([0.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0])  # heading North into the wind
    z0 = np.r_[x, 0.0, 0.5]
    wind_h = np.tile([4.0, np.pi], (n, 1))  # from the North
    ref = np.tile([10.0, 0.0, 0.0, 2.0], (n + 1, 1))
    p = ctrl._parameters(z0, ref, wind_h, np.ones((2, n + 1)),
                         np.ones((len(ctrl.families), n + 1)))
    return ctrl._initial_guess(z0, wind_h), p


def test_feasible_slacks_meet_every_soft_row_and_move_nothing_else(controllers):
    ctrl = controllers["feasible"]
    w, p = _problem(ctrl)
    g_fn = ca.Function("g", [ctrl.ocp.nlp["x"], ctrl.ocp.nlp["p"]], [ctrl.ocp.nlp["g"]])
    rows, idx = ctrl._soft_rows()
    g0 = np.asarray(g_fn(w, p)).ravel()[rows]
    assert g0.min() < -0.1  # head to wind the roll-out violates margin rows
    w2 = ctrl._feasible_slacks(w, p)
    g2 = np.asarray(g_fn(w2, p)).ravel()
    np.testing.assert_allclose(g2[rows], np.maximum(g0, 0.0), atol=1e-9)
    others = np.setdiff1d(np.arange(w.size), idx)
    np.testing.assert_array_equal(w2[others], w[others])
    assert np.all(w2[idx] >= w[idx])
    # the other rows (shooting gaps, the initial state) are as the roll-out left them
    hard = np.setdiff1d(np.arange(g2.size), rows)
    np.testing.assert_allclose(g2[hard], np.asarray(g_fn(w, p)).ravel()[hard], atol=1e-12)


def test_zero_slacks_keep_the_roll_out(controllers):
    ctrl = controllers["zero"]
    w, p = _problem(ctrl)
    np.testing.assert_array_equal(ctrl._feasible_slacks(w, p), w)


def test_the_default_keeps_zero_slacks():
    assert NMPCSettings().cold_slacks == "zero"
    with pytest.raises(ValueError, match="cold_slacks"):
        NMPCSettings(cold_slacks="half")
