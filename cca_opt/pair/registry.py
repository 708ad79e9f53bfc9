"""The one registry of methods and backends; each backend declares its own options.

A backend is a module of :mod:`cca_opt.pair.backends` named after its keyword (with a
trailing underscore when it wraps a package of the same name, so that it never
shadows it). Its availability is checked with :func:`importlib.util.find_spec` on
the packages it needs, without importing them. The module itself imports its solver
package only when it first solves, so that its ``OPTIONS`` (one dict per method) and
``CERTIFY`` policy can be read on any install.
"""

from __future__ import annotations

import importlib
import importlib.util
import math
from dataclasses import dataclass

from ..exceptions import BackendNotFound, ProblemError
from ..options import Option, choice, fraction, horizon, positive
from ..tolerances import GAP_TOL, TIE_TOL
from .geometry import DEFAULT_SIDE, SEPARATION, SIDES
from .solution import FEASIBILITY_TOL

#: Options that every method and backend accepts.
COMMON_OPTIONS = {
    "tie_break": Option(DEFAULT_SIDE, choice(*SIDES), "side taken when two pieces are equally good (keep-right)",
                        "'left' or 'right'"),
    "tie_tol": Option(TIE_TOL, fraction, "relative tolerance under which two pieces tie", "a number in [0, 1)"),
    "tol": Option(FEASIBILITY_TOL, positive, "tolerance of the final feasibility check, relative to the speeds",
                  "a number > 0"),
    "gap_tol": Option(GAP_TOL, positive, "tolerance of the certified optimality gap, relative to the cost",
                      "a number > 0"),
    "horizon": Option(math.inf, horizon, "time horizon tau [s]: collisions after tau do not count",
                      "a number > 0 or inf"),
    "separation": Option(SEPARATION, fraction,
                         "on overlap, the separating speed as a fraction of Vmax_A + Vmax_B", "a number in [0, 1)"),
}  # fmt: skip


def keep_side(side, hysteresis: float) -> dict:
    """Hysteresis as the options of a pair's program; ``{}`` when there is none.

    Keep ``side`` unless the other piece is better by more than ``hysteresis`` (relative), that is, break ties
    toward it within that tolerance.

    One rule for the pair's simulator (a robot's last side) and the fleet's decision (its last piece with each
    neighbour, ``cca_opt.fleet.decision``).
    """
    return {"tie_break": side, "tie_tol": hysteresis} if hysteresis and side in SIDES else {}


#: Methods of the CCA (``formulations/model.md`` §4).
METHODS = ("fcca", "dcca", "scca")
#: Method used when none is named.
DEFAULT_METHOD = "fcca"

_INSTALLED: dict[tuple[str, ...], bool] = {}
_LOADED: dict[str, object] = {}


@dataclass(frozen=True)
class Backend:
    """A backend keyword: where it lives, what it needs and the methods it implements."""

    name: str
    module: str
    requires: tuple[str, ...]
    extra: str | None
    methods: tuple[str, ...]
    doc: str = ""
    exact: bool = False

    def installed(self) -> bool:
        """Whether every package it needs can be imported (checked once, without importing)."""
        found = _INSTALLED.get(self.requires)
        if found is None:
            found = _INSTALLED[self.requires] = all(
                importlib.util.find_spec(mod) is not None for mod in self.requires
            )
        return found

    def load(self):
        """Import and return the backend module (it imports its solver package lazily)."""
        module = _LOADED.get(self.module)
        if module is None:
            module = _LOADED[self.module] = importlib.import_module(self.module)
        return module

    def install_hint(self) -> str:
        """The ``pip install`` line that adds this backend's packages."""
        return f"pip install 'cca_opt[{self.extra}]'" if self.extra else "pip install cca_opt"


BACKENDS: dict[str, Backend] = {
    b.name: b
    for b in (
        Backend("grid", "cca_opt.pair.backends.grid", (), None, ("fcca", "dcca"),
                "the paper's exhaustive lattice searches (``formulations/model.md`` §5)"),
        Backend("analytic", "cca_opt.pair.backends.analytic", (), None, ("scca",), "the closed-form SCCA rule"),
        Backend("dual", "cca_opt.pair.backends.dual", (), None, ("fcca", "dcca"),
                "exact per-piece programs by their one-multiplier dual (NumPy, no solver)", exact=True),
        Backend("clarabel", "cca_opt.pair.backends.clarabel_", ("clarabel", "scipy"), "clarabel", ("fcca", "dcca"),
                "per-piece convex programs in Clarabel's standard form", exact=True),
        Backend("cvxpy", "cca_opt.pair.backends.cvxpy_", ("cvxpy", "clarabel"), "cvxpy", ("fcca", "dcca"),
                "the same convex programs modelled in CVXPY (DPP, compiled once)", exact=True),
        Backend("ipopt", "cca_opt.pair.backends.ipopt_", ("casadi",), "ipopt", ("fcca",),
                "the joint nonconvex NLP in CasADi/IPOPT (local, multi-start)"),
    )
}  # fmt: skip

#: Order in which ``backend="auto"`` tries the backends of each method: the exact solver
#: formulations first (the toolkit's programs), then the solver-free exact ``dual``, the
#: local NLP, the reference searches last. ``dual`` needs only the core dependencies (NumPy and
#: numba), so ``auto`` is exact on any install.
AUTO_ORDER = {
    "fcca": ("clarabel", "cvxpy", "dual", "ipopt", "grid"),
    "dcca": ("clarabel", "cvxpy", "dual", "grid"),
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
        return BACKENDS[installed[0]]  # dual, grid and analytic need only the core dependencies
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
    raise BackendNotFound(
        f"backend {backend!r} needs {', '.join(spec.requires)}, which is not installed: "
        f"{spec.install_hint()} (installed backends of {method!r}: {', '.join(installed)})"
    )


def options_of(method: str, backend: str) -> dict[str, Option]:
    """Every option that ``method`` accepts with ``backend``, common ones included.

    Raises
    ------
    BackendNotFound
        Unknown method or backend, or a backend that does not implement the method
        (whether or not it is installed: its options are known either way).
    """
    method = _check_method(method)
    spec = BACKENDS.get(backend) if isinstance(backend, str) else None
    if spec is None or method not in spec.methods:
        raise BackendNotFound(
            f"no backend {backend!r} for {method!r}; backends of {method!r}: {', '.join(AUTO_ORDER[method])}"
        )
    return {**COMMON_OPTIONS, **spec.load().OPTIONS[method]}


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
