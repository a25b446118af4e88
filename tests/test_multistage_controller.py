"""The multi-stage NMPC controller: today's NMPC for one certain branch, non-anticipative in
every applied solution, wired into scenarios and studies, online statistics, bad settings."""

from __future__ import annotations

import numpy as np
import pytest
from nmpc_helpers import beam_leg, closed_loop, model

from sailnav.control.multistage import MultistageNMPC
from sailnav.control.nmpc import NMPC
from sailnav.errors import ConfigError
from sailnav.wind.estimator import estimate_wind_statistics

TOL_U = 1e-6  # inputs equal to solver tolerance (rad, sheet)
SIGMA10 = np.deg2rad(10.0)  # rad/sqrt(s)

# Interpreted solvers (no compilation in the unit tests); the warm-start iteration cap as
# in real time, so the equality covers the warm start and the tree shift too.
SETTINGS = {"jit": False}
AWARE = {"jit": False, "constraints": {"roll": False, "surge": False}}


class ForecastLeg:
    """The NMPC given the drift forecast ``alpha(t_k) = alpha + a k dt`` (settings.wind)."""

    def __init__(self, ctrl: NMPC, drift: float):
        self.ctrl, self.drift = ctrl, drift

    def __getattr__(self, name):
        return getattr(self.ctrl, name)

    def step(self, x, t, reference, wind):
        n = self.ctrl.horizon
        f = np.column_stack([np.full(n, wind[0]),
                             wind[1] + self.drift * self.ctrl.dt * np.arange(n)])
        return self.ctrl.step(x, t, reference, wind, f)


def _inputs(rec) -> np.ndarray:
    return np.array(rec["u"])


@pytest.mark.parametrize("settings", [SETTINGS, AWARE], ids=["baseline", "aware"])
def test_one_certain_branch_is_todays_nmpc(settings):
    """sigma = 0, M = 1: the tree is the NMPC's problem; same inputs over a closed loop."""
    leg = beam_leg(offset=2.0)
    ref = closed_loop(NMPC(model(), settings), leg, 3.0)
    tree = MultistageNMPC(model(), settings, {"branches": 1, "statistics": "scenario"})
    tree.use_wind_statistics(0.0, 0.0)
    got = closed_loop(tree, leg, 3.0)
    assert not any(i.fallback for i in got["info"])
    assert np.abs(_inputs(got) - _inputs(ref)).max() <= TOL_U


def test_the_default_tree_trusts_no_statistic_it_has_not_measured():
    """Defaults (online statistics, zero prior): until the estimator's window is full the
    three branches are the held measured wind, whatever the scenario's statistics say, so
    the tree steers as today's NMPC does, to the tolerance of three copies of one problem
    solved by the capped SQP (measured 2.6e-4 rad; with the scenario's statistics as the
    prior the sheet differs by 0.017 rad)."""
    leg = beam_leg(offset=2.0)
    ref = closed_loop(NMPC(model(), SETTINGS), leg, 3.0)
    tree = MultistageNMPC(model(), SETTINGS, {"branches": 3})
    assert (tree.multistage.statistics, tree.multistage.prior) == ("online", "zero")
    # the tree's continuation: six iterations in calls of two (the NMPC's: one call of six)
    assert tree._continue_calls == 3
    tree.use_wind_statistics(-0.1, SIGMA10)  # the planner's (a backing, 10 deg/sqrt(s))
    got = closed_loop(tree, leg, 3.0)
    assert {i.extra["wind_statistics"].source for i in got["info"]} == {"prior (zero)"}
    assert np.abs(_inputs(got) - _inputs(ref)).max() <= 1e-3


