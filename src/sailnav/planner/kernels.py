"""Compiled Gauss-Seidel sweeps of the semi-Lagrangian scheme (Numba, cached on disk).

Array layout: ``V[i, q, j]`` with row ``i`` (``r_i = r_min + i dr``), tack index ``q`` (0 for
tack 1, 1 for tack 2) and angle node ``j`` (``theta_j = j dtheta``). Row 0 is the target
boundary and holds 0. Unknown values start at :data:`BIG` (a finite "infinity", so that
interpolation never meets ``inf - inf``).

One sweep visits the rows from the target outward. In each row it first evaluates the best
steering candidate of every node of both tacks, then resolves the tack-switch coupling of the
row exactly by a short fixed-point iteration (the steering candidates do not change during it).

* Row-wise step (``sweep_rowwise``): the foot point of every move lies exactly ``1.5 dr`` in
  ``r`` from the node, half-way between two rows that are not the node's own row. Moves toward
  the target read rows already final in this sweep ("nearly causal"), and the nodes of one row
  are independent of each other, so the steering step of a row runs in parallel over
  ``(tack, theta)`` without changing the Gauss-Seidel result.
* Standard step (``sweep_standard``): the step length is the smaller of ``1.5 dr / |f_r|`` and
  ``1.5 dtheta / |f_theta|``; the foot can land in the node's own row, so the nodes are
  updated one by one in place (sequential), tack 1 then tack 2, theta in increasing order.

A move whose foot point lies inside the target costs the exact time to reach ``r = R_B``
along the move; a foot beyond ``r_max`` is forbidden.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

__all__ = ["BIG", "sweep_rowwise", "sweep_standard"]

BIG = 1.0e30
"""Initial value of unknown nodes; values >= BIG / 2 mean "not reachable"."""

# Fast-math flags without 'nnan'/'ninf': comparisons against large values must stay exact.
_FASTMATH = {"nsz", "arcp", "contract", "afn", "reassoc"}
_TINY = 1.0e-12  # a move with |f_r| below _TINY * s is treated as tangential (skipped)


@njit(cache=True, inline="always", fastmath=_FASTMATH)
def _lerp_periodic(row, p, n):
    """Linear interpolation of a periodic row at fractional index ``p``."""
    fl = np.floor(p)
    f = p - fl
    j0 = int(fl) % n
    j1 = j0 + 1
    if j1 == n:
        j1 = 0
    return row[j0] + f * (row[j1] - row[j0])


@njit(cache=True, inline="always", fastmath=_FASTMATH)
def _switch_row(V, i, q, steer, switch, C, gh_k, gh_f, gh_w):
    """Update tack ``q`` of row ``i`` with the switch operator; returns True if a value moved."""
    n = V.shape[2]
    o = 1 - q
    moved = False
    for j in range(n):
        e = 0.0
        for m in range(gh_k.shape[0]):
            j0 = (j + gh_k[m]) % n
            j1 = j0 + 1
            if j1 == n:
                j1 = 0
            e += gh_w[m] * (V[i, o, j0] + gh_f[m] * (V[i, o, j1] - V[i, o, j0]))
        sw = C + e
        best = steer[q, j]
        flag = 0
        if sw < best:
            best = sw
            flag = 1
        if best != V[i, q, j]:
            V[i, q, j] = best
            moved = True
        switch[i, q, j] = flag
    return moved


@njit(cache=True, inline="always", fastmath=_FASTMATH)
def _resolve_switches(V, i, steer, old, switch, C, gh_k, gh_f, gh_w, max_inner):
    """Exact switch coupling of row ``i`` given its steering values; returns the row change."""
    n = V.shape[2]
    for q in range(2):
        for j in range(n):
            old[q, j] = V[i, q, j]
    for _ in range(max_inner):
        m0 = _switch_row(V, i, 0, steer, switch, C, gh_k, gh_f, gh_w)
        m1 = _switch_row(V, i, 1, steer, switch, C, gh_k, gh_f, gh_w)
        if not (m0 or m1):
            break
    change = 0.0
    for q in range(2):
        for j in range(n):
            d = abs(V[i, q, j] - old[q, j])
            if d > change:
                change = d
    return change


@njit(cache=True, parallel=True, fastmath=_FASTMATH)
def sweep_rowwise(V, ctrl, switch, r_min, dr, cos_u, sin_u, speed, a, sigma, C,
                  gh_k, gh_f, gh_w, steer, old, mid_in, mid_out, max_inner):
    """One Gauss-Seidel sweep with the row-wise ("nearly causal") step, in place.

    Parameters
    ----------
    V : float64[n_r, 2, n_theta]
        Value, updated in place (row 0 must hold 0).
    ctrl : int16[n_r, 2, n_theta]
        Index of the best steering control of every node (written).
    switch : int8[n_r, 2, n_theta]
        1 where switching tack beats steering (written).
    r_min, dr : float
        Radius of row 0 (the target radius) and the row spacing.
    cos_u, sin_u, speed : float64[n_u]
        Controls: cosine and sine of the angle off the wind, and the boat speed (> 0).
    a, sigma, C : float
        Drift (rad/s), volatility (rad/sqrt(s)) and time per tack switch (s).
    gh_k, gh_f, gh_w : int64[m], float64[m], float64[m]
        Gauss-Hermite shifts of the switch operator as whole cells, fractions and weights.
    steer, old, mid_in, mid_out : float64[2, n_theta]
        Work buffers.
    max_inner : int
        Iteration limit of the switch coupling within a row.

    Returns
    -------
    float
        Largest change of any value in this sweep.
    """
    n_r, _, n_t = V.shape
    n_u = speed.shape[0]
    dtheta = 2.0 * np.pi / n_t
    inv_dth = 1.0 / dtheta
    step = 1.5 * dr
    change = 0.0
    for i in range(1, n_r):
        r = r_min + i * dr
        inv_r = 1.0 / r
        has_in = i >= 2
        has_out = i + 2 <= n_r - 1
        if has_in:
            for q in range(2):
                for j in range(n_t):
                    mid_in[q, j] = 0.5 * (V[i - 1, q, j] + V[i - 2, q, j])
        if has_out:
            for q in range(2):
                for j in range(n_t):
                    mid_out[q, j] = 0.5 * (V[i + 1, q, j] + V[i + 2, q, j])
        for idx in prange(2 * n_t):
            q = idx // n_t
            j = idx - q * n_t
            sgn = -1.0 if q == 0 else 1.0
            th = j * dtheta
            ct = np.cos(th)
            st = np.sin(th)
            best = BIG
            kb = -1
            for k in range(n_u):
                s = speed[k]
                c = ct * cos_u[k] + sgn * st * sin_u[k]
                afr = s * abs(c)
                if afr <= _TINY * s:
                    continue
                if c > 0.0 and not has_in:
                    cand = dr / afr
                    if cand < best:
                        best = cand
                        kb = k
                    continue
                tau = step / afr
                if tau >= best:
                    continue
                if c > 0.0:
                    row = mid_in[q]
                elif has_out:
                    row = mid_out[q]
                else:
                    continue
                sn = st * cos_u[k] - sgn * ct * sin_u[k]
                p = (th + (s * sn * inv_r + a) * tau) * inv_dth
                if sigma > 0.0:
                    dp = sigma * np.sqrt(tau) * inv_dth
                    val = 0.5 * (_lerp_periodic(row, p + dp, n_t)
                                 + _lerp_periodic(row, p - dp, n_t))
                else:
                    val = _lerp_periodic(row, p, n_t)
                cand = tau + val
                if cand < best:
                    best = cand
                    kb = k
            steer[q, j] = best
            ctrl[i, q, j] = kb
        d = _resolve_switches(V, i, steer, old, switch, C, gh_k, gh_f, gh_w, max_inner)
        if d > change:
            change = d
    return change


@njit(cache=True, fastmath=_FASTMATH)
def _bilinear(V, q, pr, p, n_r, n_t):
    """Bilinear value of tack ``q`` at fractional row ``pr`` and fractional angle index ``p``."""
    i0 = int(pr)
    fr = pr - i0
    if i0 >= n_r - 1:
        i0 = n_r - 2
        fr = 1.0
    v0 = _lerp_periodic(V[i0, q], p, n_t)
    v1 = _lerp_periodic(V[i0 + 1, q], p, n_t)
    return v0 + fr * (v1 - v0)


@njit(cache=True, fastmath=_FASTMATH)
def sweep_standard(V, ctrl, switch, r_min, dr, cos_u, sin_u, speed, a, sigma, C,
                   gh_k, gh_f, gh_w):
    """One Gauss-Seidel sweep with the standard step, node by node in place (sequential).

    The step length is ``min(1.5 dr / |f_r|, 1.5 dtheta / |f_theta|)``; the foot point is
    interpolated bilinearly (it may lie in the node's own row, which is why the nodes are
    visited one after another). Arguments as in :func:`sweep_rowwise`.

    Returns
    -------
    float
        Largest change of any value in this sweep.
    """
    n_r, _, n_t = V.shape
    n_u = speed.shape[0]
    dtheta = 2.0 * np.pi / n_t
    inv_dth = 1.0 / dtheta
    r_max = r_min + (n_r - 1) * dr
    step_r = 1.5 * dr
    step_t = 1.5 * dtheta
    change = 0.0
    n_gh = gh_k.shape[0]
    for i in range(1, n_r):
        r = r_min + i * dr
        inv_r = 1.0 / r
        for q in range(2):
            o = 1 - q
            sgn = -1.0 if q == 0 else 1.0
            for j in range(n_t):
                th = j * dtheta
                ct = np.cos(th)
                st = np.sin(th)
                best = BIG
                kb = -1
                for k in range(n_u):
                    s = speed[k]
                    c = ct * cos_u[k] + sgn * st * sin_u[k]
                    sn = st * cos_u[k] - sgn * ct * sin_u[k]
                    fr = -s * c
                    ft = s * sn * inv_r + a
                    afr = abs(fr)
                    tau = BIG
                    if afr > _TINY * s:
                        tau = step_r / afr
                    if abs(ft) * tau > step_t:
                        tau = step_t / abs(ft)
                    if tau >= best:
                        continue
                    rf = r + fr * tau
                    if rf <= r_min:
                        cand = (r - r_min) / afr
                    elif rf > r_max:
                        continue
                    else:
                        pr = (rf - r_min) / dr
                        p = (th + ft * tau) * inv_dth
                        if sigma > 0.0:
                            dp = sigma * np.sqrt(tau) * inv_dth
                            val = 0.5 * (_bilinear(V, q, pr, p + dp, n_r, n_t)
                                         + _bilinear(V, q, pr, p - dp, n_r, n_t))
                        else:
                            val = _bilinear(V, q, pr, p, n_r, n_t)
                        cand = tau + val
                    if cand < best:
                        best = cand
                        kb = k
                e = 0.0
                for m in range(n_gh):
                    j0 = (j + gh_k[m]) % n_t
                    j1 = j0 + 1
                    if j1 == n_t:
                        j1 = 0
                    e += gh_w[m] * (V[i, o, j0] + gh_f[m] * (V[i, o, j1] - V[i, o, j0]))
                sw = C + e
                flag = 0
                if sw < best:
                    best = sw
                    flag = 1
                d = abs(V[i, q, j] - best)
                if d > change:
                    change = d
                V[i, q, j] = best
                ctrl[i, q, j] = kb
                switch[i, q, j] = flag
    return change
