"""Planner inputs: every numeric key bounded, grids estimated before allocation, CLI options."""

import json
import math
import time

import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from sailnav.errors import ConfigError
from sailnav.exitcodes import ExitCode
from sailnav.io import jsonable as json_safe
from sailnav.planner import PlannerProblem, solve
from sailnav.planner.cli import plan_main
from sailnav.planner.result import PlanResult
from sailnav.planner.solver import MAX_TURN_PER_MOVE

INF, NAN = math.inf, math.nan


@pytest.mark.parametrize(("changes", "key"), [
    ({"drift": NAN}, "drift"),
    ({"drift": INF}, "drift"),
    ({"drift": 1e300}, "drift"),
    ({"drift": 1e6}, "drift"),
    ({"volatility": INF}, "volatility"),
    ({"volatility": 1e300}, "volatility"),
    ({"r_max": INF}, "r_max"),
    ({"tack_time": INF}, "tack_time"),
    ({"target_radius": NAN}, "target_radius"),
    ({"solver": {"tol": INF}}, "solver.tol"),
    ({"solver": {"tol": NAN}}, "solver.tol"),
    ({"solver": {"max_sweeps": 10**12}}, "solver.max_sweeps"),
    ({"grid": {"dr": NAN}}, "grid.dr"),
    ({"grid": {"dtheta": INF}}, "grid.dtheta"),
    ({"polar": {"max_speed": INF}}, "polar.max_speed"),
    ({"polar": {"wind_speed": 1e9}}, "polar.wind_speed"),
    ({"grid": {"controls": 10**9}}, "grid"),
])
def test_non_finite_and_huge_values_are_refused_with_the_key(changes, key):
    with pytest.raises(ConfigError) as err:
        PlannerProblem.reference(g=1).with_changes(**changes)
    assert err.value.key == key


def test_reference_200_is_refused_quickly_with_the_estimate_and_the_limit():
    t0 = time.perf_counter()
    with pytest.raises(ConfigError, match=r"about 15282 MB.*max_memory_mb = 2000 MB.*"
                       r"--max-memory"):
        PlannerProblem.reference(g=200)
    assert time.perf_counter() - t0 < 1.0
    # the limit can be raised (validation only: nothing is allocated here)
    assert PlannerProblem.reference(g=200, max_memory_mb=20000).grid.dr == pytest.approx(1e-4)


def test_large_domain_in_a_file_is_refused_naming_the_file(tmp_path):
    f = tmp_path / "far.toml"
    f.write_text("[planner]\ntarget_radius = 2.0\nr_max = 200000.0\ntack_time = 5.0\n"
                 "[planner.grid]\ndr = 0.25\ndtheta = 0.0125\n")
    with pytest.raises(ConfigError) as err:
        PlannerProblem.from_toml(f)
    assert str(f) in str(err.value) and "max_memory_mb" in str(err.value)
    ok = PlannerProblem.from_toml(f, solver={"max_memory_mb": 1e6})
    assert ok.solver.max_memory_mb == 1e6


def test_drift_beyond_the_scheme_bound_is_refused_by_the_solver():
    # reference g = 1: dr = 0.02, s_max = 0.05 -> |a| <= (pi/8) 0.05 / 0.03 = 0.6545 rad/s
    limit = MAX_TURN_PER_MOVE * 0.05 / (1.5 * 0.02)
    with pytest.raises(ConfigError, match=r"key 'drift'.*allowed \|a\| <= 0\.6545") as err:
        solve(PlannerProblem.reference(g=1, drift=5.0))
    assert err.value.key == "drift"
    plan = solve(PlannerProblem.reference(g=1, drift=0.9 * limit).with_changes(r_max=0.5))
    assert plan.stats.converged


@pytest.mark.parametrize("args", [
    ["--seed", "-1"], ["--seed", str(2**63)], ["--sigma", "nan"], ["--sigma", "-1"],
    ["--drift", "inf"], ["--drift", "1e6"], ["--mc", "-3"], ["--dt", "0"], ["--dt", "nan"],
    ["--max-memory", "0"], ["--reference", "0"], ["--reference", "x"],
])
def test_bad_plan_options_exit_2(args, capsys):
    with pytest.raises(SystemExit) as ex:
        plan_main(["--reference", "1", *args] if args[0] != "--reference" else args)
    assert ex.value.code == ExitCode.BAD_INPUT
    assert "allowed" in capsys.readouterr().err


def test_plan_reference_200_exits_2_without_allocating(tmp_path, capsys):
    t0 = time.perf_counter()
    assert plan_main(["--reference", "200", "--out", str(tmp_path)]) == ExitCode.BAD_INPUT
    assert time.perf_counter() - t0 < 2.0
    assert "--max-memory" in capsys.readouterr().err


