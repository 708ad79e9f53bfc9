"""The compiled kernels of the robot's program (:mod:`cca_opt.fleet.robot_program`), loaded on first use.

numba compiles them on the first call and caches the machine code on disk, next to this file.
"""

import numpy as np
from numba import njit

#: Relative slack of the feasibility test of a candidate: a row holds within ``FEAS_TOL (Vmax + |beta_m|)``.
FEAS_TOL = 1e-10
#: Near-parallel lines (``|det| <= PARALLEL``) have no meeting point.
PARALLEL = 1e-14


@njit(cache=True, inline="always")
def _holds(x, y, vm, a, beta, rows, n):
    """Whether the point (x, y) lies in the disk and satisfies rows ``rows[:n]`` (within the slack)."""
    if not (x * x + y * y <= (vm * (1.0 + FEAS_TOL)) ** 2):  # False for NaN
        return False
    for q in range(n):
        m = rows[q]
        if not (a[m, 0] * x + a[m, 1] * y <= beta[m] + FEAS_TOL * (vm + abs(beta[m]))):
            return False
    return True


@njit(cache=True, inline="always")
def _try(x, y, cx, cy, vm, a, beta, rows, n, best):
    """``best`` (x, y, squared distance) updated with the candidate (x, y) if it is nearer c and feasible."""
    d = (x - cx) ** 2 + (y - cy) ** 2
    if d < best[2] and _holds(x, y, vm, a, beta, rows, n):
        best[0], best[1], best[2] = x, y, d


@njit(cache=True)
def _project_one(cx, cy, vm, a, beta, rows, n, best):
    """The projection of c onto the disk and rows ``rows[:n]``; ``best[2]`` stays inf if the set is empty."""
    best[0], best[1], best[2] = np.nan, np.nan, np.inf
    _try(cx, cy, cx, cy, vm, a, beta, rows, n, best)
    if best[2] == 0.0:
        return
    nc = np.sqrt(cx * cx + cy * cy)
    if nc > 1e-290:  # the radial projection (a c too short to scale without overflow stays put)
        _try(cx * vm / nc, cy * vm / nc, cx, cy, vm, a, beta, rows, n, best)
    for q in range(n):  # first every face's own candidates, so that a near feasible one prunes the vertices
        m = rows[q]
        ax, ay, b = a[m, 0], a[m, 1], beta[m]
        t = ax * cx + ay * cy - b
        _try(cx - t * ax, cy - t * ay, cx, cy, vm, a, beta, rows, n, best)  # the foot on the line
        h = np.sqrt(max(vm * vm - b * b, 0.0))  # the line's two points on the circle
        _try(b * ax - h * ay, b * ay + h * ax, cx, cy, vm, a, beta, rows, n, best)
        _try(b * ax + h * ay, b * ay - h * ax, cx, cy, vm, a, beta, rows, n, best)
    for q in range(n):  # where two lines meet
        m = rows[q]
        ax, ay, b = a[m, 0], a[m, 1], beta[m]
        for p in range(q + 1, n):
            k = rows[p]
            det = ax * a[k, 1] - ay * a[k, 0]
            if abs(det) > PARALLEL:
                _try((b * a[k, 1] - beta[k] * ay) / det, (ax * beta[k] - a[k, 0] * b) / det, cx, cy, vm, a, beta,
                     rows, n, best)  # fmt: skip


@njit(cache=True)
def _project_all(c, v_max, a, beta, active):
    R, M = beta.shape
    out = np.full((R, 2), np.nan)
    ok = np.zeros(R, dtype=np.bool_)
    rows = np.empty(M, dtype=np.int64)
    best = np.empty(3)
    for r in range(R):
        n = 0
        for m in range(M):
            if active[r, m]:
                rows[n] = m
                n += 1
        _project_one(c[r, 0], c[r, 1], v_max[r], a[r], beta[r], rows, n, best)
        if best[2] < np.inf:
            out[r, 0], out[r, 1], ok[r] = best[0], best[1], True
    return out, ok





@njit(cache=True, inline="always")
def _level(x, y, g, h, soft, ns):
    """``max_m g_m . (x, y) - h_m`` over the rows ``soft[:ns]``."""
    t = -np.inf
    for q in range(ns):
        m = soft[q]
        t = max(t, g[m, 0] * x + g[m, 1] * y - h[m])
    return t


