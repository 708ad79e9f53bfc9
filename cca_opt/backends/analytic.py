"""``analytic``: the closed-form SCCA rule (model §4, paper §5.4), vectorised over encounters.

Both robots keep full speed and turn by the same angle ``delta``:
``V_A = Vmax_A e(r_A - delta)``, ``V_B = Vmax_B e(r_B - delta)``. Then ``V_A - V_B`` is
the desired relative velocity rotated by ``-delta``, and it lies on the edge of
``side`` when ``delta = wrap(theta_rel - edge_heading(side))``. Of the two
candidates, the one with the lower FCCA cost is taken (ties: ``tie_break``). When both
robots desire the same velocity (``theta_rel`` undefined) ``V_A - V_B = 0`` for every
``delta``, which lies on both edges: ``delta = 0`` is taken, each robot moving at its
desired velocity.
Formulation: ``formulations/scca.md``; tests: ``tests/test_analytic.py``.
"""

from __future__ import annotations

import math

import numpy as np

from ..batch import EncounterBatch, choose_sides, cost, cvos, desired_relative_heading, unit, wrap
from ..encounter import Encounter
from ..evaluation import cost as scalar_cost
from ..evaluation import desired_relative_heading as desired_relative_heading_scalar
from ..geometry import CVO, SIDES, choose_side
from ..solve import Candidate, Candidates


def _candidates(E: EncounterBatch) -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """The SCCA candidate of each side for every encounter: ``side -> (V_A, V_B, delta)``."""
    geo = cvos(E)
    theta, defined = desired_relative_heading(E)
    out = {}
    for side in SIDES:
        delta = np.where(defined, wrap(theta - geo.edge_heading(side)), 0.0)
        out[side] = (
            E.v_max_a[:, None] * unit(E.r_a - delta),
            E.v_max_b[:, None] * unit(E.r_b - delta),
            delta,
        )
    return out


def candidates(encounter: Encounter, geometry: CVO | None = None) -> dict[str, tuple]:
    """The SCCA candidate of each side of one encounter: ``side -> (V_A, V_B, delta)``."""
    return {
        s: (a[0], b[0], float(d[0])) for s, (a, b, d) in _candidates(EncounterBatch.of([encounter])).items()
    }


def solve_batch(method: str, encounters: list, options: dict) -> Candidates:
    """The SCCA answers of many predicted collisions, vectorised."""
    E = EncounterBatch.of(encounters)
    cands = _candidates(E)
    costs = {s: cost(E, c[0], c[1]) for s, c in cands.items()}
    sides = choose_sides(costs["left"], costs["right"], options["tie_break"], options["tie_tol"])
    left = sides == "left"
    pick = [np.where(left[:, None] if k < 2 else left, cands["left"][k], cands["right"][k]) for k in range(3)]
    extras = [
        {"delta": float(d), "side_costs": {"left": float(cl), "right": float(cr)}}
        for d, cl, cr in zip(pick[2], costs["left"], costs["right"])
    ]
    return Candidates(pick[0], pick[1], list(sides), None, extras)


def solve(method: str, encounter: Encounter, geometry: CVO, options: dict) -> Candidate:
    """The SCCA answer of one predicted collision.

    Scalar arithmetic: the array form's per-call overhead would dominate a single
    decision; ``tests/test_batch.py`` checks that both agree.
    """
    theta = desired_relative_heading_scalar(encounter)
    e = encounter
    cands, costs = {}, {}
    for side in SIDES:
        delta = (
            0.0
            if theta is None
            else (theta - geometry.edge_heading(side) + math.pi) % (2 * math.pi) - math.pi
        )
        v_a = np.array((e.v_max_a * math.cos(e.r_a - delta), e.v_max_a * math.sin(e.r_a - delta)))
        v_b = np.array((e.v_max_b * math.cos(e.r_b - delta), e.v_max_b * math.sin(e.r_b - delta)))
        cands[side] = (v_a, v_b, delta)
        costs[side] = float(scalar_cost(e, v_a, v_b))
    side = choose_side(costs, options["tie_break"], options["tie_tol"])
    v_a, v_b, delta = cands[side]
    return Candidate(v_a, v_b, side, extras={"delta": delta, "side_costs": costs})
