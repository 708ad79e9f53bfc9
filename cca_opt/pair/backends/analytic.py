"""``analytic``: the closed-form SCCA rule (``formulations/model.md`` §4, paper §5.4).

One implementation for one encounter or many.

Both robots keep full speed and turn by the same angle ``delta``:
``V_A = Vmax_A e(r_A - delta)``, ``V_B = Vmax_B e(r_B - delta)``. Then ``V_A - V_B`` is
the desired relative velocity rotated by ``-delta``, and it lies on the leg of
``side`` when ``delta = wrap(theta_rel - edge_heading(side))``. Of the two
candidates, the one with the lower FCCA cost is taken (ties: ``tie_break``). When both
robots desire the same velocity (``theta_rel`` undefined) ``V_A - V_B = 0`` for every
``delta``, which lies on both legs: ``delta = 0`` is taken, each robot moving at its
desired velocity. A horizon enters only the collision check (a relative velocity in
the front piece predicts no collision); the rule itself avoids on the legs.
Formulation: ``formulations/scca.md``; tests: ``tests/test_analytic.py``.
"""

from __future__ import annotations

import math

import numpy as np

from ...status import FEASIBLE
from ..batch import EncounterBatch, cvos
from ..candidate import Candidate, Candidates
from ..evaluation import cost, desired_relative_heading
from ..geometry import SIDES, choose_piece, choose_pieces, unit, wrap

#: Options of this backend, per method.
OPTIONS = {"scca": {}}
#: A rule, not an optimiser of the FCCA cost: no certificate.
CERTIFY = {}


def candidates(E, geo) -> dict:
    """The SCCA candidate of each side: ``side -> (V_A, V_B, delta)``, for ``E`` one encounter or many."""
    theta = desired_relative_heading(E)
    if isinstance(geo.phi, float):  # one encounter: the same formulas in plain floats
        out = {}
        for side in SIDES:
            delta = float(wrap(theta - geo.edge_heading(side))) if math.isfinite(theta) else 0.0
            a, b = E.r_a - delta, E.r_b - delta
            out[side] = (E.v_max_a * unit(a, numpy=True), E.v_max_b * unit(b, numpy=True), delta)
        return out
    defined = np.isfinite(theta)
    out = {}
    for side in SIDES:
        delta = np.where(defined, wrap(np.where(defined, theta, 0.0) - geo.edge_heading(side)), 0.0)
        v_a = np.asarray(E.v_max_a)[..., None] * unit(np.asarray(E.r_a - delta))
        v_b = np.asarray(E.v_max_b)[..., None] * unit(np.asarray(E.r_b - delta))
        out[side] = (v_a, v_b, delta)
    return out


def _pick(E, geo, options):
    cands = candidates(E, geo)
    costs = {s: cost(E, c[0], c[1]) for s, c in cands.items()}
    if isinstance(geo.phi, float):
        side = choose_piece(costs, options["tie_break"], options["tie_tol"])
        return (*cands[side], side, costs)
    sides = choose_pieces(costs, options["tie_break"], options["tie_tol"])
    left = sides == "left"
    v_a = np.where(left[..., None], cands["left"][0], cands["right"][0])
    v_b = np.where(left[..., None], cands["left"][1], cands["right"][1])
    delta = np.where(left, cands["left"][2], cands["right"][2])
    return v_a, v_b, delta, sides, costs


def solve_batch(method: str, encounters: list, options: dict) -> Candidates:
    """The SCCA answers of many predicted collisions, vectorised."""
    E = EncounterBatch.of(encounters)
    v_a, v_b, delta, sides, costs = _pick(E, cvos(E), options)
    extras = [
        {"delta": float(d), "piece_costs": {"left": float(cl), "right": float(cr)}}
        for d, cl, cr in zip(delta, costs["left"], costs["right"])
    ]
    return Candidates(v_a, v_b, [str(s) for s in sides], [FEASIBLE] * len(sides), extras)


def solve(method: str, encounter, geometry, options: dict) -> Candidate:
    """The SCCA answer of one predicted collision (the same code as :func:`solve_batch`)."""
    v_a, v_b, delta, side, costs = _pick(encounter, geometry, options)
    return Candidate(v_a, v_b, str(side), FEASIBLE, extras={"delta": float(delta),
                                                  "piece_costs": {s: float(c) for s, c in costs.items()}},
                     known_cost=Candidate.known(v_a, v_b, float(costs[side])))  # fmt: skip
