"""The pair's per-piece program solved exactly through its one-multiplier dual, over arrays.

The program of one piece (``formulations/fcca_exact.md``, ``formulations/dual.md``):

    minimise    k_A |V_A - c_A|^2 + k_B |V_B - c_B|^2
    subject to  |V_A| <= r_A,  |V_B| <= r_B,  n . (V_A - V_B) <= b.

For a multiplier ``lam >= 0`` of the half-plane the Lagrangian separates into two
projections onto the speed disks,

    V_A(lam) = proj_{r_A}(c_A - lam n / (2 k_A)),   V_B(lam) = proj_{r_B}(c_B + lam n / (2 k_B)),

and the dual function is ``d(lam) = f(V(lam)) + lam g(lam)`` with
``g(lam) = n . (V_A(lam) - V_B(lam)) - b``, continuous and non-increasing. Every
``d(lam)`` is a lower bound on the optimum (weak duality); at the root of ``g`` (or at
``lam = 0`` if ``g(0) <= 0``) it equals it (strong duality: the program is convex and
the disks have interiors). The root is found by a safeguarded Newton iteration on
``g``, bracketed from below by ``g(0) / (h_A + h_B)`` (``|g'| <= h_A + h_B``,
``h_i = 1 / (2 k_i)``) and from above by doubling; every entry of an array is solved
at once. A robot whose speed limit is 0 (``r_i = 0``) is held at rest.

Used by the ``dual`` backend, by every exact backend's optimality certificate, by the
decentralised fleet decision and by the solver-free references.
Tests: ``tests/test_dual.py``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .geometry import dot, norm

#: Newton iterations at most (each is a bisection when the Newton step leaves the bracket).
MAX_ITERATIONS = 200
#: Stop when ``|g| <= ROOT_TOL * (r_A + r_B + |b|)`` or the bracket is this narrow, relatively.
ROOT_TOL = 1e-15


@dataclass(frozen=True)
class PieceSolution:
    """Exact optima of many per-piece programs (arrays over the programs).

    Attributes
    ----------
    v_a, v_b : ndarray, shape (M, 2)
        The optimal velocities (NaN where the piece is infeasible).
    lam : ndarray, shape (M,)
        The multiplier of the half-plane.
    value : ndarray, shape (M,)
        ``k_A |V_A - c_A|^2 + k_B |V_B - c_B|^2`` at the optimum (``inf`` if infeasible).
    lower : ndarray, shape (M,)
        The dual value ``d(lam)``, a certified lower bound on ``value`` (``inf`` if infeasible).
    feasible : ndarray of bool, shape (M,)
    iterations : int
        Newton iterations the slowest entry needed.
    """

    v_a: np.ndarray
    v_b: np.ndarray
    lam: np.ndarray
    value: np.ndarray
    lower: np.ndarray
    feasible: np.ndarray
    iterations: int


def _as(x, shape):
    return np.broadcast_to(np.asarray(x, dtype=float), shape).copy()


class _Pieces:
    """The data of M per-piece programs and their dual functions."""

    def __init__(self, k_a, k_b, c_a, c_b, r_a, r_b, n, b):
        n = np.atleast_2d(np.asarray(n, dtype=float))
        m = np.broadcast_shapes(n.shape[:-1], np.shape(b), np.shape(k_a), np.shape(r_a))
        self.n = np.broadcast_to(n, m + (2,))
        self.b = _as(b, m)
        self.r_a, self.r_b = _as(r_a, m), _as(r_b, m)
        self.k_a, self.k_b = _as(k_a, m), _as(k_b, m)
        self.c_a = np.broadcast_to(np.asarray(c_a, dtype=float), m + (2,))
        self.c_b = np.broadcast_to(np.asarray(c_b, dtype=float), m + (2,))
        # a robot at rest (r = 0) does not move with lam
        self.h_a = np.where(self.r_a > 0, 0.5 / self.k_a, 0.0)
        self.h_b = np.where(self.r_b > 0, 0.5 / self.k_b, 0.0)
        self.scale = self.r_a + self.r_b + np.abs(self.b)

    def at(self, lam):
        """``V_A(lam)``, ``V_B(lam)``, ``g(lam)`` and ``g'(lam)``."""
        n = self.n
        qa = self.c_a - (lam * self.h_a)[..., None] * n
        qb = self.c_b + (lam * self.h_b)[..., None] * n
        na, nb = norm(qa), norm(qb)
        out_a, out_b = na > self.r_a, nb > self.r_b
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            sa = np.where(out_a, self.r_a / np.where(na > 0, na, 1.0), 1.0)
            sb = np.where(out_b, self.r_b / np.where(nb > 0, nb, 1.0), 1.0)
            va, vb = qa * sa[..., None], qb * sb[..., None]
            g = dot(n, va) - dot(n, vb) - self.b
            # d(n . V)/d(lam): -h inside the disk, -h (r/|q|)(1 - (n . q/|q|)^2) on its boundary
            ca = np.where(out_a, dot(n, qa) / np.where(na > 0, na, 1.0), 0.0)
            cb = np.where(out_b, dot(n, qb) / np.where(nb > 0, nb, 1.0), 0.0)
            ta = np.where(out_a, sa * (1.0 - ca * ca), 1.0)
            tb = np.where(out_b, sb * (1.0 - cb * cb), 1.0)
        dg = -(self.h_a * ta + self.h_b * tb)
        return va, vb, g, dg

    def objective(self, va, vb):
        da, db = va - self.c_a, vb - self.c_b
        fa = np.where(self.r_a > 0, self.k_a * dot(da, da), 0.0)
        fb = np.where(self.r_b > 0, self.k_b * dot(db, db), 0.0)
        return fa + fb

    def dual_value(self, lam):
        """``d(lam)``: a lower bound on the optimum for every ``lam >= 0``."""
        va, vb, g, _ = self.at(lam)
        return self.objective(va, vb) + lam * g


