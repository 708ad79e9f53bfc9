"""JSON of results that hold NumPy values."""

from __future__ import annotations

import numpy as np


def jsonable(obj):
    """``default=`` hook of :func:`json.dumps` for NumPy scalars and arrays."""
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    raise TypeError(f"not JSON-serialisable: {type(obj).__name__}")
