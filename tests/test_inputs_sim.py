"""``sailnav simulate`` / ``sailnav polar``: every argument range-checked, exit codes."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sailnav.cli import main
from sailnav.exitcodes import ExitCode
from sailnav.model.polar import Polar


@pytest.mark.parametrize("args", [
    ["simulate", "--dt", "0"], ["simulate", "--duration", "0"], ["simulate", "--duration", "1e9"],
    ["simulate", "--duration", "nan"], ["simulate", "--wind-speed", "-10"],
    ["simulate", "--wind-speed", "inf"], ["simulate", "--sheet", "1000"],
    ["simulate", "--start-speed", "-1"], ["simulate", "--heading", "nan"],
    ["simulate", "--dt-control", "0"], ["simulate", "--wind-from", "1e300"],
    ["polar", "--tws", "nan"], ["polar", "--tws", "0"], ["polar", "--tws", "-4"],
    ["polar", "--tws", "1e9"], ["polar", "--tws", "four"],
])
def test_bad_arguments_exit_2_with_the_allowed_range(args, capsys):
    with pytest.raises(SystemExit) as ex:
        main(args)
    assert ex.value.code == ExitCode.BAD_INPUT
    assert "allowed" in capsys.readouterr().err


def _no_compute(monkeypatch):
    def fail(*a, **k):
        raise AssertionError("computed before checking the input")

    monkeypatch.setattr("sailnav.sim.simulate.simulate", fail)
    monkeypatch.setattr("sailnav.model.vpp.compute_polar", fail)


def test_combinations_and_output_folder_are_checked_before_computing(tmp_path, capsys,
                                                                     monkeypatch):
    _no_compute(monkeypatch)
    out = ["--out", str(tmp_path / "o")]
    assert main(["simulate", "--duration", "86400", "--dt", "0.01", *out]) == 2
    assert main(["simulate", "--duration", "10", "--dt-control", "30", *out]) == 2
    assert main(["polar", "--tws", "4", "4", *out]) == 2
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["simulate", "--out", str(blocker / "sub")]) == ExitCode.OUTPUT
    assert main(["polar", "--out", str(blocker / "sub")]) == ExitCode.OUTPUT
    err = capsys.readouterr().err
    assert "at most 2e+06" in err and "must not exceed --duration" in err
    assert "distinct" in err and "cannot write there" in err


def test_capsize_exits_abnormal_with_last_valid_state(tmp_path, capsys):
    rc = main(["simulate", "--wind-speed", "40", "--sheet", "90", "--duration", "20",
               "--out", str(tmp_path)])
    assert rc == ExitCode.ABNORMAL
    assert "ended capsized" in capsys.readouterr().err
    assert (tmp_path / "simulation.nc").exists()


def test_completed_simulation_exits_0(tmp_path):
    assert main(["simulate", "--duration", "2", "--out", str(tmp_path)]) == ExitCode.OK


def test_write_failure_exits_4(tmp_path, monkeypatch, capsys):
    from sailnav.sim.result import SimResult

    def broken(self, path):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(SimResult, "save", broken)
    assert main(["simulate", "--duration", "1", "--out", str(tmp_path)]) == ExitCode.OUTPUT
    assert "No space left" in capsys.readouterr().err


def test_polar_without_any_steady_state_is_reported_not_written(tmp_path, monkeypatch, capsys):
    twa = np.arange(0.0, 181.0, 5.0)

    def zeros(model, tws, *a, **k):
        return Polar(twa, np.atleast_1d(tws), np.zeros((twa.size, np.size(tws))))

    monkeypatch.setattr("sailnav.model.vpp.compute_polar", zeros)
    assert main(["polar", "--tws", "4", "--out", str(tmp_path)]) == ExitCode.ABNORMAL
    assert "no sailing state at TWS [4.0]" in capsys.readouterr().err
    assert not (tmp_path / "polar.pol").exists()


class _Reached(Exception):
    pass


_arg_values = st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr),
                        st.integers(-10**20, 10**20).map(str), st.text(max_size=6),
                        st.sampled_from(["0", "-0", "1e-300", "nan", "inf", "-1", "1e9"]))
_options = st.sampled_from(["--wind-speed", "--wind-from", "--heading", "--start-heading",
                            "--start-speed", "--sheet", "--duration", "--dt", "--dt-control"])


@settings(max_examples=50, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(opts=st.lists(st.tuples(_options, _arg_values), min_size=1, max_size=3))
def test_fuzzed_simulate_arguments_exit_2_or_pass_validation(opts, monkeypatch, tmp_path):
    def reached(*a, **k):
        raise _Reached

    monkeypatch.setattr("sailnav.model.yacht.YachtModel", reached)
    monkeypatch.setenv("SAILNAV_DEBUG", "1")  # let the probe exception through main()
    argv = ["simulate", "--out", str(tmp_path)]
    for opt, val in opts:
        argv += [f"{opt}={val}"]
    try:
        rc = main(argv)
    except SystemExit as ex:
        assert ex.code == ExitCode.BAD_INPUT
        return
    except _Reached:
        return
    assert rc == ExitCode.BAD_INPUT
