"""The pair core: each pair's FCCA on every piece of its CVO's complement, over arrays of pairs.

One vectorised implementation used by the ``dual`` backend (:func:`cca_opt.solve` and
:func:`cca_opt.solve_many`), by the decentralised decision (:mod:`cca_opt.fleet.pieces`, which
adapts a fleet's pairs to it) and by the joint program's pieces (:mod:`cca_opt.fleet.joint`): the
pieces side by side (:func:`stacked`), each piece's program solved exactly by its one-multiplier
dual (:mod:`cca_opt.pair.duality`), and the best piece by the tie-break rule
(:func:`fcca_pieces`, the rule of :func:`cca_opt.pair.geometry.choose_piece`), compiled. A single
encounter is a batch of one. Tests: ``tests/test_dual.py``, ``tests/test_decision.py``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..tolerances import SAFE_TOL
from .duality import as_floats
from .geometry import PIECES, tie_order


def stacked(geo):
    """The pieces of a geometry side by side: normals (M, 4, 2), valid (M, 4) and offsets (M, 4; 0 where invalid)."""
    n = np.stack([geo.normals[p] for p in PIECES], axis=1)
    valid = np.stack([geo.valid[p] for p in PIECES], axis=1)
    b = np.stack([np.where(geo.valid[p], geo.offsets[p], 0.0) for p in PIECES], axis=1)
    return n, valid, b


def own_optima_safe(geo, rel, scale):
    """Whether the own optima's relative velocity ``rel`` lies in a piece of the CVO ``geo``: no collision predicted.

    Within :data:`cca_opt.tolerances.SAFE_TOL` of the pair's speed scale ``scale`` (``Vmax_A + Vmax_B``): the one
    judge of "do the own optima collide?" for the pair's :func:`cca_opt.solve`, the crowd's pair programs
    (:func:`cca_opt.pair._dual_kernel.choose_all`, compiled with the same test) and the right of way.
    """
    return geo.holds(rel, SAFE_TOL * np.asarray(scale, dtype=float))


@dataclass(frozen=True)
class PiecePrograms:
    """Every pair's FCCA on each piece of its CVO's complement, and the chosen piece: arrays over M pairs."""

    n: np.ndarray  # (M, 4, 2) the pieces' normals, in the order of PIECES
    b: np.ndarray  # (M, 4) their offsets (0 where invalid)
    valid: np.ndarray  # (M, 4) bool
    values: np.ndarray  # (M, 4) each solved program's value (inf: not solved, or no feasible point)
    lowers: np.ndarray  # (M, 4) its dual lower bound
    pick: np.ndarray  # (M,) the chosen piece's index
    safe: np.ndarray  # (M,) bool: the own optima already lay in a piece
    gap: np.ndarray  # (M,) the chosen program's gap to its dual bound
    v_a: np.ndarray  # (M, 2) the chosen program's optimum: A's velocity (zero where safe)
    v_b: np.ndarray  # (M, 2) B's


def fcca_pieces(k_a, k_b, c_a, c_b, r_a, r_b, n, b, valid, rel_own, scale, opts, const=0.0) -> PiecePrograms:
    """Every pair's FCCA on its valid pieces, solved exactly, and its best piece.

    Arrays over M pairs: curvatures ``k`` and centres ``c`` of A and B, speed limits ``r``, the pieces
    (``n`` (M, 4, 2), ``b``, ``valid`` (M, 4) from :func:`stacked`), the own optima's relative velocity
    ``rel_own`` (M, 2; NaN: known to predict a collision), the pairs' speed scale (M,) and the constant
    ``const`` of their costs, which completes the programs' values to the pair's cost ``J_A + J_B``
    that the tie-break compares, as :func:`cca_opt.solve` does.

    The piece of each row is the first in the tie order holding the own optima, else the best
    program by the tie-break rule (:func:`cca_opt.pair.geometry.choose_piece`), else (no piece has a
    feasible point) its first valid piece. Returns (:class:`PiecePrograms`) the pieces' normals ``n``, offsets ``b`` and
    ``valid`` (M, 4), each solved program's ``values`` and dual ``lowers`` (M, 4; inf where not
    solved or infeasible), the chosen index ``pick``, whether the own optima were ``safe``, the chosen
    program's ``gap`` to its dual bound, and its optimum ``(v_a, v_b)`` (zero where safe). Compiled,
    one pair at a time (:func:`cca_opt.pair._dual_kernel.choose_all`).
    """
    from ._dual_kernel import choose_all

    m = len(b)
    f, v = (lambda x: as_floats(x, (m,))), (lambda x: as_floats(x, (m, 2)))  # noqa: E731
    order = np.array([PIECES.index(p) for p in tie_order(opts["tie_break"])], dtype=np.int64)
    values, lowers, pick, safe, gap, v_a, v_b = choose_all(
        f(k_a), f(k_b), v(c_a), v(c_b), f(r_a), f(r_b), np.ascontiguousarray(n, dtype=float),
        np.ascontiguousarray(b, dtype=float), np.ascontiguousarray(valid, dtype=np.bool_), v(rel_own), f(scale),
        f(const), order, float(opts["tie_tol"]))  # fmt: skip
    return PiecePrograms(n, b, valid, values, lowers, pick, safe, gap, v_a, v_b)