@njit(cache=True, inline="always")
def _consider(x, y, i, vm, a, beta, g, h, soft, ns, hard, nh, best):
    """``best[0]`` lowered to the level at (x, y) if that is lower and (x, y) is feasible.

    Row ``i`` is one of the soft rows that meet there: its violation alone bounds the level from
    below (the level is the maximum over the same expressions), so a candidate that it already
    puts at or above the best is dropped before the whole level is evaluated (``i = -1``: no such row).
    """
    if i >= 0 and not g[i, 0] * x + g[i, 1] * y - h[i] < best[0]:  # also False for NaN
        return
    if np.isfinite(x) and np.isfinite(y) and x * x + y * y <= (vm * (1.0 + 1e-9)) ** 2:
        t = _level(x, y, g, h, soft, ns)
        if t < best[0] and _holds(x, y, vm, a, beta, hard, nh):  # the level first: most candidates stop there
            best[0] = t


@njit(cache=True, inline="always")
def _line_circle(nx, ny, e, i, vm, a, beta, g, h, soft, ns, hard, nh, best):
    """The points where the line ``n . V = e`` meets the circle (none if it misses the disk)."""
    nn = np.sqrt(nx * nx + ny * ny)
    if nn <= PARALLEL:
        return
    ux, uy, off = nx / nn, ny / nn, e / nn
    hh = vm * vm - off * off
    if hh < 0.0:
        hh = 0.0  # a line that misses the disk: its foot, outside (refused by the disk test)
    hh = np.sqrt(hh)
    _consider(off * ux - hh * uy, off * uy + hh * ux, i, vm, a, beta, g, h, soft, ns, hard, nh, best)
    _consider(off * ux + hh * uy, off * uy - hh * ux, i, vm, a, beta, g, h, soft, ns, hard, nh, best)


@njit(cache=True, inline="always")
def _meet(n1x, n1y, e1, n2x, n2y, e2, i, vm, a, beta, g, h, soft, ns, hard, nh, best):
    det = n1x * n2y - n1y * n2x
    if abs(det) > PARALLEL:
        _consider((e1 * n2y - e2 * n1y) / det, (n1x * e2 - n2x * e1) / det, i, vm, a, beta, g, h, soft, ns, hard,
                  nh, best)  # fmt: skip


@njit(cache=True)
def _least_one(vm, a, beta, g, h, soft, ns, hard, nh):
    """``min max_soft (g . V - h)`` over the disk and the hard rows: every vertex of that program is evaluated."""
    best = np.array([np.inf])
    if ns == 0:
        return -np.inf
    for q in range(ns):  # one row alone: its least on the circle
        m = soft[q]
        _consider(-vm * a[m, 0], -vm * a[m, 1], m, vm, a, beta, g, h, soft, ns, hard, nh, best)
    for q in range(ns):  # two equal violations: on the circle, and with a third (equal too), or with a hard line
        i = soft[q]
        for p in range(q + 1, ns):
            j = soft[p]
            dx, dy, de = g[i, 0] - g[j, 0], g[i, 1] - g[j, 1], h[i] - h[j]
            _line_circle(dx, dy, de, i, vm, a, beta, g, h, soft, ns, hard, nh, best)
            for s in range(p + 1, ns):
                k = soft[s]
                _meet(dx, dy, de, g[i, 0] - g[k, 0], g[i, 1] - g[k, 1], h[i] - h[k], i, vm, a, beta, g, h, soft,
                      ns, hard, nh, best)  # fmt: skip
            for s in range(nh):
                k = hard[s]
                _meet(dx, dy, de, a[k, 0], a[k, 1], beta[k], i, vm, a, beta, g, h, soft, ns, hard, nh, best)
    for q in range(nh):  # the hard lines: with the circle and each other
        i = hard[q]
        _line_circle(a[i, 0], a[i, 1], beta[i], -1, vm, a, beta, g, h, soft, ns, hard, nh, best)
        for p in range(q + 1, nh):
            j = hard[p]
            _meet(a[i, 0], a[i, 1], beta[i], a[j, 0], a[j, 1], beta[j], -1, vm, a, beta, g, h, soft, ns, hard, nh,
                  best)  # fmt: skip
    return best[0]


