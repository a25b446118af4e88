"""JSON that is JSON: non-finite numbers become ``null``, NumPy scalars plain numbers."""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np

__all__ = ["dumps_json", "jsonable"]


def jsonable(obj: Any) -> Any:
    """A copy of ``obj`` that :func:`json.dumps` accepts with ``allow_nan=False``.

    Non-finite floats become ``None``; NumPy scalars and arrays become Python numbers and
    lists; tuples become lists; mapping keys become strings; anything else unknown becomes
    its ``str``.
    """
    if obj is None or isinstance(obj, (bool, str)):
        return obj
    if isinstance(obj, (int, np.integer)) and not isinstance(obj, np.bool_):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        v = float(obj)
        return v if math.isfinite(v) else None
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple, set, frozenset)):
        return [jsonable(v) for v in obj]
    return str(obj)


def dumps_json(obj: Any, **kwargs: Any) -> str:
    """``json.dumps`` of :func:`jsonable` (``obj``): never ``NaN`` or ``Infinity``."""
    return json.dumps(jsonable(obj), allow_nan=False, **kwargs)
