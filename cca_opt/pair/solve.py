"""``solve``: one entry point for every method and backend.

One decision walks down these steps (each a function below):

1. :func:`prepare`: check the encounter and the options, resolve the backend, build the
   pieces of the CVO (with the horizon, if any);
2. :func:`candidate`: the own optima if they predict no collision; the separating
   program if the robots already overlap; otherwise the backend's answer, certified
   (:mod:`cca_opt.pair.certificate`);
3. :func:`finish`: cost it and verify it against the constraints.
"""

from __future__ import annotations

import time
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from ..exceptions import ProblemError, SolverError
from ..status import INFEASIBLE, OPTIMAL
from . import batch, certificate, reference, registry
from .candidate import Candidate, Candidates
from .core import own_optima_safe
from .encounter import Encounter
from .evaluation import cost, own_optima
from .geometry import CVO, cvo
from .solution import Solution


def check_encounter(encounter) -> Encounter:
    """Return ``encounter`` if it is an :class:`Encounter`, else raise ``ProblemError``."""
    if not isinstance(encounter, Encounter):
        raise ProblemError(f"encounter must be a cca_opt.Encounter, got {type(encounter).__name__}")
    return encounter


@dataclass(frozen=True)
class Plan:
    """A checked call: method, backend, its module and the options completed with defaults."""

    method: str
    spec: registry.Backend
    module: object
    options: dict


def prepare(method: str, backend: str, options: dict) -> Plan:
    """Resolve the backend and check the options (raises before any work)."""
    spec = registry.resolve_backend(method, backend)
    opts = registry.check_options(method, spec.name, options)
    return Plan(method, spec, spec.load(), opts)


def geometry_of(encounter: Encounter, options: dict) -> CVO:
    """The pieces of ``encounter``'s CVO under the call's horizon and separation (``options``)."""
    return cvo(encounter, options["horizon"], options["separation"])


def own_optimum_candidate(encounter: Encounter, geometry: CVO) -> Candidate | None:
    """The own optima if they predict no collision (``formulations/model.md`` §4, last paragraph), else None."""
    a, b = own_optima(encounter)
    if not own_optima_safe(geometry, a - b, encounter.v_max_a + encounter.v_max_b):
        return None
    j = float(cost(encounter, a, b))
    return Candidate(a, b, None, OPTIMAL, {"own_optimum": True, "certificate": certificate.own_optimum_certificate(j)},
                     known_cost=Candidate.known(a, b, j))  # fmt: skip


def overlap_candidate(encounter: Encounter, geometry: CVO, options: dict) -> Candidate:
    """The robots touch or overlap: the cheapest pair that separates them, for every method.

    The FCCA program on the single piece ``"apart"``, ``e(phi) . (V_A - V_B) <= -s``
    (``s = separation * (Vmax_A + Vmax_B)``), solved exactly by its dual
    (``formulations/model.md`` §2).
    """
    v_a, v_b, piece, costs, lower = reference.fcca(encounter, geometry, options["tie_break"], options["tie_tol"])
    cert = certificate.exact_certificate(float(cost(encounter, v_a, v_b)), lower, options)
    return Candidate(v_a, v_b, piece, OPTIMAL, {"overlap": True, "piece_costs": costs, "certificate": cert})


def candidate(plan: Plan, encounter: Encounter, geometry: CVO) -> Candidate:
    """The answer before costing and verification (steps of the module docstring)."""
    found = own_optimum_candidate(encounter, geometry)
    if found is not None:
        return found
    if geometry.overlap:
        return overlap_candidate(encounter, geometry, plan.options)
    return certified(plan, encounter, plan.module.solve(plan.method, encounter, geometry, plan.options), geometry)


