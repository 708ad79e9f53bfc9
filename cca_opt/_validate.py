"""Input checks shared by the public entry points (raise :class:`ProblemError`)."""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np

from .exceptions import ProblemError


def vector2(name: str, value) -> np.ndarray:
    """Return ``value`` as a read-only float array of shape (2,), or raise."""
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ProblemError(f"{name} must be a 2-vector of finite numbers, got {value!r}") from exc
    if arr.shape != (2,):
        raise ProblemError(f"{name} must have shape (2,), got shape {arr.shape} ({value!r})")
    if not np.all(np.isfinite(arr)):
        raise ProblemError(f"{name} must be finite, got {value!r}")
    arr.setflags(write=False)
    return arr


def _show(value) -> str:
    """``value`` as a reader would write it (a NumPy scalar as its plain number)."""
    if isinstance(value, (np.integer, np.floating, np.bool_)):
        return repr(value.item())
    return repr(value)


def real(name: str, value, *, low: float | None = None, strict: bool = True) -> float:
    """Return ``value`` as a finite float, optionally bounded below, or raise.

    ``strict`` makes the bound exclusive (``value > low``), otherwise inclusive.
    """
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ProblemError(f"{name} must be a real number, got {_show(value)}")
    x = float(value)
    if not math.isfinite(x):
        raise ProblemError(f"{name} must be finite, got {_show(value)}")
    if low is not None:
        if strict and not x > low:
            raise ProblemError(f"{name} must be > {low:g}, got {_show(value)}")
        if not strict and not x >= low:
            raise ProblemError(f"{name} must be >= {low:g}, got {_show(value)}")
    return x


def integer(name: str, value, *, low: int) -> int:
    """Return ``value`` as an int >= ``low``, or raise."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ProblemError(f"{name} must be an integer >= {low}, got {_show(value)}")
    if value < low:
        raise ProblemError(f"{name} must be an integer >= {low}, got {_show(value)}")
    return int(value)


def boolean(name: str, value) -> bool:
    """Return ``value`` if it is a bool (``True``/``False``, NumPy's included), or raise."""
    if not isinstance(value, (bool, np.bool_)):
        raise ProblemError(f"{name} must be True or False, got {_show(value)}")
    return bool(value)


def choice(name: str, value, allowed: Iterable[str]) -> str:
    """Return ``value`` if it is one of ``allowed``, or raise naming them."""
    allowed = tuple(allowed)
    if not isinstance(value, str) or value not in allowed:
        raise ProblemError(f"{name} must be one of {', '.join(map(repr, allowed))}; got {value!r}")
    return value


def points(name: str, value, n: int | None = None, allow_nan_rows=False) -> np.ndarray:
    """``value`` as a read-only float array of 2-vectors, shape ``(n, 2)`` (any N if ``n`` is None), or raise.

    ``allow_nan_rows``: a row of NaN (not given) passes.
    """
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ProblemError(f"{name} must be an array of 2-vectors (shape (N, 2)), got {value!r}") from exc
    if arr.ndim != 2 or arr.shape[1] != 2 or (n is not None and arr.shape[0] != n):
        want = f"({n}, 2)" if n is not None else "(N, 2)"
        raise ProblemError(f"{name} must have shape {want}, got shape {arr.shape}")
    finite = np.isfinite(arr).all(axis=1)
    if allow_nan_rows:
        finite |= np.isnan(arr).all(axis=1)
    if not finite.all():
        i = int(np.flatnonzero(~finite)[0])
        raise ProblemError(f"{name}[{i}] must be finite, got {arr[i].tolist()}")
    arr.setflags(write=False)
    return arr
