"""Wind processes: validation, step-size independence, reproducibility, known statistics."""

from __future__ import annotations

import math
import tomllib

import numpy as np
import pytest

from sailnav.errors import ConfigError
from sailnav.wind import (
    BrownianMotion,
    CombinedWind,
    ConstantWind,
    ConstantWindSpec,
    EnvironmentSpec,
    GustySpeed,
    OrnsteinUhlenbeck,
    RealisationRangeError,
    ScriptedShiftWind,
    SDEDirectionWind,
    SDEWindSpec,
    ShiftWindSpec,
    Wind,
    direction_to_from_deg,
    from_deg_from_direction_to,
    parse_environment_spec,
    parse_wind_spec,
)

PI = math.pi


def rng(seed: int = 0) -> np.random.Generator:
    return np.random.default_rng(seed)


def make_winds(seed: int) -> dict[str, Wind]:
    """One of each random wind, all from the same seed."""
    g = rng(seed)
    sde = SDEDirectionWind(4.0, PI, 0.01, 0.05, rng=g, duration=10.0)
    shift_bm = ScriptedShiftWind(4.0, PI, PI + 1.0, 2.0, 10.0, "linear", 0.03, rng=g)
    shift_ou = ScriptedShiftWind(4.0, PI, PI + 1.0, 2.0, 10.0, "cosine", 0.03, 1.5, rng=g)
    gusty = GustySpeed(shift_ou, 0.15, 2.0, rng=g, duration=5.0)
    return {"sde": sde, "shift_bm": shift_bm, "shift_ou": shift_ou, "gusty": gusty}


WIND_NAMES = ("sde", "shift_bm", "shift_ou", "gusty")


# --- protocol and conventions --------------------------------------------------------------


def test_every_class_implements_the_protocol():
    winds = make_winds(0)
    winds["constant"] = ConstantWind(4.0, 0.0)
    winds["combined"] = CombinedWind(direction=winds["sde"], speed=winds["gusty"])
    for w in winds.values():
        assert isinstance(w, Wind)


def test_constant_wind_values_and_shapes():
    w = ConstantWind(4.0, 1.25)
    s = w.at(np.zeros((2, 3)))
    assert s.speed.shape == (2, 3) and s.direction_to.shape == (2, 3)
    assert np.all(s.speed == 4.0) and np.all(s.direction_to == 1.25)
    assert np.ndim(w.at(3.0).speed) == 0
    f = w.forecast(1.0, [1.0, 5.0])
    assert np.all(f.speed == 4.0) and np.all(f.direction_to == 1.25)


@pytest.mark.parametrize("name", WIND_NAMES)
def test_vectorised_shapes(name):
    w = make_winds(1)[name]
    t = np.linspace(0.0, 20.0, 12).reshape(3, 4)
    s = w.at(t)
    assert s.speed.shape == (3, 4) and s.direction_to.shape == (3, 4)
    scalar = w.at(7.0)
    assert np.ndim(scalar.speed) == 0 and np.ndim(scalar.direction_to) == 0


def test_positive_drift_veers_the_from_bearing_and_increases_planner_theta():
    # d beta = a dt with beta the FROM bearing; theta = beta_from - beta_LoS grows for a > 0.
    a = 0.02
    w = SDEDirectionWind(4.0, float(direction_to_from_deg(180.0)), a, 0.0)
    t = np.array([0.0, 10.0])
    beta_deg = from_deg_from_direction_to(w.at(t).direction_to)
    np.testing.assert_allclose(beta_deg, [180.0, 180.0 + math.degrees(a * 10.0)], atol=1e-12)
    beta_los = math.radians(30.0)
    theta = np.deg2rad(beta_deg) - beta_los
    assert theta[1] - theta[0] == pytest.approx(a * 10.0)


# --- realisation: step-size independence and reproducibility -------------------------------


