"""The [sensing] table and the Sensors the loop calls: known answers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sailnav.errors import ConfigError
from sailnav.model.yacht import YachtModel
from sailnav.sensing import PRESETS, SensingSpec, Sensors, parse_sensing_spec
from sailnav.sensing.estimator import Kinematics
from sailnav.sensing.sensors import DRAWS_PER_STEP

DT = 0.2


@pytest.fixture(scope="module")
def model() -> YachtModel:
    return YachtModel()


# ------------------------------------------------------------------------ the spec
@pytest.mark.parametrize(("data", "key"), [
    ({"gnss": {"sdd": 1.0}}, "gnss.sdd"),
    ({"gnss": {"sd": -1.0}}, "gnss.sd"),
    ({"gnss": {"sd": 1e9}}, "gnss.sd"),
    ({"gnss": {"rate_hz": 0.0}}, "gnss.rate_hz"),
    ({"gnss": {"rate_hz": "fast"}}, "gnss.rate_hz"),
    ({"anemometer": {"delay": float("nan")}}, "anemometer.delay"),
    ({"anemometer": {"angle_bias_deg": float("inf")}}, "anemometer.angle_bias_deg"),
    ({"attitude": {"heading_sd_deg": 90.0}}, "attitude.heading_sd_deg"),
    ({"estimator": {"wind_window": -1.0}}, "estimator.wind_window"),
    ({"gnss": {"sd": True}}, "gnss.sd"),
    ({"speed": {"surge_sd": "0.1"}}, "speed.surge_sd"),
    ({"estimator": {"kind": "kalman"}}, "estimator.kind"),
    ({"estimator": {"wind_filter": "median"}}, "estimator.wind_filter"),
    ({"preset": "great"}, "preset"),
    ({"compass": {}}, "compass"),
])
def test_bad_sensing_keys_are_config_errors_naming_the_key(data, key):
    with pytest.raises(ConfigError) as exc:
        parse_sensing_spec(data, "case.toml")
    assert exc.value.key == key
    assert f"case.toml: key '{key}'" in str(exc.value)


def test_the_default_is_perfect_and_realistic_is_not():
    assert parse_sensing_spec(None).preset == "perfect"
    assert SensingSpec().is_perfect
    assert not SensingSpec(preset="realistic").is_perfect
    assert not SensingSpec(gnss={"sd": 0.5}).is_perfect


def test_explicit_keys_override_the_preset_one_by_one():
    r = SensingSpec(preset="realistic", gnss={"sd": 0.5},
                    estimator={"wind_window": 3.0}).resolved()
    real = PRESETS["realistic"]
    assert r.gnss.sd == 0.5
    assert r.gnss.rate_hz == real.gnss.rate_hz and r.gnss.delay == real.gnss.delay
    assert r.estimator.wind_window == 3.0
    assert r.anemometer == real.anemometer


def test_every_preset_value_is_filled_and_passes_the_bounds():
    for spec in PRESETS.values():
        again = SensingSpec.model_validate(spec.model_dump())
        assert again == spec
        for table in ("gnss", "attitude", "gyro", "speed", "anemometer", "estimator"):
            assert None not in getattr(spec, table).model_dump().values()


# ---------------------------------------------------------------- perfect sensing
def test_perfect_sensing_hands_over_the_truth_bit_for_bit_and_draws_nothing(model):
    rng = np.random.default_rng(5)
    before = rng.bit_generator.state
    s = Sensors(SensingSpec(), model, rng, DT)
    x = np.array([1.0 / 3.0, -2.7, 0.123456789, 7.1, 3.3, 0.17, 0.011, -0.02])
    w = np.array([4.4, 4.0])  # a direction outside (-pi, pi] stays as it is
    for k in range(5):
        obs = s.observe(k * DT, x, np.array([0.1, 0.5]), w)
        assert obs.x_est.tobytes() == x.tobytes()
        assert obs.wind_est.tobytes() == w.tobytes()
        assert obs.x_est is not x
    assert rng.bit_generator.state == before


# ----------------------------------------------------------------- the draw order
def test_imperfect_sensing_draws_ten_normals_per_step_whatever_the_rates(model):
    spec = SensingSpec(preset="realistic", gnss={"rate_hz": 1.0, "delay": 1.0})
    rng = np.random.default_rng(11)
    s = Sensors(spec, model, rng, DT)
    x = np.array([0.0, 0.0, 0.1, 0.5, 3.0, 0.1, 0.0, 0.0])
    for k in range(7):
        s.observe(k * DT, x, np.zeros(2), np.array([5.0, 2.0]))
    ref = np.random.default_rng(11)
    ref.standard_normal(7 * DRAWS_PER_STEP)
    assert rng.bit_generator.state == ref.bit_generator.state


def test_gnss_reading_delayed_by_three_steps_is_the_position_three_steps_earlier(model):
    spec = SensingSpec(preset="realistic", gnss={"sd": 0.0, "rate_hz": "control",
                                                  "delay": 3 * DT})
    s = Sensors(spec, model, np.random.default_rng(0), DT)
    xs = [np.array([0.5 * k, -0.25 * k * k, 0.1, 0.5, 3.0, 0.1, 0.0, 0.0])
          for k in range(10)]
    for k, x in enumerate(xs):
        obs = s.observe(k * DT, x, np.zeros(2), np.array([5.0, 2.0]))
        np.testing.assert_array_equal(obs.readings["gnss"], xs[max(0, k - 3)][:2])


# ------------------------------------------------- zero noise: the filters settle
def _straight(kin: Kinematics, legs: list[tuple[float, np.ndarray]], n: int) -> list:
    """True states sailing leg by leg at constant velocity (position integrated exactly)."""
    out, pos, k = [], np.array([10.0, -20.0]), 0
    for steps_, body in legs:
        for _ in range(steps_):
            x = np.concatenate([pos, body])
            out.append(x)
            pos = pos + DT * kin(x)[:2]
            k += 1
    return out[:n]


_ZERO_TABLES = {
    "gnss": {"sd": 0.0}, "attitude": {"heading_sd_deg": 0.0, "heel_sd_deg": 0.0},
    "gyro": {"roll_rate_sd_deg_s": 0.0, "yaw_rate_sd_deg_s": 0.0},
    "speed": {"surge_sd": 0.0, "sway_sd": 0.0},
    "anemometer": {"speed_sd": 0.0, "speed_sd_fraction": 0.0, "angle_bias_deg": 0.0,
                   "angle_sd_deg": 0.0},
    "estimator": {"kind": "complementary"}}
"""The realistic preset's noise and biases set to zero (rates and delays kept), with the
complementary filter, whose settling these tests check in closed form."""


def test_zero_noise_realistic_sensors_settle_on_the_true_state_and_wind(model):
    spec = SensingSpec(preset="realistic", **_ZERO_TABLES)
    s = Sensors(spec, model, np.random.default_rng(3), DT)
    kin = Kinematics(model)
    # Two legs: a jump in heading, heel and speeds at t = 10 s upsets the dead reckoning
    # and the wind pairing; 60 s later (300 steps, tau = 2 s) both have settled.
    leg1 = np.array([0.15, 0.5, 3.0, 0.2, 0.0, 0.0])
    leg2 = np.array([-0.1, 1.2, 2.5, -0.1, 0.0, 0.0])
    xs = _straight(kin, [(50, leg1), (300, leg2)], 350)
    w = np.array([6.0, -2.3])
    errors, wind_errors = [], []
    for k, x in enumerate(xs):
        obs = s.observe(k * DT, x, np.zeros(2), w)
        errors.append(np.abs(obs.x_est[:2] - x[:2]).max())
        wind_errors.append(np.abs(obs.wind_est - w).max())
    assert errors[49] < 1e-9 and wind_errors[49] < 1e-9  # exact on the first leg
    assert errors[55] > 1e-2 and wind_errors[55] > 1e-3  # upset by the jump
    np.testing.assert_allclose(obs.x_est, xs[-1], rtol=0, atol=1e-9)
    assert obs.wind_est[0] == pytest.approx(6.0, abs=1e-9)
    assert obs.wind_est[1] == pytest.approx(-2.3, abs=1e-9)


# ------------------------------------------------------------- noise statistics
def test_noise_of_many_samples_has_the_stated_sd_and_bias(model):
    n = 4000
    spec = SensingSpec(preset="realistic",
                       gnss={"sd": 2.0, "correlation_time": 0.0, "rate_hz": "control",
                             "delay": 0.0},
                       attitude={"heading_sd_deg": 1.5, "heading_bias_deg": 2.0,
                                 "rate_hz": "control", "delay": 0.0},
                       gyro={"delay": 0.0}, speed={"rate_hz": "control", "delay": 0.0},
                       anemometer={"speed_sd": 0.3, "speed_sd_fraction": 0.04,
                                   "speed_bias": 0.2, "angle_sd_deg": 3.0,
                                   "angle_bias_deg": -1.0, "rate_hz": "control",
                                   "delay": 0.0})
    s = Sensors(spec, model, np.random.default_rng(2024), DT)
    x = np.array([5.0, 6.0, 0.1, 0.4, 3.0, 0.1, 0.0, 0.0])
    w = np.array([7.0, 2.8])
    err = {"gx": [], "gy": [], "hdg": [], "sway": [], "aws": [], "awa": []}
    for k in range(n):
        o = s.observe(k * DT, x, np.zeros(2), w)
        r = o.readings
        err["gx"].append(r["gnss"][0] - x[0])
        err["gy"].append(r["gnss"][1] - x[1])
        err["hdg"].append(np.rad2deg(r["attitude"][1] - x[3]))
        err["sway"].append(r["speed"][1] - x[5])
        err["aws"].append(r["anemometer"][0] - o.wind_apparent_true[0])
        err["awa"].append(np.rad2deg(r["anemometer"][1] - o.wind_apparent_true[1]))
    aws = o.wind_apparent_true[0]
    want = {"gx": (0.0, 2.0), "gy": (0.0, 2.0), "hdg": (2.0, 1.5), "sway": (0.0, 0.1),
            "aws": (0.2, math.hypot(0.3, 0.04 * aws)), "awa": (-1.0, 3.0)}
    for name, (mean, sd) in want.items():
        e = np.asarray(err[name])
        # 4.5 standard errors of the mean and of the sd of n normal samples.
        assert abs(e.mean() - mean) < 4.5 * sd / math.sqrt(n), name
        assert abs(e.std(ddof=1) / sd - 1.0) < 4.5 / math.sqrt(2 * n), name


def test_gnss_gauss_markov_error_has_the_stated_sd_and_lag_one_correlation(model):
    n, tau = 4000, 1.0
    spec = SensingSpec(preset="realistic",
                       gnss={"sd": 2.0, "correlation_time": tau, "rate_hz": "control",
                             "delay": 0.0})
    s = Sensors(spec, model, np.random.default_rng(7), DT)
    x = np.array([0.0, 0.0, 0.0, 0.0, 3.0, 0.0, 0.0, 0.0])
    e = np.array([s.observe(k * DT, x, np.zeros(2), np.array([5.0, 3.0])).readings["gnss"]
                  for k in range(n)])
    a = math.exp(-DT / tau)
    rho = np.mean([np.corrcoef(e[:-1, i], e[1:, i])[0, 1] for i in range(2)])
    assert rho == pytest.approx(a, abs=0.03)
    # The effective sample size of an AR(1) series is n (1 - a) / (1 + a).
    n_eff = 2 * n * (1 - a) / (1 + a)
    assert abs(e.std() / 2.0 - 1.0) < 4.5 / math.sqrt(2 * n_eff)


def test_a_masthead_anemometer_reads_more_wind_and_the_estimate_is_the_same_true_wind(model):
    tables = {**_ZERO_TABLES, "anemometer": {**_ZERO_TABLES["anemometer"], "height": 17.0}}
    spec = SensingSpec(preset="realistic", **tables)
    s = Sensors(spec, model, np.random.default_rng(0), DT)
    x = np.array([0.0, 0.0, 0.2, 0.5, 3.0, 0.1, 0.0, 0.0])
    w = np.array([6.0, 2.9])
    for k in range(5):
        obs = s.observe(k * DT, x, np.zeros(2), w)
    at_sail = Sensors(SensingSpec(), model, np.random.default_rng(0), DT).observe(
        0.0, x, np.zeros(2), w)
    assert obs.wind_apparent_measured[0] > at_sail.wind_apparent_measured[0]
    assert obs.wind_est == pytest.approx(w, abs=1e-9)
