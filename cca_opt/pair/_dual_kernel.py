"""The compiled kernels of the pair core, loaded on first use.

The one-multiplier dual (:mod:`cca_opt.pair.duality`), the choice of each pair's piece
(:func:`cca_opt.pair.core.fcca_pieces`) and the tie-break rule.

One program at a time, in plain floats: the formulas of ``duality``'s docstring. They ship
compiled for the architecture's baseline CPU (:mod:`cca_opt._jit`: after an edit here,
``python -m cca_opt._jit``); where those do not load, numba compiles them on the first call
and caches the machine code on disk, next to this file. Division follows
IEEE (``error_model="numpy"``): a zero slope gives an infinite Newton step, which the bracket refuses.
"""

import math

import numpy as np

from .._jit import kernel
from ..tolerances import SAFE_TOL

#: Newton iterations at most (each is a bisection when the Newton step leaves the bracket).
MAX_ITERATIONS = 200
#: Stop when ``|g| <= ROOT_TOL * (r_A + r_B + |b|)`` or the bracket is this narrow, relatively.
ROOT_TOL = 1e-15


@kernel(error_model="numpy")
def _scale(nq, r):
    """The projection's scale ``t = min(1, r / |q|)``."""
    return r / nq if nq > r else 1.0


@kernel(error_model="numpy")
def _g(lam, s_a, s_b, h_a, h_b, cn_a, cn_b, cc_a, cc_b, r_a, r_b, b):
    """``g(lam)`` and ``g'(lam)``: with ``q_i = c_i + lam s_i n``, ``|q_i|^2`` and ``q_i . n`` from scalars alone."""
    qn_a, qn_b = cn_a + lam * s_a, cn_b + lam * s_b
    nq_a = math.sqrt(max(cc_a + 2.0 * lam * s_a * cn_a + (lam * s_a) ** 2, 0.0))
    nq_b = math.sqrt(max(cc_b + 2.0 * lam * s_b * cn_b + (lam * s_b) ** 2, 0.0))
    t_a, t_b = _scale(nq_a, r_a), _scale(nq_b, r_b)
    slope_a, slope_b = 1.0, 1.0
    if t_a < 1.0:
        cos = qn_a / nq_a
        slope_a = t_a * (1.0 - cos * cos)
    if t_b < 1.0:
        cos = qn_b / nq_b
        slope_b = t_b * (1.0 - cos * cos)
    return t_a * qn_a - t_b * qn_b - b, -(h_a * slope_a + h_b * slope_b)


@kernel(error_model="numpy")
def _f_part(lam, s, cn, cc, kk, r):
    """One robot's ``k |V(lam) - c|^2`` (0 at rest) and ``n . V(lam)``."""
    qn = cn + lam * s
    nq = math.sqrt(max(cc + 2.0 * lam * s * cn + (lam * s) ** 2, 0.0))
    t = _scale(nq, r)
    qc = cc + lam * s * cn  # q . c
    return max(kk * (t * t * nq * nq - 2.0 * t * qc + cc), 0.0), t * qn


@kernel(error_model="numpy")
def _data(k_a, k_b, cax, cay, cbx, cby, r_a, r_b, nx, ny):
    """Per robot: ``s`` (the step along ``n`` per unit of lam), ``h = |s|``, ``c . n``, ``|c|^2``, ``k`` (0 at rest)."""
    h_a = 0.5 / k_a if r_a > 0 else 0.0  # a robot at rest (r = 0) does not move with lam
    h_b = 0.5 / k_b if r_b > 0 else 0.0
    kk_a = k_a if r_a > 0 else 0.0
    kk_b = k_b if r_b > 0 else 0.0
    return (-h_a, h_b, h_a, h_b, cax * nx + cay * ny, cbx * nx + cby * ny, cax * cax + cay * cay,
            cbx * cbx + cby * cby, kk_a, kk_b)  # fmt: skip


