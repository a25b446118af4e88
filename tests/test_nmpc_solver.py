"""The NMPC's solver plumbing: problem structure, warm start, failures and fallback."""

import casadi as ca
import numpy as np
import pytest
from nmpc_helpers import beam_leg, closed_loop, model

from sailnav.control.base import StepInfo
from sailnav.control.nmpc import NMPC
from sailnav.control.ocp import NU, NZ


@pytest.mark.parametrize("aware", [False, True])
def test_every_constraint_row_depends_on_one_stage_only(aware):
    """What fatrop's structure detection needs: rows [gap_k; path_k] in stage order."""
    ctrl = NMPC(model(), {"constraints": {} if aware else None})
    ocp = ctrl.ocp
    jac = ca.jacobian(ocp.nlp["g"], ocp.nlp["x"]).sparsity()
    rows, cols = (np.asarray(a) for a in jac.get_triplet())
    n = ctrl.horizon
    stage_of = np.full(ocp.n_w, -1)
    for k in range(n + 1):
        stage_of[ocp.z_idx[k]] = k
        if k < n:
            stage_of[ocp.u_idx[k]] = k
            stage_of[ocp.s_idx[k]] = k
    assert np.all(stage_of >= 0)
    # order of the variables: stage by stage
    assert np.all(np.diff(stage_of) >= 0)
    for r in range(ocp.n_g):
        stages = np.unique(stage_of[cols[rows == r]])
        if ocp.equality[r] and stages.size == 2:  # a shooting gap: z_{k+1} - Phi(z_k, u_k)
            assert stages[1] == stages[0] + 1
        else:
            assert stages.size == 1
    assert sum(ocp.equality) == NZ * (n + 1)  # N gaps and the initial state
    assert ocp.n_w == NZ * (n + 1) + NU * n + sum(len(s) for s in ocp.s_idx)


def test_shift_moves_every_stage_one_step_earlier():
    ctrl = NMPC(model(), {"constraints": {}})
    ocp = ctrl.ocp
    w = np.zeros(ocp.n_w)
    for k, idx in enumerate(ocp.z_idx):
        w[idx] = k
    for k, idx in enumerate(ocp.u_idx):
        w[idx] = 100 + k
    shifted = w[ocp.shift_w]
    for k in range(ctrl.horizon):
        assert np.all(shifted[ocp.z_idx[k]] == k + 1)
    for k in range(ctrl.horizon - 1):
        assert np.all(shifted[ocp.u_idx[k]] == 100 + k + 1)
    assert np.all(shifted[ocp.u_idx[-1]] == 100 + ctrl.horizon - 1)  # last input kept


def test_warm_start_needs_fewer_iterations_than_cold_start():
    leg = beam_leg(offset=2.0)
    warm = NMPC(model(), {"solver": "ipopt"})
    rec = closed_loop(warm, leg, 6.0)
    cold = NMPC(model(), {"solver": "ipopt"})
    it_warm = [i.iterations for i in rec["info"]]
    it_cold = []
    for k, (x, t) in enumerate(zip(rec["x"], rec["t"], strict=True)):
        cold.reset()  # no warm start: the roll-out of the held input, zero multipliers
        cold.set_previous_input(rec["u"][k - 1] if k else leg.u0)
        u, info = cold.step(x, t, leg.reference, leg.wind)
        it_cold.append(info.iterations)
        np.testing.assert_allclose(u, rec["u"][k], atol=2e-2)  # the same problem
    assert sum(it_warm[1:]) < 0.7 * sum(it_cold[1:])
    assert np.median(it_warm[1:]) < np.median(it_cold[1:])


def test_iteration_limit_one_on_a_hard_case_fails_and_falls_back():
    leg = beam_leg(offset=2.0)
    good = NMPC(model(), {})
    bad = NMPC(model(), {"max_iter": 1, "max_iter_cold": 1, "continue_iterations": 0})
    # hard: 25 m off the line, heading 60 deg off the reference
    x = leg.x0.copy()
    x[0] -= 25.0
    x[3] += np.deg2rad(60.0)
    good.set_previous_input(leg.u0)
    u_good, info_good = good.step(leg.x0, 0.0, leg.reference, leg.wind)
    assert info_good.success
    # the capped controller: first a success from the trimmed state, then the hard state
    bad.set_previous_input(leg.u0)
    u0, info0 = bad.step(leg.x0, 0.0, leg.reference, leg.wind)
    plan = info0.extra["plan_u"] if info0.success else None
    u1, info1 = bad.step(x, 0.2, leg.reference, leg.wind)
    assert not info1.success and info1.fallback
    assert info1.status.startswith("failed")
    # from a warm start, a cold retry is tried before giving up
    assert info1.extra["cold_retry"] == info0.success
    assert bad.n_failed == 1 + (not info0.success) and bad.n_steps == 2
    if plan is not None:  # the next input of the shifted previous plan
        np.testing.assert_allclose(u1, plan[1])
    assert np.all(np.isfinite(u1))
    assert abs(u1[0]) <= bad.settings.delta_r_max
    assert bad.settings.delta_s_bar_min <= u1[1] <= bad.settings.delta_s_bar_max


