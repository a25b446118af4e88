"""do-mpc as a peer in the NMPC benchmark (benchmarks/bench_dompc.py): the same problem.

Needs the optional ``bench`` dependencies (``pip install sailnav[bench]``); skipped without.
"""

import sys
import warnings
from functools import lru_cache
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("do_mpc")

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))

from bench_dompc import DoMPC, Loop, Robust, comparison_case, lockstep  # noqa: E402
from nmpc_helpers import model  # noqa: E402

from sailnav.control.nmpc import NMPC  # noqa: E402

pytestmark = pytest.mark.filterwarnings("ignore::FutureWarning", "ignore::UserWarning")


@lru_cache(maxsize=2)
def _sailnav(aware: bool) -> NMPC:
    return NMPC(model(), {"constraints": {} if aware else None})


def _run(ctrl: object, aware: bool, steps: int = 3) -> tuple[Loop, Loop]:
    """``steps`` lockstep steps of sailnav's NMPC and ``ctrl`` on the comparison leg."""
    case = comparison_case(model(), t_end=steps * 0.2)
    s = Loop("sailnav", _sailnav(aware))
    d = Loop("do-mpc", ctrl, NMPC(model(), _sailnav(aware).settings))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        lockstep(model(), case, [s, d])
    return s, d


@pytest.mark.parametrize("aware", [False, True], ids=["baseline", "eq-20"])
def test_dompc_first_inputs_are_sailnavs_on_the_trimmed_leg(aware):
    """Started trimmed on the reference, both controllers hold the trim; the same problem
    (same state and previous input) gives the same input to a small fraction of a degree."""
    ctrl = DoMPC(model(), _sailnav(aware).settings,
                 _sailnav(aware).margin_fn if aware else None)
    assert ctrl.n_m == (4 if aware else 0)
    s, d = _run(ctrl, aware)
    st = ctrl.settings
    assert len(d.rec["time"]) == 3 and all(d.rec["ok"])
    u = d.u_prev
    assert -st.delta_r_max <= u[0] <= st.delta_r_max
    assert st.delta_s_bar_min <= u[1] <= st.delta_s_bar_max
    # the do-mpc input against sailnav's solve of the same problem, in degrees
    assert max(d.rec["du"]) < 0.1
    # both loops stay on the reference (started on it, trimmed)
    assert max(d.rec["err"]) < 0.1 and max(s.rec["err"]) < 0.1
    np.testing.assert_allclose(d.u_prev, s.u_prev, atol=np.deg2rad(0.2))


def test_multistage_with_zero_spread_is_the_standard_mpc():
    """With sigma = 0 the three wind branches coincide: the first input is the standard
    MPC's; with a spread the branches hedge the first input (it changes)."""
    case = comparison_case(model(), t_end=0.2)
    ref, w = case.reference, case.wind(np.array([0.0]))[0]
    std = DoMPC(model(), _sailnav(False).settings)
    flat = DoMPC(model(), _sailnav(False).settings, robust=Robust(0.0, 2.0))
    spread = DoMPC(model(), _sailnav(False).settings, robust=Robust(np.deg2rad(5.0), 2.0))
    assert flat.n_w > 2 * std.n_w
    u = {}
    for name, ctrl in (("std", std), ("flat", flat), ("spread", spread)):
        ctrl.reset(case.x0, case.u0)
        u[name] = ctrl.step(case.x0, 0.0, ref, w).u
    np.testing.assert_allclose(u["flat"], u["std"], atol=1e-6)
    assert np.max(np.abs(u["spread"] - u["std"])) > 1e-4
    np.testing.assert_allclose(Robust(0.1, 4.0).offsets, [0.0, 0.2, -0.2])


def test_multistage_slacks_of_missing_scenarios_are_fixed_at_zero():
    """The tree has one node at stage 0 and three after it: the slacks do-mpc creates for
    the two missing stage-0 scenarios are bounded to 0, the others are free (>= 0)."""
    aware = _sailnav(True)
    ctrl = DoMPC(model(), aware.settings, aware.margin_fn, Robust(np.deg2rad(5.0), 2.0))
    n, n_m = ctrl.settings.horizon, ctrl.n_m
    assert ctrl._eps_idx.size == (1 + 3 * (n - 1)) * n_m
    ub = np.asarray(ctrl.mpc._ub_opt_x.cat).ravel()
    eps = np.asarray(ctrl.mpc.opt_x.f["_eps"])
    unused = np.setdiff1d(eps, ctrl._eps_idx)
    assert unused.size == 2 * n_m
    assert np.all(ub[unused] == 0.0) and np.all(np.isinf(ub[ctrl._eps_idx]))
