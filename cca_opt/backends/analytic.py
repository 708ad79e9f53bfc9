"""``analytic``: the closed-form SCCA rule (model §4, paper §5.4).

Both robots keep full speed and turn by the same angle ``delta``:
``V_A = Vmax_A e(r_A - delta)``, ``V_B = Vmax_B e(r_B - delta)``. Then ``V_A - V_B`` is
the desired relative velocity rotated by ``-delta``, and it lies on the edge of
``side`` when ``delta = wrap(theta_rel - edge_heading(side))``. Of the two
candidates, the one with the lower FCCA cost is taken (ties: ``tie_break``).
Formulation: ``formulations/scca.md``; tests: ``tests/test_analytic.py``.
"""

from __future__ import annotations

from ..encounter import Encounter
from ..evaluation import cost, desired_relative_heading
from ..geometry import CVO, SIDES, choose_side, unit, wrap
from ..solve import Candidate


def candidates(encounter: Encounter, geometry: CVO) -> dict[str, tuple]:
    """The SCCA candidate of each side: ``side -> (V_A, V_B, delta)``."""
    theta = desired_relative_heading(encounter)
    out = {}
    for side in SIDES:
        delta = 0.0 if theta is None else float(wrap(theta - geometry.edge_heading(side)))
        out[side] = (
            encounter.v_max_a * unit(encounter.r_a - delta),
            encounter.v_max_b * unit(encounter.r_b - delta),
            delta,
        )
    return out


def solve(method: str, encounter: Encounter, geometry: CVO, options: dict) -> Candidate:
    """The SCCA answer of a predicted collision."""
    cands = candidates(encounter, geometry)
    costs = {side: float(cost(encounter, c[0], c[1])) for side, c in cands.items()}
    side = choose_side(costs, options["tie_break"], options["tie_tol"])
    v_a, v_b, delta = cands[side]
    return Candidate(v_a, v_b, side, extras={"delta": delta, "side_costs": costs})