def certified(plan: Plan, encounter: Encounter, found: Candidate, geometry: CVO | None = None) -> Candidate:
    """``found`` with the certificate of the backend's policy (``CERTIFY`` in its module)."""
    policy = plan.module.CERTIFY.get(plan.method)
    if policy is None or "certificate" in found.extras:
        return found
    geometry = geometry_of(encounter, plan.options) if geometry is None else geometry
    if plan.method == "fcca":
        return certificate.certify_fcca(encounter, geometry, found, plan.options, policy)
    return certificate.certify_dcca(encounter, geometry, found, plan.options, policy)


def finish(plan: Plan, encounter: Encounter, found: Candidate, solve_time: float, geometry: CVO) -> Solution:
    """Build the :class:`Solution` of ``found``, cost it and verify it (raises on failure)."""
    v_a = np.asarray(found.v_a, dtype=float).reshape(2)
    v_b = np.asarray(found.v_b, dtype=float).reshape(2)
    sol = Solution(
        v_a=v_a,
        v_b=v_b,
        cost=found.cost_of(encounter),
        side=found.side,
        status=found.status,
        method=plan.method,
        backend=plan.spec.name,
        solve_time=solve_time,
        overlap=bool(geometry.overlap),
        extras=found.extras,
        horizon=plan.options["horizon"],
        separation=plan.options["separation"],
    )
    return sol.verify(encounter, plan.options["tol"], geometry)