@pytest.mark.parametrize("name", WIND_NAMES)
def test_same_values_whatever_the_sampling_step(name):
    w = make_winds(2)[name]
    # Common times of a 0.05 s and a 0.013 s sampling: multiples of 0.65 s, up to 39 s
    # (beyond the 10 s realised up front, so extension is exercised as well).
    t_a = 0.05 * np.arange(0, 781)
    t_b = 0.013 * np.arange(0, 3001)
    a, b = w.at(t_a), w.at(t_b)
    ia, ib = np.arange(0, 781, 13), np.arange(0, 3001, 50)
    np.testing.assert_allclose(t_a[ia], t_b[ib], rtol=0, atol=1e-12)
    for field in ("speed", "direction_to"):
        np.testing.assert_allclose(getattr(a, field)[ia], getattr(b, field)[ib], rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", WIND_NAMES)
def test_sampling_order_and_scalar_calls_do_not_change_the_realisation(name):
    t = np.linspace(0.0, 50.0, 501)
    fresh = make_winds(3)[name]
    late_first = make_winds(3)[name]
    late_first.at(200.0)  # extends far ahead before anything else is sampled
    ref = fresh.at(t)
    again = late_first.at(t)
    scalars = np.array([late_first.at(float(x)).direction_to for x in t])
    speeds = np.array([late_first.at(float(x)).speed for x in t])
    np.testing.assert_allclose(speeds, ref.speed, rtol=0, atol=1e-12)
    assert np.array_equal(ref.direction_to, again.direction_to)
    assert np.array_equal(ref.speed, again.speed)
    # Scalar calls take a faster path; equal up to the last bit of a cosine.
    np.testing.assert_allclose(scalars, ref.direction_to, rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", WIND_NAMES)
def test_same_seed_same_realisation_different_seed_differs(name):
    t = np.linspace(0.0, 30.0, 301)
    a, b, c = make_winds(4)[name].at(t), make_winds(4)[name].at(t), make_winds(5)[name].at(t)
    assert np.array_equal(a.direction_to, b.direction_to)
    assert np.array_equal(a.speed, b.speed)
    assert not np.allclose(a.direction_to, c.direction_to)


@pytest.mark.parametrize(
    "factory",
    [
        lambda g, d: BrownianMotion(g, sigma=0.7, drift=0.1, duration=d),
        lambda g, d: OrnsteinUhlenbeck(g, std=0.3, correlation_time=2.0, duration=d),
    ],
)
def test_realisation_does_not_depend_on_duration(factory):
    t = np.linspace(0.0, 60.0, 6001)
    long = factory(rng(6), 60.0)(t)
    short = factory(rng(6), 7.3)(t)
    assert np.array_equal(long, short)


def test_grid_values_are_interpolated_linearly():
    p = BrownianMotion(rng(7), sigma=1.0, dt=0.1, duration=1.0)
    v = p.grid_values
    assert v[0] == 0.0 and p.horizon == pytest.approx(1.0)
    assert p(0.3) == pytest.approx(v[3], abs=1e-12)
    assert p(0.35) == pytest.approx(0.5 * (v[3] + v[4]), abs=1e-12)


def test_extend_false_raises_beyond_the_horizon():
    p = BrownianMotion(rng(8), sigma=1.0, duration=5.0, extend=False)
    p([0.0, 2.5, 5.0])
    with pytest.raises(RealisationRangeError, match="horizon"):
        p(5.2)
    w = SDEDirectionWind(4.0, 0.0, 0.0, 0.1, rng=rng(8), duration=5.0, extend=False)
    w.at(5.0)
    with pytest.raises(RealisationRangeError):
        w.at([1.0, 6.0])


def test_extension_continues_the_path_in_chunks():
    p = BrownianMotion(rng(9), sigma=1.0, duration=2.0)
    assert p.horizon == pytest.approx(2.0)
    p(5.5)
    assert p.horizon == pytest.approx(6.0)  # three chunks of 2 s
    assert np.all(np.isfinite(p.grid_values))
    tiny = BrownianMotion(rng(9), sigma=1.0, duration=0.05)  # 12 000 chunks of 5 steps
    t = np.linspace(0.0, 600.0, 1201)
    np.testing.assert_array_equal(tiny(t), BrownianMotion(rng(9), sigma=1.0, duration=600.0)(t))
    with pytest.raises(RealisationRangeError, match="grid steps"):
        p(1e7)


@pytest.mark.parametrize("bad", [-0.1, float("nan"), float("inf")])
def test_bad_times_raise(bad):
    w = make_winds(0)["sde"]
    with pytest.raises(ValueError, match="finite and >= 0"):
        w.at(bad)
    with pytest.raises(ValueError, match="finite and >= 0"):
        w.at([0.0, bad])


def test_rng_draws_do_not_depend_on_sigma():
    # A process consumes the same draws whether or not its noise is on, so later users of
    # the same generator see the same stream.
    g1, g2 = rng(10), rng(10)
    SDEDirectionWind(4.0, 0.0, 0.0, 0.0, rng=g1)
    SDEDirectionWind(4.0, 0.0, 0.0, 0.2, rng=g2)
    assert g1.random() == g2.random()
    g1, g2 = rng(11), rng(11)
    ScriptedShiftWind(4.0, 0.0, 1.0, 0.0, 5.0, rng=g1)
    ScriptedShiftWind(4.0, 0.0, 1.0, 0.0, 5.0, sigma=0.1, correlation_time=2.0, rng=g2)
    assert g1.random() == g2.random()


# --- statistics with known answers ---------------------------------------------------------

N_PATHS = 2000


def test_sde_direction_mean_drift_and_variance():
    a, sigma, d0 = 0.02, 0.05, 1.0
    g = rng(12)
    times = np.array([2.5, 10.0])
    d = np.array(
        [
            SDEDirectionWind(4.0, d0, a, sigma, rng=g, duration=10.0).at(times).direction_to
            for _ in range(N_PATHS)
        ]
    )
    for j, t in enumerate(times):
        x = d[:, j] - d0
        se_mean = sigma * math.sqrt(t / N_PATHS)
        assert abs(x.mean() - a * t) < 4.0 * se_mean
        var = x.var(ddof=1)
        assert abs(var / (sigma**2 * t) - 1.0) < 4.0 * math.sqrt(2.0 / (N_PATHS - 1))
    # Independent increments: Cov(W(s), W(t)) = sigma^2 min(s, t).
    c = np.cov(d[:, 0], d[:, 1])[0, 1]
    assert abs(c / (sigma**2 * times[0]) - 1.0) < 0.15


@pytest.mark.parametrize("dt", [0.01, 2.0])  # dt = tau: the discretisation must be exact
def test_ou_stationary_variance_and_correlation(dt):
    std, tau = 0.3, 2.0
    g = rng(13)
    t = np.array([0.0, 6.0, 8.0])
    x = np.array(
        [
            OrnsteinUhlenbeck(g, std=std, correlation_time=tau, mean=0.5, dt=dt, duration=8.0)(t)
            for _ in range(N_PATHS)
        ]
    )
    tol_var = 4.0 * math.sqrt(2.0 / (N_PATHS - 1))
    for j in range(3):
        assert abs(x[:, j].mean() - 0.5) < 4.0 * std / math.sqrt(N_PATHS)
        assert abs(x[:, j].var(ddof=1) / std**2 - 1.0) < tol_var
    rho = np.corrcoef(x[:, 1], x[:, 2])[0, 1]
    expected = math.exp(-2.0 / tau)
    assert abs(rho - expected) < 4.0 * (1.0 - expected**2) / math.sqrt(N_PATHS)


def test_scripted_shift_endpoints_and_shapes():
    start, end = math.radians(0.0), math.radians(60.0)
    lin = ScriptedShiftWind(4.0, start, end, 5.0, 10.0, "linear")
    cos = ScriptedShiftWind(4.0, start, end, 5.0, 10.0, "cosine")
    for w in (lin, cos):
        d = w.at([0.0, 5.0, 15.0, 100.0]).direction_to
        np.testing.assert_allclose(d, [start, start, end, end], atol=1e-15)
        assert w.at(10.0).direction_to == pytest.approx(0.5 * (start + end))
    assert lin.at(7.5).direction_to == pytest.approx(start + 0.25 * (end - start))
    # The cosine shape has zero rate at both ends, the linear one the constant rate.
    h = 1e-4
    for t_edge in (5.0 + h, 15.0 - h):
        rate_cos = (cos.at(t_edge + h).direction_to - cos.at(t_edge - h).direction_to) / (2 * h)
        assert abs(rate_cos) < 1e-3
    assert (lin.at(8.0).direction_to - lin.at(7.0).direction_to) == pytest.approx(
        (end - start) / 10.0
    )


def test_shift_is_taken_as_written_not_wrapped():
    # The comparison case "180 -> -127 deg" turns by -307 deg as written; 233 deg by +53.
    long_way = ShiftWindSpec(
        speed=4.0, from_deg_start=180.0, from_deg_end=-127.0, shift_duration=45.0
    ).build(rng(), 45.0)
    short_way = ShiftWindSpec(
        speed=4.0, from_deg_start=180.0, from_deg_end=233.0, shift_duration=45.0
    ).build(rng(), 45.0)
    d0, d1 = long_way.at([0.0, 45.0]).direction_to
    assert math.degrees(d1 - d0) == pytest.approx(-307.0)
    d0, d1 = short_way.at([0.0, 45.0]).direction_to
    assert math.degrees(d1 - d0) == pytest.approx(53.0)
    assert from_deg_from_direction_to(d1) == pytest.approx(233.0)


@pytest.mark.parametrize("correlation_time", [None, 2.0])
def test_scripted_shift_with_fluctuation_has_the_script_as_mean(correlation_time):
    start, end, sigma = PI, PI + math.radians(60.0), 0.05
    g = rng(14)
    t = np.array([0.0, 10.0, 20.0])
    d = np.array(
        [
            ScriptedShiftWind(
                4.0,
                start,
                end,
                0.0,
                10.0,
                "cosine",
                sigma,
                correlation_time,
                rng=g,
                duration=20.0,
            )
            .at(t)
            .direction_to
            for _ in range(N_PATHS)
        ]
    )
    script = np.array([start, end, end])
    if correlation_time is None:
        var = sigma**2 * t
    else:
        var = np.full(3, sigma**2 * correlation_time / 2.0)
    se = np.sqrt(np.maximum(var, 1e-30) / N_PATHS)
    assert np.all(np.abs(d.mean(axis=0) - script) <= 4.0 * se + 1e-12)
    nz = var > 0
    ratio = d.var(axis=0, ddof=1)[nz] / var[nz]
    assert np.all(np.abs(ratio - 1.0) < 4.0 * math.sqrt(2.0 / (N_PATHS - 1)))


def test_sigma_for_std_inverts_the_ou_stationary_std():
    sigma = ScriptedShiftWind.sigma_for_std(math.radians(0.2), 3.0)
    assert sigma * math.sqrt(3.0 / 2.0) == pytest.approx(math.radians(0.2))


# --- gusts and composition -----------------------------------------------------------------


def test_gusts_have_the_stated_intensity_and_keep_the_direction():
    base = SDEDirectionWind(5.0, 1.0, 0.01, 0.02, rng=rng(15))
    g = rng(16)
    speeds = np.array(
        [GustySpeed(base, 0.1, 2.0, rng=g, duration=4.0).at(4.0).speed for _ in range(N_PATHS)]
    )
    assert abs(speeds.mean() - 5.0) < 4.0 * 0.5 / math.sqrt(N_PATHS)
    assert abs(speeds.std(ddof=1) / 0.5 - 1.0) < 4.0 * math.sqrt(2.0 / (N_PATHS - 1))
    gusty = GustySpeed(base, 0.1, 2.0, rng=rng(17))
    t = np.linspace(0.0, 30.0, 31)
    np.testing.assert_array_equal(gusty.at(t).direction_to, base.at(t).direction_to)


def test_gust_speed_is_never_negative():
    w = GustySpeed(ConstantWind(3.0, 0.0), 2.0, 0.5, rng=rng(18), duration=20.0)
    s = w.at(np.linspace(0.0, 20.0, 4001)).speed
    assert s.min() == 0.0 and s.max() > 3.0


def test_combined_wind_takes_each_part_from_its_source():
    d = SDEDirectionWind(4.0, 0.3, 0.0, 0.1, rng=rng(19))
    s = GustySpeed(ConstantWind(6.0, 2.0), 0.2, 1.0, rng=rng(20))
    w = CombinedWind(direction=d, speed=s)
    t = np.linspace(0.0, 15.0, 16)
    np.testing.assert_array_equal(w.at(t).direction_to, d.at(t).direction_to)
    np.testing.assert_array_equal(w.at(t).speed, s.at(t).speed)
    f = w.forecast(5.0, t)
    np.testing.assert_array_equal(f.direction_to, d.forecast(5.0, t).direction_to)
    np.testing.assert_array_equal(f.speed, s.forecast(5.0, t).speed)


# --- forecasts -----------------------------------------------------------------------------


def test_sde_forecast_is_the_drift_from_the_current_value():
    w = SDEDirectionWind(4.0, 1.0, 0.03, 0.1, rng=rng(21))
    t0 = 4.0
    t = np.array([1.0, 4.0, 6.0, 14.0])
    f = w.forecast(t0, t)
    d0 = w.at(t0).direction_to
    assert f.direction_to[0] == w.at(1.0).direction_to  # the past is known
    assert f.direction_to[1] == d0
    np.testing.assert_allclose(f.direction_to[2:], d0 + 0.03 * (t[2:] - t0), atol=1e-14)
    np.testing.assert_array_equal(f.speed, 4.0)


def test_shift_forecast_follows_the_script_from_the_current_offset():
    start, end = 0.0, 1.0
    bm = ScriptedShiftWind(4.0, start, end, 2.0, 10.0, "linear", 0.05, rng=rng(22))
    ou = ScriptedShiftWind(4.0, start, end, 2.0, 10.0, "linear", 0.05, 1.0, rng=rng(22))
    t0 = 5.0
    t = np.array([t0, 8.0, 30.0, 200.0])
    for w, decays in ((bm, False), (ou, True)):
        off = w.at(t0).direction_to - w.scripted_direction(t0)
        f = w.forecast(t0, t).direction_to
        assert f[0] == w.at(t0).direction_to
        expected = w.scripted_direction(t) + off * (np.exp(-(t - t0)) if decays else 1.0)
        np.testing.assert_allclose(f, expected, atol=1e-14)
    assert ou.forecast(t0, 200.0).direction_to == pytest.approx(end, abs=1e-12)


def test_gust_forecast_decays_to_the_base_speed():
    w = GustySpeed(ConstantWind(5.0, 0.0), 0.2, 2.0, rng=rng(23))
    f = w.forecast(3.0, [3.0, 1000.0]).speed
    assert f[0] == w.at(3.0).speed
    assert f[1] == pytest.approx(5.0, abs=1e-9)


# --- validation ----------------------------------------------------------------------------

BAD_CONSTRUCTORS = [
    ("speed", lambda: ConstantWind(-1.0, 0.0)),
    ("direction_to", lambda: ConstantWind(1.0, float("nan"))),
    ("speed", lambda: SDEDirectionWind(-4.0, 0.0, 0.0, 0.1, rng=rng())),
    ("sigma", lambda: SDEDirectionWind(4.0, 0.0, 0.0, -0.1, rng=rng())),
    ("duration", lambda: SDEDirectionWind(4.0, 0.0, 0.0, 0.1, rng=rng(), duration=0.0)),
    ("dt", lambda: SDEDirectionWind(4.0, 0.0, 0.0, 0.1, rng=rng(), dt=-0.01)),
    ("rng", lambda: SDEDirectionWind(4.0, 0.0, 0.0, 0.1)),
    ("rng", lambda: SDEDirectionWind(4.0, 0.0, 0.0, 0.1, rng=42)),
    ("shift_duration", lambda: ScriptedShiftWind(4.0, 0.0, 1.0, 0.0, 0.0)),
    ("t_start", lambda: ScriptedShiftWind(4.0, 0.0, 1.0, -1.0, 5.0)),
    ("shape", lambda: ScriptedShiftWind(4.0, 0.0, 1.0, 0.0, 5.0, "square")),
    ("sigma", lambda: ScriptedShiftWind(4.0, 0.0, 1.0, 0.0, 5.0, sigma=-1.0, rng=rng())),
    (
        "correlation_time",
        lambda: ScriptedShiftWind(
            4.0, 0.0, 1.0, 0.0, 5.0, sigma=0.1, correlation_time=0.0, rng=rng()
        ),
    ),
    ("intensity", lambda: GustySpeed(ConstantWind(4.0, 0.0), -0.1, 2.0, rng=rng())),
    ("correlation_time", lambda: GustySpeed(ConstantWind(4.0, 0.0), 0.1, -2.0, rng=rng())),
    ("base", lambda: GustySpeed("wind", 0.1, 2.0, rng=rng())),
    ("std", lambda: OrnsteinUhlenbeck(rng(), std=-1.0, correlation_time=1.0)),
    ("duration", lambda: BrownianMotion(rng(), sigma=1.0, duration=1e9)),
]


@pytest.mark.parametrize(("key", "make"), BAD_CONSTRUCTORS)
def test_bad_specifications_raise_config_error_naming_the_parameter(key, make):
    with pytest.raises(ConfigError) as info:
        make()
    assert info.value.key == key
    assert f"'{key}'" in str(info.value)
    assert "allowed" in str(info.value) or "must" in str(info.value)


# --- specifications (scenario files) -------------------------------------------------------

SCENARIO = """
[wind]
kind = "shift"
speed = 4.0
from_deg_start = 180.0
from_deg_end = 240.0
t_start = 0.0
shift_duration = 10.0
shape = "cosine"
sigma = 0.01
correlation_time = 2.0
gusts = { intensity = 0.1, correlation_time = 3.0 }

[waves]
fractions = [0.10, 0.10, 1.00, 1.00]
nominal = "auto"
"""


def test_scenario_tables_build_the_processes_converting_from_degrees_once():
    spec = parse_environment_spec(tomllib.loads(SCENARIO), "case.toml")
    env = spec.build(rng(24), 20.0)
    assert isinstance(env.wind, GustySpeed)
    script = env.wind.base.scripted_direction(np.array([0.0, 10.0]))
    np.testing.assert_allclose(from_deg_from_direction_to(script), [180.0, 240.0])
    assert env.waves is not None
    np.testing.assert_allclose(env.waves.rms[0], 0.1 * 0.5 * 1.2 * 170.0 * 16.0)
    again = spec.build(rng(24), 20.0)
    t = np.linspace(0.0, 30.0, 61)
    np.testing.assert_array_equal(env.wind.at(t).speed, again.wind.at(t).speed)
    np.testing.assert_array_equal(env.waves.at(t), again.waves.at(t))


def test_constant_and_sde_specs_convert_from_degrees():
    w = parse_wind_spec({"kind": "constant", "speed": 4.0, "from_deg": 0.0}, "f.toml")
    assert isinstance(w, ConstantWindSpec)
    assert float(w.build(rng(), 10.0).at(0.0).direction_to) == pytest.approx(PI)
    s = parse_wind_spec(
        {"kind": "sde", "speed": 4.0, "from_deg": 90.0, "drift": 0.01, "sigma": 0.02}, "f.toml"
    )
    assert isinstance(s, SDEWindSpec)
    built = s.build(rng(), 10.0)
    assert isinstance(built, SDEDirectionWind) and built.sigma == 0.02
    assert built.direction_to0 == pytest.approx(math.radians(90.0) + PI)


def test_spec_round_trips_through_its_dump():
    spec = parse_environment_spec(tomllib.loads(SCENARIO), "case.toml")
    dumped = spec.model_dump(exclude_none=True)
    assert dumped["wind"]["kind"] == "shift" and dumped["wind"]["sigma"] == 0.01
    assert parse_environment_spec(dumped, "resolved.toml") == spec
    assert EnvironmentSpec.model_validate_json(spec.model_dump_json()) == spec


@pytest.mark.parametrize(
    ("table", "key", "text"),
    [
        (
            {"kind": "sde", "speed": -1.0, "from_deg": 0.0},
            "wind.speed",
            "greater than 0",
        ),
        (
            {"kind": "sde", "speed": 1.0, "from_deg": 0.0, "sigma": -0.1},
            "wind.sigma",
            "greater than or equal to 0",
        ),
        ({"kind": "sde", "speed": 1.0, "from_deg": "north"}, "wind.from_deg", "number"),
        (
            {"kind": "sde", "speed": 1.0, "from_deg": 0.0, "sigmaa": 0.1},
            "wind.sigmaa",
            "unknown key",
        ),
        ({"kind": "breeze", "speed": 1.0}, "wind", "'constant', 'sde', 'shift'"),
        ({"speed": 1.0}, "wind", "missing required key 'kind'"),
        (
            {
                "kind": "shift",
                "speed": 1.0,
                "from_deg_start": 0.0,
                "from_deg_end": 1.0,
                "shift_duration": 0.0,
            },
            "wind.shift_duration",
            "greater than 0",
        ),
        (
            {
                "kind": "shift",
                "speed": 1.0,
                "from_deg_start": 0.0,
                "from_deg_end": 1.0,
                "shift_duration": 5.0,
                "shape": "square",
            },
            "wind.shape",
            "'linear' or 'cosine'",
        ),
        (
            {
                "kind": "shift",
                "speed": 1.0,
                "from_deg_start": 0.0,
                "from_deg_end": 1.0,
                "shift_duration": 5.0,
                "correlation_time": -1.0,
            },
            "wind.correlation_time",
            "greater than 0",
        ),
        (
            {
                "kind": "constant",
                "speed": 1.0,
                "from_deg": 0.0,
                "gusts": {"intensity": 0.1, "correlation_time": 0.0},
            },
            "wind.gusts.correlation_time",
            "greater than 0",
        ),
        ({"kind": "constant", "speed": 1.0, "from_deg": float("inf")}, "wind.from_deg", "finite"),
    ],
)
def test_bad_wind_tables_name_file_and_key(table, key, text):
    with pytest.raises(ConfigError) as info:
        parse_wind_spec(table, "case.toml")
    msg = str(info.value)
    assert info.value.key == key and f"case.toml: key '{key}'" in msg
    assert text in msg


def test_build_rejects_a_non_positive_duration():
    spec = SDEWindSpec(speed=4.0, from_deg=0.0, sigma=0.1)
    with pytest.raises(ConfigError, match="'duration'"):
        spec.build(rng(), 0.0)


def test_forecast_view_is_the_drift_line_of_the_sde_wind():
    from sailnav.wind.base import ForecastView

    sde = SDEDirectionWind(4.0, PI, 0.02, 0.05, rng=rng(3), duration=30.0)
    view = ForecastView(sde, 0.0)
    t = np.array([0.0, 5.0, 20.0])
    np.testing.assert_allclose(view.at(t).direction_to, PI + 0.02 * t)  # closed form
    np.testing.assert_allclose(view.at(t).speed, 4.0)
    # the realisation itself wanders off the line (sigma sqrt(20) = 0.22 rad at 20 s)
    assert abs(float(sde.at(20.0).direction_to) - (PI + 0.4)) > 1e-3
    assert isinstance(view, Wind)
