"""Optimality certificates: every answer a backend calls exact carries its gap to a lower bound.

FCCA (``formulations/certificates.md``): the global optimum is the best of the
per-piece programs, so the least of the pieces' lower bounds is a lower bound on it.
A solved piece's bound is its dual value at the solver's multiplier (or, when the
backend gives none or that bound is loose, at the exact multiplier of
:mod:`cca_opt.pair.duality`); a pruned piece's is its closed-form relaxation. The gap is
the answer's cost minus that bound. It is within tolerance when

    gap <= (gap_tol + tie_tol) max(1, |J|, |bound|),

``tie_tol`` because the tie-break may take a piece whose cost is that much above
the best. An answer outside it is either **recovered** from the exact dual (the
``clarabel``, ``cvxpy`` and ``dual`` backends: their programs are convex, so a poor
point is a numerical failure) or labelled **inaccurate** (``ipopt``: a local
method, whose poor point is its own answer). DCCA's two stages are certified the
same way against their closed forms.
"""

from __future__ import annotations

import numpy as np

from ..status import FEASIBLE, INACCURATE, OPTIMAL
from ..tolerances import relative_scale
from . import reference
from .duality import dual_bound
from .evaluation import cost
from .geometry import CVO
from .programs import QuadraticPair, piece_bound, quadratic_pair

#: What each backend does with an answer whose gap exceeds the tolerance.
RECOVER, FLAG, REPORT = "recover", "flag", "report"


def allowed_gap(j: float, lower: float, options: dict) -> float:
    """The largest gap that certifies a cost ``j`` against the bound ``lower``."""
    return (options["gap_tol"] + options["tie_tol"]) * relative_scale(j, lower)


def fcca_lower_bound(q: QuadraticPair, geometry: CVO, multipliers: dict, pruned) -> tuple[float, dict]:
    """The least lower bound over the pieces, and each piece's bound.

    ``multipliers[piece]``: the solver's half-plane multiplier (dual value at it);
    pieces in ``pruned``: the closed-form relaxation; any other piece: the exact dual.
    """
    bounds, exact = {}, []
    for p in geometry.pieces:
        n, b = geometry.normal(p), geometry.offset(p)
        if p in multipliers:
            lam = multipliers[p]
            bounds[p] = q.const + float(dual_bound(q.k_a, q.k_b, q.c_a, q.c_b, q.v_max_a, q.v_max_b, n, b, lam)[0])
        elif p in pruned:
            bounds[p] = piece_bound(q, n, b)
        else:
            exact.append(p)
    if exact:
        bounds.update({p: r[3] for p, r in reference.fcca_pieces(q, geometry, exact).items()})
    return min(bounds.values()), bounds


def certify_fcca(encounter, geometry: CVO, candidate, options: dict, policy: str):
    """Attach the FCCA certificate to ``candidate``; recover or flag it per ``policy``. Returns the candidate."""
    q = quadratic_pair(encounter)
    j = float(cost(encounter, candidate.v_a, candidate.v_b))
    pruned = candidate.extras.get("pruned", ())
    lower, bounds = fcca_lower_bound(q, geometry, candidate.multipliers, pruned)
    source = "solver multipliers" if candidate.multipliers else "exact dual"
    if j - lower > allowed_gap(j, lower, options) and candidate.multipliers:
        # the solver's multipliers may be poor while its point is fine: the exact dual decides
        lower, bounds = fcca_lower_bound(q, geometry, {}, pruned)
        source = "exact dual"
    cert = {"lower_bound": lower, "gap": j - lower, "tolerance": allowed_gap(j, lower, options),
            "bound_from": source, "recovered": False}  # fmt: skip
    if cert["gap"] <= cert["tolerance"]:
        candidate.status = OPTIMAL  # certified, whatever the solver's own accuracy flag said
    elif policy == RECOVER:
        v_a, v_b, piece, costs, lower = reference.fcca(encounter, geometry, options["tie_break"], options["tie_tol"])
        j_new = float(cost(encounter, v_a, v_b))
        cert.update(recovered=True, solver_gap=cert["gap"], solver_piece=candidate.side, lower_bound=lower,
                    gap=j_new - lower, tolerance=allowed_gap(j_new, lower, options),
                    bound_from="exact dual")  # fmt: skip
        candidate.v_a, candidate.v_b, candidate.side, candidate.status = v_a, v_b, piece, OPTIMAL
        candidate.extras["piece_costs"] = costs
    elif policy == FLAG:
        candidate.status = INACCURATE
    elif policy == REPORT:  # a lattice optimum: optimal only within the tolerance of the exact bound
        candidate.status = FEASIBLE
    candidate.extras["certificate"] = cert
    return candidate


def certify_dcca(encounter, geometry: CVO, candidate, options: dict, policy: str):
    """Certify both DCCA stages against their closed forms; recover per ``policy``."""
    kind = options["relative"]
    progs = reference.relative_programs(encounter, geometry, kind)
    exact = {p: prog.value(reference.relative_side(prog)) for p, prog in progs.items()}
    v_star = np.asarray(candidate.extras["relative_velocity"], dtype=float)
    value1 = progs[candidate.side].value(v_star) if candidate.side in progs else np.inf
    lower1 = min(exact.values())
    q = quadratic_pair(encounter)
    v_a_exact = reference.stage2(q, v_star)
    j2 = float(q.value(candidate.v_a, candidate.v_a - v_star))
    lower2 = float(q.value(v_a_exact, v_a_exact - v_star))
    tol1 = allowed_gap(value1, lower1, options)
    tol2 = options["gap_tol"] * relative_scale(j2 + q.const, lower2 + q.const)
    cert = {
        "stage1": {"value": value1, "lower_bound": lower1, "gap": value1 - lower1, "tolerance": tol1},
        "stage2": {"value": j2 + q.const, "lower_bound": lower2 + q.const, "gap": j2 - lower2, "tolerance": tol2},
        "recovered": False,
    }
    ok = value1 - lower1 <= tol1 and j2 - lower2 <= tol2
    if ok:
        candidate.status = OPTIMAL
    elif policy == RECOVER:
        v_a, v_b, piece, v_star, values = reference.dcca(
            encounter, geometry, kind, options["tie_break"], options["tie_tol"]
        )
        cert.update(recovered=True, solver_piece=candidate.side)
        candidate.v_a, candidate.v_b, candidate.side, candidate.status = v_a, v_b, piece, OPTIMAL
        candidate.extras.update(relative_velocity=v_star.tolist(), piece_values=values)
    else:
        candidate.status = INACCURATE
    candidate.extras["certificate"] = cert
    return candidate


def exact_certificate(j: float, lower: float, options: dict) -> dict:
    """The certificate of an answer computed by the exact dual (no solver to recover from).

    A bound above the answer's own cost can only be rounding (the answer is feasible): it is clipped to it.
    """
    lower = min(lower, j)
    return {"lower_bound": lower, "gap": j - lower, "tolerance": allowed_gap(j, lower, options),
            "bound_from": "exact dual", "recovered": False}  # fmt: skip


def own_optimum_certificate(j: float) -> dict:
    """The own optima are the unconstrained optimum: their cost ``j`` is its own lower bound."""
    return {"lower_bound": j, "gap": 0.0, "tolerance": 0.0, "bound_from": "unconstrained optimum",
            "recovered": False}  # fmt: skip