def test_one_certain_branch_with_drift_is_the_forecast_nmpc():
    """sigma = 0, drift a: the branch is the forecast alpha + a t of the NMPC's forecast mode."""
    a = 0.05
    leg = beam_leg(offset=2.0)
    nmpc = NMPC(model(), {**SETTINGS, "wind": "forecast"})
    ref = closed_loop(ForecastLeg(nmpc, a), leg, 3.0)
    # Three branches with sigma = 0 are three copies of one problem: the same optimum, but
    # the capped SQP's QPs (interior point, eps_abs 1e-7) on the larger problem stop at
    # iterates that differ in the fifth digit (measured 1.4e-5).
    for m, tol in ((1, TOL_U), (3, 1e-4)):
        tree = MultistageNMPC(model(), SETTINGS, {"branches": m, "statistics": "scenario"})
        tree.use_wind_statistics(a, 0.0)
        got = closed_loop(tree, leg, 3.0)
        assert np.abs(_inputs(got) - _inputs(ref)).max() <= tol, m


@pytest.mark.parametrize("rh", [1, 2])
def test_first_inputs_equal_across_branches_in_every_applied_solution(rh):
    leg = beam_leg(offset=2.0)
    tree = MultistageNMPC(model(), SETTINGS, {"branches": 3, "robust_horizon": rh,
                                              "statistics": "scenario"})
    tree.use_wind_statistics(0.0, SIGMA10)
    rec = closed_loop(tree, leg, 3.0)
    applied = [i for i in rec["info"] if not i.fallback]
    assert len(applied) == len(rec["info"])
    spread_later = 0.0
    for info, u in zip(rec["info"], rec["u"], strict=True):
        plans = info.extra["branch_plan_u"]  # (M, N, 2)
        assert plans.shape == (3, tree.horizon, 2)
        for k in range(rh):
            assert np.abs(plans[:, k] - plans[0, k]).max() <= TOL_U
        assert np.abs(info.extra["branch_first_inputs"] - u).max() <= TOL_U
        spread_later = max(spread_later, float(np.abs(plans[:, rh] - plans[0, rh]).max()))
        # the branches fan out symmetrically about the measured direction
        dirs = info.extra["branch_winds"][:, -1, 1]
        assert dirs[0] < dirs[1] < dirs[2]
        assert dirs[2] - dirs[1] == pytest.approx(dirs[1] - dirs[0], abs=1e-12)
        assert info.extra["branch_costs"].shape == (3,)
    assert spread_later > 1e-4  # the later inputs do adapt to their branch


def test_worst_branch_tree_runs_and_is_non_anticipative():
    leg = beam_leg(offset=2.0)
    tree = MultistageNMPC(model(), SETTINGS, {"branches": 3, "risk": "worst",
                                              "statistics": "scenario"})
    tree.use_wind_statistics(0.0, SIGMA10)
    rec = closed_loop(tree, leg, 2.0)
    # One step of the ten falls back: its warm solve aborts in the eigen-clip convexification
    # and the cold retry stops at a NaN of the model in the line search
    # (Non_Regular_Sensitivities); an aborted solve is a failure (docs/multistage.md).
    assert sum(i.fallback for i in rec["info"]) <= 1
    for info in (i for i in rec["info"] if not i.fallback):
        f = info.extra["branch_first_inputs"]
        # equal to the tolerance of an applied iterate's hard rows: after the regularised
        # cold solves of steps 2 and 3 the capped warm solves stop with the shared inputs
        # apart by up to 4e-3 (settings.accept_tol), not to solver tolerance
        assert np.abs(f - f[0]).max() <= tree.settings.accept_tol
        # the reported shortfall is the worst branch's cost above the epigraph bound
        short = info.extra["branch_costs"].max() - info.cost
        assert info.extra["epigraph_shortfall"] == pytest.approx(max(short, 0.0), abs=1e-9)


