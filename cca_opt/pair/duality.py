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

import math
from dataclasses import dataclass

import numpy as np

from .geometry import dot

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


class _Pieces:
    """The data of M per-piece programs (flattened) and their dual functions.

    Both robots are stacked on a leading axis of length 2, and everything a dual
    evaluation needs is a scalar per robot and program: with ``q_i = c_i + lam s_i n``
    (``s_A = -h_A``, ``s_B = h_B``) and ``|n| = 1``, ``|q_i|^2 = |c_i|^2 + 2 lam s_i (c_i . n) + lam^2 s_i^2``
    and ``q_i . n = c_i . n + lam s_i``, so no vector is formed until the end.
    """

    def __init__(self, k_a, k_b, c_a, c_b, r_a, r_b, n, b):
        n = np.atleast_2d(np.asarray(n, dtype=float))
        shape = np.broadcast_shapes(n.shape[:-1], np.shape(b), np.shape(k_a), np.shape(k_b), np.shape(r_a),
                                    np.shape(r_b), np.shape(c_a)[:-1], np.shape(c_b)[:-1])  # fmt: skip
        flat = lambda x: np.broadcast_to(np.asarray(x, dtype=float), shape).reshape(-1)  # noqa: E731
        vec = lambda x: np.broadcast_to(np.asarray(x, dtype=float), shape + (2,)).reshape(-1, 2)  # noqa: E731
        self.shape = shape
        self.n = vec(n)
        self.b = flat(b)
        self.r = np.stack([flat(r_a), flat(r_b)])
        self.k = np.stack([flat(k_a), flat(k_b)])
        self.c = np.stack([vec(c_a), vec(c_b)])
        moving = self.r > 0  # a robot at rest (r = 0) does not move with lam
        h = np.where(moving, 0.5 / self.k, 0.0)
        self.s = np.stack([-h[0], h[1]])
        self.h = h
        self.cn = self.c[..., 0] * self.n[:, 0] + self.c[..., 1] * self.n[:, 1]
        self.cc = self.c[..., 0] ** 2 + self.c[..., 1] ** 2
        self.kk = np.where(moving, self.k, 0.0)
        self.scale = self.r[0] + self.r[1] + np.abs(self.b)

    def take(self, idx) -> _Pieces:
        """The programs at ``idx`` (a view for the Newton iteration's active ones)."""
        out = object.__new__(_Pieces)
        out.shape = (len(idx),)
        out.n, out.b = self.n[idx], self.b[idx]
        for name in ("r", "k", "s", "h", "cn", "cc", "kk"):
            setattr(out, name, getattr(self, name)[:, idx])
        out.c = self.c[:, idx]
        out.scale = self.scale[idx]
        return out

    def scalars(self, lam):
        """Per robot: ``|q|``, the projection's scale ``t = min(1, r / |q|)`` and ``q . n``."""
        qn = self.cn + lam * self.s
        nq = np.sqrt(np.maximum(self.cc + 2.0 * lam * self.s * self.cn + (lam * self.s) ** 2, 0.0))
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            t = np.where(nq > self.r, self.r / np.where(nq > 0, nq, 1.0), 1.0)
        return nq, t, qn

    def g(self, lam):
        """``g(lam)`` and ``g'(lam)``."""
        nq, t, qn = self.scalars(lam)
        nv = t * qn  # n . V_i(lam)
        with np.errstate(divide="ignore", invalid="ignore"):
            cos = np.where(t < 1.0, qn / np.where(nq > 0, nq, 1.0), 0.0)
        slope = np.where(t < 1.0, t * (1.0 - cos * cos), 1.0)
        return nv[0] - nv[1] - self.b, -(self.h[0] * slope[0] + self.h[1] * slope[1])

    def velocities(self, lam):
        """``V_A(lam)``, ``V_B(lam)`` (projected with the vectors' own norms: exactly in the disks)."""
        q = self.c + (lam * self.s)[..., None] * self.n[None]
        nq = np.hypot(q[..., 0], q[..., 1])
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            t = np.where(nq > self.r, self.r / np.where(nq > 0, nq, 1.0), 1.0)
        v = q * t[..., None]
        return v[0], v[1]

    def objective_and_g(self, lam):
        """``f(V(lam))`` (the objective without its constant) and ``g(lam)``."""
        nq, t, qn = self.scalars(lam)
        qc = self.cc + lam * self.s * self.cn  # q . c
        f = self.kk * (t * t * nq * nq - 2.0 * t * qc + self.cc)
        nv = t * qn
        return np.maximum(f[0], 0.0) + np.maximum(f[1], 0.0), nv[0] - nv[1] - self.b

    def dual_value(self, lam):
        """``d(lam) = f(V(lam)) + lam g(lam)``: a lower bound on the optimum for every ``lam >= 0``."""
        f, g = self.objective_and_g(lam)
        return f + lam * g


