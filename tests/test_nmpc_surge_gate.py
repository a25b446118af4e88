"""surge_gate = "attainable": the surge rows only where a sheet can still give surge authority.

Known answers: head to wind no sheet gives thrust, so the margin at the best sheet is below 0
(the rows are gated off at every stage); on a beam reach below the polar speed it is above 0
(the rows stay on); gating only switches surge rows, never another family's.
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


def test_the_paper_form_is_the_default():
    assert ConstraintSettings().surge_gate == "always"
    with pytest.raises(ValueError, match="surge_gate"):
        ConstraintSettings(surge_gate="never")
