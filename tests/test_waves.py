"""Wave force: RMS per DOF, band limit, reproducibility, zero DOFs, nominal magnitudes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sailnav.errors import ConfigError
from sailnav.wind import (
    DEFAULT_BAND_HZ,
    DEFAULT_FRACTIONS,
    Waves,
    WaveSpec,
    nominal_wave_magnitudes,
    parse_wave_spec,
)

NOMINAL = nominal_wave_magnitudes(4.0)


def waves(seed: int = 0, **kw) -> Waves:
    return Waves(kw.pop("nominal", NOMINAL), rng=np.random.default_rng(seed), **kw)


def test_defaults_are_the_papers_percentages_and_periods_3_to_12_s():
    assert DEFAULT_FRACTIONS == (0.10, 0.10, 1.00, 1.00)
    assert DEFAULT_BAND_HZ == pytest.approx((1.0 / 12.0, 1.0 / 3.0))
    w = waves()
    np.testing.assert_allclose(w.rms, np.array(DEFAULT_FRACTIONS) * NOMINAL)


def test_nominal_magnitudes_from_dynamic_pressure_on_the_sail():
    q_a = 0.5 * 1.2 * 170.0 * 4.0**2  # 1632 N
    np.testing.assert_allclose(NOMINAL, [q_a, q_a, q_a * 11.58, q_a * 0.9])
    custom = nominal_wave_magnitudes(
        8.0, rho_air=1.0, sail_area=10.0, sail_height=2.0, yaw_lever=0.5
    )
    np.testing.assert_allclose(custom, [320.0, 320.0, 640.0, 160.0])
    assert nominal_wave_magnitudes(0.0).tolist() == [0.0, 0.0, 0.0, 0.0]


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_rms_per_dof_matches_the_target(seed):
    w = waves(seed)
    t = np.arange(0.0, 3000.0, 0.1)
    f = w.at(t)
    rms = np.sqrt(np.mean(f**2, axis=0))
    np.testing.assert_allclose(rms / w.rms, 1.0, atol=0.05)
    np.testing.assert_allclose(f.mean(axis=0) / w.rms, 0.0, atol=0.05)


def test_spectrum_lies_in_the_band():
    w = waves(4, n_components=32)
    dt, n = 0.25, 2**14  # 4096 s, resolution 2.4e-4 Hz
    f = w.at(dt * np.arange(n))
    win = np.hanning(n)[:, None]
    power = np.abs(np.fft.rfft(f * win, axis=0)) ** 2
    freq = np.fft.rfftfreq(n, dt)
    margin = 4.0 / (n * dt)  # the Hann main lobe is 2 bins wide either side
    inside = (freq >= w.f_min - margin) & (freq <= w.f_max + margin)
    share = power[inside].sum(axis=0) / power.sum(axis=0)
    assert np.all(share > 0.999)
    # And the band is used: power both in its lower and its upper half.
    mid = 0.5 * (w.f_min + w.f_max)
    low = power[(freq >= w.f_min) & (freq < mid)].sum(axis=0)
    high = power[(freq >= mid) & (freq <= w.f_max)].sum(axis=0)
    assert np.all(low > 0.2 * power.sum(axis=0)) and np.all(high > 0.2 * power.sum(axis=0))


def test_frequencies_one_per_sub_band():
    w = waves(5, f_min=0.1, f_max=0.5, n_components=8)
    edges = np.linspace(0.1, 0.5, 9)
    assert np.all((w.frequencies >= edges[:-1]) & (w.frequencies < edges[1:]))


def test_reproducible_by_seed_and_different_seeds_differ():
    t = np.linspace(0.0, 60.0, 601)
    np.testing.assert_array_equal(waves(6).at(t), waves(6).at(t))
    assert not np.allclose(waves(6).at(t), waves(7).at(t))


def test_zero_fraction_gives_zero_and_leaves_the_other_dofs_unchanged():
    t = np.linspace(0.0, 100.0, 1001)
    full = waves(8).at(t)
    part = waves(8, fractions=(0.0, 0.1, 0.0, 1.0)).at(t)
    assert np.all(part[:, 0] == 0.0) and np.all(part[:, 2] == 0.0)
    np.testing.assert_allclose(part[:, [1, 3]], full[:, [1, 3]], rtol=1e-12, atol=1e-9)


def test_vectorised_shapes_and_values():
    w = waves(9)
    assert w.at(3.0).shape == (4,)
    grid = np.linspace(0.0, 30.0, 12).reshape(3, 4)
    out = w.at(grid)
    assert out.shape == (3, 4, 4)
    loop = np.array([w.at(float(x)) for x in grid.ravel()]).reshape(3, 4, 4)
    np.testing.assert_allclose(out, loop, rtol=1e-12, atol=1e-9)
    # Direct sum of cosines (the definition), against the evaluated form.
    t = 7.3
    direct = (w.amplitudes[:, None] * np.cos(2 * np.pi * w.frequencies * t + w.phases)).sum(1)
    np.testing.assert_allclose(w.at(t), direct, rtol=1e-12, atol=1e-9)
    big = w.at(np.linspace(0.0, 10.0, 10_001))  # more than one evaluation chunk
    np.testing.assert_allclose(big[5000], w.at(5.0), rtol=1e-12, atol=1e-9)


@pytest.mark.parametrize(
    ("key", "kwargs"),
    [
        ("fractions[X]", {"fractions": (-0.1, 0.1, 1.0, 1.0)}),
        ("nominal[K]", {"nominal": (1.0, 1.0, -1.0, 1.0)}),
        ("nominal", {"nominal": (1.0, 1.0, 1.0)}),
        ("f_min", {"f_min": 0.3, "f_max": 0.1}),
        ("f_min", {"f_min": 0.2, "f_max": 0.2}),
        ("f_min", {"f_min": 0.0}),
        ("f_max", {"f_max": float("nan")}),
        ("n_components", {"n_components": 0}),
        ("n_components", {"n_components": 2.5}),
    ],
)
def test_bad_wave_parameters_raise_config_error(key, kwargs):
    with pytest.raises(ConfigError) as info:
        waves(**kwargs)
    assert info.value.key == key and f"'{key}'" in str(info.value)
    assert "allowed" in str(info.value) or "must" in str(info.value)


def test_rng_must_be_a_generator():
    with pytest.raises(ConfigError, match="Generator"):
        Waves(NOMINAL, rng=np.random.RandomState(0))


@pytest.mark.parametrize(
    ("key", "kwargs"),
    [
        ("wind_speed", {"wind_speed": -1.0}),
        ("rho_air", {"wind_speed": 4.0, "rho_air": 0.0}),
        ("sail_area", {"wind_speed": 4.0, "sail_area": -1.0}),
        ("yaw_lever", {"wind_speed": 4.0, "yaw_lever": -1.0}),
    ],
)
def test_bad_nominal_inputs(key, kwargs):
    ws = kwargs.pop("wind_speed")
    with pytest.raises(ConfigError) as info:
        nominal_wave_magnitudes(ws, **kwargs)
    assert info.value.key == key


def test_wave_spec_auto_uses_the_scenario_wind_speed_unless_given():
    spec = parse_wave_spec({"nominal": "auto"}, "case.toml")
    np.testing.assert_allclose(spec.nominal_magnitudes(4.0), NOMINAL)
    fixed = parse_wave_spec({"sail": {"wind_speed": 8.0}}, "case.toml")
    np.testing.assert_allclose(fixed.nominal_magnitudes(4.0), 4.0 * NOMINAL)
    with pytest.raises(ConfigError, match="sail.wind_speed"):
        spec.build(np.random.default_rng(0))
    explicit = parse_wave_spec(
        {
            "nominal": [100.0, 200.0, 300.0, 400.0],
            "fractions": [1, 1, 1, 0],
            "band_hz": [0.1, 0.2],
            "n_components": 16,
        },
        "case.toml",
    )
    w = explicit.build(np.random.default_rng(0), 45.0)
    np.testing.assert_allclose(w.rms, [100.0, 200.0, 300.0, 0.0])
    assert (w.f_min, w.f_max, w.n_components) == (0.1, 0.2, 16)
    assert isinstance(WaveSpec().build(np.random.default_rng(0), wind_speed=4.0), Waves)


@pytest.mark.parametrize(
    ("table", "key", "text"),
    [
        ({"fractions": [0.1, -0.1, 1.0, 1.0]}, "waves.fractions", "4 numbers >= 0"),
        ({"fractions": [0.1, 0.1, 1.0]}, "waves.fractions", "4 numbers >= 0"),
        ({"band_hz": [0.3, 0.1]}, "waves.band_hz", "f_min < f_max"),
        ({"band_hz": [0.0, 0.1]}, "waves.band_hz.0", "greater than 0"),
        ({"nominal": "big"}, "waves.nominal", '"auto" or 4 numbers >= 0'),
        ({"nominal": [1.0, 2.0, -3.0, 4.0]}, "waves.nominal", '"auto" or 4 numbers >= 0'),
        ({"n_components": 0}, "waves.n_components", "greater than or equal to 1"),
        ({"sail": {"sail_area": 0.0}}, "waves.sail.sail_area", "greater than 0"),
        ({"amplitude": 1.0}, "waves.amplitude", "unknown key"),
    ],
)
def test_bad_wave_tables_name_file_and_key(table, key, text):
    with pytest.raises(ConfigError) as info:
        parse_wave_spec(table, "case.toml")
    msg = str(info.value)
    assert info.value.key == key and f"case.toml: key '{key}'" in msg
    assert text in msg


def test_rms_is_exact_for_a_single_component_over_whole_periods():
    w = waves(10, nominal=(1.0, 1.0, 1.0, 1.0), fractions=(0.5, 1.0, 2.0, 0.0), n_components=1)
    period = 1.0 / w.frequencies[0]
    t = np.linspace(0.0, 20 * period, 20 * 400, endpoint=False)
    rms = np.sqrt(np.mean(w.at(t) ** 2, axis=0))
    np.testing.assert_allclose(rms, [0.5, 1.0, 2.0, 0.0], rtol=1e-9, atol=1e-12)
    peak = np.abs(w.at(t)).max(axis=0)
    np.testing.assert_allclose(peak, math.sqrt(2.0) * np.array([0.5, 1.0, 2.0, 0.0]), rtol=1e-4)