@kernel(error_model="numpy")  # scalars only: an ordinary call, compiled once for its three callers
def _solve_one(k_a, k_b, cax, cay, cbx, cby, ra, rb, nx, ny, bi):
    """One program's optimum: ``(feasible, vax, vay, vbx, vby, lam, value, lower, iterations)``."""
    s_a, s_b, h_a, h_b, cn_a, cn_b, cc_a, cc_b, kk_a, kk_b = _data(k_a, k_b, cax, cay, cbx, cby, ra, rb, nx, ny)
    tol = ROOT_TOL * (ra + rb + abs(bi))
    limit = -ra - rb - bi  # g(inf): the half-plane misses the disks' sum if > 0
    if not limit <= tol:
        return False, np.nan, np.nan, np.nan, np.nan, np.inf, np.inf, np.inf, 0
    g0, _ = _g(0.0, s_a, s_b, h_a, h_b, cn_a, cn_b, cc_a, cc_b, ra, rb, bi)
    if limit > -tol and g0 > tol:  # the half-plane only touches the disks' sum: one feasible point
        vax, vay, vbx, vby = -ra * nx, -ra * ny, rb * nx, rb * ny
        da_x, da_y, db_x, db_y = vax - cax, vay - cay, vbx - cbx, vby - cby
        value = kk_a * (da_x * da_x + da_y * da_y) + kk_b * (db_x * db_x + db_y * db_y)
        return True, vax, vay, vbx, vby, 0.0, value, value, 0
    lam = 0.0
    it = 0
    if g0 > tol:  # the own optima violate the half-plane: the root of g by safeguarded Newton
        slope = h_a + h_b
        lo = g0 / (slope if slope > 0 else 1.0)  # g(lo) >= 0, since |g'| <= slope
        hi = np.inf  # the first point found with g <= 0
        lam = lo
        g, dg = _g(lam, s_a, s_b, h_a, h_b, cn_a, cn_b, cc_a, cc_b, ra, rb, bi)
        if g <= 0:
            hi = lam
        todo = abs(g) > tol
        while todo and it < MAX_ITERATIONS:
            it += 1
            step = lam - g / dg
            if np.isfinite(step) and lo < step < hi:
                lam = step
            elif np.isfinite(hi):  # outside the bracket: bisect, or double while no upper end is known
                lam = 0.5 * (lo + hi)
            else:
                lam = 2.0 * max(lam, lo) + 1e-300
            g, dg = _g(lam, s_a, s_b, h_a, h_b, cn_a, cn_b, cc_a, cc_b, ra, rb, bi)
            if g > 0:
                lo = lam
            else:
                hi = lam
            narrow = np.isfinite(hi) and hi - lo <= ROOT_TOL * hi
            todo = abs(g) > tol and not narrow
        if g > tol and np.isfinite(hi):  # end on the feasible side of the root (g <= 0)
            lam = hi
    f_a, nv_a = _f_part(lam, s_a, cn_a, cc_a, kk_a, ra)
    f_b, nv_b = _f_part(lam, s_b, cn_b, cc_b, kk_b, rb)
    value = f_a + f_b
    lower = min(value + lam * (nv_a - nv_b - bi), value)
    # V_A(lam), V_B(lam), projected with the vectors' own norms: exactly in the disks
    qx, qy = cax + lam * s_a * nx, cay + lam * s_a * ny
    t = _scale(math.hypot(qx, qy), ra)
    vax, vay = qx * t, qy * t
    qx, qy = cbx + lam * s_b * nx, cby + lam * s_b * ny
    t = _scale(math.hypot(qx, qy), rb)
    return True, vax, vay, qx * t, qy * t, lam, value, lower, it


@kernel(error_model="numpy")
def solve_all(k_a, k_b, c_a, c_b, r_a, r_b, n, b):
    """Every program's optimum: ``v_a, v_b`` (M, 2), ``lam``, ``value``, ``lower`` (M,), ``feasible``, iterations."""
    m = len(b)
    v_a, v_b = np.empty((m, 2)), np.empty((m, 2))
    lam, value, lower = np.empty(m), np.empty(m), np.empty(m)
    feasible = np.empty(m, dtype=np.bool_)
    most = 0
    for i in range(m):
        feasible[i], v_a[i, 0], v_a[i, 1], v_b[i, 0], v_b[i, 1], lam[i], value[i], lower[i], it = _solve_one(
            k_a[i], k_b[i], c_a[i, 0], c_a[i, 1], c_b[i, 0], c_b[i, 1], r_a[i], r_b[i], n[i, 0], n[i, 1], b[i])
        most = max(most, it)
    return v_a, v_b, lam, value, lower, feasible, most


@kernel(error_model="numpy")
def solve_pair(k_a, k_b, cax, cay, cbx, cby, r_a, r_b, n, b):
    """:func:`solve_all` of one pair (scalars) on the pieces ``n`` (P, 2), ``b`` (P,)."""
    m = len(b)
    c_a, c_b = np.empty((m, 2)), np.empty((m, 2))
    c_a[:, 0], c_a[:, 1], c_b[:, 0], c_b[:, 1] = cax, cay, cbx, cby
    return solve_all(np.full(m, k_a), np.full(m, k_b), c_a, c_b, np.full(m, r_a), np.full(m, r_b), n, b)