def _hard_second_step(settings: dict) -> tuple[NMPC, np.ndarray, StepInfo]:
    """A trimmed first step, then 25 m off the line with the heading 60 deg off."""
    leg = beam_leg(offset=2.0)
    ctrl = NMPC(model(), settings)
    ctrl.set_previous_input(leg.u0)
    ctrl.step(leg.x0, 0.0, leg.reference, leg.wind)
    x = leg.x0.copy()
    x[0] -= 25.0
    x[3] += np.deg2rad(60.0)
    ctrl.set_previous_input(leg.u0)
    u, info = ctrl.step(x, 0.2, leg.reference, leg.wind)
    return ctrl, u, info


def test_continuation_resumes_a_capped_warm_solve_and_reaches_the_optimum():
    """A warm solve cut off at one iteration goes on from its own iterate, not from scratch.

    The continued solve lands on the optimum a solve with no cap reaches (the problem's, not
    the path's), within the continuation's cap, so no cold start follows.
    """
    capped = {"max_iter": 1, "min_step": 1e-6, "continue_iterations": 0}
    _, _, plain = _hard_second_step(capped)
    assert plain.extra["cold_retry"]  # the premise: one iteration is not enough here
    assert plain.extra["retry"] == "cold"
    ctrl, u, info = _hard_second_step({**capped, "continue_iterations": 60})
    assert info.success and not info.fallback
    assert info.extra["retry"] == "continued" and not info.extra["cold_retry"]
    assert info.iterations <= 1 + 60  # the warm iteration and the continuation only
    _, u_ref, ref = _hard_second_step({"max_iter": 200, "min_step": 1e-6})
    assert ref.success and ref.extra["retry"] == "none"
    np.testing.assert_allclose(u, u_ref, atol=1e-3)


def test_continuation_of_an_aborted_solve_runs_regularised():
    """An eigen-clip solve that aborts is continued with the regularised convexification."""
    ctrl = NMPC(model(), {"continue_iterations": 4})
    cont = ctrl._continue_solver
    assert cont.first is not cont.second
    calls = []

    class Aborting:
        def __call__(self, **kw):
            calls.append("first")
            return {}

        def stats(self):
            return {"return_status": "Maximum_Iterations_Exceeded", "iter_count": 0,
                    "n_call_BFGS": 0, "n_call_nlp_hess_l": 1}

    cont.first = Aborting()
    ocp = ctrl.ocp
    sol = cont(x0=np.zeros(ocp.n_w), p=np.zeros(ocp.nlp["p"].numel()), lbx=ocp.lbx,
               ubx=ocp.ubx, lbg=ocp.lbg, ubg=ocp.ubg)
    assert calls == ["first"] and cont._last is cont.second
    assert "x" in sol
    assert NMPC(model(), {"continue_iterations": 0})._continue_solver is None


@pytest.mark.parametrize("bad_input", ["nan_wind", "nan_state", "bad_reference"])
def test_bad_inputs_never_raise(bad_input):
    leg = beam_leg()
    ctrl = NMPC(model(), {"constraints": {}})
    ctrl.set_previous_input(leg.u0)
    u0, info0 = ctrl.step(leg.x0, 0.0, leg.reference, leg.wind)
    assert info0.success
    x, wind, ref = leg.x0.copy(), leg.wind.copy(), leg.reference
    if bad_input == "nan_wind":
        wind[1] = np.nan
    elif bad_input == "nan_state":
        x[4] = np.nan
    else:
        ref = np.zeros((3, 4))  # wrong shape
    u1, info1 = ctrl.step(x, 0.2, ref, wind)
    assert isinstance(info1, StepInfo)
    assert not info1.success and info1.fallback and ctrl.n_failed == 1
    np.testing.assert_allclose(u1, info0.extra["plan_u"][1])
    # two failures in a row: the plan keeps being played out
    u2, info2 = ctrl.step(x, 0.4, ref, wind)
    np.testing.assert_allclose(u2, info0.extra["plan_u"][2])
    assert ctrl.n_failed == 2
    # and the controller recovers on good data
    u3, info3 = ctrl.step(leg.x0, 0.6, leg.reference, leg.wind)
    assert info3.success and ctrl.n_failed == 2


