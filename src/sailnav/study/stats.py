"""Statistics of a study: per-cell summaries, paired differences, seeded bootstrap intervals.

Confidence intervals are percentile-bootstrap intervals (``B`` resamples with replacement
of the runs, or of the seed pairs for paired differences). Each interval draws from its
own generator, seeded by ``SeedSequence([seed, crc32(label)])`` with ``label`` naming the
cell, the metric and the statistic, so every number is reproducible and independent of the
order in which cells are summarised.
"""

from __future__ import annotations

import math
import zlib
from collections.abc import Callable, Sequence

import numpy as np
from scipy.special import ndtri

__all__ = [
    "FAILURE_STATUSES",
    "PAIRED_METRICS",
    "SUMMARY_METRICS",
    "bootstrap_ci",
    "cell_counts",
    "describe",
    "label_rng",
    "paired_difference",
    "paired_ratio",
    "wilson_interval",
]

SUMMARY_METRICS = ("final_distance", "min_distance", "min_distance_estimated",
                   "arrived_estimated", "arrival_time", "rmse_path",
                   "rmse_time", "time_low_controllability",
                   "time_low_controllability_stalled", "time_low_controllability_sailing",
                   "n_tacks", "fallbacks", "continuations", "cold_retries", "multiplier_resets",
                   "max_slack", "solve_ms_median", "solve_ms_p95", "solve_ms_max",
                   "step_ms_median", "step_ms_p95", "step_ms_max", "nlp_ms_median",
                   "cpu_ms_median", "cpu_ms_p95", "n_decisions", "n_replans", "n_turn_choices",
                   "wall_time")
"""Metrics summarised per cell (``arrival_time`` over the runs that arrived)."""

PAIRED_METRICS = ("final_distance", "time_low_controllability", "rmse_path", "arrival_time",
                  "n_tacks")
"""Metrics compared between controllers seed by seed."""

FAILURE_STATUSES = {"capsized": "capsized", "nonfinite": "diverged",
                    "left_domain": "diverged", "error": "error", "timed_out": "timed_out"}
"""Run statuses that count as failures, and the count they fall into."""


def label_rng(seed: int, label: str) -> np.random.Generator:
    """A generator seeded by ``(seed, crc32(label))``: one independent stream per label."""
    return np.random.default_rng(np.random.SeedSequence([int(seed),
                                                         zlib.crc32(label.encode())]))


def bootstrap_ci(values: np.ndarray, stat: Callable[[np.ndarray], np.ndarray],
                 rng: np.random.Generator, n_boot: int = 2000,
                 confidence: float = 0.95) -> tuple[float, float]:
    """Percentile bootstrap interval of ``stat`` over resamples of ``values``.

    Parameters
    ----------
    values
        1-D sample (finite values only).
    stat
        Vectorised statistic: maps an (n_boot, n) array to (n_boot,) along axis 1.
    rng
        Source of the resampling indices.
    n_boot, confidence
        Resamples and coverage.

    Returns
    -------
    lo, hi
        NaN for fewer than 2 values.
    """
    v = np.asarray(values, dtype=float)
    n = v.size
    if n < 2:
        return float("nan"), float("nan")
    idx = rng.integers(0, n, size=(int(n_boot), n))
    s = stat(v[idx])
    a = (1.0 - confidence) / 2.0
    lo, hi = np.quantile(s, [a, 1.0 - a])
    return float(lo), float(hi)


def _mean(a: np.ndarray) -> np.ndarray:
    return np.mean(a, axis=-1)


def _median(a: np.ndarray) -> np.ndarray:
    return np.median(a, axis=-1)


def describe(values: Sequence[float] | np.ndarray, *, seed: int, label: str,
             n_boot: int = 2000, confidence: float = 0.95) -> dict[str, float]:
    """n, mean, std, median, p90, min, max and bootstrap intervals of the mean and median.

    Non-finite values are dropped (``n`` counts the finite ones).
    """
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    out: dict[str, float] = {"n": int(v.size)}
    if v.size == 0:
        out.update({k: float("nan") for k in ("mean", "mean_lo", "mean_hi", "std", "median",
                                              "median_lo", "median_hi", "p90", "min", "max")})
        return out
    m_lo, m_hi = bootstrap_ci(v, _mean, label_rng(seed, label + "/mean"), n_boot, confidence)
    d_lo, d_hi = bootstrap_ci(v, _median, label_rng(seed, label + "/median"), n_boot,
                              confidence)
    out.update(mean=float(v.mean()), mean_lo=m_lo, mean_hi=m_hi,
               std=float(v.std(ddof=1)) if v.size > 1 else float("nan"),
               median=float(np.median(v)), median_lo=d_lo, median_hi=d_hi,
               p90=float(np.percentile(v, 90)), min=float(v.min()), max=float(v.max()))
    return out


