"""The per-piece driver shared by the convex backends (``clarabel``, ``cvxpy``).

A backend supplies three primitive solves, each of one convex program of
``formulations/`` in its scaled form (:class:`~cca_opt.pair.programs.ScaledPair`); this
driver runs them on the pieces of the CVO's complement in the order of their
closed-form bounds, skips the pieces that cannot win, compares the rest with the
tie-break, and assembles the candidate. Each primitive returns
``(x, status, info)`` or raises :class:`~cca_opt.SolverError`; ``info`` holds
``solver_status``, ``iterations``, ``time`` (wall time around the solver call) and,
for FCCA, ``multiplier`` (the scaled half-plane multiplier).
"""

from __future__ import annotations

import threading
from typing import Protocol

import numpy as np

from ...status import INACCURATE, OPTIMAL
from ...tolerances import PRUNE_SLACK, relative_scale
from ..candidate import Candidate
from ..encounter import Encounter
from ..evaluation import cost
from ..geometry import CVO, choose_piece
from ..programs import (
    RELATIVE_PIECES,
    QuadraticPair,
    RelativeProgram,
    ScaledPair,
    piece_bound,
    quadratic_pair,
    relative_program,
    scaled_pair,
)


class ConvexPrograms(Protocol):
    """What a convex backend implements."""

    def fcca_piece(self, program: ScaledPair, options: dict):
        """FCCA on one piece: returns scaled ``x = (x_A, x_B)`` of shape (4,)."""

    def relative_piece(self, program: RelativeProgram, options: dict):
        """DCCA stage 1 on one piece: returns ``v*`` of shape (2,)."""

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
    ``paper`` evaluation always puts ``v*`` there (``formulations/model.md`` §4). Returns
    ``(v*, V_A)`` with ``v*`` scaled exactly onto the circle.
    """
    radius = q.v_max_a + q.v_max_b
    norm = float(np.hypot(*v_star))
    if norm < radius * (1.0 - RING_TOL):
        return None
    v_star = v_star * (radius / norm)
    return v_star, v_star * (q.v_max_a / radius)


#: The solver objects of each thread (:func:`per_thread`): none is shared between threads.
_local = threading.local()


def per_thread(name: str, make):
    """This thread's object ``name``, made by ``make()`` on its first use (every backend's solver cache)."""
    value = getattr(_local, name, None)
    if value is None:
        value = make()
        setattr(_local, name, value)
    return value


def cannot_win(bound: float, value: float, tie_tol: float) -> bool:
    """Whether a piece whose value is at least ``bound`` loses to a piece of ``value`` on every tie-break.

    :func:`~cca_opt.pair.geometry.choose_piece` takes the lowest value unless another is
    within ``tie_tol * max(1, |values|)`` of it. ``x - value - tie_tol * max(1, |x|,
    |value|)`` does not decrease in ``x`` when ``tie_tol < 1``, so it is positive at
    every value ``x >= bound`` once it is at ``bound``.
    """
    tol = tie_tol + PRUNE_SLACK
    return tol < 1.0 and bound - value > tol * relative_scale(bound, value)


def best_piece(solve_piece, value_of, bounds: dict, options: dict):
    """Solve the pieces in the order of their lower bounds and keep the best one.

    ``solve_piece(piece)`` returns ``(x, status, info)``, ``value_of(piece, x)`` the
    piece's value at ``x``, and ``bounds[piece]`` a lower bound on that value. The piece
    with the lowest bound is solved first; each further piece is solved only if its
    bound does not show that it loses on every tie-break (:func:`cannot_win`; option
    ``prune``, on by default): the piece chosen is the same either way. Returns
    ``(piece, results, values)``, with ``values[piece]`` None for a pruned piece and no
    entry in ``results``.
    """
    order = sorted(bounds, key=bounds.__getitem__)
    res, values = {}, {}
    for p in order:
        if res and options["prune"]:
            solved = [v for v in values.values() if v is not None]
            if cannot_win(bounds[p], min(solved), options["tie_tol"]):
                values[p] = None
                continue
        res[p] = solve_piece(p)
        values[p] = value_of(p, res[p][0])
    piece = choose_piece({p: v for p, v in values.items() if v is not None}, options["tie_break"], options["tie_tol"])
    return piece, res, values


def _common_extras(res: dict, bounds: dict) -> dict:
    calls = [{"program": p, **{k: v for k, v in r[2].items() if k != "multiplier"}} for p, r in res.items()]
    return {
        "piece_bounds": bounds,
        "pruned": [p for p in bounds if p not in res],
        "solver_time": sum(c["time"] for c in calls),
        "solver_calls": calls,
    }


def worst(statuses) -> str:
    """``INACCURATE`` if any status is, else ``OPTIMAL``."""
    return INACCURATE if INACCURATE in statuses else OPTIMAL


def solve(programs: ConvexPrograms, method: str, encounter: Encounter, geometry: CVO, options: dict) -> Candidate:
    """Solve ``method`` ("fcca" or "dcca") as the best of its per-piece programs.

    FCCA's bound is :func:`~cca_opt.pair.programs.piece_bound`, DCCA stage 1's is
    :meth:`~cca_opt.pair.programs.RelativeProgram.bound`; a pruned piece's cost or value is
    None in the extras.
    """
    q = quadratic_pair(encounter)
    if method == "fcca":
        scaled = {p: scaled_pair(q, geometry.normal(p), geometry.offset(p)) for p in geometry.pieces}
        bounds = {p: piece_bound(q, geometry.normal(p), geometry.offset(p)) for p in scaled}

        def solve_piece(p):
            x, status, info = programs.fcca_piece(scaled[p], options)
            return np.concatenate(scaled[p].velocities(x)), status, info

        piece, res, values = best_piece(solve_piece, lambda p, x: float(cost(encounter, x[:2], x[2:])), bounds, options)
        x = res[piece][0]
        return Candidate(
            x[:2],
            x[2:],
            piece,
            worst(r[1] for r in res.values()),
            extras={"piece_costs": values, **_common_extras(res, bounds)},
            multipliers={p: scaled[p].multiplier(r[2]["multiplier"]) for p, r in res.items()},
        )
    kind = options["relative"]
    progs = {p: relative_program(encounter, geometry, p, kind) for p in geometry.pieces if p in RELATIVE_PIECES[kind]}
    bounds = {p: progs[p].bound() for p in progs}
    piece, res, values = best_piece(
        lambda p: programs.relative_piece(progs[p], options), lambda p, v: progs[p].value(v), bounds, options
    )
    v_star = res[piece][0]
    ring = single_point_stage2(q, v_star)
    extras = {"relative": kind, "piece_values": values, **_common_extras(res, bounds)}
    if ring is None:
        v_a, status2, info2 = programs.stage2(q, v_star, options)
        extras["solver_calls"].append({"program": "stage2", **info2})
        extras["solver_time"] += info2["time"]
    else:
        v_star, v_a = ring
        status2 = OPTIMAL
        extras["solver_calls"].append({"program": "stage2", "single_feasible_point": True, "time": 0.0})
    extras["relative_velocity"] = v_star.tolist()
    return Candidate(v_a, v_a - v_star, piece, worst([*(r[1] for r in res.values()), status2]), extras=extras)
