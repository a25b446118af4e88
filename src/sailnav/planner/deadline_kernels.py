"""Compiled kernels of the deadline planner: one explicit step in the remaining time ``s``.

Array layout as in :mod:`sailnav.planner.kernels`: ``w[i, q, j]`` with row ``i`` (``r_i = r_min
+ i dr``, row 0 the target boundary, where ``w = 1``), tack index ``q`` and angle node ``j``.

Every move lasts exactly one step ``ds`` of the remaining time, so layer ``k`` (``s = k ds``)
reads only layer ``k - 1`` for steering and layers ``k - C / ds`` (interpolated) for a tack
switch: the march is explicit and causal. The foot point of a move does not depend on ``s``;
:func:`feet` computes it once for every node and control, on the exact straight line of the
move (course fixed during the step, the line of sight turning with the geometry) plus the
drift ``a ds``. The two noise branches ``theta +- sigma sqrt(ds)`` are applied to the previous
layer once per step (:func:`smooth`), so a candidate costs one bilinear interpolation.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

__all__ = ["HIT", "OUT", "SETTLED", "TIE", "feet", "greedy", "smooth", "step_layer"]

_FASTMATH = {"nsz", "arcp", "contract", "afn", "reassoc"}

HIT = -1
"""``foot_i`` of a move that enters the target disc within the step (candidate value 1)."""

OUT = -2
"""``foot_i`` of a move whose foot lies beyond ``r_max`` (forbidden)."""

_EPS = 1.0e-12  # a switch must beat steering by this much

TIE = 1.0e-12
"""Tie-break of the steering choice: a candidate's value less ``TIE`` per row of its foot's
distance, so that equal values (e.g. all 0 far from the target, all 1 near it) pick the move
that gets nearest the target."""

SETTLED = 1.0e-15
"""A node whose every readable row lies below this (above ``1 -`` this) gets ``w = 0``
(``w = 1``) without evaluating its moves."""


@njit(cache=True, parallel=True)
def feet(r_min, dr, n_r, n_t, cos_u, sin_u, speed, ds, a, foot_i, foot_f, foot_p):
    """Foot points of every node ``(i, q, j)`` and control ``k`` after one step ``ds``.

    Parameters
    ----------
    r_min, dr : float
        Radius of row 0 and row spacing.
    n_r, n_t : int
        Rows and angle nodes.
    cos_u, sin_u, speed : float64[n_u]
        Controls: angle off the wind (cosine, sine) and boat speed.
    ds, a : float
        Step of the remaining time (s) and drift (rad/s).
    foot_i : int16[n_r, 2, n_t, n_u]
        Written: row ``i0`` below the foot, :data:`HIT` or :data:`OUT`.
    foot_f, foot_p : float32[n_r, 2, n_t, n_u]
        Written: fraction of the foot between rows ``i0`` and ``i0 + 1``; fractional angle
        index of the foot in ``[0, n_t)`` (drift included).
    """
    n_u = speed.shape[0]
    dth = 2.0 * np.pi / n_t
    r_max = r_min + (n_r - 1) * dr
    for idx in prange(n_r * 2 * n_t):
        i = idx // (2 * n_t)
        rem = idx - i * 2 * n_t
        q = rem // n_t
        j = rem - q * n_t
        r = r_min + i * dr
        sgn = -1.0 if q == 0 else 1.0
        th = j * dth
        ct = np.cos(th)
        st = np.sin(th)
        for k in range(n_u):
            L = speed[k] * ds
            c = ct * cos_u[k] + sgn * st * sin_u[k]     # cos(angle course -> line of sight)
            sn = st * cos_u[k] - sgn * ct * sin_u[k]
            lm = r * c if c > 0.0 else 0.0
            if lm > L:
                lm = L
            if i == 0 or r * r - 2.0 * r * lm * c + lm * lm <= r_min * r_min:
                foot_i[i, q, j, k] = HIT
                foot_f[i, q, j, k] = 0.0
                foot_p[i, q, j, k] = 0.0
                continue
            r2 = np.sqrt(max(r * r - 2.0 * r * L * c + L * L, 0.0))
            if r2 > r_max * (1.0 + 1.0e-12):
                foot_i[i, q, j, k] = OUT
                foot_f[i, q, j, k] = 0.0
                foot_p[i, q, j, k] = 0.0
                continue
            pr = (r2 - r_min) / dr
            i0 = int(pr)
            if i0 >= n_r - 1:
                i0 = n_r - 2
            fr = pr - i0
            if fr > 1.0:
                fr = 1.0
            turn = np.arctan2(L * sn, r - L * c)
            p = (th + turn + a * ds) / dth
            p = p - n_t * np.floor(p / n_t)
            if p >= n_t:
                p = 0.0
            foot_i[i, q, j, k] = i0
            foot_f[i, q, j, k] = fr
            foot_p[i, q, j, k] = p


@njit(cache=True, parallel=True)
def greedy(foot_i, foot_f, ctrl):
    """The control whose foot lies nearest the target at every node (the tie-break policy).

    ``ctrl`` : int[n_r, 2, n_t], written (-1 where every move is forbidden).
    """
    n_r, _, n_t, n_u = foot_i.shape
    for idx in prange(n_r * 2 * n_t):
        i = idx // (2 * n_t)
        rem = idx - i * 2 * n_t
        q = rem // n_t
        j = rem - q * n_t
        best = 1.0e30
        kb = -1
        for k in range(n_u):
            i0 = foot_i[i, q, j, k]
            if i0 == OUT:
                continue
            d = -1.0 if i0 == HIT else i0 + foot_f[i, q, j, k]
            if d < best:
                best = d
                kb = k
        ctrl[i, q, j] = kb


@njit(cache=True, inline="always", fastmath=_FASTMATH)
def _lerp(row, p, n):
    """Linear interpolation of a padded periodic row (``row[n] == row[0]``) at ``p``."""
    j0 = int(p)
    if j0 >= n:
        j0 = n - 1
    f = p - j0
    return row[j0] + f * (row[j0 + 1] - row[j0])


@njit(cache=True, parallel=True, fastmath=_FASTMATH)
def smooth(w, out, dp, n_rows, lo, hi):
    """``out[i, q, j] = (w(theta_j + dp) + w(theta_j - dp)) / 2`` (``dp`` in cells), padded.

    ``w`` : float64[n_r, 2, n_t]; ``out`` : float64[n_r, 2, n_t + 1]; rows ``0 .. n_rows - 1``.
    ``lo``, ``hi`` : float64[n_r, 2], written: the smallest and largest value of each row of
    ``w``.
    """
    n_t = w.shape[2]
    for idx in prange(n_rows * 2):
        i = idx // 2
        q = idx - 2 * i
        row = w[i, q]
        mn = row[0]
        mx = row[0]
        for j in range(n_t):
            v = row[j]
            mn = min(mn, v)
            mx = max(mx, v)
        lo[i, q] = mn
        hi[i, q] = mx
        for j in range(n_t):
            if dp == 0.0:
                out[i, q, j] = row[j]
                continue
            v = 0.0
            for sg in (-1.0, 1.0):
                p = j + sg * dp
                p = p - n_t * np.floor(p / n_t)
                j0 = int(p)
                if j0 >= n_t:
                    j0 = 0
                    p = 0.0
                j1 = j0 + 1 if j0 + 1 < n_t else 0
                f = p - j0
                v += row[j0] + f * (row[j1] - row[j0])
            out[i, q, j] = 0.5 * v
        out[i, q, n_t] = out[i, q, 0]


@njit(cache=True, parallel=True, fastmath=_FASTMATH)
def step_layer(prev, w, ctrl, switch, foot_i, foot_f, foot_p, sw_lo, sw_hi, beta,
               allow_switch, gh_k, gh_f, gh_w, n_rows, row_lo, row_hi, span, fallback):
    """One step of the remaining time: layer ``k`` from the smoothed layer ``k - 1``.

    Parameters
    ----------
    prev : float64[n_r, 2, n_t + 1]
        Layer ``k - 1`` after :func:`smooth` (padded rows).
    w : float64[n_r, 2, n_t]
        Layer ``k``, written on rows ``1 .. n_rows - 1`` (row 0 must hold 1).
    ctrl, switch : int[n_r, 2, n_t], int8[n_r, 2, n_t]
        Best steering control and switch flag of layer ``k`` (written on the same rows).
    foot_i, foot_f, foot_p
        Foot points from :func:`feet`.
    sw_lo, sw_hi : float64[n_r, 2, n_t]
        Layers below and above ``s - C`` (raw); their blend is ``(1 - beta) sw_lo + beta sw_hi``.
    allow_switch : bool
        Whether ``s > C`` (a switch is possible).
    gh_k, gh_f, gh_w
        Gauss-Hermite shifts of the wind during the switch (whole cells, fractions, weights).
    n_rows : int
        Rows computed; rows ``n_rows ..`` lie outside the reachable cone and get ``w = 0``
        and the tie-break policy.
    row_lo, row_hi : float64[n_r, 2]
        Smallest and largest value of each row of layer ``k - 1`` (from :func:`smooth`).
    span : int
        Rows a foot point can lie from its node (below or above).
    fallback : int[n_r, 2, n_t]
        The tie-break policy (:func:`greedy`), used where the rows read are all below
        :data:`SETTLED` (``w = 0``) or all above ``1 - SETTLED`` (``w = 1``).
    """
    n_r, _, n_t, n_u = foot_i.shape
    n_gh = gh_k.shape[0]
    for idx in prange((n_r - 1) * 2 * n_t):
        i = 1 + idx // (2 * n_t)
        rem = idx - (i - 1) * 2 * n_t
        q = rem // n_t
        j = rem - q * n_t
        if i >= n_rows:
            w[i, q, j] = 0.0
            ctrl[i, q, j] = fallback[i, q, j]
            switch[i, q, j] = 0
            continue
        mx = 0.0
        mn = 1.0
        for m in range(max(0, i - span), min(n_r, i + span + 1)):
            mx = max(mx, max(row_hi[m, 0], row_hi[m, 1]))
            mn = min(mn, min(row_lo[m, 0], row_lo[m, 1]))
        if mx < SETTLED or mn > 1.0 - SETTLED:
            w[i, q, j] = 0.0 if mx < SETTLED else 1.0
            ctrl[i, q, j] = fallback[i, q, j]
            switch[i, q, j] = 0
            continue
        best = 0.0
        key = -1.0  # candidate less a tie-break of TIE per row of the foot's distance
        kb = -1
        for k in range(n_u):
            i0 = foot_i[i, q, j, k]
            if i0 == OUT:
                continue
            if i0 == HIT:
                cand = 1.0
                c_key = 1.0 + TIE
            else:
                f = foot_f[i, q, j, k]
                p = foot_p[i, q, j, k]
                v0 = _lerp(prev[i0, q], p, n_t)
                v1 = _lerp(prev[i0 + 1, q], p, n_t)
                cand = v0 + f * (v1 - v0)
                c_key = cand - TIE * (i0 + f)
            best = max(best, cand)
            if c_key > key:
                key = c_key
                kb = k
        flag = 0
        if allow_switch:
            o = 1 - q
            sw = 0.0
            for m in range(n_gh):
                j0 = (j + gh_k[m]) % n_t
                j1 = j0 + 1 if j0 + 1 < n_t else 0
                lo = sw_lo[i, o, j0] + gh_f[m] * (sw_lo[i, o, j1] - sw_lo[i, o, j0])
                hi = sw_hi[i, o, j0] + gh_f[m] * (sw_hi[i, o, j1] - sw_hi[i, o, j0])
                sw += gh_w[m] * (lo + beta * (hi - lo))
            if sw > best + _EPS:
                best = sw
                flag = 1
        if best > 1.0:
            best = 1.0
        w[i, q, j] = best
        ctrl[i, q, j] = kb
        switch[i, q, j] = flag
