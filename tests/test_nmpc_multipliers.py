"""The multipliers a solve passes on: bounded by ``multiplier_limit``, a cold start's beyond it.

A QP that piqp does not solve leaves multipliers of 1e10 and more, and ``sqpmethod`` takes
its step regardless; carried into the next solve they weight its Hessian by as much
(``docs/nmpc.md``, "Multipliers that blow up"). These tests check where the limit applies:
the next step's warm start, the continuation of a capped solve, and the tree's cold start.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from nmpc_helpers import beam_leg, model

from sailnav.control.base import StepInfo
from sailnav.control.multistage import MultistageNMPC
from sailnav.control.nmpc import NMPC
from sailnav.errors import ConfigError

AWARE = {"jit": False, "constraints": {}}
BLOWN_UP = 1e20  # the size a failed QP leaves (1e10-1e39 in the matrix's runs)


def _one_step(ctrl: NMPC) -> tuple[np.ndarray, StepInfo]:
    leg = beam_leg(offset=2.0)
    ctrl.set_previous_input(leg.u0)
    return ctrl.step(leg.x0, 0.0, leg.reference, leg.wind)


def _adopt_blown_up(ctrl: NMPC, factor: float) -> StepInfo:
    """Solve one step, then adopt that solution again with its multipliers times ``factor``."""
    _, info = _one_step(ctrl)
    assert info.success
    res = ctrl._last_result
    blown = dataclasses.replace(res, lam_x=res.lam_x * factor, lam_g=res.lam_g * factor)
    info = StepInfo(status=blown.status, success=True, iterations=blown.iterations)
    ctrl._adopt(blown, info, np.ones((2, ctrl.horizon + 1)),
                np.ones((ctrl.ocp.n_margins, ctrl.horizon + 1)), np.tile([4.0, np.pi],
                                                                          (ctrl.horizon, 1)))
    return info


@pytest.fixture
def keep_last_result(monkeypatch):
    """Keep each solve's result on the controller (``_last_result``) for the test to read."""
    solve = NMPC._solve

    def recording(self, z0, wind_h, p):
        self._last_result = solve(self, z0, wind_h, p)
        return self._last_result

    monkeypatch.setattr(NMPC, "_solve", recording)


def test_multipliers_above_the_limit_are_replaced_by_a_cold_starts(keep_last_result):
    ctrl = NMPC(model(), AWARE)
    info = _adopt_blown_up(ctrl, BLOWN_UP)
    assert info.extra["multipliers_reset"] and ctrl.n_multiplier_resets == 1
    # the primal point is kept: the plan and the next warm start are the solution's
    assert ctrl._w is ctrl._last_result.w
    np.testing.assert_array_equal(ctrl._lam_x, 0.0)
    np.testing.assert_array_equal(ctrl._lam_g, 0.0)
    z0 = np.r_[beam_leg().x0, ctrl._u_prev]
    w0, lam_x0, lam_g0 = ctrl._warm_start(z0, np.tile([4.0, np.pi], (ctrl.horizon, 1)))
    assert np.all(lam_x0 == 0.0) and np.all(lam_g0 == 0.0)
    assert np.array_equal(w0[ctrl.ocp.u_idx[0]], ctrl._last_result.w[ctrl.ocp.u_idx[1]])


def test_multipliers_within_the_limit_are_carried_unchanged(keep_last_result):
    ctrl = NMPC(model(), AWARE)
    info = _adopt_blown_up(ctrl, 1.0)
    assert "multipliers_reset" not in info.extra and ctrl.n_multiplier_resets == 0
    np.testing.assert_array_equal(ctrl._lam_g, ctrl._last_result.lam_g)
    np.testing.assert_array_equal(ctrl._lam_x, ctrl._last_result.lam_x)
    # the healthy multipliers of this step are far below the default limit of 1e8
    assert np.abs(ctrl._lam_g).max() < 1e6


def test_no_limit_carries_any_multiplier(keep_last_result):
    ctrl = NMPC(model(), {**AWARE, "multiplier_limit": None})
    info = _adopt_blown_up(ctrl, BLOWN_UP)
    assert "multipliers_reset" not in info.extra
    assert np.abs(ctrl._lam_g).max() > 1e8


def test_the_continuation_starts_from_bounded_multipliers():
    """A capped warm solve with blown-up multipliers is continued from a cold start's."""
    ctrl = NMPC(model(), {**AWARE, "max_iter": 1, "continue_iterations": 2})
    _one_step(ctrl)
    ocp = ctrl.ocp
    seen = {}
    n_w, n_g = ocp.n_w, ocp.n_g

    class Capped:
        """A warm solve that stops with a violated row and multipliers of 1e20."""

        def __call__(self, **kw):
            return {"x": kw["x0"], "g": np.full(n_g, 1.0), "f": 0.0,
                    "lam_x": np.full(n_w, BLOWN_UP), "lam_g": np.full(n_g, BLOWN_UP)}

        def stats(self):
            return {"return_status": "Maximum_Iterations_Exceeded", "iter_count": 1,
                    "success": False}

    class Continuation(Capped):
        def __call__(self, **kw):
            seen.update(lam_x0=np.asarray(kw["lam_x0"]), lam_g0=np.asarray(kw["lam_g0"]))
            return super().__call__(**kw)

    ctrl.solver, ctrl._continue_solver = Capped(), Continuation()
    z0 = np.r_[beam_leg().x0, ctrl._u_prev]
    wind_h = np.tile([4.0, np.pi], (ctrl.horizon, 1))
    ctrl._solve(z0, wind_h, np.zeros(ocp.nlp["p"].numel()))
    assert np.all(seen["lam_x0"] == 0.0) and np.all(seen["lam_g0"] == 0.0)


def test_the_trees_cold_multipliers_keep_the_epigraph_weights():
    """A worst-branch tree restarts from its own cold multipliers: the branch weights."""
    tree = MultistageNMPC(model(), {"jit": False},
                          {"branches": 3, "risk": "worst", "statistics": "scenario"})
    lam_x, lam_g, reset = tree._bounded_multipliers(np.full(tree.ocp.n_w, BLOWN_UP),
                                                    np.zeros(tree.ocp.n_g))
    assert reset
    np.testing.assert_array_equal(lam_x, 0.0)
    np.testing.assert_array_equal(lam_g, tree.ocp.initial_multipliers())
    assert lam_g[tree.ocp.epigraph_rows].sum() == pytest.approx(1.0)


@pytest.mark.parametrize("bad", [0.0, -1.0, float("inf"), float("nan")])
def test_a_bad_limit_names_the_key(bad):
    with pytest.raises(ConfigError, match="multiplier_limit"):
        NMPC(model(), {**AWARE, "multiplier_limit": bad})


def test_a_run_records_every_reset_as_an_event_and_counts_them():
    """A limit below every multiplier resets every applied solve; the run counts each."""
    from sailnav.loop.run import run
    from sailnav.study.commands import scenario_path
    from sailnav.study.scenario import load_scenario

    sc = load_scenario(scenario_path("comparison")).with_changes(
        duration=2.0, controller={"kind": "aware",
                                  "nmpc": {"jit": False, "multiplier_limit": 1e-3}})
    res = run(sc, 1)
    resets = [e for e in res.events if e["kind"] == "solver_multipliers_reset"]
    applied = round(res.metrics["duration"] / sc.sim.dt_control) - res.metrics["fallbacks"]
    assert res.metrics["multiplier_resets"] == len(resets) == applied > 0
    # a cold start's multipliers at every step still steer the boat: no solve fails
    assert res.metrics["fallbacks"] == 0 and res.status == "completed"
