"""Exact solutions of every per-piece program without an optimisation solver.

They use only the structure of each program (``formulations/exact_references.md``):

- FCCA on a piece ``n . (V_A - V_B) <= b``: the one-multiplier dual
  (:mod:`cca_opt.pair.duality`), exact to machine precision, with its dual value as a
  certified lower bound;
- DCCA stage 1, ``nearest``: the projection of ``c*_A - c*_B`` onto a disk cut by a
  half-plane, in closed form; ``paper``: ``(Vmax_A + Vmax_B) e(psi)``;
- DCCA stage 2: the projection of the weighted mean of the two centres onto the
  lens of two disks, in closed form.

The ``dual`` backend answers with these, and every exact backend's certificate and
recovery (:mod:`cca_opt.pair.certificate`) compare against them.
"""

from __future__ import annotations

import numpy as np

from ..tolerances import TIE_TOL
from .duality import solve_pieces
from .geometry import CVO, DEFAULT_SIDE, choose_piece, dot, norm, project_disk, unit
from .programs import RELATIVE_PIECES, QuadraticPair, RelativeProgram, quadratic_pair, relative_program


def fcca_pieces(q: QuadraticPair, geometry: CVO, pieces=None) -> dict:
    """Exact optimum of the FCCA program on each piece: ``piece -> (V_A, V_B, cost, lower bound)``.

    Cost and bound include the completed square's constant; an infeasible piece
    (only ``"apart"`` can be) has cost ``inf``.
    """
    pieces = geometry.pieces if pieces is None else pieces
    if not pieces:
        return {}
    n = np.array([geometry.normal(p) for p in pieces])
    b = np.array([geometry.offset(p) for p in pieces])
    sol = solve_pieces(q.k_a, q.k_b, q.c_a, q.c_b, q.v_max_a, q.v_max_b, n, b)
    return {
        p: (sol.v_a[i], sol.v_b[i], q.const + float(sol.value[i]), q.const + float(sol.lower[i]))
        for i, p in enumerate(pieces)
    }


def fcca(encounter, geometry: CVO, tie_break: str = DEFAULT_SIDE, tie_tol: float = TIE_TOL):
    """The exact FCCA answer: ``(V_A, V_B, piece, per-piece costs, lower bound)``."""
    q = quadratic_pair(encounter)
    per = fcca_pieces(q, geometry)
    costs = {p: r[2] for p, r in per.items()}
    piece = choose_piece(costs, tie_break, tie_tol)
    lower = min(r[3] for r in per.values())
    return per[piece][0], per[piece][1], piece, costs, lower


def project_disk_halfplane(t: np.ndarray, radius: float, n: np.ndarray, b: float = 0.0) -> np.ndarray:
    """Euclidean projection of ``t`` onto ``{ |v| <= radius, n . v <= b }`` (``|n| = 1``, non-empty)."""
    p = project_disk(t, radius)
    if float(n @ p) <= b:
        return p
    on_line = t - (float(n @ t) - b) * n  # the projection onto the line n . v = b
    if float(norm(on_line)) <= radius:
        return on_line
    # the nearer of the line's two points on the circle
    foot = b * n
    h = np.sqrt(max(radius * radius - b * b, 0.0))
    tangent = np.array([-n[1], n[0]])
    corners = [foot + h * tangent, foot - h * tangent]
    return min(corners, key=lambda c: float(dot(c - t, c - t)))


def project_lens(m: np.ndarray, r1: float, centre2: np.ndarray, r2: float) -> np.ndarray:
    """Euclidean projection of ``m`` onto ``{ |V| <= r1 } cap { |V - centre2| <= r2 }`` (non-empty)."""
    d = float(norm(centre2))
    if d + r2 <= r1:  # the second disk lies inside the first: the lens is the second disk
        return centre2 + project_disk(m - centre2, r2)
    if d + r1 <= r2:  # and the other way round
        return project_disk(m, r1)
    slack = 1e-12 * (r1 + r2 + d)  # rounding in |V - centre2| at the data's scale

    def inside(v):
        return norm(v) <= r1 + slack and norm(v - centre2) <= r2 + slack

    if inside(m):
        return m.copy()
    p1 = project_disk(m, r1)
    if inside(p1):
        return p1
    p2 = centre2 + project_disk(m - centre2, r2)
    if inside(p2):
        return p2
    # the corners of the lens: the intersections of the two circles
    x = (d * d + r1 * r1 - r2 * r2) / (2 * d)
    h = np.sqrt(max(r1 * r1 - x * x, 0.0))
    u = centre2 / d
    w = np.array([-u[1], u[0]])
    corners = [x * u + h * w, x * u - h * w]
    return min(corners, key=lambda c: float(np.sum((c - m) ** 2)))


def stage2(q: QuadraticPair, v_star: np.ndarray) -> np.ndarray:
    """Exact DCCA stage-2 ``V_A`` for relative velocity ``v_star``."""
    m = (q.k_a * q.c_a + q.k_b * (v_star + q.c_b)) / (q.k_a + q.k_b)
    return project_lens(m, q.v_max_a, v_star, q.v_max_b)


def relative_side(program: RelativeProgram) -> np.ndarray:
    """Exact DCCA stage-1 ``v*`` of one piece."""
    if program.kind == "paper":
        return program.radius * unit(program.psi, numpy=True)
    return project_disk_halfplane(program.target, program.radius, program.n, program.b)


def relative_programs(encounter, geometry: CVO, kind: str) -> dict:
    """The stage-1 programs of the pieces on which ``kind`` has one."""
    return {
        p: relative_program(encounter, geometry, p, kind) for p in geometry.pieces if p in RELATIVE_PIECES[kind]
    }


def dcca(encounter, geometry: CVO, relative: str = "paper", tie_break: str = DEFAULT_SIDE, tie_tol: float = TIE_TOL):
    """The exact DCCA answer: ``(V_A, V_B, piece, v*, per-piece stage-1 values)``."""
    progs = relative_programs(encounter, geometry, relative)
    per = {p: relative_side(prog) for p, prog in progs.items()}
    values = {p: progs[p].value(v) for p, v in per.items()}
    piece = choose_piece(values, tie_break, tie_tol)
    v_a = stage2(quadratic_pair(encounter), per[piece])
    return v_a, v_a - per[piece], piece, per[piece], values
