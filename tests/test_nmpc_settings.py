"""NMPC settings: bad configuration is a ConfigError at construction, naming key and range."""

import pytest
from nmpc_helpers import model

from sailnav.control.nmpc import NMPC
from sailnav.control.settings import (
    MAX_ITER,
    MAX_ITER_COLD,
    ConstraintSettings,
    NMPCSettings,
    parse_nmpc_settings,
)
from sailnav.errors import ConfigError

SOURCE = "scenario.toml [controller]"

BAD = [
    ({"weights": {"psi": -1.0}}, "weights.psi", "greater than or equal to 0"),
    ({"weights": {"rate_delta_r": -0.5}}, "weights.rate_delta_r", "greater than or equal to 0"),
    ({"constraints": {"slack_l1": -1.0}}, "constraints.slack_l1", "greater than or equal to 0"),
    ({"horizon": 0}, "horizon", "greater than or equal to 1"),
    ({"horizon": 2.5}, "horizon", "integer"),
    ({"solver": "snopt"}, "solver", "'sqpmethod', 'fatrop', 'ipopt' or 'rti'"),
    ({"qpsol": "gurobi"}, "qpsol", "'piqp'"),
    ({"delta_s_bar_min": 1.0, "delta_s_bar_max": 0.5}, "delta_s_bar_max",
     "must be above delta_s_bar_min = 1.0"),
    ({"delta_s_bar_min": 0.7, "delta_s_bar_max": 0.7}, "delta_s_bar_max", "no input is"),
    ({"delta_r_max": 0.0}, "delta_r_max", "greater than 0"),
    ({"constraints": {"eps_v": -0.01}}, "constraints.eps_v", "greater than 0"),
    ({"constraints": {"form": "cubed"}}, "constraints.form", "'sign_locked', 'squared'"),
    ({"constraints": {"scales": {"heave": 1.0}}}, "constraints.scales.heave", "'sway'"),
    ({"dt": -0.2}, "dt", "greater than 0"),
    ({"horizn": 10}, "horizn", "unknown key"),
]


@pytest.mark.parametrize(("data", "key", "text"), BAD)
def test_bad_settings_name_the_key_and_the_range(data, key, text):
    with pytest.raises(ConfigError) as err:
        parse_nmpc_settings(data, SOURCE)
    msg = str(err.value)
    assert err.value.key == key
    assert f"key '{key}'" in msg
    assert text in msg
    assert msg.startswith(SOURCE)


@pytest.mark.parametrize(("data", "key", "text"), BAD[:8])
def test_the_controller_rejects_bad_settings_before_building(data, key, text):
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        NMPC(model(), data)


def test_direct_construction_is_validated_too():
    with pytest.raises(ValueError, match="horizon"):
        NMPCSettings(horizon=0)
    with pytest.raises(ValueError, match="eps_r"):
        ConstraintSettings(eps_r=0.0)


def test_defaults_are_valid_and_documented():
    st = parse_nmpc_settings(None)
    assert st.horizon == 10 and st.dt == pytest.approx(0.2)
    assert st.solver == "sqpmethod" and st.constraints is None and not st.aware
    assert st.iteration_cap == MAX_ITER["sqpmethod"]
    aware = parse_nmpc_settings({"constraints": {}})
    assert aware.aware and aware.constraints == ConstraintSettings()
    off = parse_nmpc_settings({"constraints": {"sway": False, "yaw_rate": False,
                                               "roll": False, "surge": False}})
    assert not off.aware
    assert parse_nmpc_settings({"solver": "ipopt"}).iteration_cap == MAX_ITER["ipopt"]
    assert parse_nmpc_settings({"max_iter": 3}).iteration_cap == 3
    assert parse_nmpc_settings(None).cold_iteration_cap == MAX_ITER_COLD["sqpmethod"]
    assert parse_nmpc_settings({"max_iter": 40}).cold_iteration_cap == 40  # never below
    assert parse_nmpc_settings({"max_iter_cold": 7}).cold_iteration_cap == 7


def test_cold_solves_get_the_cold_cap_and_the_line_search_its_steps():
    from sailnav.control.nmpc import solver_options
    from sailnav.control.ocp import build_ocp

    st = parse_nmpc_settings({"max_iter": 4, "line_search_steps": 12})
    ocp = build_ocp(model().smooth_variant, st)
    _, warm = solver_options(st, ocp)
    _, cold = solver_options(st, ocp, cold=True)
    assert (warm["max_iter"], cold["max_iter"]) == (4, MAX_ITER_COLD["sqpmethod"])
    st7 = parse_nmpc_settings({"max_iter": 4, "max_iter_cold": 7})
    assert solver_options(st7, ocp, cold=True)[1]["max_iter"] == 7
    assert warm["max_iter_ls"] == cold["max_iter_ls"] == 12
    rti = parse_nmpc_settings({"solver": "rti"})
    assert solver_options(rti, ocp)[1]["max_iter_ls"] == 0  # one full step


def test_margin_minima_keep_their_family_columns():
    import numpy as np

    from sailnav.loop.recorder import _margin_minima

    m = np.array([[3.0, 1.0], [2.0, 5.0]])  # rows: stages; columns: roll, surge
    out = _margin_minima(m, ("roll", "surge"))
    np.testing.assert_array_equal(np.isnan(out), [True, True, False, False])
    np.testing.assert_array_equal(out[2:], [2.0, 1.0])
    assert np.isnan(_margin_minima(None, ())).all()
