"""Compiled Gauss-Seidel sweeps of the semi-Lagrangian scheme (Numba, cached on disk).

Array layout: ``V[i, q, j]`` with row ``i`` (``r_i = r_min + i dr``), tack index ``q`` (0 for
tack 1, 1 for tack 2) and angle node ``j`` (``theta_j = j dtheta``). Row 0 is the target
boundary and holds 0. Unknown values start at :data:`BIG` (a finite "infinity", so that
interpolation never meets ``inf - inf``).

One sweep visits the rows from the target outward (a *forward* sweep) or from ``r_max``
inward (a *backward* sweep); the solver alternates them by default. In each row it first
evaluates the best
steering candidate of every node of both tacks, then resolves the tack-switch coupling of the
row exactly by a short fixed-point iteration (the steering candidates do not change during it).

* Row-wise step (``sweep_rowwise``): the foot point of every move lies exactly ``1.5 dr`` in
  ``r`` from the node, half-way between two rows that are not the node's own row. By default
  the foot is found on the exact straight line of the move (see :func:`_exact_step`);
  the linearised step ``tau = 1.5 dr / |f_r|`` of the reference scheme is an option. Moves toward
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
def _lerp_padded(row, p, n, inv_n):
    """Linear interpolation at fractional index ``p`` of a periodic row padded to ``n + 1``.

    ``row[n]`` must equal ``row[0]``; the index is wrapped in floating point (no integer
    division in the hot loop).
    """
    p = p - n * np.floor(p * inv_n)
    j0 = int(p)
    if j0 >= n:
        j0 = 0
        p = 0.0
    f = p - j0
    return row[j0] + f * (row[j0 + 1] - row[j0])


@njit(cache=True, inline="always")
def _mark_readers(dirty, i, d, itself):
    """Add row ``i``'s change ``d`` to the rows that read it (``i -+ 1``, ``i -+ 2``)."""
    if d > 0.0:
        n_r = dirty.shape[0]
        for m in range(i - 2, i + 3):
            if 1 <= m < n_r and (m != i or itself):
                dirty[m] += d


@njit(cache=True, inline="always", fastmath=_FASTMATH)
def _row_min(row, n):
    """Smallest of the first ``n`` values of a row."""
    m = row[0]
    for j in range(1, n):
        if row[j] < m:
            m = row[j]
    return m


@njit(cache=True, inline="always", fastmath=_FASTMATH)
def _switch_value(V, i, o, j, C, gh_k, gh_f, gh_w):
    """``C + sum_m w_m V(r_i, theta_j + shift_m, o)``: the switch operator into tack ``o``."""
    n = V.shape[2]
    e = 0.0
    for m in range(gh_k.shape[0]):
        j0 = (j + gh_k[m]) % n
        j1 = j0 + 1
        if j1 == n:
            j1 = 0
        e += gh_w[m] * (V[i, o, j0] + gh_f[m] * (V[i, o, j1] - V[i, o, j0]))
    return C + e


@njit(cache=True, inline="always", fastmath=_FASTMATH)
def _switch_row(V, i, q, steer, switch, C, gh_k, gh_f, gh_w):
    """Update tack ``q`` of row ``i`` with the switch operator; returns True if a value moved."""
    moved = False
    for j in range(V.shape[2]):
        sw = _switch_value(V, i, 1 - q, j, C, gh_k, gh_f, gh_w)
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


_NONE, _HIT, _IN, _OUT = 0, 1, 2, 3  # kinds of move: forbidden, into the target, to a row


@njit(cache=True, inline="always", fastmath=_FASTMATH)
def _atan2(y, x):
    """``atan2(y, x)``; a series for the common small angles (error below 1e-11 rad)."""
    if x > 0.0 and abs(y) < 0.25 * x:
        t = y / x
        t2 = t * t
        return t * (1.0 + t2 * (-1.0 / 3.0 + t2 * (1.0 / 5.0 + t2 * (-1.0 / 7.0 + t2 * (
            1.0 / 9.0 + t2 * (-1.0 / 11.0 + t2 * (1.0 / 13.0 + t2 * (-1.0 / 15.0))))))))
    return np.arctan2(y, x)


