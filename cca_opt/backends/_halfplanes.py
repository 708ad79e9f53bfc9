"""The per-half-plane driver shared by the convex backends (``clarabel``, ``cvxpy``).

A backend supplies three primitive solves, each of one convex program of
``formulations/``; this driver runs them on both sides, compares the sides with
the tie-break, and assembles the candidate. Each primitive returns
``(x, status, info)`` or raises :class:`~cca_opt.SolverError`.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from ..encounter import Encounter
from ..evaluation import cost
from ..geometry import CVO, SIDES, choose_side
from ..programs import QuadraticPair, RelativeProgram, quadratic_pair, relative_program
from ..solution import INACCURATE, OPTIMAL
from ..solve import Candidate


class ConvexPrograms(Protocol):
    """What a convex backend implements."""

    def fcca_side(self, q: QuadraticPair, n: np.ndarray, options: dict):
        """FCCA on one half-plane: returns ``x = (V_A, V_B)`` of shape (4,)."""

    def relative_side(self, program: RelativeProgram, options: dict):
        """DCCA stage 1 on one half-plane: returns ``v*`` of shape (2,)."""

    def stage2(self, q: QuadraticPair, v_star: np.ndarray, options: dict):
        """DCCA stage 2: returns ``V_A`` of shape (2,) (``V_B = V_A - v*``)."""


#: Relative gap to the outer circle ``|v*| = Vmax_A + Vmax_B`` under which ``v*`` is taken
#: to lie on it (far below the solvers' accuracy of 1e-10 in ``v*``'s direction, and
#: above their error in its length).
RING_TOL = 1e-8


def single_point_stage2(q: QuadraticPair, v_star: np.ndarray):
    """Stage 2 when ``v*`` lies on the outer circle of ``RV_AB``, else None.

    Then the disks ``|V_A| <= Vmax_A`` and ``|V_A - v*| <= Vmax_B`` touch at the single
    point ``V_A = Vmax_A v* / (Vmax_A + Vmax_B)``: the program has no interior, so an
    interior-point solver cannot be asked, and its solution is that point. The
    ``paper`` evaluation always puts ``v*`` there (model §4). Returns
    ``(v*, V_A)`` with ``v*`` scaled exactly onto the circle.
    """
    radius = q.v_max_a + q.v_max_b
    norm = float(np.hypot(*v_star))
    if norm < radius * (1.0 - RING_TOL):
        return None
    v_star = v_star * (radius / norm)
    return v_star, v_star * (q.v_max_a / radius)


def worst(statuses) -> str:
    """``INACCURATE`` if any status is, else ``OPTIMAL``."""
    return INACCURATE if INACCURATE in statuses else OPTIMAL


def solve(
    programs: ConvexPrograms, method: str, encounter: Encounter, geometry: CVO, options: dict
) -> Candidate:
    """Solve ``method`` ("fcca" or "dcca") as the better of its two half-plane programs."""
    tie = options["tie_break"], options["tie_tol"]
    q = quadratic_pair(encounter)
    if method == "fcca":
        res = {s: programs.fcca_side(q, geometry.normal(s), options) for s in SIDES}
        values = {s: float(cost(encounter, x[:2], x[2:])) for s, (x, _, _) in res.items()}
        side = choose_side(values, *tie)
        x = res[side][0]
        return Candidate(
            x[:2],
            x[2:],
            side,
            worst(r[1] for r in res.values()),
            extras={"side_costs": values, "sides": {s: r[2] for s, r in res.items()}},
        )
    kind = options["relative"]
    progs = {s: relative_program(encounter, geometry, s, kind) for s in SIDES}
    res = {s: programs.relative_side(progs[s], options) for s in SIDES}
    values = {s: progs[s].value(res[s][0]) for s in SIDES}
    side = choose_side(values, *tie)
    v_star = res[side][0]
    ring = single_point_stage2(q, v_star)
    if ring is None:
        v_a, status2, info2 = programs.stage2(q, v_star, options)
    else:
        v_star, v_a = ring
        status2, info2 = OPTIMAL, {"single_feasible_point": True}
    return Candidate(
        v_a,
        v_a - v_star,
        side,
        worst([*(r[1] for r in res.values()), status2]),
        extras={
            "relative": kind,
            "relative_velocity": v_star.tolist(),
            "side_values": values,
            "sides": {s: r[2] for s, r in res.items()},
            "stage2": info2,
        },
    )
