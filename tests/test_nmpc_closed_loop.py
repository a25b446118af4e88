"""The NMPC in closed loop on the plant: convergence to a straight beam-reach line.

From 2 m to leeward of a beam-reach line (constant 4 m/s wind, reference at 97 % of the
model's steady speed), every solver brings the boat onto the line: from t = 12 s on the
cross-track error stays below 0.1 m and the distance to the moving reference point below
0.5 m (measured: cross-track <= 0.05 m, distance <= 0.35 m for every solver).
"""

import numpy as np
import pytest
from nmpc_helpers import beam_leg, closed_loop, model

from sailnav.control.nmpc import NMPC

CASES = [("sqpmethod", False), ("sqpmethod", True), ("ipopt", False), ("ipopt", True),
         ("rti", False), ("rti", True), ("fatrop", False),
         pytest.param("fatrop", True, marks=pytest.mark.slow)]


@pytest.mark.parametrize(("solver", "aware"), CASES)
def test_converges_to_the_beam_reach_line(solver, aware):
    leg = beam_leg(offset=2.0)
    ctrl = NMPC(model(), {"solver": solver, "constraints": {} if aware else None})
    rec = closed_loop(ctrl, leg, 20.0)
    t = np.array(rec["t"])
    xs = np.array(rec["x"])
    ref = leg.reference.sample(t)
    dist = np.hypot(xs[:, 0] - ref[:, 0], xs[:, 1] - ref[:, 1])
    cross = np.abs([leg.cross_track(x) for x in xs])
    late = t >= 12.0
    assert cross[0] == pytest.approx(2.0)
    assert cross[late].max() < 0.1
    assert dist[late].max() < 0.5
    assert ctrl.n_failed == 0
    assert ctrl.n_steps == len(t)
    assert all(info.success and not info.fallback for info in rec["info"])
    if aware:
        assert all(info.margins is not None for info in rec["info"])