@njit(cache=True, inline="always", fastmath=_FASTMATH)
def _exact_run(r, c, sn, step, r_min, has_out):
    """Length of the straight run from distance ``r`` until the distance is ``r -+ step``.

    ``c = cos(beta)`` and ``sn = sin(beta)`` with ``beta`` the angle from the course to the
    line of sight. The target seen from the boat after a run ``L`` is ``r - L e^{-i beta}``
    in the frame of the line of sight, so the distance is ``sqrt(r^2 - 2 r L c + L^2)`` and the
    line of sight turns by ``atan2(L sn, r - L c)``. The move goes to ``r - step`` if the line
    comes that close (first crossing), else to ``r + step``; a line through the target disc
    before that ends there.

    Returns
    -------
    (kind, run)
        Kind of move and the length of the run.
    """
    rs2 = (r * sn) * (r * sn)
    rc = r * c
    if c > 0.0:
        rin = r - step
        if rin <= r_min:
            d = r_min * r_min - rs2
            if d >= 0.0:
                return _HIT, rc - np.sqrt(d)
        elif rs2 < rin * rin:
            return _IN, rc - np.sqrt(rin * rin - rs2)
    if not has_out:
        return _NONE, 0.0
    rout = r + step
    return _OUT, rc + np.sqrt(rout * rout - rs2)


@njit(cache=True, inline="always", fastmath=_FASTMATH)
def _linear_tau(c, s, step, dr, has_in, has_out):
    """The linearised row-wise move of the reference scheme: ``tau = step / |f_r|``.

    Returns ``(kind, tau)``; the turn of the line of sight is ``f_theta tau`` (plus drift).
    """
    afr = s * abs(c)
    if afr <= _TINY * s:
        return _NONE, 0.0
    if c > 0.0 and not has_in:
        return _HIT, dr / afr
    if c <= 0.0 and not has_out:
        return _NONE, 0.0
    return (_IN if c > 0.0 else _OUT), step / afr


