"""Each pair's and each obstacle's piece, by its own exact program, over arrays (``formulations/decentralised.md``).

A robot's decision keeps, against each neighbour, the piece of the pair's CVO complement that
the pair's FCCA chose (:func:`pair_pieces`), and against each obstacle the piece of its velocity
obstacle that the robot's own program chose (:func:`obstacle_pieces`). Both solve every piece
exactly through the one-multiplier dual and pick the best by the tie-break rule, in the pair
core's compiled choice (:func:`cca_opt.pair._dual_kernel.choose_all`; for the pairs through
:func:`cca_opt.fleet._kernels.pair_programs`).

Each pair's program is solved in one orientation that both of its robots compute alike: the
robot whose position comes first (by x, then y) is A. So the two robots of a pair, perceiving
the same positions, compute the same numbers, not merely numbers equal up to rounding, and
their shares of the pair's constraints add up exactly (the safety theorem's split).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..pair.core import PiecePrograms, fcca_pieces, stacked
from ..pair.geometry import PIECES, pair_geometry, tie_order
from ..tolerances import CONTACT_SLACK
from .obstacles import obstacle_geometry


@dataclass(frozen=True)
class PairPieces:
    """Each (robot i, neighbour j) pair's pieces and its own FCCA's choice, in i's frame: arrays over M pairs.

    The relative velocity is ``V_i - V_j``; a non-cooperative j's offsets hold ``n . v_j``.
    """

    n: np.ndarray  # (M, 4, 2) the pieces' normals, in the order of PIECES
    b: np.ndarray  # (M, 4) their offsets
    valid: np.ndarray  # (M, 4) bool
    values: np.ndarray  # (M, 4) each solved program's value (inf: not solved, or no feasible point)
    lowers: np.ndarray  # (M, 4) its dual lower bound
    pick: np.ndarray  # (M,) the chosen piece's index
    safe: np.ndarray  # (M,) bool: the pair's own optima already lay in a piece
    gap: np.ndarray  # (M,) the chosen program's gap to its dual bound
    vi_star: np.ndarray  # (M, 2) the pair's optimum: i's velocity (its own optimum where safe)
    vj_star: np.ndarray  # (M, 2) j's
    coop: np.ndarray  # (M,) bool: j cooperates (and the decision is reciprocal)
    rr: np.ndarray  # (M,) the combined radius, with the margin
    flip: np.ndarray  # (M,) bool: j is the pair's A


@dataclass(frozen=True)
class ObstaclePieces(PiecePrograms):
    """Each robot's pieces of an obstacle's velocity obstacle, with its step-safety row against it.

    Its own program's choice (:class:`~cca_opt.pair.core.PiecePrograms`, B the obstacle at rest), and ``axis``
    and ``clear``, the safety row's direction and room.
    """

    axis: np.ndarray = None  # (M, 2) the unit direction from the robot's centre to the obstacle's nearest point
    clear: np.ndarray = None  # (M,) the distance left before contact along it (negative on overlap)


def first_is_a(p_i, p_j) -> np.ndarray:
    """Per pair: whether robot i is A of the pair's program (its position first by x, then y)."""
    return (p_i[:, 0] < p_j[:, 0]) | ((p_i[:, 0] == p_j[:, 0]) & (p_i[:, 1] <= p_j[:, 1]))


def pair_pieces(fleet, costs, own, i_idx, j_idx, p_j, opts, margin=0.0, reciprocal: bool = True,
                neighbour_costs=None) -> PairPieces:  # fmt: skip
    """Each pair's piece by the pair's own FCCA, exactly (arrays over the pairs ``(i_idx, j_idx)``).

    ``p_j`` are the positions of the j's as i perceives them. A cooperative j: the pair's FCCA on
    every piece, solved with the pair's first robot as A (:func:`first_is_a`), best by the
    tie-break rule; if the pair's own optima already lie in a piece, the first such piece and the
    own optima. A non-cooperative j keeps its velocity: i's program alone against it
    (``n . V_i <= b + n . v_j``). Returned in i's frame (relative velocity ``V_i - V_j``): the
    pieces' normals ``n`` and offsets ``b`` (M, 4), the chosen index ``pick``, the pair's
    optimum ``(vi_star, vj_star)``, whether the own optima were ``safe``, each chosen program's
    ``gap`` to its dual bound, ``coop``, the pair's combined radius ``rr`` (with ``margin``, a
    scalar or one per pair) and ``flip`` (j is the pair's A). ``reciprocal=False`` treats every
    neighbour as non-cooperative. ``neighbour_costs``: the j's costs as the i's take them (default
    ``costs``: their own), e.g. inferred from their motion (:func:`cca_opt.fleet.robots.observed_costs`).
    """
    p_i = fleet.positions[i_idx]
    vm_i, vm_j = fleet.v_max[i_idx], fleet.v_max[j_idx]
    rr = (fleet.radius[i_idx] + fleet.radius[j_idx]) + margin  # the same sum from either robot
    coop = fleet.cooperative[j_idx] & reciprocal
    flip = coop & ~first_is_a(p_i, p_j)  # the pair's program has j as A: solve it so, read it back in i's frame
    p_rel = np.where(flip[:, None], p_i - p_j, p_j - p_i)  # B relative to A
    geo = pair_geometry(p_rel, rr, opts["horizon"], opts["separation"] * (vm_i + vm_j))
    n, valid, b = stacked(geo)
    from ._kernels import pair_programs

    order = np.array([PIECES.index(p) for p in tie_order(opts["tie_break"])], dtype=np.int64)
    nb = costs if neighbour_costs is None else neighbour_costs
    own_n = own if neighbour_costs is None else nb.own_optima()
    b, values, lowers, pick, safe, gap, vi, vj, n_i = pair_programs(
        i_idx, j_idx, flip, coop, costs.k, costs.c, costs.const, own, nb.k, nb.c, nb.const, own_n, fleet.v_max,
        fleet.velocities, np.ascontiguousarray(n), valid, np.ascontiguousarray(b), order,
        float(opts["tie_tol"]))  # fmt: skip
    return PairPieces(n_i, b, valid, values, lowers, pick, safe, gap, vi, vj, coop, rr, flip)



def obstacle_pieces(fleet, costs, own, robots, obstacle, opts, margin: float = 0.0) -> ObstaclePieces:
    """Each robot's piece of an obstacle's velocity obstacle: its own program against the static obstacle.

    Also returns ``axis``, the unit direction from each robot's centre to the obstacle's nearest point, and
    ``clear``, the distance left before contact along it (negative on overlap): the robot's step-safety row.
    """
    robots = np.asarray(robots)
    p = fleet.positions[robots]
    vm = fleet.v_max[robots]
    r = fleet.radius[robots] + margin
    geo = obstacle_geometry(obstacle, p, r, min(opts["horizon"], opts.get("obstacle_horizon", math.inf)),
                            opts["separation"] * vm)
    n, valid, b = stacked(geo)
    out = fcca_pieces(costs.k[robots], 1.0, costs.c[robots], np.zeros(2), vm, 0.0, n, b, valid, own[robots], vm, opts,
                      costs.const[robots])  # fmt: skip
    gap = geo.distance - geo.combined_radius  # to the surface
    gap = np.where(geo.overlap & (gap > 0), -(geo.distance + r), gap)  # a centre inside a polygon: as deep as can be
    gap = np.where((gap <= 0) & (gap > -CONTACT_SLACK * r), 0.0, gap)  # at contact up to rounding: room 0
    return ObstaclePieces(**vars(out), axis=geo.axis, clear=gap)
