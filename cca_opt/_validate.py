"""Input checks shared by the public entry points (raise :class:`ProblemError`)."""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np

from .exceptions import ProblemError


def vector2(name: str, value) -> np.ndarray:
    """Return ``value`` as a read-only float array of shape (2,), or raise."""
    try:
        arr = np.array(_numbers(value), dtype=float)
    except (TypeError, ValueError) as exc:
        raise ProblemError(f"{name} must be a 2-vector of finite numbers, got {value!r}") from exc
    if arr.shape != (2,):
        raise ProblemError(f"{name} must have shape (2,), got shape {arr.shape} ({value!r})")
    if not np.all(np.isfinite(arr)):
        raise ProblemError(f"{name} must be finite, got {value!r}")
    arr.setflags(write=False)
    return arr


def _numbers(value):
    """``value`` as an array, or ``TypeError`` where it holds booleans or texts (which NumPy would read as numbers)."""
    given = value if isinstance(value, np.ndarray) else np.asarray(value)
    if given.dtype.kind in "bUSc":  # complex ones too: NumPy would drop their imaginary parts with a warning
        raise TypeError(f"{given.dtype.name} values are not real numbers")
    return given


def show(value) -> str:
    """``value`` as a reader would write it (a NumPy scalar as its plain number)."""
    if isinstance(value, (np.integer, np.floating, np.bool_)):
        return repr(value.item())
    return repr(value)


def real(name: str, value, *, low: float | None = None, strict: bool = True) -> float:
    """Return ``value`` as a finite float, optionally bounded below, or raise.

    ``strict`` makes the bound exclusive (``value > low``), otherwise inclusive.
    """
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ProblemError(f"{name} must be a real number, got {show(value)}")
    x = float(value)
    if not math.isfinite(x):
        raise ProblemError(f"{name} must be finite, got {show(value)}")
    if low is not None:
        if strict and not x > low:
            raise ProblemError(f"{name} must be > {low:g}, got {show(value)}")
        if not strict and not x >= low:
            raise ProblemError(f"{name} must be >= {low:g}, got {show(value)}")
    return x


def integer(name: str, value, *, low: int) -> int:
    """Return ``value`` as an int >= ``low``, or raise."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ProblemError(f"{name} must be an integer >= {low}, got {show(value)}")
    if value < low:
        raise ProblemError(f"{name} must be an integer >= {low}, got {show(value)}")
    return int(value)


def boolean(name: str, value) -> bool:
    """Return ``value`` if it is a bool (``True``/``False``, NumPy's included), or raise."""
    if not isinstance(value, (bool, np.bool_)):
        raise ProblemError(f"{name} must be True or False, got {show(value)}")
    return bool(value)


def choice(name: str, value, allowed: Iterable[str]) -> str:
    """Return ``value`` if it is one of ``allowed``, or raise naming them."""
    allowed = tuple(allowed)
    if not isinstance(value, str) or value not in allowed:
        raise ProblemError(f"{name} must be one of {', '.join(map(repr, allowed))}; got {value!r}")
    return value


def per_robot(name: str, value, n: int, *, low: float | None = None, strict: bool = True,
              allow_nan: bool = False) -> np.ndarray:  # fmt: skip
    """``value``, one number or one per robot, as a read-only float array of shape ``(n,)``, or raise.

    Each entry is checked as :func:`real` checks one number (finite, ``> low`` or with ``strict`` False
    ``>= low``), and a failing one named by its robot, ``name[i]``; ``allow_nan``: NaN passes (not given).
    The one check of every field of a fleet, a pair's scenario and a unicycle that is per robot.
    """
    try:
        given = np.asarray(value)
        arr = None
        if given.dtype.kind not in "bUS":
            given = np.asarray(given, dtype=float)
            if given.shape == (n,):
                arr = given.copy()
            elif given.ndim == 0:
                arr = np.full(n, given)
            else:
                arr = np.array(np.broadcast_to(given, (n,)))
    except (TypeError, ValueError) as exc:
        raise ProblemError(f"{name} must be one number or {n} (one per robot), got {value!r}") from exc
    if arr is None:  # bools or texts, which NumPy would read as numbers: the first that is no number, named
        for i, item in enumerate(np.asarray(value, dtype=object).ravel()):
            real(f"{name}[{i}]", item)
        raise ProblemError(f"{name} must be one number or {n} (one per robot), got {value!r}")
    if np.isfinite(arr).all() and (low is None or ((arr > low) if strict else (arr >= low)).all()):  # the usual case
        arr.setflags(write=False)
        return arr
    bad = ~np.isfinite(arr) & ~(allow_nan & np.isnan(arr))
    if low is not None:
        bad |= np.isfinite(arr) & ((arr <= low) if strict else (arr < low))
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        real(f"{name}[{i}]", float(arr[i]), low=low, strict=strict)  # raises with the message
    arr.setflags(write=False)
    return arr


def points(name: str, value, n: int | None = None, allow_nan_rows=False) -> np.ndarray:
    """``value`` as a read-only float array of 2-vectors, shape ``(n, 2)`` (any N if ``n`` is None), or raise.

    ``allow_nan_rows``: a row of NaN (not given) passes.
    """
    want = f"({n}, 2)" if n is not None else "(N, 2)"
    try:
        arr = np.array(_numbers(value), dtype=float)
    except (TypeError, ValueError) as exc:
        raise ProblemError(f"{name} must be an array of 2-vectors of numbers (shape {want}), got {value!r}") from exc
    if arr.ndim != 2 or arr.shape[1] != 2 or (n is not None and arr.shape[0] != n):
        raise ProblemError(f"{name} must have shape {want}, got shape {arr.shape}")
    finite = np.isfinite(arr).all(axis=1)
    if allow_nan_rows:
        finite |= np.isnan(arr).all(axis=1)
    if not finite.all():
        i = int(np.flatnonzero(~finite)[0])
        raise ProblemError(f"{name}[{i}] must be finite, got {arr[i].tolist()}")
    arr.setflags(write=False)
    return arr
