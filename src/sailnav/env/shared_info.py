"""The lean info of a vector step in shared memory: no pickling per step.

The lean info (``expert_info=False``, see ``docs/env.md``) of a vector step is five arrays
over the boats, ``t``, ``seed``, ``leg``, ``distance`` and ``status``, each with its
Gymnasium mask ``_key``. :class:`SharedInfo` holds them for all the boats of a
:class:`~sailnav.env.vector_async.YachtAsyncVectorEnv` in shared buffers: a worker writes
its boats' rows (:meth:`SharedInfo.put`), the caller reads the whole dict
(:meth:`SharedInfo.get`). The status is stored as its index in :data:`STATUS_NAMES`. An
info that is anything else (the expert's info, the ``final_obs`` and ``final_info`` of a
``SameStep`` autoreset, a status not in the table) is refused by :meth:`SharedInfo.put`,
and the worker pickles it instead.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from sailnav.sim.simulate import Status

__all__ = ["LEAN_KEYS", "STATUS_NAMES", "SharedInfo"]

LEAN_KEYS = ("t", "seed", "leg", "distance", "status")
"""The keys of the lean info, in the order the vector environments give them."""

STATUS_NAMES = ("running", *(s.value for s in Status))
"""The statuses a shared info can hold; a status is stored as its index here."""

_NUMERIC = {"t": np.dtype(np.float64), "seed": np.dtype(np.int64),
            "leg": np.dtype(np.int64), "distance": np.dtype(np.float64)}
_CODE = {name: i for i, name in enumerate(STATUS_NAMES)}
_NAMES = np.array(STATUS_NAMES, dtype=object)
_MASKS = tuple("_" + key for key in LEAN_KEYS)
_KEYS = frozenset((*LEAN_KEYS, *_MASKS))


def _raw(ctx: Any, nbytes: int) -> Any:
    return ctx.RawArray("b", max(1, nbytes))


class SharedInfo:
    """The lean info of ``n`` boats in shared memory.

    Parameters
    ----------
    n
        Number of boats.
    ctx
        A ``multiprocessing`` context to allocate the buffers from; ``None`` with
        ``buffers``, to attach to those of an existing one (in a worker).
    buffers
        :attr:`buffers` of the ``SharedInfo`` to attach to.
    """

    def __init__(self, n: int, ctx: Any = None, buffers: dict[str, Any] | None = None):
        self.n = int(n)
        if buffers is None:
            buffers = {key: _raw(ctx, self.n * dt.itemsize) for key, dt in _NUMERIC.items()}
            buffers["status"] = _raw(ctx, self.n)
            buffers["masks"] = _raw(ctx, len(LEAN_KEYS) * self.n)
        self.buffers = buffers
        self._values = {key: np.frombuffer(buffers[key], dtype=dt, count=self.n)
                        for key, dt in _NUMERIC.items()}
        self._codes = np.frombuffer(buffers["status"], dtype=np.int8, count=self.n)
        self._masks = np.frombuffer(buffers["masks"], dtype=np.bool_,
                                    count=len(LEAN_KEYS) * self.n).reshape(-1, self.n)

    def put(self, info: dict[str, Any], lo: int, hi: int) -> bool:
        """Write ``info`` (of the boats ``lo .. hi - 1``) into the rows ``lo:hi``.

        Returns
        -------
        bool
            Whether ``info`` was the lean info and is now stored; ``False`` leaves the
            buffers in an unspecified state for those rows (the caller must then be given
            ``info`` itself).
        """
        if info.keys() != _KEYS:
            return False
        m = hi - lo
        for key, dt in _NUMERIC.items():
            value = info[key]
            if not (isinstance(value, np.ndarray) and value.dtype == dt
                    and value.shape == (m,)):
                return False
        for key in _MASKS:
            mask = info[key]
            if not (isinstance(mask, np.ndarray) and mask.dtype == np.bool_
                    and mask.shape == (m,)):
                return False
        status = info["status"]
        if not (isinstance(status, np.ndarray) and status.shape == (m,)):
            return False
        try:
            codes = [_CODE[s] for s in status.tolist()]
        except (KeyError, TypeError):
            return False
        self._fill(lo, hi, [info[key] for key in _NUMERIC], codes,
                   [info[key] for key in _MASKS])
        return True

    def write(self, lo: int, t: np.ndarray, seed: np.ndarray, leg: np.ndarray,
              distance: np.ndarray, status: np.ndarray) -> None:
        """Store the lean info of the boats ``lo .. lo + len(t) - 1`` from its arrays.

        The arrays are those of a :class:`~sailnav.env.vector.YachtVectorEnv` (its
        ``_info_sink``): no dict is built and nothing is checked but the statuses, whose
        names must be in :data:`STATUS_NAMES` (every status a run can end with is).
        """
        self._fill(lo, lo + len(t), (t, seed, leg, distance),
                   [_CODE[s] for s in status.tolist()], True)

    def _fill(self, lo: int, hi: int, values: Any, codes: list[int], masks: Any) -> None:
        """Store rows ``lo:hi``: numeric values, status codes and masks.

        ``values`` follow :data:`_NUMERIC`'s order; ``masks`` is one row per key of
        :data:`LEAN_KEYS`, or one value for all.
        """
        for column, value in zip(self._values.values(), values, strict=True):
            column[lo:hi] = value
        self._codes[lo:hi] = codes
        self._masks[:, lo:hi] = masks

    def get(self, lo: int = 0, hi: int | None = None) -> dict[str, Any]:
        """The info of the boats ``lo .. hi - 1`` (default: all), as new arrays."""
        hi = self.n if hi is None else hi
        out: dict[str, Any] = {key: value[lo:hi].copy() for key, value in self._values.items()}
        out["status"] = _NAMES[self._codes[lo:hi]]
        masks = self._masks[:, lo:hi].copy()  # one copy, a row per key
        for j, key in enumerate(_MASKS):
            out[key] = masks[j]
        return out