def dual_bound(k_a, k_b, c_a, c_b, r_a, r_b, n, b, lam) -> np.ndarray:
    """The dual value ``d(lam)`` of the per-piece program: a certified lower bound on its optimum.

    Any ``lam`` (a solver's multiplier, say) gives a valid bound; negative or non-finite
    multipliers are replaced by 0.
    """
    prog = _Pieces(k_a, k_b, c_a, c_b, r_a, r_b, n, b)
    lam = np.broadcast_to(np.asarray(lam, dtype=float), prog.b.shape)
    lam = np.where(np.isfinite(lam) & (lam > 0), lam, 0.0)
    return prog.dual_value(lam)


def solve_pieces(k_a, k_b, c_a, c_b, r_a, r_b, n, b) -> PieceSolution:
    """Exact optima of the per-piece programs, vectorised over the leading axes of the data.

    Scalars and vectors broadcast against each other (``n`` of shape (M, 2), say, with
    one ``c_A``); ``k_i > 0``, ``r_i >= 0``.
    """
    prog = _Pieces(k_a, k_b, c_a, c_b, r_a, r_b, n, b)
    shape = prog.b.shape
    zero = np.zeros(shape)
    va, vb, g0, _ = prog.at(zero)
    tol = ROOT_TOL * prog.scale
    limit = -prog.r_a - prog.r_b - prog.b  # g(inf): the half-plane misses the disks' sum if > 0
    feasible = limit <= tol
    active = (g0 > tol) & feasible
    lam = zero.copy()
    g = g0
    iterations = 0
    if active.any():
        slope = prog.h_a + prog.h_b
        lo = np.where(active, g0 / np.where(slope > 0, slope, 1.0), 0.0)  # g(lo) >= 0
        hi = np.where(active, 2.0 * lo, 0.0)
        _, _, ghi, _ = prog.at(hi)
        grow = active & (ghi > 0)
        for _ in range(1100):  # doubling: reaches every finite root
            if not grow.any():
                break
            hi = np.where(grow, 2.0 * hi, hi)
            _, _, ghi, _ = prog.at(hi)
            grow = grow & (ghi > 0)
        lam = lo.copy()
        _, _, g, dg = prog.at(lam)
        todo = active & (np.abs(g) > tol)
        while todo.any() and iterations < MAX_ITERATIONS:
            iterations += 1
            with np.errstate(divide="ignore", invalid="ignore"):
                step = lam - g / dg
            bisect = ~np.isfinite(step) | (step <= lo) | (step >= hi)
            new = np.where(bisect, 0.5 * (lo + hi), step)
            lam = np.where(todo, new, lam)
            _, _, g, dg = prog.at(lam)
            lo = np.where(todo & (g > 0), lam, lo)
            hi = np.where(todo & (g <= 0), lam, hi)
            todo = todo & (np.abs(g) > tol) & (hi - lo > ROOT_TOL * hi)
        # end on the feasible side of the root (g <= 0): the bracket's upper end if needed
        _, _, g, _ = prog.at(lam)
        lam = np.where(active & (g > tol), hi, lam)
        va, vb, g, _ = prog.at(lam)
    value = prog.objective(va, vb)
    lower = value + lam * g
    # a half-plane that only touches the disks' sum: the single feasible point
    touch = feasible & (limit > -tol) & active
    if touch.any():
        va = np.where(touch[..., None], -prog.r_a[..., None] * prog.n, va)
        vb = np.where(touch[..., None], prog.r_b[..., None] * prog.n, vb)
        value = np.where(touch, prog.objective(va, vb), value)
        lower = np.where(touch, value, lower)
    inf = np.full(shape, np.inf)
    nan2 = np.full(shape + (2,), np.nan)
    return PieceSolution(
        v_a=np.where(feasible[..., None], va, nan2),
        v_b=np.where(feasible[..., None], vb, nan2),
        lam=np.where(feasible, lam, np.inf),
        value=np.where(feasible, value, inf),
        lower=np.where(feasible, np.minimum(lower, value), inf),
        feasible=feasible,
        iterations=iterations,
    )


def relaxed_bound(k_a, k_b, c_a, c_b, n, b) -> np.ndarray:
    """Closed-form lower bound on a piece's optimum with the speed limits dropped.

    The projection onto the half-plane in the metric ``diag(k_A, k_A, k_B, k_B)``:
    ``max(0, n . (c_A - c_B) - b)^2 / (1/k_A + 1/k_B)``; adding the disks can only raise it.
    """
    t = np.maximum(0.0, dot(n, np.asarray(c_a) - np.asarray(c_b)) - np.asarray(b, dtype=float))
    return t * t / (1.0 / np.asarray(k_a, dtype=float) + 1.0 / np.asarray(k_b, dtype=float))