def solve(
    encounter: Encounter, method: str = registry.DEFAULT_METHOD, backend: str = "auto", **options
) -> Solution:
    """Choose both robots' next velocities for one encounter.

    Parameters
    ----------
    encounter : Encounter
        The decision's data.
    method : {"fcca", "dcca", "scca"}
        Full, decomposed or simplified CCA (``formulations/model.md`` §4). Default ``"fcca"``.
    backend : str
        A keyword of :data:`cca_opt.pair.registry.BACKENDS` or ``"auto"`` (the first
        installed of :data:`cca_opt.pair.registry.AUTO_ORDER`: clarabel, cvxpy, dual, ipopt,
        grid for fcca; clarabel, cvxpy, dual, grid for dcca; analytic for scca; on a
        base install ``dual``, exact with the core dependencies alone, NumPy and numba).
    **options
        ``tie_break`` ("right" or "left"), ``tie_tol``, ``tol``, ``gap_tol``, ``horizon``
        and ``separation`` for every backend, and the backend's own
        (``cca_opt.pair.registry.options_of(method, backend)``).

    Returns
    -------
    Solution
        Checked against the encounter's constraints within ``tol``; ``status`` is
        ``"optimal"`` only with a certified gap (``extras["certificate"]``).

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
    plan = prepare(method, backend, options)
    start = time.perf_counter()
    geometry = geometry_of(encounter, plan.options)
    found = candidate(plan, encounter, geometry)
    elapsed = time.perf_counter() - start
    return finish(plan, encounter, found, elapsed, geometry)


def _check_encounters(encounters) -> list[Encounter]:
    if isinstance(encounters, Encounter) or not isinstance(encounters, Iterable):
        raise ProblemError(
            "encounters must be an iterable of cca_opt.Encounter (a list, say), "
            f"got {type(encounters).__name__}"
        )
    encs = list(encounters)
    for k, e in enumerate(encs):
        if not isinstance(e, Encounter):
            raise ProblemError(f"encounters[{k}] must be a cca_opt.Encounter, got {type(e).__name__}")
    return encs


def _batch_candidates(plan: Plan, encs: list[Encounter], E: batch.EncounterBatch, geo: CVO) -> Candidates:
    """Every encounter's candidate, with the backend's vectorised ``solve_batch`` where it has one."""
    n = len(encs)
    own_a, own_b = own_optima(E)
    colliding = ~own_optima_safe(geo, own_a - own_b, E.v_max_a + E.v_max_b)
    v_a, v_b = own_a.copy(), own_b.copy()
    sides, statuses = [None] * n, [OPTIMAL] * n
    own_costs = cost(E, own_a, own_b)
    extras = [
        None if colliding[k]
        else {"own_optimum": True, "certificate": certificate.own_optimum_certificate(float(own_costs[k]))}
        for k in range(n)
    ]  # fmt: skip
    solve_idx = np.flatnonzero(colliding & ~geo.overlap)
    if solve_idx.size:
        sub = [encs[i] for i in solve_idx]
        found = plan.module.solve_batch(plan.method, sub, plan.options)
        if isinstance(found, list):  # one candidate each: certified one by one, as solve() does
            found = Candidates.of([certified(plan, e, c) for e, c in zip(sub, found)])
        v_a[solve_idx], v_b[solve_idx] = found.v_a, found.v_b
        for j, i in enumerate(solve_idx):
            sides[i] = found.side[j]
            statuses[i] = found.status[j] if found.status is not None else OPTIMAL
            extras[i] = found.extras[j] if found.extras else {}
    for i in np.flatnonzero(colliding & geo.overlap):
        c = overlap_candidate(encs[i], geometry_of(encs[i], plan.options), plan.options)
        v_a[i], v_b[i], sides[i], statuses[i], extras[i] = c.v_a, c.v_b, c.side, c.status, c.extras
    return Candidates(v_a, v_b, sides, statuses, extras)


def solve_many(
    encounters, method: str = registry.DEFAULT_METHOD, backend: str = "auto", **options
) -> list[Solution]:
    """Solve many encounters with one method and backend, amortising every set-up.

    The same answers as ``[solve(e, method, backend, **options) for e in encounters]``.
    The backends with a vectorised ``solve_batch`` (``dual``, ``grid`` for FCCA,
    ``analytic``) solve all encounters at once, with the collision check, the costs and
    the feasibility check vectorised too; the others (``clarabel``, ``cvxpy``,
    ``ipopt``) reuse one solver object. Each solution's ``solve_time`` is the batch's
    wall time divided by its size.

    Raises
    ------
    ProblemError, BackendNotFound
        As :func:`solve`, before anything is solved.
    SolverError
        A solver failed, or an answer failed the feasibility check (the message names
        the encounter's index).
    """
    encs = _check_encounters(encounters)
    plan = prepare(method, backend, options)
    opts = plan.options
    start = time.perf_counter()
    E = batch.EncounterBatch.of(encs)
    geo = batch.cvos(E, opts["horizon"], opts["separation"])
    if hasattr(plan.module, "solve_batch"):
        found = _batch_candidates(plan, encs, E, geo)
    else:
        per = []
        for k, e in enumerate(encs):
            try:
                per.append(candidate(plan, e, geometry_of(e, opts)))
            except SolverError as exc:
                raise SolverError(f"encounters[{k}]: {exc}", status=exc.status, extras=exc.extras) from exc
        found = Candidates.of(per)
    elapsed = time.perf_counter() - start
    n = len(encs)
    if not n:
        return []
    costs = cost(E, found.v_a, found.v_b)
    worst = batch.residuals(E, geo, found.v_a, found.v_b)
    bad = np.flatnonzero(~(worst <= opts["tol"]))
    if bad.size:
        k = int(bad[0])
        raise SolverError(
            f"{method}/{plan.spec.name} returned an infeasible point for encounters[{k}] (largest relative "
            f"residual {worst[k]:.3g}, tolerance {opts['tol']:g}): V_A={found.v_a[k].tolist()}, "
            f"V_B={found.v_b[k].tolist()}",
            status=INFEASIBLE, extras={"index": k, "residual": float(worst[k])},
        )  # fmt: skip
    per_time = elapsed / n
    return [
        Solution(found.v_a[k], found.v_b[k], float(costs[k]), found.side[k], found.status[k], method,
                 plan.spec.name, per_time, bool(geo.overlap[k]), found.extras[k], opts["horizon"],
                 opts["separation"])
        for k in range(n)
    ]  # fmt: skip
