"""``solve``: one entry point for every method and backend."""

from __future__ import annotations

import time
from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np

from . import batch, registry
from .encounter import Encounter
from .evaluation import cost, own_optima
from .exceptions import ProblemError, SolverError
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


@dataclass
class Candidates:
    """Many candidates as arrays (what a backend's ``solve_batch`` returns)."""

    v_a: np.ndarray  # (N, 2)
    v_b: np.ndarray  # (N, 2)
    side: list  # N sides (None where no side was chosen)
    status: list | None = None  # N statuses; None: all OPTIMAL
    extras: list | None = None  # N dicts

    @classmethod
    def of(cls, candidates: list[Candidate]) -> Candidates:
        """Pack a list of :class:`Candidate`."""
        if not candidates:
            return cls(np.zeros((0, 2)), np.zeros((0, 2)), [], [], [])
        return cls(
            np.array([c.v_a for c in candidates], dtype=float),
            np.array([c.v_b for c in candidates], dtype=float),
            [c.side for c in candidates],
            [c.status for c in candidates],
            [c.extras for c in candidates],
        )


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


def solve_many(
    encounters, method: str = registry.DEFAULT_METHOD, backend: str = "auto", **options
) -> list[Solution]:
    """Solve many encounters with one method and backend, amortising every set-up.

    The same answers as ``[solve(e, method, backend, **options) for e in encounters]``,
    computed with the collision check, the costs and the feasibility check vectorised
    over encounters; the ``grid`` (FCCA) and ``analytic`` backends are vectorised over
    encounters too, and ``clarabel``, ``cvxpy`` and ``ipopt`` reuse one solver object.
    Each solution's ``solve_time`` is the batch's wall time divided by its size.

    Raises
    ------
    ProblemError, BackendNotFound
        As :func:`solve`, before anything is solved.
    SolverError
        A solver failed, or an answer failed the feasibility check (the message names
        the encounter's index).
    """
    if isinstance(encounters, Encounter) or not isinstance(encounters, Iterable):
        raise ProblemError(
            "encounters must be an iterable of cca_opt.Encounter (a list, say), "
            f"got {type(encounters).__name__}"
        )
    encs = list(encounters)
    for k, e in enumerate(encs):
        if not isinstance(e, Encounter):
            raise ProblemError(f"encounters[{k}] must be a cca_opt.Encounter, got {type(e).__name__}")
    spec = registry.resolve_backend(method, backend)
    opts = registry.check_options(method, spec.name, options)
    module = spec.load()
    start = time.perf_counter()
    E = batch.EncounterBatch.of(encs)
    geo = batch.cvos(E)
    own_a, own_b = batch.own_optima(E)
    idx = np.flatnonzero(geo.contains(own_a - own_b))
    n = len(encs)
    v_a, v_b = own_a.copy(), own_b.copy()
    sides, statuses, extras = [None] * n, [OPTIMAL] * n, [None] * n
    if idx.size:
        sub = [encs[i] for i in idx]
        if hasattr(module, "solve_batch"):
            found = module.solve_batch(method, sub, opts)
        else:
            found = [module.solve(method, e, cvo(e), opts) for e in sub]
        if isinstance(found, list):
            found = Candidates.of(found)
        v_a[idx], v_b[idx] = found.v_a, found.v_b
        for j, i in enumerate(idx):
            sides[i] = found.side[j]
            if found.status is not None:
                statuses[i] = found.status[j]
            extras[i] = found.extras[j] if found.extras else {}
    elapsed = time.perf_counter() - start
    costs = batch.cost(E, v_a, v_b)
    worst = batch.residuals(E, geo, v_a, v_b)
    bad = np.flatnonzero(~(worst <= opts["tol"]))
    if bad.size:
        k = int(bad[0])
        raise SolverError(
            f"{method}/{spec.name} returned an infeasible point for encounters[{k}] (largest residual "
            f"{worst[k]:.3g}, tolerance {opts['tol']:g}): V_A={v_a[k].tolist()}, V_B={v_b[k].tolist()}",
            status=statuses[k], extras={"index": k, "residual": float(worst[k])},
        )  # fmt: skip
    per = elapsed / max(n, 1)
    return [
        Solution(v_a[k], v_b[k], float(costs[k]), sides[k], statuses[k], method, spec.name, per,
                 bool(geo.overlap[k]), extras[k] if extras[k] is not None else {"own_optimum": True})
        for k in range(n)
    ]  # fmt: skip