def paired_difference(a: Sequence[float] | np.ndarray, b: Sequence[float] | np.ndarray, *,
                      seed: int, label: str, n_boot: int = 2000,
                      confidence: float = 0.95) -> dict[str, float]:
    """Statistics of ``a - b`` over the pairs where both are finite.

    Returns n, the mean difference and its bootstrap interval, the median difference and its
    interval, and ``frac_a_lower``: the fraction of pairs with ``a < b`` (ties count half).
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    ok = np.isfinite(a) & np.isfinite(b)
    d = a[ok] - b[ok]
    out: dict[str, float] = {"n": int(d.size)}
    if d.size == 0:
        out.update({k: float("nan") for k in ("mean", "mean_lo", "mean_hi", "median",
                                              "median_lo", "median_hi", "frac_a_lower")})
        return out
    m_lo, m_hi = bootstrap_ci(d, _mean, label_rng(seed, label + "/mean"), n_boot, confidence)
    d_lo, d_hi = bootstrap_ci(d, _median, label_rng(seed, label + "/median"), n_boot,
                              confidence)
    out.update(mean=float(d.mean()), mean_lo=m_lo, mean_hi=m_hi, median=float(np.median(d)),
               median_lo=d_lo, median_hi=d_hi,
               frac_a_lower=float((np.sum(d < 0) + 0.5 * np.sum(d == 0)) / d.size))
    return out


def paired_ratio(a: Sequence[float] | np.ndarray, b: Sequence[float] | np.ndarray, *,
                 seed: int, label: str, n_boot: int = 2000,
                 confidence: float = 0.95) -> dict[str, float]:
    """The relative difference of means ``mean(a) / mean(b) - 1`` over the finite pairs.

    The interval resamples the pairs (seeds) together, so the numerator and the denominator
    of each resample come from the same seeds. For a target such as "within 5 % of the
    baseline's time": ``rel_hi <= 0.05`` holds it with the interval, ``rel <= 0.05`` on
    average.

    Returns
    -------
    dict
        ``n``, ``rel``, ``rel_lo``, ``rel_hi`` (NaN without pairs, or where ``mean(b)`` is
        0; the interval NaN for fewer than 2 pairs) and ``rel_median``: the median over the
        pairs of ``a / b - 1`` (the typical pair; one long run moves the ratio of means,
        not this).
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    ok = np.isfinite(a) & np.isfinite(b)
    va, vb = a[ok], b[ok]
    out: dict[str, float] = {"n": int(va.size), "rel": float("nan"),
                             "rel_lo": float("nan"), "rel_hi": float("nan"),
                             "rel_median": float("nan")}
    if va.size == 0 or vb.mean() == 0:
        return out
    out["rel"] = float(va.mean() / vb.mean() - 1.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        each = va / vb - 1.0
    each = each[np.isfinite(each)]
    if each.size:
        out["rel_median"] = float(np.median(each))
    def ratio(idx: np.ndarray) -> np.ndarray:  # resamples of the pair indices
        i = idx.astype(int)
        return va[i].mean(axis=-1) / vb[i].mean(axis=-1) - 1.0

    out["rel_lo"], out["rel_hi"] = bootstrap_ci(np.arange(va.size), ratio,
                                                label_rng(seed, label + "/ratio"), n_boot,
                                                confidence)
    return out


def cell_counts(status: Sequence[str], arrival_time: Sequence[float] | np.ndarray,
                fallbacks: Sequence[float] | np.ndarray) -> dict[str, int]:
    """Counts over a cell's runs.

    ``success``: the run reached the goal radius (finite ``arrival_time``) and did not fail;
    ``capsized``, ``diverged`` (non-finite state or left the domain), ``error`` (the run
    raised or its worker died), ``timed_out`` (stopped at its time limit): see
    :data:`FAILURE_STATUSES`; ``with_fallbacks``: runs with at least one solver fallback;
    ``fallbacks``: their total.
    """
    arr = np.asarray(arrival_time, dtype=float)
    fb = np.nan_to_num(np.asarray(fallbacks, dtype=float), nan=0.0)
    c = {"runs": len(status), "success": 0, "capsized": 0, "diverged": 0, "error": 0,
         "timed_out": 0,
         "with_fallbacks": int(np.sum(fb > 0)), "fallbacks": int(np.sum(fb))}
    for st, a in zip(status, arr, strict=True):
        kind = FAILURE_STATUSES.get(str(st))
        if kind is not None:
            c[kind] += 1
        elif np.isfinite(a):
            c["success"] += 1
    return c


def wilson_interval(successes: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (``successes`` of ``n``).

    ``p = k / n``, ``z`` the standard normal quantile of ``(1 + confidence) / 2``; the
    interval is ``(p + z^2/2n -+ z sqrt(p(1-p)/n + z^2/4n^2)) / (1 + z^2/n)``: it stays in
    [0, 1] and is not empty at ``k = 0`` or ``k = n``, unlike the normal approximation.

    Returns
    -------
    lo, hi
        NaN for ``n = 0``.

    Raises
    ------
    ValueError
        ``successes`` outside ``[0, n]`` or ``confidence`` outside (0, 1).
    """
    k, n = int(successes), int(n)
    if n < 0 or k < 0 or k > n:
        raise ValueError(f"successes must be in [0, n], got {k} of {n}")
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must be in (0, 1), got {confidence}")
    if n == 0:
        return float("nan"), float("nan")
    z = float(ndtri(0.5 + confidence / 2.0))
    p = k / n
    den = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1.0 - p) / n + z * z / (4.0 * n * n)) / den
    lo, hi = centre - half, centre + half
    # exact ends where they belong (rounding can leave 1e-17 outside)
    return (0.0 if k == 0 else max(0.0, lo)), (1.0 if k == n else min(1.0, hi))
