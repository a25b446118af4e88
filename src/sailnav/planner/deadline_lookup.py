"""The deadline policy at a continuous state and remaining time (compiled).

The policy of remaining time ``s`` is the one of layer ``floor(s / ds)``, clipped to
``[1, n_layers]``: beyond the horizon the horizon's policy, once the deadline has passed (or
with less than one step left) the first layer's, which heads for the target as fast as it
can (the tie-break of equal probabilities). Within the layer, the lookup rules of
:mod:`sailnav.planner.lookup`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from sailnav.planner.lookup import policy_at

__all__ = ["layer_of", "policy_in_time"]


@njit(cache=True, inline="always")
def layer_of(remaining, ds, n_layers):
    """Policy layer of a remaining time (s): ``floor(remaining / ds)`` in ``[1, n_layers]``."""
    if not remaining == remaining:  # NaN
        return 1
    x = np.floor(remaining / ds + 1.0e-9)
    if x < 1.0:
        return 1
    if x > n_layers:
        return n_layers
    return int(x)


@njit(cache=True)
def policy_in_time(ctrl, switch, ds, remaining, r_min, dr, r, theta, q, rule):
    """Switch decision and steering control at ``(r, theta, q)`` with ``remaining`` time.

    ``ctrl``, ``switch``: the policy on every layer, shape ``(n_layers + 1, n_r, 2, n_t)``.
    """
    k = layer_of(remaining, ds, ctrl.shape[0] - 1)
    return policy_at(ctrl[k], switch[k], r_min, dr, r, theta, q, rule)
