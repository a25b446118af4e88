"""Sampling, hold and delay on the control clock."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from sailnav.sensing.channel import Channel, Timing, steps, timing


@given(period=st.integers(1, 6), k_samples=st.integers(0, 5))
def test_a_delay_of_k_sample_periods_reads_the_sample_taken_k_samples_earlier(period,
                                                                               k_samples):
    ch = Channel(Timing(period=period, delay=k_samples * period, dt=0.2))
    for n in range(60):
        value = 10.0 * n + 1.0  # the measurement at step n
        r = ch.update(n, np.array([value]) if ch.is_sample_step(n) else None)
        last_sample = period * (n // period)
        want_step = max(0, last_sample - k_samples * period)
        assert r.taken == want_step
        assert r.value[0] == 10.0 * want_step + 1.0
        assert r.new == (n % period == 0 and n >= k_samples * period)


def test_sampling_holds_the_last_sample_between_updates():
    ch = Channel(Timing(period=3, delay=0, dt=0.1))
    got = [ch.update(n, np.array([float(n)]) if n % 3 == 0 else None).value[0]
           for n in range(9)]
    assert got == [0, 0, 0, 3, 3, 3, 6, 6, 6]


def test_a_delay_not_a_multiple_of_the_period_counts_from_the_sample():
    # Sampled every 2 steps, available 3 steps later: step n reads the latest sample s
    # with s + 3 <= n.
    ch = Channel(Timing(period=2, delay=3, dt=0.1))
    got = [ch.update(n, np.array([float(n)]) if n % 2 == 0 else None).taken
           for n in range(10)]
    assert got == [0, 0, 0, 0, 0, 2, 2, 4, 4, 6]


@pytest.mark.parametrize(("rate", "delay", "dt", "want"), [
    ("control", 0.0, 0.2, (1, 0)),
    (5.0, 0.2, 0.2, (1, 1)),
    (10.0, 0.05, 0.2, (1, 0)),
    (1.0, 0.25, 0.2, (5, 1)),
    (2.0, 0.1, 0.2, (3, 1)),      # 2.5 steps and 0.5 step: halves round up
    (1000.0, 0.0, 0.2, (1, 0)),
])
def test_timing_is_the_nearest_whole_number_of_control_steps(rate, delay, dt, want):
    tm = timing(rate, delay, dt)
    assert (tm.period, tm.delay) == want
    assert tm.delay_s == pytest.approx(want[1] * dt)


def test_steps_of_a_whole_multiple_is_exact_despite_rounding_error():
    assert steps(0.6, 0.2) == 3
    assert steps(0.3, 0.1) == 3