def test_first_step_failure_uses_a_safe_default():
    ctrl = NMPC(model(), {})
    ctrl.set_previous_input([0.2, 0.4])
    u, info = ctrl.step(np.full(8, np.nan), 0.0, beam_leg().reference, [4.0, np.pi])
    assert info.fallback
    np.testing.assert_allclose(u, [0.0, 0.4])  # rudder amidships, sheet held


def test_step_info_fields_and_reset():
    leg = beam_leg()
    ctrl = NMPC(model(), {"constraints": {}})
    ctrl.set_previous_input(leg.u0)
    u, info = ctrl.step(leg.x0, 0.0, leg.reference, leg.wind)
    n = ctrl.horizon
    assert info.status in ("Solve_Succeeded", "Search_Direction_Becomes_Too_Small",
                           "Maximum_Iterations_Exceeded")
    assert info.success and info.iterations >= 1 and info.solve_time > 0
    assert np.isfinite(info.cost) and info.max_slack >= 0
    assert info.predicted.shape == (n + 1, 8)
    np.testing.assert_allclose(info.predicted[0], leg.x0, atol=1e-9)
    assert info.margins.shape == (n + 1, 4)
    assert info.extra["plan_u"].shape == (n, 2)
    np.testing.assert_allclose(u, info.extra["plan_u"][0])
    assert ctrl.n_steps == 1
    ctrl.reset()
    assert ctrl.n_steps == 0 and ctrl.n_failed == 0


def test_reference_as_array_and_forecast_wind():
    leg = beam_leg()
    ctrl = NMPC(model(), {"wind": "forecast"})
    ctrl.set_previous_input(leg.u0)
    ref = leg.reference.sample(ctrl.horizon_times)
    forecast = np.tile(leg.wind, (ctrl.horizon, 1))
    u1, i1 = ctrl.step(leg.x0, 0.0, ref, leg.wind, forecast)
    ctrl.reset()
    ctrl.set_previous_input(leg.u0)
    u2, i2 = ctrl.step(leg.x0, 0.0, leg.reference, leg.wind)
    assert i1.success and i2.success
    np.testing.assert_allclose(u1, u2, atol=1e-8)


def test_recorder_keeps_each_steps_retry_kind_by_index():
    """The per-step ``retry`` record is the index of ``info.extra["retry"]`` in RETRY_KINDS."""
    from sailnav.control.base import RETRY_KINDS
    from sailnav.loop.recorder import Recorder

    rec = Recorder(4, 10, ("sway",))
    for kind in (*RETRY_KINDS, None):  # None: a controller that reports no retries
        info = StepInfo(status="ok", success=True, iterations=1)
        if kind is not None:
            info.extra["retry"] = kind
        rec.add(0.0, np.zeros(8), np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(4), info)
    assert rec.records()["retry"].tolist() == [0, 1, 2, 0]


def test_chunked_continuation_stops_at_the_first_applied_iterate():
    """``continue_chunk``: the continuation resumes in short calls and stops once applied.

    One call of 60 iterations runs to the optimum; calls of 2 stop at the first iterate whose
    hard rows hold to ``accept_tol``, so they take fewer iterations. That iterate is a
    real-time one, not the optimum: it turns the boat the same way, with the sheet near
    the optimum's.
    """
    capped = {"max_iter": 1, "min_step": 1e-6, "continue_iterations": 60}
    _, u_whole, whole = _hard_second_step(capped)
    ctrl, u, info = _hard_second_step({**capped, "continue_chunk": 2})
    assert whole.extra["retry"] == "continued" and info.extra["retry"] == "continued"
    assert info.success and not info.fallback and not info.extra["cold_retry"]
    assert ctrl._continue_calls == 30
    assert info.iterations < whole.iterations
    assert info.extra["constraint_violation"] <= ctrl.settings.accept_tol
    assert np.sign(u[0]) == np.sign(u_whole[0])
    assert abs(u[1] - u_whole[1]) < 0.05


def test_chunked_continuation_calls_are_capped_by_the_continuation_budget():
    """A chunk larger than the budget is the budget; the calls cover it, rounded up."""
    assert NMPC(model(), {"continue_iterations": 5, "continue_chunk": 2})._continue_calls == 3
    assert NMPC(model(), {"continue_iterations": 4, "continue_chunk": 9})._continue_calls == 1
    assert NMPC(model(), {"continue_iterations": 6})._continue_calls == 1  # one call