@njit(cache=True)
def _least_all(v_max, a, beta, weight, active, hard_mask):
    R, M = beta.shape
    out = np.empty(R)
    soft = np.empty(M, dtype=np.int64)
    hard = np.empty(M, dtype=np.int64)
    g = np.empty((M, 2))
    h = np.empty(M)
    for r in range(R):
        ns = nh = 0
        for m in range(M):
            if not active[r, m]:
                continue
            if hard_mask[r, m]:
                hard[nh] = m
                nh += 1
            else:
                soft[ns] = m
                ns += 1
                g[m, 0], g[m, 1], h[m] = a[r, m, 0] / weight[r, m], a[r, m, 1] / weight[r, m], beta[r, m] / weight[r, m]
        out[r] = _least_one(v_max[r], a[r], beta[r], g, h, soft, ns, hard, nh)
    return out





@njit(cache=True)
def _tiers_one(cx, cy, vm, a, beta, active, tier, weight, tiers, out_beta, level, best):
    """One robot's tiered program; ``out_beta`` its kept offsets, ``level`` each tier's reached level."""
    M = len(beta)
    rows = np.empty(M, dtype=np.int64)
    n = 0
    for m in range(M):
        out_beta[m] = beta[m]
        if active[m]:
            rows[n] = m
            n += 1
    _project_one(cx, cy, vm, a, out_beta, rows, n, best)  # every row at once: most robots of most steps
    if best[2] < np.inf:
        return
    fixed = np.empty(M, dtype=np.int64)
    cur = np.empty(M, dtype=np.int64)
    soft = np.empty(M, dtype=np.int64)
    g = np.empty((M, 2))
    h = np.empty(M)
    relaxed = np.zeros(tiers, dtype=np.bool_)
    nf = 0
    for k in range(tiers):
        nc = 0
        for q in range(n):
            if tier[rows[q]] == k:
                cur[nc] = rows[q]
                nc += 1
        if nc == 0:
            continue
        trial = np.empty(nf + nc, dtype=np.int64)
        trial[:nf] = fixed[:nf]
        trial[nf:] = cur[:nc]
        zero = True  # V = 0 keeps every row of the trial: feasible without a projection
        for q in range(nf + nc):
            if out_beta[trial[q]] < 0.0:
                zero = False
                break
        if not zero:
            _project_one(cx, cy, vm, a, out_beta, trial, nf + nc, best)
            if best[2] == np.inf:
                for q in range(nc):
                    m = cur[q]
                    soft[q] = m
                    g[m, 0], g[m, 1], h[m] = a[m, 0] / weight[m], a[m, 1] / weight[m], out_beta[m] / weight[m]
                t = _least_one(vm, a, out_beta, g, h, soft, nc, fixed, nf)
                t = max(t, 0.0) if np.isfinite(t) else 0.0
                for grow in (1.0, 10.0, 1e2, 1e3, 1e4, 1e6):  # rounding can leave the least level's set empty
                    shift = (1.0 + 1e-9 * grow) * t + 1e-9 * grow
                    for q in range(nc):
                        out_beta[cur[q]] = beta[cur[q]] + shift * weight[cur[q]]
                    _project_one(cx, cy, vm, a, out_beta, trial, nf + nc, best)
                    if best[2] < np.inf:
                        break
                relaxed[k] = True
        fixed[nf : nf + nc] = cur[:nc]
        nf += nc
    _project_one(cx, cy, vm, a, out_beta, rows, n, best)
    if best[2] == np.inf:
        return
    for k in range(tiers):  # each relaxed tier's level: the largest weighted violation the answer reaches
        if relaxed[k]:
            t = 0.0
            for q in range(n):
                m = rows[q]
                if tier[m] == k:
                    t = max(t, (a[m, 0] * best[0] + a[m, 1] * best[1] - beta[m]) / weight[m])
            level[k] = t


@njit(cache=True)
def _tiers_all(c, v_max, a, beta, active, tier, weight, tiers):
    R, M = beta.shape
    v = np.full((R, 2), np.nan)
    kept = np.empty((R, M))
    level = np.zeros((R, tiers))
    best = np.empty(3)
    for r in range(R):
        _tiers_one(c[r, 0], c[r, 1], v_max[r], a[r], beta[r], active[r], tier[r], weight[r], tiers, kept[r],
                   level[r], best)  # fmt: skip
        if best[2] < np.inf:
            v[r, 0], v[r, 1] = best[0], best[1]
    return v, kept, level
