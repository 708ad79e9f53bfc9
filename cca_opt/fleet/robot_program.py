"""One robot's decentralised program, exactly: a projection onto a disk cut by half-planes, kept tier by tier.

``min k |V - c|^2`` subject to ``|V| <= Vmax`` and ``a_m . V <= beta_m`` (``formulations/decentralised.md``)
is the Euclidean projection of ``c`` onto a convex set whose boundary is made of
segments of the lines ``a_m . V = beta_m`` and arcs of the circle. The projection lies in
the relative interior of one face: the set's interior (then it is ``c``), an edge on a
line (the projection onto that line), an arc (the radial projection ``Vmax c / |c|``), or
a vertex (two lines, or a line and the circle, meeting). The feasible candidate nearest
``c`` among all of them is therefore the exact optimum (:func:`project`).

A robot's rows come in tiers, kept in order (:func:`solve_tiers`): when a tier's rows have no
common point with the disk and the tiers before it, their largest weighted violation ``t`` is
minimised, exactly, by the vertices of that piecewise-linear program (:func:`least_violation`),
with the tiers before kept exactly, and the projection is taken onto that least level.

The kernels are compiled (numba, cached on disk; :mod:`cca_opt.fleet._kernels`, imported on first use) and
loop over robots and candidates, so that a candidate farther from ``c`` than the best feasible one is
never checked; a row holds within ``1e-10 (Vmax + |beta_m|)`` (``_kernels.FEAS_TOL``). The arrays
are padded to a common row count; ``active`` marks the real rows.
"""

from __future__ import annotations

import numpy as np


def project(c, v_max, a, beta, active) -> tuple[np.ndarray, np.ndarray]:
    """The exact projection of each ``c`` (R, 2) onto ``{|V| <= v_max} cap {a . V <= beta}``.

    ``a`` (R, M, 2) unit normals, ``beta`` (R, M), ``active`` (R, M) bool. Returns
    ``(V, feasible)``; ``V`` is NaN where the set is empty.
    """
    c, v_max = np.ascontiguousarray(c, dtype=float), np.ascontiguousarray(v_max, dtype=float)
    a, beta = np.ascontiguousarray(a, dtype=float), np.ascontiguousarray(beta, dtype=float)
    from ._kernels import project_all

    return project_all(c, v_max, a, beta, np.ascontiguousarray(active, dtype=np.bool_))


def least_violation(v_max, a, beta, weight, active, hard=None, every_vertex: bool = False) -> np.ndarray:
    """Per robot: ``t* = min max_m (a_m . V - beta_m) / w_m`` over the active soft ``m``, exactly.

    The minimum is over ``|V| <= Vmax`` and, with ``hard`` (R, M), the hard constraints
    ``a_k . V <= beta_k`` kept exactly. ``t(V)`` is convex and piecewise linear, so its
    minimum over that convex set is at a vertex: where three weighted violations are equal;
    where two are and the circle or a hard line is met; where one alone is least on the
    circle (``V = -Vmax a_m``); or a corner of the hard constraints and the circle. Every
    candidate is evaluated; the least value is ``t*`` (``-inf`` with no soft constraint, ``inf``
    when the hard constraints leave no point). The candidates are those the optimum's point makes: an incremental
    program (RVO2's ``linearProgram3``, weighted) finds the point, and the vertices made of the lines through it
    are evaluated, which gives the least value of every vertex to the bit where the point is pinned (else, and with
    ``every_vertex``, every vertex is evaluated).
    """
    active = np.ascontiguousarray(active, dtype=np.bool_)
    hard = np.zeros_like(active) if hard is None else np.ascontiguousarray(hard, dtype=np.bool_) & active
    from ._kernels import least_all

    return least_all(np.ascontiguousarray(v_max, dtype=float), np.ascontiguousarray(a, dtype=float),
                      np.ascontiguousarray(beta, dtype=float), np.ascontiguousarray(weight, dtype=float), active,
                      hard, bool(every_vertex))  # fmt: skip


def solve_tiers(c, v_max, a, beta, active, tier, weight, tiers: int):
    """Per robot: its program with its rows kept tier by tier (``formulations/decentralised.md``).

    ``minimise |V - c|^2`` over ``|V| <= Vmax`` and the rows ``a_m . V <= beta_m``, where the rows of
    tier 0 are kept first, then those of tier 1, and so on: a tier whose rows have no common point
    with the disk and the tiers before it is kept at its least largest weighted violation ``t``
    (each row ``m`` of it may then be violated by ``t w_m``; :func:`least_violation`, with the tiers
    before it kept exactly), and later tiers are kept within what is left. Arrays as
    :func:`project`, plus ``tier`` (R, M) ints in ``0..tiers-1`` and ``weight`` (R, M) > 0.

    Returns ``(V, beta_kept, level)``: the exact optimum of the program with the offsets
    ``beta_kept`` (each relaxed tier's rows moved out by their least level; rounding can add up to
    a few ``1e-9`` of it), and the level each tier's rows reach at ``V`` (R, tiers), 0 where the
    tier was kept whole.
    """
    from ._kernels import tiers_all

    return tiers_all(np.ascontiguousarray(c, dtype=float), np.ascontiguousarray(v_max, dtype=float),
                      np.ascontiguousarray(a, dtype=float), np.ascontiguousarray(beta, dtype=float),
                      np.ascontiguousarray(active, dtype=np.bool_), np.ascontiguousarray(tier, dtype=np.int64),
                      np.ascontiguousarray(weight, dtype=float), int(tiers))  # fmt: skip