def dual_bound(k_a, k_b, c_a, c_b, r_a, r_b, n, b, lam) -> np.ndarray:
    """The dual value ``d(lam)`` of the per-piece program: a certified lower bound on its optimum.

    Any ``lam`` (a solver's multiplier, say) gives a valid bound; negative or non-finite
    multipliers are replaced by 0. ``n`` must be unit normals.
    """
    if np.shape(n) == (2,) and all(isinstance(x, float) for x in (k_a, k_b, r_a, r_b, b)) and np.ndim(lam) == 0:
        return np.array([_dual_value_one(k_a, k_b, c_a, c_b, r_a, r_b, n, b, float(lam))])
    prog = _Pieces(k_a, k_b, c_a, c_b, r_a, r_b, n, b)
    lam = np.broadcast_to(np.asarray(lam, dtype=float), prog.shape).reshape(-1)
    lam = np.where(np.isfinite(lam) & (lam > 0), lam, 0.0)
    return prog.dual_value(lam).reshape(prog.shape)


def _dual_value_one(k_a, k_b, c_a, c_b, r_a, r_b, n, b, lam) -> float:
    """:meth:`_Pieces.dual_value` of one program in plain floats (the same formulas; a certificate's hot path)."""
    lam = lam if math.isfinite(lam) and lam > 0 else 0.0
    nx, ny = float(n[0]), float(n[1])
    f, nv = 0.0, []
    for k, c, r, sign in ((k_a, c_a, r_a, -1.0), (k_b, c_b, r_b, 1.0)):
        moving = r > 0
        sc = sign * (0.5 / k if moving else 0.0)
        cx, cy = float(c[0]), float(c[1])
        cn, cc = cx * nx + cy * ny, cx * cx + cy * cy
        qn = cn + lam * sc
        nq = math.sqrt(max(cc + 2.0 * lam * sc * cn + (lam * sc) ** 2, 0.0))
        t = r / nq if nq > r and nq > 0 else 1.0
        qc = cc + lam * sc * cn
        f += max((k if moving else 0.0) * (t * t * nq * nq - 2.0 * t * qc + cc), 0.0)
        nv.append(t * qn)
    return f + lam * (nv[0] - nv[1] - b)


