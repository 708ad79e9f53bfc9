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
from ..programs import QuadraticPair, RelativeProgram, half_plane_bound, quadratic_pair, relative_program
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


#: Relative slack added to the tie tolerance before a side is pruned, for the solver's
#: error in the value of the side that was solved (1e-10 in the objective).
PRUNE_SLACK = 1e-9


def cannot_win(bound: float, value: float, tie_tol: float) -> bool:
    """Whether a side whose value is at least ``bound`` loses to a side of ``value`` on every tie-break.

    :func:`~cca_opt.geometry.choose_side` takes the lower value unless the two agree
    within ``tie_tol * max(1, |left|, |right|)``. ``x - value - tie_tol * max(1, |x|,
    |value|)`` does not decrease in ``x`` when ``tie_tol < 1``, so it is positive at
    every value ``x >= bound`` once it is at ``bound``.
    """
    tol = tie_tol + PRUNE_SLACK
    return tol < 1.0 and bound - value > tol * max(1.0, abs(bound), abs(value))


def better_side(solve_side, value_of, bounds: dict, options: dict):
    """Solve the sides in the order of their lower bounds and keep the better one.

    ``solve_side(side)`` returns ``(x, status, info)``, ``value_of(side, x)`` the side's
    value at ``x``, and ``bounds[side]`` a lower bound on that value. The side with the
    lower bound is solved first; the other is solved only if its bound does not show
    that it loses on every tie-break (:func:`cannot_win`; option ``prune``, on by
    default): the side chosen is the same either way. Returns ``(side, results,
    values)``, with ``values[side]`` None for a pruned side and no entry in ``results``.
    """
    order = sorted(SIDES, key=bounds.__getitem__)
    res, values = {}, {}
    for s in order:
        if res and options["prune"] and cannot_win(bounds[s], min(values.values()), options["tie_tol"]):
            values[s] = None
            continue
        res[s] = solve_side(s)
        values[s] = value_of(s, res[s][0])
    if len(res) == 1:
        side = order[0]
    else:
        side = choose_side(values, options["tie_break"], options["tie_tol"])
    return side, res, {s: values[s] for s in SIDES}


def _side_extras(res: dict, bounds: dict) -> dict:
    return {
        "side_bounds": bounds,
        "pruned": [s for s in SIDES if s not in res],
        "sides": {s: r[2] for s, r in res.items()},
    }


def worst(statuses) -> str:
    """``INACCURATE`` if any status is, else ``OPTIMAL``."""
    return INACCURATE if INACCURATE in statuses else OPTIMAL


def solve(
    programs: ConvexPrograms, method: str, encounter: Encounter, geometry: CVO, options: dict
) -> Candidate:
    """Solve ``method`` ("fcca" or "dcca") as the better of its two half-plane programs.

    FCCA's bound is :func:`~cca_opt.programs.half_plane_bound` plus the constant of the
    completed square, DCCA stage 1's is :meth:`~cca_opt.programs.RelativeProgram.bound`;
    a pruned side's cost or value is None in the extras.
    """
    q = quadratic_pair(encounter)
    if method == "fcca":
        const = float(cost(encounter, q.c_a, q.c_b))  # J at the centres: the completed square's constant
        bounds = {s: const + half_plane_bound(q, geometry.normal(s)) for s in SIDES}
        side, res, values = better_side(
            lambda s: programs.fcca_side(q, geometry.normal(s), options),
            lambda s, x: float(cost(encounter, x[:2], x[2:])),
            bounds,
            options,
        )
        x = res[side][0]
        return Candidate(
            x[:2],
            x[2:],
            side,
            worst(r[1] for r in res.values()),
            extras={"side_costs": values, **_side_extras(res, bounds)},
        )
    kind = options["relative"]
    progs = {s: relative_program(encounter, geometry, s, kind) for s in SIDES}
    bounds = {s: progs[s].bound() for s in SIDES}
    side, res, values = better_side(
        lambda s: programs.relative_side(progs[s], options), lambda s, v: progs[s].value(v), bounds, options
    )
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
            **_side_extras(res, bounds),
            "stage2": info2,
        },
    )
