"""The planner's result object: lookup rules, NetCDF round trip, plots; the CLI entry."""

import json

import matplotlib.pyplot as plt
import numpy as np
import pytest

from sailnav.errors import ConfigError
from sailnav.planner import PlannerProblem, PlanResult, monte_carlo, rollout, solve
from sailnav.planner.cli import plan_main
from sailnav.wind import ConstantWind


@pytest.fixture(scope="module")
def plan():
    return solve(PlannerProblem.reference(g=2, volatility=0.1, drift=0.05))


def test_value_lookup_at_nodes_and_between(plan):
    g = plan.grid
    i, j = 57, 101
    assert plan.value_at(g.r[i], g.theta[j], 2) == pytest.approx(plan.value[i, 1, j])
    # periodic in theta, 0 inside the target, broadcasting
    assert plan.value_at(g.r[i], g.theta[j] - 2 * np.pi, 2) == pytest.approx(plan.value[i, 1, j])
    assert plan.value_at(0.05, 1.0, 1) == 0.0
    mid = plan.value_at(0.5 * (g.r[i] + g.r[i + 1]), g.theta[j], 1)
    assert mid == pytest.approx(0.5 * (plan.value[i, 0, j] + plan.value[i + 1, 0, j]))
    assert plan.value_at(np.ones((3, 4)), 0.0, [1, 2, 1, 2]).shape == (3, 4)
    with pytest.raises(ConfigError, match="tack"):
        plan.value_at(1.0, 0.0, 3)


def test_policy_rules_are_ordered(plan):
    rng = np.random.default_rng(0)
    r = rng.uniform(0.15, 1.95, 4000)
    th = rng.uniform(-np.pi, np.pi, 4000)
    q = rng.integers(1, 3, 4000)
    sw = {rule: plan.policy_at(r, th, q, rule).switch for rule in ("all", "majority", "any")}
    near = plan.policy_at(r, th, q, "nearest")
    assert np.all(sw["all"] <= sw["majority"]) and np.all(sw["majority"] <= sw["any"])
    assert np.all(sw["all"] <= near.switch) and np.all(near.switch <= sw["any"])
    assert sw["any"].sum() > sw["all"].sum()
    assert np.all(np.isin(near.angle, plan.controls.angle)) and np.all(near.index >= 0)
    g = plan.grid
    node = plan.policy_at(g.r[30], g.theta[7], 1, "nearest")
    assert node.switch == plan.switch[30, 0, 7]
    assert node.index == plan.control[30, 0, 7]


def test_save_load_round_trip(plan, tmp_path):
    path = plan.save(tmp_path / "sub" / "plan.nc")
    assert [p.name for p in path.parent.iterdir()] == ["plan.nc"]  # no temporary left
    back = PlanResult.load(path)
    assert back.problem == plan.problem and back.grid == plan.grid
    assert np.array_equal(back.value, plan.value) and np.array_equal(back.switch, plan.switch)
    assert np.array_equal(back.control, plan.control)
    assert np.array_equal(back.controls.speed, plan.controls.speed)
    assert back.stats == plan.stats and back.metadata["versions"]["numpy"] == np.__version__
    assert back.value_at(1.3, 0.2, 1) == plan.value_at(1.3, 0.2, 1)
    ds = plan.to_dataset()
    assert ds["value"].dims == ("tack", "r", "theta")
    assert json.loads(ds.attrs["problem"])["volatility"] == 0.1
    with pytest.raises(ConfigError, match="not found"):
        PlanResult.load(tmp_path / "missing.nc")


def test_plots(plan):
    mc = monte_carlo(plan, (1.8, 0.0, 1), 20, np.random.default_rng(0), dt=0.02, record=3)
    fig = plan.plot(paths=mc)
    assert len(fig.axes) >= 4
    assert plan.plot_value(2).get_title() == "value, tack 2"
    assert plan.plot_switch(1).get_title() == "switch set, tack 1"
    assert len(mc.plot().axes) == 2
    ref = rollout(plan, (0.0, 0.0), (1.5, 0.3), ConstantWind(4.0, np.pi))
    assert ref.plot(goal=(1.5, 0.3)).get_xlabel() == "East y (m)"
    plt.close("all")


def test_cli_reference_run_writes_plan_and_figures(tmp_path, capsys):
    out = tmp_path / "run"
    rc = plan_main(["--reference", "1", "--sigma", "0.05", "--mc", "40", "--start", "1.8", "0",
                    "1", "--seed", "3", "--out", str(out)])
    assert rc == 0
    names = {p.name for p in out.iterdir()}
    assert {"plan.nc", "problem.toml", "summary.json", "plan.png", "arrival.png"} <= names
    summary = json.loads((out / "summary.json").read_text())
    assert summary["monte_carlo"]["seed"] == 3 and summary["problem"]["volatility"] == 0.05
    assert PlanResult.load(out / "plan.nc").problem.volatility == 0.05
    assert PlannerProblem.from_toml(out / "problem.toml").volatility == 0.05
    assert "sweeps" in capsys.readouterr().out
    plt.close("all")


def test_cli_bad_input_exits_2(tmp_path, capsys):
    assert plan_main([]) == 2
    bad = tmp_path / "bad.toml"
    bad.write_text("[planner]\ntarget_radius = 1.0\nr_max = 0.5\ntack_time = 2\n"
                   "[planner.grid]\ndr = 0.1\ndtheta = 0.1\n")
    assert plan_main([str(bad), "--out", str(tmp_path / "o"), "--no-figures"]) == 2
    assert "target_radius must be < r_max" in capsys.readouterr().err
