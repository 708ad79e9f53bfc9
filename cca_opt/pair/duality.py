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
``h_i = 1 / (2 k_i)``) and from above by doubling; each program of an array in turn, in
compiled code (:mod:`cca_opt.pair._dual_kernel`). A robot whose speed limit is 0 (``r_i = 0``) is held at rest.

Used by the ``dual`` backend, by every exact backend's optimality certificate, by the
decentralised fleet decision and by the solver-free references.
Tests: ``tests/test_dual.py``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .geometry import dot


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


def as_floats(x, shape) -> np.ndarray:
    """``x`` broadcast to ``shape`` as a contiguous float array (``x`` itself when it already is one)."""
    if isinstance(x, np.ndarray) and x.dtype == np.float64 and x.shape == shape and x.flags.c_contiguous:
        return x
    out = np.empty(shape)
    out[...] = x
    return out


def _flat(x, shape):
    """``x`` broadcast to ``shape`` and flattened, as contiguous floats (no copy when it already is)."""
    return as_floats(x, shape).reshape(-1)


def _shape(x) -> tuple:
    return x.shape if isinstance(x, np.ndarray) else () if isinstance(x, (float, int)) else np.shape(x)


def _programs(k_a, k_b, c_a, c_b, r_a, r_b, n, b):
    """The programs' shape and their data broadcast against each other and flattened (vectors to (M, 2))."""
    n = np.asarray(n, dtype=float)
    n = n[None] if n.ndim == 1 else n
    shapes = {_shape(x) for x in (b, k_a, k_b, r_a, r_b)} | {n.shape[:-1], _shape(c_a)[:-1], _shape(c_b)[:-1]}
    shapes.discard(())
    shape = shapes.pop() if len(shapes) == 1 else np.broadcast_shapes((), *shapes)
    vec = lambda x: _flat(x, shape + (2,)).reshape(-1, 2)  # noqa: E731
    return shape, (_flat(k_a, shape), _flat(k_b, shape), vec(c_a), vec(c_b), _flat(r_a, shape), _flat(r_b, shape),
                   vec(n), _flat(b, shape))  # fmt: skip


def dual_bound(k_a, k_b, c_a, c_b, r_a, r_b, n, b, lam) -> np.ndarray:
    """The dual value ``d(lam)`` of the per-piece program: a certified lower bound on its optimum.

    Any ``lam`` (a solver's multiplier, say) gives a valid bound; negative or non-finite
    multipliers are replaced by 0. ``n`` must be unit normals.
    """
    from ._dual_kernel import bound_all, bound_one

    one = isinstance(lam, (float, int)) or (isinstance(lam, np.ndarray) and lam.ndim == 0)
    one = one and isinstance(n, np.ndarray) and n.shape == (2,)
    if one and all(isinstance(x, float) for x in (k_a, k_b, r_a, r_b, b)):
        # one program in plain floats: a certificate's hot path
        return np.array([bound_one(k_a, k_b, float(c_a[0]), float(c_a[1]), float(c_b[0]), float(c_b[1]), r_a, r_b,
                                   float(n[0]), float(n[1]), b, float(lam))])  # fmt: skip
    shape, data = _programs(k_a, k_b, c_a, c_b, r_a, r_b, n, b)
    return bound_all(*data, _flat(lam, shape)).reshape(shape)


def solve_pieces(k_a, k_b, c_a, c_b, r_a, r_b, n, b) -> PieceSolution:
    """Exact optima of the per-piece programs, vectorised over the leading axes of the data.

    Scalars and vectors broadcast against each other (``n`` of shape (M, 2), say, with
    one ``c_A``); ``k_i > 0``, ``r_i >= 0``, ``|n| = 1``. Only the programs whose own optima
    violate their half-plane are iterated (compiled: :mod:`cca_opt.pair._dual_kernel`).
    """
    from ._dual_kernel import solve_all, solve_pair

    one = all(isinstance(x, float) for x in (k_a, k_b, r_a, r_b)) and isinstance(c_a, np.ndarray)
    one = one and isinstance(c_b, np.ndarray) and c_a.shape == c_b.shape == (2,) and isinstance(n, np.ndarray)
    if one and n.ndim == 2 and isinstance(b, np.ndarray) and b.shape == n.shape[:1]:  # one pair, its pieces
        shape = b.shape
        v_a, v_b, lam, value, lower, feasible, iterations = solve_pair(
            k_a, k_b, float(c_a[0]), float(c_a[1]), float(c_b[0]), float(c_b[1]), r_a, r_b,
            np.ascontiguousarray(n, dtype=float), np.ascontiguousarray(b, dtype=float))  # fmt: skip
    else:
        shape, data = _programs(k_a, k_b, c_a, c_b, r_a, r_b, n, b)
        v_a, v_b, lam, value, lower, feasible, iterations = solve_all(*data)
    return PieceSolution(v_a.reshape(shape + (2,)), v_b.reshape(shape + (2,)), lam.reshape(shape),
                         value.reshape(shape), lower.reshape(shape), feasible.reshape(shape), int(iterations))


def relaxed_bound(k_a, k_b, c_a, c_b, n, b) -> np.ndarray:
    """Closed-form lower bound on a piece's optimum with the speed limits dropped.

    The projection onto the half-plane in the metric ``diag(k_A, k_A, k_B, k_B)``:
    ``max(0, n . (c_A - c_B) - b)^2 / (1/k_A + 1/k_B)``; adding the disks can only raise it.
    """
    t = np.maximum(0.0, dot(n, np.asarray(c_a) - np.asarray(c_b)) - np.asarray(b, dtype=float))
    return t * t / (1.0 / np.asarray(k_a, dtype=float) + 1.0 / np.asarray(k_b, dtype=float))