def _newton(prog: _Pieces, g0) -> tuple[np.ndarray, int]:
    """The root of each program's ``g`` (all have ``g(0) > 0`` and a finite root), by safeguarded Newton."""
    tol = ROOT_TOL * prog.scale
    slope = prog.h[0] + prog.h[1]
    lo = g0 / np.where(slope > 0, slope, 1.0)  # g(lo) >= 0, since |g'| <= slope
    hi = np.full(len(lo), np.inf)  # found by the iteration: the first point with g <= 0
    lam = lo.copy()
    g, dg = prog.g(lam)
    hi = np.where(g <= 0, lam, hi)
    todo = np.abs(g) > tol
    iterations = 0
    while todo.any() and iterations < MAX_ITERATIONS:
        iterations += 1
        with np.errstate(divide="ignore", invalid="ignore"):
            step = lam - g / dg
        inside = np.isfinite(step) & (step > lo) & (step < hi)
        # outside the bracket: bisect, or double while no upper end is known
        fallback = np.where(np.isfinite(hi), 0.5 * (lo + hi), 2.0 * np.maximum(lam, lo) + 1e-300)
        lam = np.where(todo, np.where(inside, step, fallback), lam)
        g, dg = prog.g(lam)
        lo = np.where(todo & (g > 0), lam, lo)
        hi = np.where(todo & (g <= 0), lam, hi)
        with np.errstate(invalid="ignore"):
            narrow = np.isfinite(hi) & (hi - lo <= ROOT_TOL * hi)
        todo = todo & (np.abs(g) > tol) & ~narrow
    # end on the feasible side of the root (g <= 0): the bracket's upper end if needed
    return np.where((g > tol) & np.isfinite(hi), hi, lam), iterations


def solve_pieces(k_a, k_b, c_a, c_b, r_a, r_b, n, b) -> PieceSolution:
    """Exact optima of the per-piece programs, vectorised over the leading axes of the data.

    Scalars and vectors broadcast against each other (``n`` of shape (M, 2), say, with
    one ``c_A``); ``k_i > 0``, ``r_i >= 0``, ``|n| = 1``. Only the programs whose own optima
    violate their half-plane are iterated.
    """
    prog = _Pieces(k_a, k_b, c_a, c_b, r_a, r_b, n, b)
    m = len(prog.b)
    g0, _ = prog.g(np.zeros(m))
    tol = ROOT_TOL * prog.scale
    limit = -prog.r[0] - prog.r[1] - prog.b  # g(inf): the half-plane misses the disks' sum if > 0
    feasible = limit <= tol
    touch = feasible & (limit > -tol) & (g0 > tol)  # the half-plane only touches: one feasible point
    active = np.flatnonzero((g0 > tol) & feasible & ~touch)
    lam = np.zeros(m)
    iterations = 0
    if active.size:
        lam[active], iterations = _newton(prog.take(active), g0[active])
    value, g = prog.objective_and_g(lam)
    lower = value + lam * g
    va, vb = prog.velocities(lam)
    if touch.any():
        va[touch] = -prog.r[0][touch, None] * prog.n[touch]
        vb[touch] = prog.r[1][touch, None] * prog.n[touch]
        da, db = va[touch] - prog.c[0][touch], vb[touch] - prog.c[1][touch]
        value[touch] = prog.kk[0][touch] * np.sum(da * da, 1) + prog.kk[1][touch] * np.sum(db * db, 1)
        lower[touch] = value[touch]
    shape = prog.shape
    va[~feasible], vb[~feasible] = np.nan, np.nan
    value, lower = np.where(feasible, value, np.inf), np.where(feasible, np.minimum(lower, value), np.inf)
    return PieceSolution(
        v_a=va.reshape(shape + (2,)),
        v_b=vb.reshape(shape + (2,)),
        lam=np.where(feasible, lam, np.inf).reshape(shape),
        value=value.reshape(shape),
        lower=lower.reshape(shape),
        feasible=feasible.reshape(shape),
        iterations=iterations,
    )


def relaxed_bound(k_a, k_b, c_a, c_b, n, b) -> np.ndarray:
    """Closed-form lower bound on a piece's optimum with the speed limits dropped.

    The projection onto the half-plane in the metric ``diag(k_A, k_A, k_B, k_B)``:
    ``max(0, n . (c_A - c_B) - b)^2 / (1/k_A + 1/k_B)``; adding the disks can only raise it.
    """
    t = np.maximum(0.0, dot(n, np.asarray(c_a) - np.asarray(c_b)) - np.asarray(b, dtype=float))
    return t * t / (1.0 / np.asarray(k_a, dtype=float) + 1.0 / np.asarray(k_b, dtype=float))