def test_online_statistics_warm_up_then_estimate():
    """Prior until the window is full, then the rolling estimate of the measured wind."""
    leg = beam_leg(offset=2.0)
    dt = 0.2
    a_true = 0.02
    tree = MultistageNMPC(model(), SETTINGS, {"branches": 3, "statistics": "online",
                                              "window": 1.0, "speed_std": 0.3,
                                              "speed_branches": 1, "prior": "scenario"})
    tree.use_wind_statistics(-0.1, 0.05, 0.0)
    tree.reset()
    tree.set_previous_input(leg.u0)
    x = leg.x0.copy()
    rng = np.random.default_rng(3)
    dirs, speeds, seen = [], [], []
    from sailnav.sim.simulate import Plant

    plant = Plant(model(), lambda t: np.tile(leg.wind, (np.size(t), 1)))
    t = 0.0
    for k in range(10):
        d = np.pi + a_true * k * dt + 0.01 * rng.standard_normal()
        v = 4.0 + 0.1 * rng.standard_normal()
        dirs.append(d)
        speeds.append(v)
        u, info = tree.step(x, t, leg.reference, np.array([v, d]))
        s = info.extra["wind_statistics"]
        seen.append(s.source)
        if k >= 5:  # window of 1 s at 0.2 s: six samples
            want = estimate_wind_statistics(dirs[-6:], dt, speeds[-6:])
            assert s.drift == pytest.approx(want.drift, rel=1e-12)
            assert s.sigma == pytest.approx(want.sigma, rel=1e-12)
            assert s.speed_std == 0.3  # given in m/s
        else:
            assert (s.drift, s.sigma) == (-0.1, 0.05)
        assert not info.fallback
        x, status, msg, t = plant.advance(x, u, t, dt)
        assert status is None, msg
    assert seen[:5] == ["prior (scenario)"] * 5 and seen[5:] == ["online"] * 5
    tree.reset()
    assert tree.estimator.n_samples == 0


def test_speed_branches_make_a_product_tree():
    leg = beam_leg(offset=2.0)
    tree = MultistageNMPC(model(), SETTINGS, {"branches": 3, "speed_branches": 3,
                                              "statistics": "scenario"})
    tree.use_wind_statistics(0.0, SIGMA10, 0.5)
    u, info = tree.step(leg.x0, 0.0, leg.reference, leg.wind)
    assert tree.m == 9 and not info.fallback
    w = info.extra["branch_winds"]
    assert np.allclose(info.extra["branch_weights"].sum(), 1.0)
    # speeds at the end of the ramp: the measured speed +- sqrt(3) x 0.5 m/s
    assert sorted(set(np.round(w[:, -1, 0], 9))) == pytest.approx(
        [4.0 - 0.5 * np.sqrt(3) * 0.9, 4.0, 4.0 + 0.5 * np.sqrt(3) * 0.9])


# ------------------------------------------------------------------ scenarios and studies
def _comparison(**changes):
    from sailnav.study.commands import scenario_path
    from sailnav.study.scenario import load_scenario

    sc = load_scenario(scenario_path("comparison"))
    return sc.with_changes(**changes) if changes else sc


@pytest.mark.parametrize(
    ("table", "key"),
    [({"branches": 12}, "controller.multistage.branches"),
     ({"branchez": 3}, "controller.multistage.branchez"),
     ({"risk": "cvar"}, "controller.multistage.risk"),
     ({"tau": -1.0}, "controller.multistage.tau"),
     ({"statistics": "oracle"}, "controller.multistage.statistics"),
     ({"speed_std": "storm"}, "controller.multistage.speed_std"),
     ({"window": 0.0}, "controller.multistage.window"),
     ({"branches": 9, "speed_branches": 9}, "controller.multistage"),
     ({"robust_horizon": 11}, "controller"),
     ({"branches": 3.0}, "controller.multistage.branches")],
)
def test_bad_multistage_settings_name_the_key(table, key):
    with pytest.raises(ConfigError) as err:
        _comparison(controller={"kind": "multistage", "multistage": table})
    assert f"'{key}" in str(err.value)


