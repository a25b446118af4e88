"""The cheaper of the two turns of the sign-locked yaw-rate rows (``turn_choice``).

``|r| >= eps_r`` is two convex pieces, ``r >= eps_r`` and ``r <= -eps_r``; the sign schedule
picks one per stage. Known answers from the geometry of a beam reach (wind 4 m/s from
North, the boat heading East): a reference line turned 20 deg to port (heading up) needs
``r < 0``. A schedule forced to starboard at every stage forbids that turn; the other piece
is cheaper, and ``turn_choice = "cheaper"`` takes it.
"""

from __future__ import annotations

import numpy as np
import pytest
from nmpc_helpers import beam_leg, closed_loop, model

from sailnav.control.base import ReferenceWindow
from sailnav.control.nmpc import NMPC
from sailnav.control.settings import ConstraintSettings, NMPCSettings
from sailnav.control.signs import SignSchedule

N = 10
DT = 0.2
FAMILIES = ("sway", "yaw_rate", "roll", "surge")
EAST = np.pi / 2
REF = np.tile([0.0, 0.0, EAST, 2.0], (N + 1, 1))
WIND = np.tile([4.0, np.pi], (N, 1))  # from North
STATE = np.array([0.0, 0.0, 0.0, EAST, 2.0, 0.0, 0.0, 0.0])
NORTH_EAST = np.array([10.0, 10.0])   # a turn to port
SOUTH_EAST = np.array([-10.0, 10.0])  # a turn to starboard


def test_an_adopted_schedule_holds_its_turn_for_the_stated_steps():
    s = SignSchedule(ConstraintSettings(), N, DT, FAMILIES, len(FAMILIES))
    s.signs(STATE, REF, WIND, NORTH_EAST)                 # r: -1 everywhere
    chosen = np.ones((2, N + 1))                           # the other piece, at every stage
    s.adopt(chosen, hold_steps=3)
    np.testing.assert_array_equal(s.current, chosen)
    # the reference still asks for the port turn; for 3 steps the newest stage keeps +1
    for _ in range(3):
        assert s.signs(STATE, REF, WIND, NORTH_EAST)[1, -1] == 1.0
    after = s.signs(STATE, REF, WIND, NORTH_EAST)
    assert after[1, -1] == -1.0                            # the rule's sign again
    np.testing.assert_array_equal(after[1, 1:N], 1.0)      # entering at the far end
    s.reset()
    assert s.current is None


def _turned_leg(deg: float = 20.0):
    """The beam leg's start, the reference line turned ``deg`` to port (heading up)."""
    leg = beam_leg(0.0)
    course = EAST - np.deg2rad(deg)
    ref = ReferenceWindow.straight_line(np.zeros(2), course, leg.speed, 60.0)
    vals = ref.values.copy()
    vals[:, 2] = course - (leg.reference.values[0, 2] - leg.course)  # the same leeway
    leg.reference = ReferenceWindow(ref.t, vals)
    return leg, course


def _starboard_only(monkeypatch):
    """A sign rule that always asks for a turn to starboard (the wrong piece here)."""
    orig = SignSchedule.end_signs

    def end_signs(self, *args, **kwargs):
        out = orig(self, *args, **kwargs)
        out[1] = 1.0
        return out

    monkeypatch.setattr(SignSchedule, "end_signs", end_signs)


def _off_line(x: np.ndarray, course: float) -> np.ndarray:
    """Distance (m) of the positions from the reference line through the origin."""
    return np.abs(-np.sin(course) * x[:, 0] + np.cos(course) * x[:, 1])


def test_the_cheaper_turn_is_taken_where_the_schedule_forbids_it(monkeypatch):
    _starboard_only(monkeypatch)
    runs = {}
    for choice in ("schedule", "cheaper"):
        leg, course = _turned_leg()
        # the pinned rows' multipliers are about 0.2 here (per normalised unit): below the
        # default threshold, so the test states its own
        c = ConstraintSettings(turn_choice=choice, turn_choice_multiplier=0.1)
        ctrl = NMPC(model(), NMPCSettings(constraints=c, jit=False))
        rec = closed_loop(ctrl, leg, 8.0)
        x = np.array(rec["x"])
        err = np.angle(np.exp(1j * (x[:, 3] - leg.reference.values[0, 2])))
        events = [i.extra["turn_event"] for i in rec["info"] if "turn_event" in i.extra]
        assert not any(i.fallback for i in rec["info"])
        runs[choice] = (err, _off_line(x, course), events, ctrl.n_turn_choices, c)
    err, off, events, n, _ = runs["schedule"]
    # pinned at r >= eps_r: the heading never comes up towards the line's
    assert not events and n == 0
    assert err.min() > np.deg2rad(15.0)
    err_c, off_c, events_c, n_c, c = runs["cheaper"]
    # the port piece is chosen at once, and the heading comes up through the line's
    assert events_c and events_c[0].side == -1 and events_c[0].t < 1.0
    assert n_c == len(events_c)
    assert err_c[: int(4.0 / DT)].min() < 0.0
    assert off_c[-1] < 0.5 * off[-1]
    # one choice per dwell at most: no dithering
    times = np.array([e.t for e in events_c])
    assert np.all(np.diff(times) >= c.turn_choice_dwell - 1e-9)


def test_a_reference_that_needs_no_turn_makes_no_choice():
    leg = beam_leg(0.0)
    c = ConstraintSettings(turn_choice="cheaper", turn_choice_multiplier=0.1)
    ctrl = NMPC(model(), NMPCSettings(constraints=c, jit=False))
    rec = closed_loop(ctrl, leg, 8.0)
    assert ctrl.n_turn_choices == 0
    assert not any("turn_event" in i.extra for i in rec["info"])
    assert not any(i.fallback for i in rec["info"])


def test_the_tree_refuses_the_turn_choice():
    from sailnav.control.multistage import MultistageNMPC
    from sailnav.errors import ConfigError

    c = ConstraintSettings(turn_choice="cheaper")
    with pytest.raises(ConfigError, match="turn_choice.*'schedule'") as err:
        MultistageNMPC(model(), NMPCSettings(constraints=c, jit=False))
    assert err.value.key == "controller.nmpc.constraints.turn_choice"
