"""``solve``: one entry point for every method and backend."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from . import registry
from .encounter import Encounter
from .evaluation import cost, own_optima
from .exceptions import ProblemError
from .geometry import CVO, cvo
from .solution import OPTIMAL, Solution


@dataclass
class Candidate:
    """What a backend returns to :func:`solve`, before it is checked and costed."""

    v_a: np.ndarray
    v_b: np.ndarray
    side: str | None
    status: str = OPTIMAL
    extras: dict = field(default_factory=dict)


def check_encounter(encounter) -> Encounter:
    """Return ``encounter`` if it is an :class:`Encounter`, else raise ``ProblemError``."""
    if not isinstance(encounter, Encounter):
        raise ProblemError(f"encounter must be a cca_opt.Encounter, got {type(encounter).__name__}")
    return encounter


def collision_free_candidate(encounter: Encounter, geometry: CVO) -> Candidate | None:
    """The own optima if they predict no collision (model §4, last paragraph), else None."""
    a, b = own_optima(encounter)
    if geometry.contains(a - b):
        return None
    return Candidate(a, b, None, OPTIMAL, {"own_optimum": True})


def finish(
    encounter: Encounter,
    candidate: Candidate,
    method: str,
    backend: str,
    solve_time: float,
    geometry: CVO,
    tol: float,
) -> Solution:
    """Build the :class:`Solution` of ``candidate``, cost it and verify it (raises on failure)."""
    v_a = np.asarray(candidate.v_a, dtype=float).reshape(2)
    v_b = np.asarray(candidate.v_b, dtype=float).reshape(2)
    sol = Solution(
        v_a=v_a,
        v_b=v_b,
        cost=float(cost(encounter, v_a, v_b)),
        side=candidate.side,
        status=candidate.status,
        method=method,
        backend=backend,
        solve_time=solve_time,
        overlap=geometry.overlap,
        extras=candidate.extras,
    )
    return sol.verify(encounter, tol)


def solve(
    encounter: Encounter, method: str = registry.DEFAULT_METHOD, backend: str = "auto", **options
) -> Solution:
    """Choose both robots' next velocities for one encounter.

    Parameters
    ----------
    encounter : Encounter
        The decision's data.
    method : {"fcca", "dcca", "scca"}
        Full, decomposed or simplified CCA (model §4). Default ``"fcca"``.
    backend : str
        A keyword of :data:`cca_opt.registry.BACKENDS` or ``"auto"`` (the first
        installed of :data:`cca_opt.registry.AUTO_ORDER`: clarabel, cvxpy, ipopt,
        grid for fcca; clarabel, cvxpy, grid for dcca; analytic for scca).
    **options
        ``tie_break`` ("right" or "left"), ``tie_tol``, ``tol`` for every backend,
        and the backend's own (``cca_opt.registry.options_of(method, backend)``).

    Returns
    -------
    Solution
        Checked against the encounter's constraints within ``tol``.

    Raises
    ------
    ProblemError
        Bad encounter, option name or option value.
    BackendNotFound
        Unknown method or backend, or one that is not installed.
    SolverError
        The solver failed, or its answer failed the feasibility check.
    """
    check_encounter(encounter)
    spec = registry.resolve_backend(method, backend)
    opts = registry.check_options(method, spec.name, options)
    module = spec.load()
    start = time.perf_counter()
    geometry = cvo(encounter)
    candidate = collision_free_candidate(encounter, geometry)
    if candidate is None:
        candidate = module.solve(method, encounter, geometry, opts)
    elapsed = time.perf_counter() - start
    return finish(encounter, candidate, method, spec.name, elapsed, geometry, opts["tol"])
