"""The NMPC's fallback after the previous plan is used up: a heading hold, not a held rudder."""

import numpy as np

from sailnav.control.nmpc import NMPC
from sailnav.model.yacht import YachtModel


def test_fallback_after_plan_is_a_heading_hold():
    ctl = NMPC(YachtModel(), {"jit": False})
    n = ctl.settings.horizon
    ctl._plan_u = np.tile([0.3, 0.5], (n, 1))  # a plan turning hard to starboard
    ctl._plan_age = n - 1  # used up
    ctl._u_prev = np.array([0.3, 0.5])
    x = np.array([0, 0, 0, 0.2, 3.0, 0, 0, 0])  # heading 0.2 rad right of the reference
    ref = np.zeros((n + 1, 4))
    u = ctl._fallback(x, ref)
    assert u[0] < 0  # rudder to port, towards the reference heading
    assert u[1] == 0.5  # sheet held
    ctl._plan_age = 0
    np.testing.assert_allclose(ctl._fallback(x, ref), [0.3, 0.5])  # the plan first
