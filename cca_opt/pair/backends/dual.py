"""``dual``: the per-piece programs solved exactly without an optimisation solver (NumPy and numba only).

FCCA: each piece's program by its one-multiplier dual (:mod:`cca_opt.pair.duality`), the
best piece by the tie-break rule; vectorised over encounters and pieces in ``solve_batch``,
through the pair core (:mod:`cca_opt.pair.core`) that the fleet layer runs too. DCCA: both
stages in closed form (:mod:`cca_opt.pair.reference`). Every answer carries its dual certificate.
Formulation: ``formulations/dual.md``; tests: ``tests/test_dual.py``.
"""

from __future__ import annotations

import numpy as np

from ...options import Option, choice
from ...status import OPTIMAL
from .. import reference
from ..batch import EncounterBatch, cvos
from ..candidate import Candidate, Candidates
from ..certificate import RECOVER, exact_certificate
from ..core import fcca_pieces, stacked
from ..evaluation import RELATIVE_EVALUATIONS, centre, cost, curvature
from ..geometry import PIECES, cvo

#: Options of this backend, per method.
OPTIONS = {
    "fcca": {},
    "dcca": {"relative": Option("paper", choice(*RELATIVE_EVALUATIONS), "stage-1 relative evaluation",
                                "'paper' or 'nearest'")},
}  # fmt: skip
#: Exact by construction; the certificate is checked all the same.
CERTIFY = {"fcca": RECOVER, "dcca": RECOVER}


def solve(method, encounter, geometry, options) -> Candidate:
    """The exact answer of ``method`` for one encounter."""
    if method == "fcca":
        v_a, v_b, piece, costs, lower = reference.fcca(encounter, geometry, options["tie_break"], options["tie_tol"])
        j = float(cost(encounter, v_a, v_b))
        cert = exact_certificate(j, lower, options)
        return Candidate(v_a, v_b, piece, OPTIMAL, {"piece_costs": costs, "certificate": cert},
                         known_cost=Candidate.known(v_a, v_b, j))  # fmt: skip
    v_a, v_b, piece, v_star, values = reference.dcca(
        encounter, geometry, options["relative"], options["tie_break"], options["tie_tol"]
    )
    return Candidate(v_a, v_b, piece, OPTIMAL, {"relative": options["relative"], "piece_values": values,
                                                "relative_velocity": v_star.tolist()})  # fmt: skip


def solve_batch(method: str, encounters: list, options: dict):
    """FCCA: every encounter's pieces in one vectorised dual solve, certified; DCCA: one by one."""
    if method != "fcca":
        return [solve(method, e, cvo(e, options["horizon"], options["separation"]), options) for e in encounters]
    E = EncounterBatch.of(encounters)
    geo = cvos(E, options["horizon"], options["separation"])
    n, valid, b = stacked(geo)
    k_a, k_b = curvature(E, "a"), curvature(E, "b")
    c_a, c_b = centre(E, "a"), centre(E, "b")
    # the pair core (cca_opt.pair.core), as the decentralised decision runs it; these own optima predict a collision
    # (NaN: no piece holds them)
    out = fcca_pieces(k_a, k_b, c_a, c_b, E.v_max_a, E.v_max_b, n, b, valid, np.full((len(encounters), 2), np.nan),
                      E.v_max_a + E.v_max_b, options, cost(E, c_a, c_b))  # fmt: skip
    values, lower = out.values, np.min(out.lowers, axis=1)
    names = [PIECES[k] for k in out.pick]
    rows = np.arange(len(encounters))
    v_a, v_b = out.v_a, out.v_b
    j = cost(E, v_a, v_b)
    extras = []
    for k in rows:
        costs = {p: float(values[k, i]) for i, p in enumerate(PIECES) if valid[k, i] and p != "apart"}
        cert = exact_certificate(float(j[k]), float(lower[k]), options)
        extras.append({"piece_costs": costs, "certificate": cert})
    return Candidates(v_a, v_b, list(names), [OPTIMAL] * len(rows), extras)