def test_bad_start_and_unwritable_out_are_refused_before_solving(tmp_path, capsys, monkeypatch):
    def no_solve(*a, **k):
        raise AssertionError("solved before checking the input")

    monkeypatch.setattr("sailnav.planner.cli.solve", no_solve)
    assert plan_main(["--reference", "1", "--mc", "5", "--start", "1.8", "0", "3",
                      "--out", str(tmp_path)]) == ExitCode.BAD_INPUT
    assert plan_main(["--reference", "1", "--mc", "5", "--start", "9", "0", "1",
                      "--out", str(tmp_path)]) == ExitCode.BAD_INPUT
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert plan_main(["--reference", "1", "--out", str(blocker / "sub")]) == ExitCode.OUTPUT
    err = capsys.readouterr().err
    assert "TACK must be 1 or 2" in err and "R must lie in" in err and "--out" in err


def test_write_failure_exits_4_and_json_has_no_nan(tmp_path, monkeypatch, capsys):
    out = tmp_path / "o"
    # one path: the standard error is NaN, which strict JSON cannot hold
    assert plan_main(["--reference", "1", "--mc", "1", "--no-figures", "--out", str(out)]) == 0
    text = (out / "summary.json").read_text()
    summary = json.loads(text, parse_constant=lambda c: pytest.fail(f"{c} in JSON"))
    assert summary["monte_carlo"]["std_error"] is None

    def broken(self, path):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(PlanResult, "save", broken)
    assert plan_main(["--reference", "1", "--no-figures", "--out", str(out)]) == ExitCode.OUTPUT
    assert "No space left" in capsys.readouterr().err


def test_json_safe_turns_non_finite_numbers_into_null():
    import numpy as np

    got = json_safe({"a": NAN, "b": [1.0, INF, np.float64(-INF)], "c": np.array([1.0, NAN])})
    assert json.dumps(got, allow_nan=False) == ('{"a": null, "b": [1.0, null, null], '
                                                '"c": [1.0, null]}')


_values = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**20, 10**20),
                    st.text(max_size=5), st.none(), st.booleans(), st.lists(st.integers(),
                                                                            max_size=2))
_keys = st.sampled_from(["target_radius", "r_max", "tack_time", "drift", "volatility",
                         "grid.dr", "grid.dtheta", "grid.controls", "solver.tol",
                         "solver.max_sweeps", "solver.max_memory_mb", "solver.threads",
                         "solver.gauss_hermite", "polar.wind_speed", "polar.max_speed"])


@settings(max_examples=50, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(key=_keys, value=_values)
@example(key="grid.dr", value=2.225073858507e-311)  # a subnormal: the row count overflows
def test_fuzzed_planner_mapping_loads_or_names_the_key(key, value):
    data = PlannerProblem.reference(g=1).model_dump()
    section, _, leaf = key.rpartition(".")
    (data[section] if section else data)[leaf] = value
    try:
        p = PlannerProblem.from_mapping(data, source="fuzz.toml")
    except ConfigError as exc:
        assert "fuzz.toml" in str(exc) and exc.key is not None
        return
    for name in ("target_radius", "r_max", "tack_time", "drift", "volatility"):
        assert math.isfinite(getattr(p, name))
    assert math.isfinite(p.solver.tol) and math.isfinite(p.grid.dr)


def test_reference_granularity_must_be_a_sensible_integer():
    for g in (0, 1.5, math.inf, "4", True, 10**6):
        with pytest.raises(ConfigError, match="key 'g'"):
            PlannerProblem.reference(g=g)


def test_monte_carlo_refuses_unreachable_starts_and_non_finite_steps():
    import numpy as np

    from sailnav.planner import monte_carlo

    plan = solve(PlannerProblem.reference(g=1).with_changes(r_max=0.5))
    rng = np.random.default_rng(0)
    for kwargs, key in [({"dt": math.nan}, "n_paths"), ({"dt": math.inf}, "n_paths"),
                        ({"dt": 0.01, "t_max": math.inf}, "t_max"),
                        ({"dt": 1e-9, "record": 5}, "record")]:
        with pytest.raises(ConfigError) as err:
            monte_carlo(plan, (0.4, 0.0, 1), 5, rng, **kwargs)
        assert err.value.key == key
    with pytest.raises(ConfigError, match="theta must be finite"):
        monte_carlo(plan, (0.4, math.nan, 1), 5, rng, 0.01)


def test_planner_table_that_is_not_a_table_is_a_config_error(tmp_path):
    f = tmp_path / "p.toml"
    f.write_text('planner = 5\n')
    with pytest.raises(ConfigError, match="must be a table"):
        PlannerProblem.from_toml(f)
    f.write_text('[planner]\npolar = "x"\ntarget_radius = 1.0\nr_max = 5.0\ntack_time = 1.0\n'
                 '[planner.grid]\ndr = 0.1\ndtheta = 0.1\n')
    with pytest.raises(ConfigError, match="key 'polar'"):
        PlannerProblem.from_toml(f)


def test_loading_something_that_is_not_a_plan_is_a_config_error(tmp_path):
    bad = tmp_path / "plan.nc"
    bad.write_bytes(b"\x89HDF\x00garbage")
    for path in (bad, tmp_path):
        with pytest.raises(ConfigError, match=str(path)):
            PlanResult.load(path)
