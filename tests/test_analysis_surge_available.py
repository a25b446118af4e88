"""The surge family's "available" form: the thrust at the best sheet exceeds the resistance."""

import numpy as np
import pytest

from sailnav.analysis.margins import Margins, MarginSettings
from sailnav.model.vpp import steady_state
from sailnav.model.yacht import YachtModel


@pytest.fixture(scope="module")
def margins():
    m = YachtModel().smooth_variant
    return (Margins(m, MarginSettings(resistance="table")),
            Margins(m, MarginSettings(resistance="table", surge_form="available")))


@pytest.mark.parametrize("twa", [50.0, 75.0, 90.0, 120.0, 150.0])
def test_available_thrust_is_the_maximum_over_the_sheet(margins, twa):
    applied, available = margins
    m = applied.model
    ss = steady_state(m, 4.0, twa)
    w = np.array([4.0, np.pi])
    f_app, f_av = applied.function("surge"), available.function("surge")
    for fac in (0.7, 1.0, 1.3):
        x = np.array([0, 0, ss["phi"], ss["psi"], ss["u"] * fac, ss["v"], 0, 0])
        sheets = np.deg2rad(np.arange(0.0, 90.01, 0.25))
        best = max(float(f_app(x, [ss["delta_r"], s], w)) for s in sheets)
        got = float(f_av(x, [ss["delta_r"], np.pi / 2], w))
        # the smooth maximum over angle-of-attack settings: within a few newtons
        assert got == pytest.approx(best, abs=0.03 * abs(best) + 15.0)
        # it is never below the applied input's own margin (the applied sheet is a candidate)
        for s in np.deg2rad([0.0, 10.0, 45.0, 90.0]):
            assert float(f_av(x, [ss["delta_r"], s], w)) >= float(
                f_app(x, [ss["delta_r"], s], w)) - 1e-9


def test_easing_the_sheet_keeps_the_available_margin(margins):
    applied, available = margins
    ss = steady_state(applied.model, 4.0, 90.0)
    x = np.array([0, 0, ss["phi"], ss["psi"], ss["u"], ss["v"], 0, 0])
    w = np.array([4.0, np.pi])
    trimmed = [ss["delta_r"], ss["sheet"]]
    eased = [ss["delta_r"], np.pi / 2]
    f_app, f_av = applied.function("surge"), available.function("surge")
    assert float(f_app(x, eased, w)) < -500.0  # the paper's form forbids slowing down
    assert float(f_av(x, eased, w)) == pytest.approx(float(f_av(x, trimmed, w)), abs=10.0)
    assert float(f_av(x, eased, w)) > 0.0


def test_the_available_margin_changes_sign_across_the_polar_speed(margins):
    # With the heading and sheet of a steady state held, a slower hull can accelerate and a
    # much faster one cannot: the margin changes sign between the two.
    _, available = margins
    w = np.array([4.0, np.pi])
    f = available.function("surge")
    for twa in (60.0, 90.0, 135.0):
        ss = steady_state(available.model, 4.0, twa)
        g = [float(f(np.array([0, 0, ss["phi"], ss["psi"], fac * ss["u"], ss["v"], 0, 0]),
                     [ss["delta_r"], ss["sheet"]], w)) for fac in (0.7, 1.3)]
        assert g[0] > 0 > g[1], (twa, g)


def test_bad_surge_settings_are_refused():
    with pytest.raises(ValueError, match="surge_form"):
        MarginSettings(surge_form="max")
    with pytest.raises(ValueError, match="n_sheets"):
        MarginSettings(n_sheets=1)
