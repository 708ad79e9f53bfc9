"""The pair core: each pair's FCCA on every piece of its CVO's complement, over arrays of pairs.

One vectorised implementation used by the ``dual`` backend (:func:`cca_opt.solve` and
:func:`cca_opt.solve_many`), by the decentralised decision (:mod:`cca_opt.fleet.pieces`, which
adapts a fleet's pairs to it) and by the joint program's pieces (:mod:`cca_opt.fleet.joint`): the
pieces side by side (:func:`stacked`), each piece's program solved exactly by its one-multiplier
dual (:func:`cca_opt.pair.duality.solve_pieces`), and the best piece by the tie-break rule
(:func:`choose`, the same rule as :func:`cca_opt.pair.geometry.choose_piece`). A single encounter is
a batch of one. Tests: ``tests/test_dual.py``, ``tests/test_decision.py``.
"""

from __future__ import annotations

import numpy as np

from .duality import solve_pieces
from .geometry import PIECES, choose_pieces, dot, tie_order


def stacked(geo):
    """The pieces of a geometry side by side: normals (M, 4, 2), valid (M, 4) and offsets (M, 4; 0 where invalid)."""
    n = np.stack([geo.normals[p] for p in PIECES], axis=1)
    valid = np.stack([geo.valid[p] for p in PIECES], axis=1)
    b = np.stack([np.where(geo.valid[p], geo.offsets[p], 0.0) for p in PIECES], axis=1)
    return n, valid, b


def choose(n, b, valid, rel_own, scale, opts, solve, const=0.0) -> dict:
    """The piece of each row: the first holding the own optima, else the best program by the tie-break rule.

    ``solve(rows, cols)`` solves the programs of the rows whose own optima hold no piece, on
    their valid pieces only (flattened: ``rows`` and ``cols`` index the (row, piece) pairs);
    ``const`` (per row) completes their values to the pair's cost ``J_A + J_B``, which the tie-break
    compares, as :func:`cca_opt.solve` does. Returns
    the pieces' normals ``n``, offsets ``b`` and ``valid`` (M, 4), each solved program's ``values``
    and dual ``lowers`` (M, 4; inf where not solved or infeasible), the chosen index ``pick``, whether
    the own optima were ``safe``, the chosen program's ``gap`` to its dual bound, and its optimum
    ``(v_a, v_b)`` (zero where safe).
    """
    m = len(b)
    holds = valid & (dot(n, rel_own[:, None, :]) <= b + 1e-12 * np.asarray(scale)[:, None])
    order = [PIECES.index(p) for p in tie_order(opts["tie_break"])]
    safe = holds.any(axis=1)
    pick = np.array(order)[np.argmax(holds[:, order], axis=1)]
    values = np.full((m, len(PIECES)), np.inf)
    lowers = np.full((m, len(PIECES)), np.inf)
    v_a, v_b, gap = np.zeros((m, 2)), np.zeros((m, 2)), np.zeros(m)
    rows, cols = np.nonzero(valid & ~safe[:, None])
    if rows.size:
        solve_rows = solve(rows, cols)
        add = np.broadcast_to(np.asarray(const, dtype=float), (m,))[rows]
        values[rows, cols] = np.where(solve_rows.feasible, solve_rows.value + add, np.inf)
        lowers[rows, cols] = np.where(solve_rows.feasible, solve_rows.lower + add, np.inf)
        unsafe = np.flatnonzero(~safe)
        chosen = choose_pieces({p: values[unsafe, k] for k, p in enumerate(PIECES)}, opts["tie_break"],
                               opts["tie_tol"])  # fmt: skip
        pick[unsafe] = [PIECES.index(p) for p in chosen]
        none = unsafe[~np.isfinite(values[unsafe]).any(axis=1)]  # no piece has a feasible point: its first
        pick[none] = np.argmax(valid[none], axis=1)
        hit = pick[rows] == cols  # the solved program of each unsafe row's chosen piece
        r_hit = rows[hit]
        v_a[r_hit], v_b[r_hit] = solve_rows.v_a[hit], solve_rows.v_b[hit]
        feas = solve_rows.feasible[hit]
        lower = np.where(feas, solve_rows.lower[hit], 0.0)
        gap[r_hit] = np.where(feas, solve_rows.value[hit] - lower, 0.0)  # infeasible: no gap
    return {"n": n, "b": b, "valid": valid, "values": values, "lowers": lowers, "pick": pick, "safe": safe,
            "gap": gap, "v_a": v_a, "v_b": v_b}  # fmt: skip


def fcca_pieces(k_a, k_b, c_a, c_b, r_a, r_b, n, b, valid, rel_own, scale, opts, const=0.0) -> dict:
    """Every pair's FCCA on its valid pieces, solved exactly, and its best piece (:func:`choose`).

    Arrays over M pairs: curvatures ``k`` and centres ``c`` of A and B, speed limits ``r``, the pieces
    (``n`` (M, 4, 2), ``b``, ``valid`` (M, 4) from :func:`stacked`), the own optima's relative velocity
    ``rel_own`` (M, 2), the pairs' speed scale (M,) and the constant ``const`` of their costs.
    """
    k_a, k_b, r_a, r_b = (np.broadcast_to(np.asarray(x, dtype=float), (len(b),)) for x in (k_a, k_b, r_a, r_b))
    c_a, c_b = (np.broadcast_to(np.asarray(x, dtype=float), (len(b), 2)) for x in (c_a, c_b))
    return choose(n, b, valid, rel_own, scale, opts,
                  lambda rows, cols: solve_pieces(k_a[rows], k_b[rows], c_a[rows], c_b[rows], r_a[rows], r_b[rows],
                                                  n[rows, cols], b[rows, cols]), const)  # fmt: skip
