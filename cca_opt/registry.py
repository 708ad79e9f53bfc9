"""The one registry of methods, backends and their options.

A backend is a module of :mod:`cca_opt.backends` named after its keyword (with a
trailing underscore when it wraps a package of the same name, so that it never
shadows it). Its availability is checked with :func:`importlib.util.find_spec` on
the packages it needs, without importing them; the module itself is imported
only when it is first used.
"""

from __future__ import annotations

import importlib
import importlib.util
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from . import _validate
from .evaluation import RELATIVE_EVALUATIONS
from .exceptions import BackendNotFound, ProblemError
from .geometry import SIDES, TIE_TOL
from .solution import FEASIBILITY_TOL

#: Methods of the CCA (model §4).
METHODS = ("fcca", "dcca", "scca")
#: Method used when none is named.
DEFAULT_METHOD = "fcca"


@dataclass(frozen=True)
class Option:
    """A keyword option: its default, a checker and a one-line description."""

    default: Any
    check: Callable[[str, Any], Any]
    doc: str


def _optional_dict(name, value):
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise ProblemError(f"{name} must be a dict of solver settings, got {value!r}")
    return dict(value)


def _tie_break(name, value):
    return _validate.choice(name, value, SIDES)


def _positive(name, value):
    return _validate.real(name, value, low=0.0)


#: Largest lattice resolution the grids accept: a lattice holds ``a^2 + 1`` points per
#: robot, and the FCCA search ``(a^2 + 1)^2`` pairs (about 1 s per decision at a = 128).
MAX_RESOLUTION = 1024


def _resolution(name, value):
    a = _validate.integer(name, value, low=1)
    if a > MAX_RESOLUTION:
        raise ProblemError(
            f"{name} must be an integer in 1..{MAX_RESOLUTION} (a lattice of a^2 + 1 points per robot; "
            f"the FCCA search evaluates (a^2 + 1)^2 pairs), got {value!r}"
        )
    return a


def _relative(name, value):
    return _validate.choice(name, value, RELATIVE_EVALUATIONS)


def _pair_or_none(name, value):
    if value is None:
        return None
    try:
        v_a, v_b = value
    except (TypeError, ValueError) as exc:
        raise ProblemError(f"{name} must be a pair (v_a, v_b) of 2-vectors or None, got {value!r}") from exc
    return (_validate.vector2(f"{name}[0]", v_a), _validate.vector2(f"{name}[1]", v_b))


def _starts(name, value):
    if value is None:
        return None
    if isinstance(value, str):
        return _validate.choice(name, value, ("sides", "own"))
    try:
        pairs = [_pair_or_none(f"{name}[{i}]", p) for i, p in enumerate(value)]
    except TypeError as exc:
        raise ProblemError(
            f"{name} must be 'sides', 'own' or a list of (v_a, v_b) pairs, got {value!r}"
        ) from exc
    if not pairs:
        raise ProblemError(f"{name} must hold at least one start, got {value!r}")
    return pairs


#: Options that every method and backend accepts.
COMMON_OPTIONS = {
    "tie_break": Option(
        "right", _tie_break, "side taken when both sides are equally good (keep-right by default)"
    ),
    "tie_tol": Option(TIE_TOL, _positive, "relative tolerance under which the sides tie"),
    "tol": Option(FEASIBILITY_TOL, _positive, "tolerance of the final feasibility check [m/s]"),
}

_GRID_FCCA = {"resolution": Option(16, _resolution, "lattice resolution a (a^2 + 1 points per robot)")}
_GRID_DCCA = {**_GRID_FCCA, "relative": Option("paper", _relative, "stage-1 relative evaluation")}
_RELATIVE = {"relative": Option("paper", _relative, "stage-1 relative evaluation")}
_CLARABEL = {"settings": Option(None, _optional_dict, "Clarabel settings overriding the package's")}
_CVXPY = {"settings": Option(None, _optional_dict, "keyword arguments of cvxpy.Problem.solve")}
_PRUNE = {
    "prune": Option(
        True, _validate.boolean, "skip the half-plane whose closed-form lower bound shows it cannot win"
    )
}
_IPOPT = {
    "starts": Option(
        None, _starts, "'sides' (default: one start per half-plane), 'own' or a list of (v_a, v_b)"
    ),
    "warm_start": Option(None, _pair_or_none, "an extra start (v_a, v_b) tried first"),
    "ipopt_options": Option(None, _optional_dict, "IPOPT options (e.g. {'print_level': 5})"),
}


_INSTALLED: dict[tuple[str, ...], bool] = {}
_LOADED: dict[str, object] = {}


def refresh() -> None:
    """Forget which backends are installed (after installing one at run time)."""
    _INSTALLED.clear()


@dataclass(frozen=True)
class Backend:
    """A backend keyword: where it lives, what it needs and the methods it implements."""

    name: str
    module: str
    requires: tuple[str, ...]
    extra: str | None
    methods: dict[str, dict[str, Option]] = field(default_factory=dict)
    doc: str = ""

    def installed(self) -> bool:
        """Whether every package it needs can be imported (checked without importing).

        The answer is cached per set of packages (a file-system search is slow on a hot
        path); :func:`refresh` forgets it after installing a package at run time.
        """
        found = _INSTALLED.get(self.requires)
        if found is None:
            found = _INSTALLED[self.requires] = all(
                importlib.util.find_spec(mod) is not None for mod in self.requires
            )
        return found

    def load(self):
        """Import and return the backend module."""
        module = _LOADED.get(self.module)
        if module is None:
            module = _LOADED[self.module] = importlib.import_module(self.module)
        return module


