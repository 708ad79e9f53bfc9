"""The compiled kernel of the one-multiplier dual (:mod:`cca_opt.pair.duality`), loaded on first use.

One program at a time, in plain floats: the formulas of ``duality``'s docstring. numba compiles
them on the first call and caches the machine code on disk, next to this file. Division follows
IEEE (``error_model="numpy"``): a zero slope gives an infinite Newton step, which the bracket refuses.
"""

import math

import numpy as np
from numba import njit

from .duality import MAX_ITERATIONS, ROOT_TOL


@njit(cache=True, inline="always", error_model="numpy")
def _scale(nq, r):
    """The projection's scale ``t = min(1, r / |q|)``."""
    return r / nq if nq > r else 1.0


@njit(cache=True, inline="always", error_model="numpy")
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


@njit(cache=True, inline="always", error_model="numpy")
def _f_part(lam, s, cn, cc, kk, r):
    """One robot's ``k |V(lam) - c|^2`` (0 at rest) and ``n . V(lam)``."""
    qn = cn + lam * s
    nq = math.sqrt(max(cc + 2.0 * lam * s * cn + (lam * s) ** 2, 0.0))
    t = _scale(nq, r)
    qc = cc + lam * s * cn  # q . c
    return max(kk * (t * t * nq * nq - 2.0 * t * qc + cc), 0.0), t * qn


@njit(cache=True, inline="always", error_model="numpy")
def _data(k_a, k_b, cax, cay, cbx, cby, r_a, r_b, nx, ny):
    """Per robot: ``s`` (the step along ``n`` per unit of lam), ``h = |s|``, ``c . n``, ``|c|^2``, ``k`` (0 at rest)."""
    h_a = 0.5 / k_a if r_a > 0 else 0.0  # a robot at rest (r = 0) does not move with lam
    h_b = 0.5 / k_b if r_b > 0 else 0.0
    kk_a = k_a if r_a > 0 else 0.0
    kk_b = k_b if r_b > 0 else 0.0
    return (-h_a, h_b, h_a, h_b, cax * nx + cay * ny, cbx * nx + cby * ny, cax * cax + cay * cay,
            cbx * cbx + cby * cby, kk_a, kk_b)  # fmt: skip


@njit(cache=True, error_model="numpy")
def solve_all(k_a, k_b, c_a, c_b, r_a, r_b, n, b):
    """Every program's optimum: ``v_a, v_b`` (M, 2), ``lam``, ``value``, ``lower`` (M,), ``feasible``, iterations."""
    m = len(b)
    v_a, v_b = np.empty((m, 2)), np.empty((m, 2))
    lam_out, value, lower = np.empty(m), np.empty(m), np.empty(m)
    feasible = np.empty(m, dtype=np.bool_)
    most = 0
    for i in range(m):
        nx, ny, bi, ra, rb = n[i, 0], n[i, 1], b[i], r_a[i], r_b[i]
        cax, cay, cbx, cby = c_a[i, 0], c_a[i, 1], c_b[i, 0], c_b[i, 1]
        s_a, s_b, h_a, h_b, cn_a, cn_b, cc_a, cc_b, kk_a, kk_b = _data(k_a[i], k_b[i], cax, cay, cbx, cby, ra, rb,
                                                                       nx, ny)  # fmt: skip
        tol = ROOT_TOL * (ra + rb + abs(bi))
        limit = -ra - rb - bi  # g(inf): the half-plane misses the disks' sum if > 0
        if not limit <= tol:
            v_a[i, 0] = v_a[i, 1] = v_b[i, 0] = v_b[i, 1] = np.nan
            lam_out[i] = value[i] = lower[i] = np.inf
            feasible[i] = False
            continue
        feasible[i] = True
        g0, _ = _g(0.0, s_a, s_b, h_a, h_b, cn_a, cn_b, cc_a, cc_b, ra, rb, bi)
        if limit > -tol and g0 > tol:  # the half-plane only touches the disks' sum: one feasible point
            v_a[i, 0], v_a[i, 1], v_b[i, 0], v_b[i, 1] = -ra * nx, -ra * ny, rb * nx, rb * ny
            da_x, da_y, db_x, db_y = v_a[i, 0] - cax, v_a[i, 1] - cay, v_b[i, 0] - cbx, v_b[i, 1] - cby
            value[i] = kk_a * (da_x * da_x + da_y * da_y) + kk_b * (db_x * db_x + db_y * db_y)
            lower[i], lam_out[i] = value[i], 0.0
            continue
        lam = 0.0
        if g0 > tol:  # the own optima violate the half-plane: the root of g by safeguarded Newton
            slope = h_a + h_b
            lo = g0 / (slope if slope > 0 else 1.0)  # g(lo) >= 0, since |g'| <= slope
            hi = np.inf  # the first point found with g <= 0
            lam = lo
            g, dg = _g(lam, s_a, s_b, h_a, h_b, cn_a, cn_b, cc_a, cc_b, ra, rb, bi)
            if g <= 0:
                hi = lam
            todo = abs(g) > tol
            it = 0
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
            most = max(most, it)
            if g > tol and np.isfinite(hi):  # end on the feasible side of the root (g <= 0)
                lam = hi
        f_a, nv_a = _f_part(lam, s_a, cn_a, cc_a, kk_a, ra)
        f_b, nv_b = _f_part(lam, s_b, cn_b, cc_b, kk_b, rb)
        value[i] = f_a + f_b
        lower[i] = min(value[i] + lam * (nv_a - nv_b - bi), value[i])
        lam_out[i] = lam
        # V_A(lam), V_B(lam), projected with the vectors' own norms: exactly in the disks
        qx, qy = cax + lam * s_a * nx, cay + lam * s_a * ny
        t = _scale(math.hypot(qx, qy), ra)
        v_a[i, 0], v_a[i, 1] = qx * t, qy * t
        qx, qy = cbx + lam * s_b * nx, cby + lam * s_b * ny
        t = _scale(math.hypot(qx, qy), rb)
        v_b[i, 0], v_b[i, 1] = qx * t, qy * t
    return v_a, v_b, lam_out, value, lower, feasible, most


@njit(cache=True, error_model="numpy")
def bound_one(k_a, k_b, cax, cay, cbx, cby, r_a, r_b, nx, ny, b, lam):
    """The dual value ``d(lam) = f(V(lam)) + lam g(lam)`` of one program (a negative or non-finite lam: 0)."""
    s_a, s_b, _, _, cn_a, cn_b, cc_a, cc_b, kk_a, kk_b = _data(k_a, k_b, cax, cay, cbx, cby, r_a, r_b, nx, ny)
    lam = lam if np.isfinite(lam) and lam > 0 else 0.0
    f_a, nv_a = _f_part(lam, s_a, cn_a, cc_a, kk_a, r_a)
    f_b, nv_b = _f_part(lam, s_b, cn_b, cc_b, kk_b, r_b)
    return f_a + f_b + lam * (nv_a - nv_b - b)


@njit(cache=True, error_model="numpy")
def bound_all(k_a, k_b, c_a, c_b, r_a, r_b, n, b, lam):
    """:func:`bound_one` of every program."""
    out = np.empty(len(b))
    for i in range(len(b)):
        out[i] = bound_one(k_a[i], k_b[i], c_a[i, 0], c_a[i, 1], c_b[i, 0], c_b[i, 1], r_a[i], r_b[i], n[i, 0],
                           n[i, 1], b[i], lam[i])  # fmt: skip
    return out
