"""Keyword options: their declaration type and the checkers shared by the backends.

Each backend declares its own options next to the code that reads them (an
``OPTIONS`` dict per method in its module); the options every backend accepts are
:data:`cca_opt.pair.registry.COMMON_OPTIONS`; :mod:`cca_opt.pair.registry` checks a call's options against both.
Every other table of options is declared alike and checked by :func:`check_all`: the decision's
(``cca_opt.fleet.decision.OPTIONS``), the tracker's, ORCA's and the barrier QP's.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from . import _validate
from .exceptions import ProblemError


@dataclass(frozen=True)
class Option:
    """A keyword option: its default, a checker, a one-line description and its allowed values."""

    default: Any
    check: Callable[[str, Any], Any]
    doc: str
    allowed: str

    def describe(self) -> str:
        """``default <value>; <allowed>: <doc>`` in one line."""
        return f"default {self.default!r}; {self.allowed}: {self.doc}"


def check_all(options: dict, table: dict, what: str) -> dict:
    """``options`` completed with ``table``'s defaults, each checked; :class:`ProblemError` names an unknown one."""
    unknown = sorted(set(options) - set(table))
    if unknown:
        raise ProblemError(f"unknown option(s) {', '.join(map(repr, unknown))} for {what}; "
                           f"allowed: {', '.join(sorted(table))}")  # fmt: skip
    return {k: opt.check(k, options.get(k, opt.default)) for k, opt in table.items()}


def settings_dict(name, value):
    """None or a dict (a copy), else :class:`ProblemError`."""
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise ProblemError(f"{name} must be a dict of solver settings, got {value!r}")
    return dict(value)


def fraction(name, value):
    """A real number in ``[0, 1)``."""
    x = _validate.real(name, value)
    if not 0.0 <= x < 1.0:
        raise ProblemError(f"{name} must be a number in [0, 1), got {value!r}")
    return x


def positive(name, value):
    """A real number > 0."""
    return _validate.real(name, value, low=0.0)


def nonnegative(name, value):
    """A real number >= 0."""
    return _validate.real(name, value, low=0.0, strict=False)


def positive_or_none(name, value):
    """None (the caller's own default), or a real number > 0."""
    return None if value is None else positive(name, value)


def nonnegative_or_none(name, value):
    """None (the caller's own default), or a real number >= 0."""
    return None if value is None else nonnegative(name, value)


#: How an infinite horizon may be written as text: the package's JSON writes ``inf`` so (strict JSON has no infinity).
INFINITE = ("inf", "+inf", "infinity", "+infinity")


def horizon(name, value):
    """A time horizon: a real number > 0, or ``inf`` (the paper's cone; as text too, as the package writes it)."""
    if isinstance(value, (int, float)) and not isinstance(value, bool) and value == math.inf:
        return math.inf
    if isinstance(value, str) and value.strip().lower() in INFINITE:
        return math.inf
    return _validate.real(name, value, low=0.0)


def boolean(name, value):
    """True or False."""
    return _validate.boolean(name, value)


def choice(*allowed):
    """A checker accepting one of ``allowed``."""

    def check(name, value):
        return _validate.choice(name, value, allowed)

    return check