def test_scenario_kind_multistage_resolves():
    sc = _comparison(controller={"kind": "multistage"})
    ms = sc.controller.multistage
    assert (ms.branches, ms.robust_horizon, ms.risk, ms.tau) == (3, 1, "mean", "horizon")
    assert sc.controller.nmpc_settings().aware  # controllability rows on by default
    off = _comparison(controller={"kind": "multistage", "multistage": {"aware": False}})
    assert not off.controller.nmpc_settings().aware
    # other kinds do not carry the table (their run identities are unchanged)
    assert "multistage" not in _comparison().resolved()["controller"]
    assert sc.resolved()["controller"]["multistage"]["branches"] == 3


def test_scenario_statistics_are_the_planners():
    from sailnav.study.cache import wind_statistics

    sc = _comparison(controller={"kind": "multistage"})
    assert wind_statistics(sc) == (pytest.approx(-0.11906), pytest.approx(0.00349), 0.0)
    un = sc.with_changes(wind={"drift": 0.0}, planner={"reference_wind": "planner",
                                                       "drift": -0.05})
    assert wind_statistics(un)[0] == pytest.approx(-0.05)
    gusty = sc.with_changes(wind={"speed": 2.5, "gusts": {"intensity": 0.2,
                                                          "correlation_time": 5.0}})
    assert wind_statistics(gusty)[2] == pytest.approx(0.5)


def test_study_controller_entry_takes_a_multistage_table(tmp_path):
    from sailnav.study.spec import load_study

    path = tmp_path / "s.toml"
    path.write_text(
        'name = "ms"\nn_seeds = 2\n'
        f'scenarios = ["{_comparison().source}"]\n'
        '[[controllers]]\nkind = "aware"\n'
        '[[controllers]]\nkind = "multistage"\nlabel = "ms5"\nmultistage = { branches = 5 }\n')
    study = load_study(path)
    cells = {c.controller: c for c in study.cells}
    assert cells["ms5"].scenario.controller.multistage.branches == 5
    path.write_text(path.read_text().replace("branches = 5", "branches = 0"))
    with pytest.raises(ConfigError, match="branches"):
        load_study(path)


@pytest.mark.slow
def test_closed_loop_run_of_a_multistage_scenario():
    """The comparison leg (compiled tree, M = 3, aware) completes with at most 2 fallbacks.

    Slow on a fresh cache: compiling the tree takes about 3 minutes (10 s once cached).
    """
    from sailnav.study.closedloop import run

    sc = _comparison(controller={"kind": "multistage"}, duration=20.0)
    res = run(sc)
    m = res.metrics
    assert res.status in ("completed", "arrived")
    assert m["fallbacks"] <= 2
    assert np.isfinite(m["solve_ms_median"])


def test_shipped_multistage_study_is_the_robustness_matrix_stochastic_cells():
    from sailnav.study.commands import study_path
    from sailnav.study.spec import load_study

    st = load_study(study_path("multistage"))
    rob = load_study(study_path("robustness"))
    assert st.controller_names == ["aware", "multistage", "multistage_scenario"]
    assert st.scenario_names == ["sigma10", "light_gusty", "unexpected"]
    assert st.seeds == rob.seeds[: len(st.seeds)]  # the matrix's seeds: paired with it
    mine = {(c.scenario_name, c.controller): c.scenario for c in st.cells}
    theirs = {(c.scenario_name, c.controller): c.scenario for c in rob.cells}
    for cell in st.scenario_names:
        want = theirs[(f"{cell}-nominal-perfect", "aware")]
        got = mine[(cell, "aware")]
        assert got.resolved() | {"name": ""} == want.resolved() | {"name": ""}, cell
        ms = mine[(cell, "multistage")].controller
        assert ms.kind == "multistage" and ms.nmpc_settings().aware
        assert ms.multistage.statistics == "online"
        assert mine[(cell, "multistage_scenario")].controller.multistage.statistics == \
            "scenario"