@njit(cache=True, parallel=True, fastmath=_FASTMATH)
def sweep_rowwise(V, ctrl, switch, r_min, dr, cos_u, sin_u, speed, a, sigma, C,
                  gh_k, gh_f, gh_w, steer, old, mid_in, mid_out, max_inner, forward, exact,
                  dirty, skip_tol):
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
    steer, old : float64[2, n_theta]
        Work buffers.
    mid_in, mid_out : float64[2, n_theta + 1]
        Work buffers (padded periodic rows).
    max_inner : int
        Iteration limit of the switch coupling within a row.
    forward : bool
        Visit the rows from the target outward (True) or from ``r_max`` inward (False).
    exact : bool
        Foot points on the exact straight line of the move (True) or from the linearised
        step ``tau = 1.5 dr / |f_r|``, ``theta + f_theta tau`` (False).
    dirty : float64[n_r]
        Total change of the rows each row reads since it was last computed (updated).
    skip_tol : float
        Rows whose inputs changed by no more than this are not recomputed.

    Returns
    -------
    (float, int)
        Largest change of any value in this sweep, and the number of rows computed.
    """
    n_r, _, n_t = V.shape
    n_u = speed.shape[0]
    dtheta = 2.0 * np.pi / n_t
    inv_dth = 1.0 / dtheta
    inv_n = 1.0 / n_t
    step = 1.5 * dr
    lo = np.empty(4)
    change = 0.0
    n_rows = 0
    for ii in range(1, n_r):
        i = ii if forward else n_r - ii
        if dirty[i] <= skip_tol:
            continue
        dirty[i] = 0.0
        n_rows += 1
        r = r_min + i * dr
        inv_r = 1.0 / r
        has_in = i >= 2
        has_out = i + 2 <= n_r - 1
        if has_in:
            for q in range(2):
                for j in range(n_t):
                    mid_in[q, j] = 0.5 * (V[i - 1, q, j] + V[i - 2, q, j])
                mid_in[q, n_t] = mid_in[q, 0]
        if has_out:
            for q in range(2):
                for j in range(n_t):
                    mid_out[q, j] = 0.5 * (V[i + 1, q, j] + V[i + 2, q, j])
                mid_out[q, n_t] = mid_out[q, 0]
        for q in range(2):
            lo[q] = _row_min(mid_in[q], n_t) if has_in else BIG
            lo[2 + q] = _row_min(mid_out[q], n_t) if has_out else BIG
        for idx in prange(2 * n_t):
            q = idx // n_t
            j = idx - q * n_t
            sgn = -1.0 if q == 0 else 1.0
            th = j * dtheta
            ct = np.cos(th)
            st = np.sin(th)
            best = BIG
            kb = -1
            k_prev = ctrl[i, q, j]
            for kk in range(-1, n_u):
                # the previous sweep's best control first: a tight bound prunes the others
                if kk < 0:
                    if k_prev < 0:
                        continue
                    k = k_prev
                elif kk == k_prev:
                    continue
                else:
                    k = kk
                s = speed[k]
                c = ct * cos_u[k] + sgn * st * sin_u[k]
                sn = st * cos_u[k] - sgn * ct * sin_u[k]
                run = 0.0
                if exact:
                    kind, run = _exact_run(r, c, sn, step, r_min, has_out)
                    tau = run / s
                else:
                    kind, tau = _linear_tau(c, s, step, dr, has_in, has_out)
                if kind == _NONE:
                    continue
                if kind == _HIT:
                    cand = tau
                else:
                    if kind == _IN:
                        row = mid_in[q]
                        bound = lo[q]
                    else:
                        row = mid_out[q]
                        bound = lo[2 + q]
                    if tau + bound >= best:
                        continue
                    if exact:
                        dth = _atan2(run * sn, r - run * c)
                    else:
                        dth = s * sn * inv_r * tau
                    p = (th + dth + a * tau) * inv_dth
                    if sigma > 0.0:
                        dp = sigma * np.sqrt(tau) * inv_dth
                        val = 0.5 * (_lerp_padded(row, p + dp, n_t, inv_n)
                                     + _lerp_padded(row, p - dp, n_t, inv_n))
                    else:
                        val = _lerp_padded(row, p, n_t, inv_n)
                    cand = tau + val
                if cand < best:
                    best = cand
                    kb = k
            steer[q, j] = best
            ctrl[i, q, j] = kb
        d = _resolve_switches(V, i, steer, old, switch, C, gh_k, gh_f, gh_w, max_inner)
        _mark_readers(dirty, i, d, False)
        if d > change:
            change = d
    return change, n_rows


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
                   gh_k, gh_f, gh_w, forward, dirty, skip_tol):
    """One Gauss-Seidel sweep with the standard step, node by node in place (sequential).

    The step length is ``min(1.5 dr / |f_r|, 1.5 dtheta / |f_theta|)``; the foot point is
    interpolated bilinearly (it may lie in the node's own row, which is why the nodes are
    visited one after another). Arguments as in :func:`sweep_rowwise` (a row also reads
    itself here, so its own change marks it).

    Returns
    -------
    (float, int)
        Largest change of any value in this sweep, and the number of rows computed.
    """
    n_r, _, n_t = V.shape
    n_u = speed.shape[0]
    dtheta = 2.0 * np.pi / n_t
    inv_dth = 1.0 / dtheta
    r_max = r_min + (n_r - 1) * dr
    step_r = 1.5 * dr
    step_t = 1.5 * dtheta
    change = 0.0
    n_rows = 0
    for ii in range(1, n_r):
        i = ii if forward else n_r - ii
        if dirty[i] <= skip_tol:
            continue
        dirty[i] = 0.0
        n_rows += 1
        row_change = 0.0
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
                sw = _switch_value(V, i, o, j, C, gh_k, gh_f, gh_w)
                flag = 0
                if sw < best:
                    best = sw
                    flag = 1
                d = abs(V[i, q, j] - best)
                if d > row_change:
                    row_change = d
                V[i, q, j] = best
                ctrl[i, q, j] = kb
                switch[i, q, j] = flag
        _mark_readers(dirty, i, row_change, True)
        if row_change > change:
            change = row_change
    return change, n_rows
