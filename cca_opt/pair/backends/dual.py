"""``dual``: the per-piece programs solved exactly without an optimisation solver (NumPy only).

FCCA: each piece's program by its one-multiplier dual (:mod:`cca_opt.pair.duality`), the
best piece by the tie-break rule; vectorised over encounters and pieces in
``solve_batch``. DCCA: both stages in closed form (:mod:`cca_opt.pair.reference`). Every
answer carries its dual certificate. Formulation: ``formulations/dual.md``; tests:
``tests/test_dual.py``.
"""

from __future__ import annotations

import numpy as np

from ...options import Option, choice
from ...status import OPTIMAL
from .. import reference
from ..batch import EncounterBatch, cvos
from ..candidate import Candidate, Candidates
from ..certificate import RECOVER, exact_certificate
from ..duality import solve_pieces
from ..evaluation import RELATIVE_EVALUATIONS, centre, cost, curvature
from ..geometry import choose_pieces, cvo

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
        cert = exact_certificate(float(cost(encounter, v_a, v_b)), lower, options)
        return Candidate(v_a, v_b, piece, OPTIMAL, {"piece_costs": costs, "certificate": cert})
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
    pieces = [p for p in ("left", "right", "front") if np.any(geo.valid[p])]
    n = np.stack([geo.normals[p] for p in pieces], axis=1)  # (N, P, 2)
    b = np.stack([np.where(geo.valid[p], geo.offsets[p], np.inf) for p in pieces], axis=1)
    k_a, k_b = curvature(E, "a"), curvature(E, "b")
    c_a, c_b = centre(E, "a"), centre(E, "b")
    sol = solve_pieces(k_a[:, None], k_b[:, None], c_a[:, None, :], c_b[:, None, :], E.v_max_a[:, None],
                       E.v_max_b[:, None], n, np.where(np.isfinite(b), b, 0.0))  # fmt: skip
    const = cost(E, c_a, c_b)
    valid = np.isfinite(b)
    values = np.where(valid, const[:, None] + sol.value, np.inf)
    lower = np.where(valid, const[:, None] + sol.lower, np.inf).min(axis=1)
    names = choose_pieces({p: values[:, i] for i, p in enumerate(pieces)}, options["tie_break"], options["tie_tol"])
    idx = np.array([pieces.index(x) for x in names])
    rows = np.arange(len(encounters))
    v_a, v_b = sol.v_a[rows, idx], sol.v_b[rows, idx]
    j = cost(E, v_a, v_b)
    extras = []
    for k in rows:
        costs = {p: float(values[k, i]) for i, p in enumerate(pieces) if valid[k, i]}
        cert = exact_certificate(float(j[k]), float(lower[k]), options)
        extras.append({"piece_costs": costs, "certificate": cert})
    return Candidates(v_a, v_b, list(names), [OPTIMAL] * len(rows), extras)
