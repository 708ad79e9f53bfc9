"""Each pair's and each obstacle's piece, by its own exact program, over arrays (``formulations/decentralised.md``).

A robot's decision keeps, against each neighbour, the piece of the pair's CVO complement that
the pair's FCCA chose (:func:`pair_pieces`), and against each obstacle the piece of its velocity
obstacle that the robot's own program chose (:func:`obstacle_pieces`). Both solve every piece
exactly through the one-multiplier dual (:func:`cca_opt.pair.duality.solve_pieces`) and pick the
best by the tie-break rule (:func:`choose`).

Each pair's program is solved in one orientation that both of its robots compute alike: the
robot whose position comes first (by x, then y) is A. So the two robots of a pair, perceiving
the same positions, compute the same numbers, not merely numbers equal up to rounding, and
their shares of the pair's constraints add up exactly (the safety theorem's split).
"""

from __future__ import annotations

import math

import numpy as np

from ..pair.core import fcca_pieces, stacked
from ..pair.geometry import dot, pair_geometry
from .obstacles import obstacle_geometry

#: A gap below 0 by less than this fraction of the combined radius is contact up to rounding, not overlap:
#: what the steps before leave (the robot's program keeps its rows to 1e-10 of the speeds).
CONTACT_SLACK = 1e-9


def first_is_a(p_i, p_j) -> np.ndarray:
    """Per pair: whether robot i is A of the pair's program (its position first by x, then y)."""
    return (p_i[:, 0] < p_j[:, 0]) | ((p_i[:, 0] == p_j[:, 0]) & (p_i[:, 1] <= p_j[:, 1]))


def pair_pieces(fleet, costs, own, i_idx, j_idx, p_j, opts, margin=0.0, reciprocal: bool = True) -> dict:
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
    neighbour as non-cooperative.
    """
    p_i = fleet.positions[i_idx]
    vm_i, vm_j = fleet.v_max[i_idx], fleet.v_max[j_idx]
    rr = (fleet.radius[i_idx] + fleet.radius[j_idx]) + margin  # the same sum from either robot
    coop = fleet.cooperative[j_idx] & reciprocal
    flip = coop & ~first_is_a(p_i, p_j)  # the pair's program has j as A: solve it so, read it back in i's frame
    p_rel = np.where(flip[:, None], p_i - p_j, p_j - p_i)  # B relative to A
    geo = pair_geometry(p_rel, rr, opts["horizon"], opts["separation"] * (vm_i + vm_j))
    n, valid, b = stacked(geo)
    v_j = fleet.velocities[j_idx]
    sel = lambda mask, x, y: np.where(mask.reshape(mask.shape + (1,) * (np.ndim(x) - 1)), x, y)  # noqa: E731
    # A's and B's parts of each program; a non-cooperative B is at rest with b shifted by n . v_j
    k_i, c_i = costs.k[i_idx], costs.c[i_idx]
    k_j = np.where(coop, costs.k[j_idx], 1.0)
    c_j = np.where(coop[:, None], costs.c[j_idx], 0.0)
    r_j = np.where(coop, vm_j, 0.0)
    k_a, k_b, c_a, c_b = sel(flip, k_j, k_i), sel(flip, k_i, k_j), sel(flip, c_j, c_i), sel(flip, c_i, c_j)
    r_a, r_b = sel(flip, r_j, vm_i), sel(flip, vm_i, r_j)
    b = b + np.where(coop, 0.0, 1.0)[:, None] * dot(n, v_j[:, None, :])
    own_j = np.where(coop[:, None], own[j_idx], v_j)
    rel_own = sel(flip, own_j - own[i_idx], own[i_idx] - own_j)
    const = costs.const[i_idx] + np.where(coop, costs.const[j_idx], 0.0)  # the pair's cost J_A + J_B, as solve()
    out = fcca_pieces(k_a, k_b, c_a, c_b, r_a, r_b, n, b, valid, rel_own, vm_i + vm_j, opts, const)
    own_a, own_b = sel(flip, own_j, own[i_idx]), sel(flip, own[i_idx], own_j)
    va = np.where(out["safe"][:, None], own_a, out["v_a"])
    vb = np.where(out["safe"][:, None], own_b, out["v_b"])
    out["vi_star"], out["vj_star"] = sel(flip, vb, va), sel(flip, va, vb)
    out["n"] = np.where(flip[:, None, None], -n, n)  # in i's frame: V_i - V_j = -(V_A - V_B)
    out["coop"], out["rr"], out["flip"] = coop, rr, flip
    return out



def obstacle_pieces(fleet, costs, own, robots, obstacle, opts, margin: float = 0.0) -> dict:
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
    out["axis"], out["clear"] = geo.axis, gap
    return out
