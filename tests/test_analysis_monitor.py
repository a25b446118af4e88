"""The margin monitor along a trajectory and its plot."""

import numpy as np
import pytest

from sailnav.analysis.margins import FAMILIES, Margins
from sailnav.analysis.monitor import monitor_margins


@pytest.fixture(scope="module")
def margins():
    return Margins()


def _trajectory(n=11):
    t = np.arange(n, dtype=float)
    X = np.zeros((n, 8))
    X[:, 2] = 0.05
    X[:, 3] = np.pi / 2
    X[:, 4] = 2.0
    X[:, 5] = np.where(t <= 4, 0.0, 0.05)  # sway margin violated for t <= 4
    X[:, 7] = 0.01
    U = np.tile([0.0, np.deg2rad(45)], (n, 1))
    W = np.tile([4.0, np.pi], (n, 1))
    return t, X, U, W


def test_time_violated_and_min_margin(margins):
    t, X, U, W = _trajectory()
    tr = monitor_margins(t, X, U, W, margins)
    # Indicator at t = 0..4: four full intervals and one half interval.
    assert tr.time_violated["sway"] == pytest.approx(4.5)
    assert tr.min_margin["sway"] == pytest.approx(-margins.settings.eps_v)
    assert tr.time_violated["yaw_rate"] == 0.0
    assert tr.time_violated["any"] >= tr.time_violated["sway"]
    assert tr.time_violated["all"] <= tr.time_violated["sway"]
    ds = tr.dataset
    assert {f"margin_{f}" for f in FAMILIES} <= set(ds.data_vars)
    assert {"tau_x", "F_rh", "k_x", "aw_angle"} <= set(ds.data_vars)
    np.testing.assert_allclose(ds["margin_roll"], 2.0 * (np.cos(0.05) + 1))
    assert ds.attrs["eps_v"] == margins.settings.eps_v
    summ = tr.summary()
    assert summ["duration_s"] == 10.0
    assert summ["fraction_violated"]["sway"] == pytest.approx(0.45)
    assert "| sway |" in tr.to_markdown()


def test_monitor_input_checks(margins):
    t, X, U, W = _trajectory()
    with pytest.raises(ValueError):
        monitor_margins(t[:-1], X, U, W, margins)
    with pytest.raises(ValueError):
        monitor_margins(t[::-1], X, U, W, margins)


def test_plot(margins, tmp_path):
    t, X, U, W = _trajectory()
    tr = monitor_margins(t, X, U, W, margins)
    fig = tr.plot(path=tmp_path / "margins")
    assert len(fig.axes) >= 5
    assert (tmp_path / "margins.png").exists()
    import matplotlib.pyplot as plt

    plt.close(fig)