def test_run_command_takes_the_multistage_controller():
    from sailnav.cli import _parser
    from sailnav.study.commands import prepare

    args = _parser().parse_args(["run", "comparison", "--controller", "multistage"])
    sc = prepare(args.scenario, args.controller)
    assert sc.controller.kind == "multistage" and sc.controller.multistage.branches == 3


# Timings of the machine, not of the run: every other variable of a run is a function of
# (scenario, seed).
_TIMINGS = ("solve_time", "solver_time", "step_time", "cpu_time")


def test_the_same_run_twice_in_a_process_is_bit_identical():
    """(scenario, seed) twice with the cached, reset tree: the same run, bit for bit.

    ``tacking_stochastic`` (the branches differ), seed 3: in its first second sqpmethod's
    eigen-clip convexification aborts, warm and cold, first without a status, in the second
    run with the stale status of the solver's previous call
    (:func:`~sailnav.control.nmpc.solver_stats`).
    """
    from sailnav.loop import run
    from sailnav.study.commands import scenario_path
    from sailnav.study.scenario import load_scenario

    sc = load_scenario(scenario_path("tacking_stochastic")).with_changes(
        duration=1.0, controller={"kind": "multistage", "nmpc": {"jit": False},
                                  "multistage": {"statistics": "scenario"}})
    a, b = run(sc, 3).data, run(sc, 3).data
    assert a["delta_r"].size == 6
    for k in a.data_vars:
        if k not in _TIMINGS:
            np.testing.assert_array_equal(a[k].values, b[k].values, err_msg=k)


def _one_block_sqp():
    """An sqpmethod whose eigen-clip fails at ``q = 0`` (dense 3 x 3 Hessian block, at most
    one QR sweep) and converges at ``q = 1`` (the identity: no sweep needed)."""
    import casadi as ca

    x, q = ca.MX.sym("x", 3), ca.MX.sym("q")
    h = ca.DM([[2.0, 1.0, 0.0], [1.0, 2.0, 1.0], [0.0, 1.0, 2.0]]) * (1 - q) + ca.DM.eye(3) * q
    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g")
    hess = ca.Function("hess_fn", [x, q, lam_f, lam_g], [ca.densify(lam_f * h)])
    quiet = {"print_iter": False, "print_header": False, "print_info": False,
             "error_on_fail": False}
    return ca.nlpsol("one_block", "sqpmethod",
                     {"x": x, "p": q, "f": 0.5 * ca.bilin(h, x, x), "g": ca.sum1(x)},
                     {"hess_lag": hess, "convexify_strategy": "eigen-clip", "max_iter_eig": 1,
                      "qpsol": "qrqp", "qpsol_options": quiet, "print_header": False,
                      "print_iteration": False, "print_status": False,
                      "error_on_fail": False, "print_time": False})


def test_an_aborted_sqp_call_is_reported_as_aborted_whatever_ran_before():
    """sqpmethod keeps the previous call's status through an abort; solver_stats does not."""
    from sailnav.control.nmpc import ABORTED, solver_stats

    solver = _one_block_sqp()
    seen = []
    for q in (0.0, 1.0, 0.0):
        sol = solver(x0=1.0, p=q, lbg=1.0, ubg=1.0)
        seen.append((solver_stats(solver), np.array(sol["x"]).ravel()))
    first, ok, again = seen
    assert first[0]["return_status"] == ABORTED and not first[0]["success"]
    assert ok[0]["return_status"] == "Solve_Succeeded" and ok[0]["success"]
    np.testing.assert_allclose(ok[1], np.full(3, 1 / 3), atol=1e-9)  # min |x|^2, sum x = 1
    # CasADi's own statistics of the third call: the second call's status, no iteration
    raw = solver.stats()
    assert raw["return_status"] == "Solve_Succeeded" and raw["iter_count"] == 0
    assert again[0]["return_status"] == ABORTED and not again[0]["success"]
    assert again[0]["stale_status"] == "Solve_Succeeded"
    np.testing.assert_array_equal(again[1], np.ones(3))  # the initial guess, unchanged
