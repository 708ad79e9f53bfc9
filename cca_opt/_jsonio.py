"""JSON of results that hold NumPy values."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from .exceptions import ProblemError


def jsonable(obj):
    """``default=`` hook of :func:`json.dumps` for NumPy scalars and arrays."""
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    raise TypeError(f"not JSON-serialisable: {type(obj).__name__}")


def strict(obj):
    """``obj`` with every infinite or NaN float as the text ``"inf"``, ``"-inf"`` or ``"nan"``: standard JSON.

    Python's :mod:`json` writes them as ``Infinity`` and ``NaN``, which other readers (``jq``, JavaScript) refuse;
    ``float("inf")`` reads the text back. NumPy values are taken as :func:`jsonable` takes them.
    """
    if isinstance(obj, (np.generic, np.ndarray)):
        obj = jsonable(obj)
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else str(obj)
    if isinstance(obj, dict):
        return {k: strict(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [strict(v) for v in obj]
    return obj


def read_object(path, label: str, of: str = "") -> dict:
    """The JSON object in the file ``path``; :class:`ProblemError` starting with ``label`` says why not."""
    try:
        data = json.loads(Path(path).read_text())
    except OSError as exc:
        raise ProblemError(f"{label}: cannot read {str(path)!r} ({exc.strerror or exc})") from None
    except json.JSONDecodeError as exc:
        raise ProblemError(f"{label}: {str(path)!r} is not JSON ({exc.msg})") from None
    except UnicodeDecodeError as exc:
        raise ProblemError(f"{label}: {str(path)!r} is not JSON (not UTF-8 text: {exc.reason} at byte "
                           f"{exc.start})") from None  # fmt: skip
    if not isinstance(data, dict):
        raise ProblemError(f"{label}: {str(path)!r} must hold a JSON object{' of ' + of if of else ''}")
    return data