@kernel(inline="always")
def _tie_pick(values, order, tie_tol):
    """The tie-break rule (:func:`cca_opt.pair.geometry.choose_piece`): an index of ``values``, -1 if none is finite.

    Of the finite ``values[order[q]]`` within ``tie_tol max(1, max |value|)`` of the least, the first in ``order``.
    """
    best, scale = np.inf, 1.0
    for q in range(len(order)):
        v = values[order[q]]
        if np.isfinite(v):
            best, scale = min(best, v), max(scale, abs(v))
    for q in range(len(order)):
        v = values[order[q]]
        if np.isfinite(v) and v - best <= tie_tol * scale:
            return order[q]
    return -1


@kernel()
def tie_pick(values, tie_tol):
    """:func:`_tie_pick` of ``values`` in their own order."""
    return _tie_pick(values, np.arange(len(values)), tie_tol)


@kernel()
def tie_picks(values, order, tie_tol):
    """:func:`_tie_pick` of every row of ``values`` (M, P): indices into the columns, -1 where none is finite."""
    out = np.empty(len(values), dtype=np.int64)
    for i in range(len(values)):
        out[i] = _tie_pick(values[i], order, tie_tol)
    return out


@kernel(error_model="numpy")
def choose_all(k_a, k_b, c_a, c_b, r_a, r_b, n, b, valid, rel_own, scale, const, order, tie_tol):
    """:func:`cca_opt.pair.core.fcca_pieces`' choice, every valid piece's program solved here (M rows, P pieces)."""
    m, npc = b.shape
    values, lowers = np.full((m, npc), np.inf), np.full((m, npc), np.inf)
    pick = np.zeros(m, dtype=np.int64)
    safe = np.zeros(m, dtype=np.bool_)
    gap = np.zeros(m)
    v_a, v_b = np.zeros((m, 2)), np.zeros((m, 2))
    va_p, vb_p = np.empty((npc, 2)), np.empty((npc, 2))
    gap_p = np.zeros(npc)  # each solved program's own gap (0 if infeasible)
    for i in range(m):
        for q in range(len(order)):  # the first piece in the tie order that holds the own optima (core.own_optima_safe)
            k = order[q]
            if valid[i, k] and n[i, k, 0] * rel_own[i, 0] + n[i, k, 1] * rel_own[i, 1] - b[i, k] <= SAFE_TOL * scale[i]:
                safe[i], pick[i] = True, k
                break
        if safe[i]:
            continue
        first = -1
        for k in range(npc):
            if not valid[i, k]:
                continue
            first = k if first < 0 else first
            ok, vax, vay, vbx, vby, _, value, lower, _ = _solve_one(
                k_a[i], k_b[i], c_a[i, 0], c_a[i, 1], c_b[i, 0], c_b[i, 1], r_a[i], r_b[i], n[i, k, 0], n[i, k, 1],
                b[i, k])  # fmt: skip
            va_p[k, 0], va_p[k, 1], vb_p[k, 0], vb_p[k, 1] = vax, vay, vbx, vby
            gap_p[k] = value - lower if ok else 0.0
            if ok:
                values[i, k], lowers[i, k] = value + const[i], lower + const[i]
        k = _tie_pick(values[i], order, tie_tol)
        if k < 0:  # no piece has a feasible point: its first valid one (none valid: piece 0, unsolved)
            k = max(first, 0)
        pick[i] = k
        if valid[i, k]:
            v_a[i, 0], v_a[i, 1], v_b[i, 0], v_b[i, 1] = va_p[k, 0], va_p[k, 1], vb_p[k, 0], vb_p[k, 1]
            gap[i] = gap_p[k]
    return values, lowers, pick, safe, gap, v_a, v_b


@kernel(error_model="numpy")
def bound_one(k_a, k_b, cax, cay, cbx, cby, r_a, r_b, nx, ny, b, lam):
    """The dual value ``d(lam) = f(V(lam)) + lam g(lam)`` of one program (a negative or non-finite lam: 0)."""
    s_a, s_b, _, _, cn_a, cn_b, cc_a, cc_b, kk_a, kk_b = _data(k_a, k_b, cax, cay, cbx, cby, r_a, r_b, nx, ny)
    lam = lam if np.isfinite(lam) and lam > 0 else 0.0
    f_a, nv_a = _f_part(lam, s_a, cn_a, cc_a, kk_a, r_a)
    f_b, nv_b = _f_part(lam, s_b, cn_b, cc_b, kk_b, r_b)
    return f_a + f_b + lam * (nv_a - nv_b - b)


@kernel(error_model="numpy")
def bound_all(k_a, k_b, c_a, c_b, r_a, r_b, n, b, lam):
    """:func:`bound_one` of every program."""
    out = np.empty(len(b))
    for i in range(len(b)):
        out[i] = bound_one(k_a[i], k_b[i], c_a[i, 0], c_a[i, 1], c_b[i, 0], c_b[i, 1], r_a[i], r_b[i], n[i, 0],
                           n[i, 1], b[i], lam[i])  # fmt: skip
    return out
