"""The estimator's filters: known answers for the true-wind filter and the EKF."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sailnav.model.yacht import YachtModel
from sailnav.sensing import SensingSpec, Sensors
from sailnav.sensing.estimator import WindFilter, gain

DT = 0.2


@pytest.fixture(scope="module")
def model() -> YachtModel:
    return YachtModel()


def _ramp(k: int) -> np.ndarray:
    return np.array([3.0 + 0.05 * k, -4.0 + 0.02 * k])


@pytest.mark.parametrize("n", [1, 2, 3, 10, 50])
def test_the_linear_wind_filter_follows_a_linear_change_without_lag(n):
    f = WindFilter(n, "linear")
    for k in range(80):
        out = f.update(_ramp(k))
        want = _ramp(k)
        assert out[0] == pytest.approx(math.hypot(*want), abs=1e-12)
        assert out[1] == pytest.approx(math.atan2(want[1], want[0]), abs=1e-12)


@pytest.mark.parametrize("n", [1, 4, 25])
def test_the_mean_wind_filter_lags_a_linear_change_by_half_its_window(n):
    f = WindFilter(n, "mean")
    for k in range(60):
        out = f.update(_ramp(k))
    want = _ramp(59 - (n - 1) / 2)
    assert out[0] == pytest.approx(math.hypot(*want), abs=1e-12)
    assert out[1] == pytest.approx(math.atan2(want[1], want[0]), abs=1e-12)


def test_filter_weights_sum_to_one_and_the_line_reads_the_newest_end():
    for m in (1, 2, 3, 7, 50):
        for method in ("mean", "linear"):
            w = WindFilter(m, method).weights(m)
            assert w.sum() == pytest.approx(1.0, abs=1e-12)
        w = WindFilter(m, "linear").weights(m)
        assert w @ np.arange(m) == pytest.approx(m - 1, abs=1e-9)


def test_the_complementary_gain_is_one_minus_exp_of_period_over_tau():
    assert gain(0.2, 0.0) == 1.0
    assert gain(0.2, 2.0) == pytest.approx(1.0 - math.exp(-0.1), abs=1e-15)


# --------------------------------------------------------------------------- EKF
def _model_run(model: YachtModel, x0: np.ndarray, u: np.ndarray, w: np.ndarray,
               n: int) -> list[np.ndarray]:
    """The model's own trajectory: 4 RK4 steps of 0.05 s per control interval."""
    w3, d3 = np.tile(w[:, None], (1, 3)), np.zeros((4, 3))
    xs, x = [], x0.copy()
    for _ in range(n):
        xs.append(x.copy())
        for _ in range(4):
            x = np.asarray(model.rk4(x, u, w3, d3, 0.05)).ravel()
    return xs


_ZERO = {"gnss": {"sd": 0.0}, "attitude": {"heading_sd_deg": 0.0, "heel_sd_deg": 0.0},
         "gyro": {"roll_rate_sd_deg_s": 0.0, "yaw_rate_sd_deg_s": 0.0},
         "speed": {"surge_sd": 0.0, "sway_sd": 0.0},
         "anemometer": {"speed_sd": 0.0, "speed_sd_fraction": 0.0, "angle_bias_deg": 0.0,
                        "angle_sd_deg": 0.0}}


def test_a_zero_noise_ekf_recovers_the_model_state_after_a_jump_it_did_not_predict(model):
    spec = SensingSpec(preset="realistic", estimator={"kind": "ekf"}, **_ZERO)
    s = Sensors(spec, model, np.random.default_rng(0), DT)
    u, w = np.array([0.05, 0.6]), np.array([5.0, 2.2])
    xs = _model_run(model, np.array([0.0, 0.0, 0.0, 0.3, 2.0, 0.0, 0.0, 0.0]), u, w, 120)
    jump = np.array([4.0, -3.0, 0, 0, 0, 0, 0, 0])
    xs = [x + (jump if k >= 40 else 0.0) for k, x in enumerate(xs)]
    errs = []
    for k, x in enumerate(xs):
        obs = s.observe(k * DT, x, u if k else np.zeros(2), w)
        errs.append(np.abs(obs.x_est - x).max())
    assert errs[39] < 1e-9  # exact before the jump: the prediction is the model
    assert errs[40] > 1.0   # the jump is seen one GNSS delay later
    np.testing.assert_allclose(obs.x_est, xs[-1], rtol=0, atol=1e-9)
    assert obs.wind_est[0] == pytest.approx(5.0, abs=1e-9)
    assert obs.wind_est[1] == pytest.approx(2.2, abs=1e-9)


def test_the_ekf_filters_attitude_and_speed_noise_below_the_sensors(model):
    spec = SensingSpec(preset="realistic", estimator={"kind": "ekf"})
    s = Sensors(spec, model, np.random.default_rng(1), DT)
    u, w = np.array([0.0, 0.6]), np.array([5.0, 2.2])
    xs = _model_run(model, np.array([0.0, 0.0, 0.0, 0.3, 2.0, 0.0, 0.0, 0.0]), u, w, 250)
    err = np.array([s.observe(k * DT, x, u if k else np.zeros(2), w).x_est - x
                    for k, x in enumerate(xs)])[50:]
    rms = np.sqrt((err**2).mean(axis=0))
    assert rms[3] < 0.5 * np.deg2rad(1.5)   # heading
    assert rms[4] < 0.5 * 0.1 and rms[5] < 0.5 * 0.1  # surge, sway


def test_a_prediction_that_is_not_finite_restarts_the_ekf_from_the_readings(model):
    from sailnav.sensing.channel import Reading
    from sailnav.sensing.ekf import ExtendedKalmanFilter

    ekf = ExtendedKalmanFilter(model, DT, np.full(8, 1e-2), 1)
    vals = {"gnss": [1.0, 2.0], "attitude": [0.1, 0.2], "speed": [3.0, 0.1],
            "gyro": [0.0, 0.01]}
    rd = {n: Reading(np.array(v), 0, False) for n, v in vals.items()}
    ekf.update(0, rd, np.zeros(2), np.array([5.0, 2.0]))
    x = ekf.update(1, rd, np.zeros(2), np.array([np.nan, 2.0]))
    np.testing.assert_array_equal(x, [1.0, 2.0, 0.1, 0.2, 3.0, 0.1, 0.0, 0.01])


def test_the_ekf_prediction_is_the_model_step_and_its_jacobian_built_once_per_model(model):
    from sailnav.sensing.ekf import prediction_function

    f = prediction_function(model, DT)
    assert prediction_function(model, DT) is f
    assert prediction_function(YachtModel(), DT) is not f
    x0, u, w = np.array([0.0, 0.0, 0.05, 0.3, 2.0, 0.1, 0.0, 0.02]), np.array([0.1, 0.6]), \
        np.array([5.0, 2.2])
    xn, jac = (np.asarray(v) for v in f(x0, u, w))
    np.testing.assert_allclose(xn.ravel(), _model_run(model, x0, u, w, 2)[1], rtol=0,
                               atol=1e-12)
    h = 1e-6
    for i in range(8):
        dx = np.zeros(8)
        dx[i] = h
        fd = (_model_run(model, x0 + dx, u, w, 2)[1] - _model_run(model, x0 - dx, u, w, 2)[1])
        np.testing.assert_allclose(jac[:, i], fd / (2 * h), rtol=1e-5, atol=1e-6)
