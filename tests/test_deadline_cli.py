"""``sailnav plan --objective deadline``: outputs, figures and bad input."""

from __future__ import annotations

import json

import pytest

from sailnav.cli import main
from sailnav.exitcodes import ExitCode
from sailnav.planner import DeadlineResult


def test_plan_deadline_writes_the_plan_the_probabilities_and_the_figures(tmp_path, capsys):
    out = tmp_path / "plan"
    rc = main(["plan", "--reference", "1", "--sigma", "0.1", "--objective", "deadline",
               "--deadline", "55", "--mc", "400", "--start", "1.8", "0", "1", "--seed", "3",
               "--out", str(out)])
    assert rc == ExitCode.OK
    summary = json.loads((out / "summary.json").read_text())["deadline"]
    assert summary["deadline"] == 55.0 and summary["horizon"] == pytest.approx(55.0)
    assert 0.4 < summary["w_start"] < 0.7
    mc = summary["monte_carlo"]
    lo, hi = mc["interval_deadline_policy"]
    assert lo <= mc["p_deadline_policy"] <= hi
    res = DeadlineResult.load(out / "deadline.nc")
    assert res.value_at(1.8, 0.0, 1, 55.0) == pytest.approx(summary["w_start"])
    for name in ("deadline_value.png", "deadline_policy.png", "deadline_cdf.png"):
        assert (out / name).stat().st_size > 0
    assert "deadline policy" in capsys.readouterr().out


@pytest.mark.parametrize("argv", [
    ["--objective", "deadline"],                                  # no deadline
    ["--deadline", "30"],                                         # deadline without objective
    ["--objective", "deadline", "--deadline", "0"],
    ["--objective", "deadline", "--deadline", "nan"],
    ["--objective", "deadline", "--deadline", "30", "--horizon", "20"],
    ["--objective", "deadline", "--deadline", "30", "--ds", "5"],   # ds > tack_time
    ["--objective", "fastest"],
])
def test_bad_deadline_options_exit_2_before_computing(argv, tmp_path, capsys):
    out = tmp_path / "o"
    with pytest.raises(SystemExit) as exc:
        raise SystemExit(main(["plan", "--reference", "1", "--out", str(out), *argv]))
    assert exc.value.code == ExitCode.BAD_INPUT
    assert not (out / "plan.nc").exists()
    assert "solved" not in capsys.readouterr().out
