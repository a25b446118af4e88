"""Value and feedback policy at continuous states (compiled; shared by every consumer).

The value is interpolated bilinearly in ``(r, theta)`` (0 inside the target, the last row
beyond ``r_max``). The policy is looked up on the four grid corners around the state:

* the steering control is always the one of the **nearest** corner;
* whether to switch tack follows the *rule*: ``nearest`` (the nearest corner's flag),
  ``majority`` (switch if at least 3 of the 4 corners switch; 2 of 4 defers to the nearest),
  ``all`` (all 4 corners switch) or ``any`` (at least one corner switches).

Row 0 (the target boundary) carries no policy; states below row 1 use row 1.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from sailnav.errors import ConfigError

__all__ = ["RULES", "policy_at", "policy_many", "rule_code", "value_at", "value_many"]

RULES = ("nearest", "majority", "all", "any")
"""Names of the switch lookup rules, in the order of their integer codes."""


def rule_code(rule: str) -> int:
    """Integer code of a lookup rule name (see :data:`RULES`)."""
    try:
        return RULES.index(rule)
    except ValueError:
        raise ConfigError(f"key 'rule': unknown lookup rule {rule!r}; allowed: "
                          f"{list(RULES)}", key="rule") from None


@njit(cache=True, inline="always")
def _angle_cell(theta, n_t):
    """Cell ``j0`` (with ``j0 + 1`` wrapped to ``j1``) and fraction of an angle on the circle."""
    p = theta * (n_t / (2.0 * np.pi))
    p -= n_t * np.floor(p / n_t)
    j0 = int(p)
    if j0 >= n_t:
        j0 = 0
        p = 0.0
    j1 = j0 + 1 if j0 + 1 < n_t else 0
    return j0, j1, p - j0


@njit(cache=True)
def value_at(V, r_min, dr, r, theta, q):
    """Bilinear value at ``(r, theta)`` for tack index ``q`` (0 or 1)."""
    n_r = V.shape[0]
    n_t = V.shape[2]
    if r <= r_min:
        return 0.0
    pr = (r - r_min) / dr
    i0 = int(pr)
    fr = pr - i0
    if i0 >= n_r - 1:
        i0 = n_r - 2
        fr = 1.0
    j0, j1, ft = _angle_cell(theta, n_t)
    v0 = V[i0, q, j0] + ft * (V[i0, q, j1] - V[i0, q, j0])
    v1 = V[i0 + 1, q, j0] + ft * (V[i0 + 1, q, j1] - V[i0 + 1, q, j0])
    return v0 + fr * (v1 - v0)


@njit(cache=True)
def policy_at(ctrl, switch, r_min, dr, r, theta, q, rule):
    """Switch decision and steering control index at a continuous state.

    Parameters
    ----------
    ctrl, switch : int16[n_r, 2, n_theta], int8[n_r, 2, n_theta]
        The solver's policy arrays.
    r_min, dr : float
        Radius of row 0 and row spacing.
    r, theta : float
        State (``theta`` in rad, any range).
    q : int
        Tack index (0 for tack 1, 1 for tack 2).
    rule : int
        Switch rule code (see :data:`RULES`).

    Returns
    -------
    (bool, int)
        Whether to switch now, and the steering control index of the nearest corner.
    """
    n_r = ctrl.shape[0]
    n_t = ctrl.shape[2]
    pr = (r - r_min) / dr
    if pr < 1.0:
        pr = 1.0
    elif pr > n_r - 1:
        pr = n_r - 1.0
    i0 = int(pr)
    i1 = i0 + 1 if i0 < n_r - 1 else i0
    j0, j1, ft = _angle_cell(theta, n_t)
    inear = i0 if pr - i0 < 0.5 else i1
    jnear = j0 if ft < 0.5 else j1
    k = ctrl[inear, q, jnear]
    near = switch[inear, q, jnear] != 0
    if rule == 0:
        return near, k
    cnt = (switch[i0, q, j0] + switch[i0, q, j1] + switch[i1, q, j0]
           + switch[i1, q, j1])
    if rule == 1:
        if cnt >= 3:
            return True, k
        if cnt == 2:
            return near, k
        return False, k
    if rule == 2:
        return cnt == 4, k
    return cnt >= 1, k


@njit(cache=True)
def value_many(V, r_min, dr, r, theta, q, out):
    """:func:`value_at` over 1-D arrays ``r``, ``theta``, ``q`` (tack indices), into ``out``."""
    for n in range(r.shape[0]):
        out[n] = value_at(V, r_min, dr, r[n], theta[n], q[n])


@njit(cache=True)
def policy_many(ctrl, switch, r_min, dr, r, theta, q, rule, out_switch, out_k):
    """:func:`policy_at` over 1-D arrays, into ``out_switch`` (int8) and ``out_k`` (int64)."""
    for n in range(r.shape[0]):
        sw, k = policy_at(ctrl, switch, r_min, dr, r[n], theta[n], q[n], rule)
        out_switch[n] = 1 if sw else 0
        out_k[n] = k