BACKENDS: dict[str, Backend] = {
    b.name: b
    for b in (
        Backend(
            "grid",
            "cca_opt.backends.grid",
            (),
            None,
            {"fcca": _GRID_FCCA, "dcca": _GRID_DCCA},
            "the paper's exhaustive lattice searches (model §5)",
        ),
        Backend("analytic", "cca_opt.backends.analytic", (), None, {"scca": {}}, "the closed-form SCCA rule"),
        Backend(
            "clarabel",
            "cca_opt.backends.clarabel_",
            ("clarabel", "scipy"),
            "clarabel",
            {"fcca": {**_CLARABEL, **_PRUNE}, "dcca": {**_RELATIVE, **_CLARABEL, **_PRUNE}},
            "per-half-plane convex programs in Clarabel's standard form",
        ),
        Backend(
            "cvxpy",
            "cca_opt.backends.cvxpy_",
            ("cvxpy", "clarabel"),
            "cvxpy",
            {"fcca": {**_CVXPY, **_PRUNE}, "dcca": {**_RELATIVE, **_CVXPY, **_PRUNE}},
            "the same convex programs modelled in CVXPY (DPP, compiled once)",
        ),
        Backend(
            "ipopt",
            "cca_opt.backends.ipopt_",
            ("casadi",),
            "ipopt",
            {"fcca": _IPOPT},
            "the joint nonconvex NLP in CasADi/IPOPT (local, multi-start)",
        ),
    )
}

#: Order in which ``backend="auto"`` tries the backends of each method: exact and
#: fastest first, the reference searches last.
AUTO_ORDER = {
    "fcca": ("clarabel", "cvxpy", "ipopt", "grid"),
    "dcca": ("clarabel", "cvxpy", "grid"),
    "scca": ("analytic",),
}


def _check_method(method) -> str:
    if not isinstance(method, str) or method not in METHODS:
        raise BackendNotFound(f"unknown method {method!r}; methods: {', '.join(METHODS)}")
    return method


def available_backends() -> dict[str, tuple[str, ...]]:
    """Installed backends of each method, in the order ``backend="auto"`` tries them."""
    return {m: tuple(name for name in AUTO_ORDER[m] if BACKENDS[name].installed()) for m in METHODS}


def resolve_backend(method: str, backend: str = "auto") -> Backend:
    """Return the :class:`Backend` that runs ``method``; ``"auto"`` picks the first installed.

    Raises
    ------
    BackendNotFound
        Unknown method or backend, a backend that does not implement the method, or
        one whose packages are not installed (the message gives the pip extra).
    """
    method = _check_method(method)
    spec = BACKENDS.get(backend) if isinstance(backend, str) else None
    if spec is not None and method in spec.methods and spec.installed():
        return spec  # the hot path: a named, installed backend
    installed = available_backends()[method]
    if backend == "auto":
        if not installed:  # pragma: no cover - grid and analytic need only numpy
            raise BackendNotFound(f"no backend installed for {method!r}")
        return BACKENDS[installed[0]]
    known = AUTO_ORDER[method]
    if not isinstance(backend, str) or backend not in BACKENDS:
        raise BackendNotFound(
            f"unknown backend {backend!r} for {method!r}; backends of {method!r}: "
            f"{', '.join(known)} (installed: {', '.join(installed)}), or 'auto'"
        )
    spec = BACKENDS[backend]
    if method not in spec.methods:
        raise BackendNotFound(
            f"backend {backend!r} does not implement {method!r}; backends of {method!r}: "
            f"{', '.join(known)} (installed: {', '.join(installed)})"
        )
    if not spec.installed():
        raise BackendNotFound(
            f"backend {backend!r} needs {', '.join(spec.requires)}, which is not installed: "
            f"pip install 'cca_opt[{spec.extra}]' (installed backends of {method!r}: "
            f"{', '.join(installed)})"
        )
    return spec


def options_of(method: str, backend: str) -> dict[str, Option]:
    """Every option that ``method`` accepts with ``backend``, common ones included."""
    return {**COMMON_OPTIONS, **BACKENDS[backend].methods[method]}


#: Per (method, backend): the allowed options and their checked defaults (built on first use;
#: every default passes its own check, ``tests/test_api.py``). Backends read their options and
#: never mutate them: the checked defaults (an empty settings dict among them) are shared.
_CHECKED: dict[tuple[str, str], tuple[dict[str, Option], dict]] = {}


def _allowed_and_defaults(method: str, backend: str) -> tuple[dict[str, Option], dict]:
    found = _CHECKED.get((method, backend))
    if found is None:
        allowed = options_of(method, backend)
        found = _CHECKED[method, backend] = (
            allowed,
            {name: opt.check(name, opt.default) for name, opt in allowed.items()},
        )
    return found


def check_options(method: str, backend: str, options: dict) -> dict:
    """Validate ``options`` and return them completed with defaults.

    Raises
    ------
    ProblemError
        An unknown option (the message lists the allowed ones) or a bad value.
    """
    allowed, defaults = _allowed_and_defaults(method, backend)
    out = dict(defaults)
    for name, value in options.items():
        opt = allowed.get(name)
        if opt is None:
            unknown = sorted(set(options) - set(allowed))
            raise ProblemError(
                f"unknown option{'s' if len(unknown) > 1 else ''} {', '.join(map(repr, unknown))} "
                f"for {method}/{backend}; allowed: {', '.join(sorted(allowed))}"
            )
        out[name] = opt.check(name, value)
    return out
