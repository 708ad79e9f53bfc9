"""The compiled kernels of the fleet layer, loaded on first use.

The robot's program (:mod:`cca_opt.fleet.robot_program`), the pairs' separating lines
(:func:`cca_opt.fleet.constraints.separating_line`) and the pairs' programs
(:func:`cca_opt.fleet.pieces.pair_pieces`).

They ship compiled for the architecture's baseline CPU (:mod:`cca_opt._jit`: after an edit here, rebuild that
with ``python -m cca_opt._jit``); where those do not load, numba compiles them on the first call and caches the
machine code on disk, next to this file. The helpers
that take arrays are inlined in numba's own code (``inline="always"``: else every call counts the arrays'
references); those of scalars only are left to LLVM, which inlines them too, at less compile time (a fresh
install's first ``decide_many``: 10.4 s against 11.9 s with every helper inlined by numba, this machine).
"""

import numpy as np
from numba import types

from .._jit import kernel
from ..pair._dual_kernel import choose_all

# The helpers that the kernels call with constant counts (0, 1) get one signature each: without it numba
# compiles a version for every constant it is called with.
_F, _I = types.float64, types.int64
_F1, _F2, _I1 = types.float64[::1], types.float64[:, ::1], types.int64[::1]

#: Relative slack of the feasibility test of a candidate: a row holds within ``FEAS_TOL (Vmax + |beta_m|)``.
FEAS_TOL = 1e-10
#: Near-parallel lines (``|det| <= PARALLEL``) have no meeting point.
PARALLEL = 1e-14


#: Candidates are gathered into a buffer and checked a chunk at a time, in the order they were made. numba
#: counts the references of every array handed to a helper, and at a candidate per call that costs more than
#: the candidate's own arithmetic; the helpers that make candidates take scalars only.
CHUNK = 256


@kernel(inline="always")
def _holds(x, y, vm, a, beta, rows, n):
    """Whether the point (x, y) lies in the disk and satisfies rows ``rows[:n]`` (within the slack)."""
    if not (x * x + y * y <= (vm * (1.0 + FEAS_TOL)) ** 2):  # False for NaN
        return False
    for q in range(n):
        m = rows[q]
        if not (a[m, 0] * x + a[m, 1] * y <= beta[m] + FEAS_TOL * (vm + abs(beta[m]))):
            return False
    return True


@kernel(types.UniTuple(_F, 3)(_F2, _I, _F, _F2, _F1, _I1, _I, _F, _F, _F))
def _nearest(buf, k, vm, a, beta, rows, n, bx, by, bd):
    """The best (x, y, squared distance) so far, with the nearest feasible of ``buf[:k]`` (rows: x, y, distance).

    A candidate replaces the best only if it is strictly nearer: the first of equals is kept.
    """
    for c in range(k):
        d = buf[c, 2]
        if d < bd and _holds(buf[c, 0], buf[c, 1], vm, a, beta, rows, n):
            bx, by, bd = buf[c, 0], buf[c, 1], d
    return bx, by, bd


@kernel(inline="always")
def _push(buf, k, x, y, key, bound):
    """``buf[k] = (x, y, key)`` if ``key < bound`` (False for NaN); the new count."""
    if key < bound:
        buf[k, 0], buf[k, 1], buf[k, 2] = x, y, key
        return k + 1
    return k


@kernel(types.none(_F, _F, _F, _F2, _F1, _I1, _I, _F1))
def _project_one(cx, cy, vm, a, beta, rows, n, best):
    """The projection of c onto the disk and rows ``rows[:n]`` into ``best``; ``best[2]`` stays inf if none."""
    buf = np.empty((CHUNK + 4 * n + 2, 3))
    buf[0, 0], buf[0, 1], buf[0, 2] = cx, cy, 0.0
    bx, by, bd = _nearest(buf, 1, vm, a, beta, rows, n, np.nan, np.nan, np.inf)
    if bd != 0.0:
        k = 0
        nc = np.sqrt(cx * cx + cy * cy)
        if nc > 1e-290:  # the radial projection (a c too short to scale without overflow stays put)
            x, y = cx * vm / nc, cy * vm / nc
            k = _push(buf, k, x, y, (x - cx) ** 2 + (y - cy) ** 2, bd)
        for q in range(n):  # first every face's own candidates, so that a near feasible one prunes the vertices
            m = rows[q]
            ax, ay, b = a[m, 0], a[m, 1], beta[m]
            t = ax * cx + ay * cy - b
            x, y = cx - t * ax, cy - t * ay  # the foot on the line
            k = _push(buf, k, x, y, (x - cx) ** 2 + (y - cy) ** 2, bd)
            h = np.sqrt(max(vm * vm - b * b, 0.0))  # the line's two points on the circle
            x, y = b * ax - h * ay, b * ay + h * ax
            k = _push(buf, k, x, y, (x - cx) ** 2 + (y - cy) ** 2, bd)
            x, y = b * ax + h * ay, b * ay - h * ax
            k = _push(buf, k, x, y, (x - cx) ** 2 + (y - cy) ** 2, bd)
        bx, by, bd = _nearest(buf, k, vm, a, beta, rows, n, bx, by, bd)
        k = 0
        for q in range(n):  # where two lines meet
            m = rows[q]
            ax, ay, b = a[m, 0], a[m, 1], beta[m]
            for p in range(q + 1, n):
                j = rows[p]
                det = ax * a[j, 1] - ay * a[j, 0]
                if abs(det) > PARALLEL:
                    x, y = (b * a[j, 1] - beta[j] * ay) / det, (ax * beta[j] - a[j, 0] * b) / det
                    k = _push(buf, k, x, y, (x - cx) ** 2 + (y - cy) ** 2, bd)
            if k >= CHUNK:
                bx, by, bd = _nearest(buf, k, vm, a, beta, rows, n, bx, by, bd)
                k = 0
        bx, by, bd = _nearest(buf, k, vm, a, beta, rows, n, bx, by, bd)
    best[0], best[1], best[2] = bx, by, bd


@kernel()
def project_all(c, v_max, a, beta, active):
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


@kernel(_F(_F2, _I, _F, _F2, _F1, _F2, _F1, _I1, _I, _I1, _I, _F))
def _least_in(buf, k, vm, a, beta, g, h, soft, ns, hard, nh, best):
    """``best`` lowered to the least level of the feasible candidates ``buf[:k]`` (rows: x, y, a bound).

    The bound is the violation of one soft row that meets at the candidate: the level is the
    maximum over the same expressions, so a candidate whose bound is at or above the best is
    dropped before the whole level is evaluated.
    """
    lim = (vm * (1.0 + 1e-9)) ** 2
    for c in range(k):
        x, y = buf[c, 0], buf[c, 1]
        if not (buf[c, 2] < best and np.isfinite(x) and np.isfinite(y) and x * x + y * y <= lim):
            continue
        t = -np.inf  # the level: the largest weighted violation of the soft rows
        for q in range(ns):
            m = soft[q]
            t = max(t, g[m, 0] * x + g[m, 1] * y - h[m])
        if t < best and _holds(x, y, vm, a, beta, hard, nh):
            best = t
    return best


@kernel()
def _crossing(n1x, n1y, e1, n2x, n2y, e2):
    """Where the lines ``n1 . V = e1`` and ``n2 . V = e2`` meet: ``(ok, x, y)``, not ok if near parallel."""
    det = n1x * n2y - n1y * n2x
    if abs(det) > PARALLEL:
        return True, (e1 * n2y - e2 * n1y) / det, (n1x * e2 - n2x * e1) / det
    return False, 0.0, 0.0


@kernel()
def _on_circle(nx, ny, e, vm):
    """The two points where the line ``n . V = e`` meets the circle ``|V| = vm``: ``(ok, x1, y1, x2, y2)``.

    A line that misses the disk gives its foot twice, outside (refused by the disk test).
    """
    nn = np.sqrt(nx * nx + ny * ny)
    if nn <= PARALLEL:
        return False, 0.0, 0.0, 0.0, 0.0
    ux, uy, off = nx / nn, ny / nn, e / nn
    hh = np.sqrt(max(vm * vm - off * off, 0.0))
    return True, off * ux - hh * uy, off * uy + hh * ux, off * ux + hh * uy, off * uy - hh * ux


@kernel(inline="always")
def _push_pair_hard(buf, k, dx, dy, de, gx, gy, hi, a, beta, rows, n, best):
    """The candidates where a soft pair's line of equal violations meets each hard line ``rows[:n]``."""
    for s in range(n):
        m = rows[s]
        ok, x, y = _crossing(dx, dy, de, a[m, 0], a[m, 1], beta[m])
        if ok:
            k = _push(buf, k, x, y, gx * x + gy * y - hi, best)
    return k


@kernel(inline="always")
def _push_hard(buf, k, vm, a, beta, rows, n, q, circle, best):
    """The candidates of hard line ``rows[q]``: with the circle (``circle``) and with each later hard line."""
    i = rows[q]
    if circle:
        ok, x1, y1, x2, y2 = _on_circle(a[i, 0], a[i, 1], beta[i], vm)
        if ok:
            k = _push(buf, k, x1, y1, -np.inf, best)
            k = _push(buf, k, x2, y2, -np.inf, best)
    for p in range(q + 1, n):
        j = rows[p]
        ok, x, y = _crossing(a[i, 0], a[i, 1], beta[i], a[j, 0], a[j, 1], beta[j])
        if ok:
            k = _push(buf, k, x, y, -np.inf, best)
    return k


@kernel(_F(_F, _F2, _F1, _F2, _F1, _I1, _I, _I1, _I))
def _vertices(vm, a, beta, g, h, soft, ns, hard, nh):
    """``min max_soft (g . V - h)`` over the disk and the hard rows: every vertex of that program is evaluated."""
    best = np.inf
    buf = np.empty((CHUNK + 2 * (ns + nh) + 4, 3))
    k = 0
    for q in range(ns):  # one row alone: its least on the circle
        m = soft[q]
        x, y = -vm * a[m, 0], -vm * a[m, 1]
        k = _push(buf, k, x, y, g[m, 0] * x + g[m, 1] * y - h[m], best)
    best = _least_in(buf, k, vm, a, beta, g, h, soft, ns, hard, nh, best)
    k = 0
    for q in range(ns):  # two equal violations: on the circle, and with a third (equal too), or with a hard line
        i = soft[q]
        gx, gy, hi = g[i, 0], g[i, 1], h[i]
        for p in range(q + 1, ns):
            j = soft[p]
            dx, dy, de = gx - g[j, 0], gy - g[j, 1], hi - h[j]
            ok, x1, y1, x2, y2 = _on_circle(dx, dy, de, vm)
            if ok:
                k = _push(buf, k, x1, y1, gx * x1 + gy * y1 - hi, best)
                k = _push(buf, k, x2, y2, gx * x2 + gy * y2 - hi, best)
            for s in range(p + 1, ns):
                m = soft[s]
                ok, x, y = _crossing(dx, dy, de, gx - g[m, 0], gy - g[m, 1], hi - h[m])
                if ok:
                    k = _push(buf, k, x, y, gx * x + gy * y - hi, best)
            k = _push_pair_hard(buf, k, dx, dy, de, gx, gy, hi, a, beta, hard, nh, best)
            if k >= CHUNK:
                best = _least_in(buf, k, vm, a, beta, g, h, soft, ns, hard, nh, best)
                k = 0
    for q in range(nh):  # the hard lines: with the circle and each other (no soft row to bound them)
        k = _push_hard(buf, k, vm, a, beta, hard, nh, q, True, best)
        if k >= CHUNK:
            best = _least_in(buf, k, vm, a, beta, g, h, soft, ns, hard, nh, best)
            k = 0
    return _least_in(buf, k, vm, a, beta, g, h, soft, ns, hard, nh, best)


#: At the incremental program's optimum, a soft row within this share of its scale of the level, a hard row of its
#: line, two soft rows' line of equal violations of the point, and the circle of it, count as there.
ACTIVE_TOL = 1e-7
#: At most this many rows active there (soft and hard): more, and every vertex is evaluated.
ACTIVE_MAX = 8


@kernel(inline="always")
def _on_line(k, nx, ny, b, r, cx, cy):
    """``min c . V`` on the line ``n_k . V = b_k``, within the disk ``|V| <= r`` and the rows before ``k``."""
    nn = nx[k] * nx[k] + ny[k] * ny[k]
    if nn <= 1e-300:
        return False, 0.0, 0.0
    inv = 1.0 / np.sqrt(nn)
    px, py = b[k] * nx[k] / nn, b[k] * ny[k] / nn  # the line's point nearest the origin
    dx, dy = -ny[k] * inv, nx[k] * inv
    disc = r * r - (px * px + py * py)
    if disc < 0.0:
        return False, 0.0, 0.0
    lo, hi = -np.sqrt(disc), np.sqrt(disc)
    for j in range(k):
        den = nx[j] * dx + ny[j] * dy
        num = b[j] - (nx[j] * px + ny[j] * py)
        if abs(den) <= PARALLEL:
            if num < -FEAS_TOL * (r + abs(b[j])):
                return False, 0.0, 0.0
            continue
        if den > 0.0:
            hi = min(hi, num / den)
        else:
            lo = max(lo, num / den)
    if lo > hi + FEAS_TOL * r:
        return False, 0.0, 0.0
    s = lo if cx * dx + cy * dy > 0.0 else hi
    return True, px + s * dx, py + s * dy


@kernel(inline="always")
def _program2(cx, cy, r, nx, ny, b, n):
    """``min c . V`` over ``|V| <= r`` and the rows ``n_k . V <= b_k``, ``k < n``, one row at a time."""
    cn = np.sqrt(cx * cx + cy * cy)
    x, y = 0.0, 0.0
    if cn > 0.0:
        x, y = -r * cx / cn, -r * cy / cn
    for k in range(n):
        if nx[k] * x + ny[k] * y > b[k] + FEAS_TOL * (r + abs(b[k])):
            ok, x, y = _on_line(k, nx, ny, b, r, cx, cy)
            if not ok:
                return False, 0.0, 0.0
    return True, x, y


@kernel(types.Tuple((types.boolean, _F, _F, _F))(_F, _F2, _F1, _F2, _F1, _I1, _I, _I1, _I))
def _least_incremental(vm, a, beta, g, h, soft, ns, hard, nh):
    """The least level as RVO2's ``linearProgram3`` finds it, weighted, with hard rows: ``(ok, t, x, y)``.

    The soft rows one at a time; where the point violates one by more than the level, the two-dimensional
    program on that row's level set: its violation least with every earlier row's at most its own, the hard rows
    kept and the disk. Expected O(m) row tests, no tie-breaking: where the optimum is not unique its point is one of
    them (:func:`_least_one` evaluates the vertices of the lines through the point, where the point is pinned).
    """
    nx, ny, b = np.empty(nh + ns), np.empty(nh + ns), np.empty(nh + ns)
    for q in range(nh):
        m = hard[q]
        nx[q], ny[q], b[q] = a[m, 0], a[m, 1], beta[m]
    m = soft[0]
    ok, x, y = _program2(g[m, 0], g[m, 1], vm, nx, ny, b, nh)
    if not ok:
        return False, 0.0, 0.0, 0.0
    t = g[m, 0] * x + g[m, 1] * y - h[m]
    for q in range(1, ns):
        i = soft[q]
        if g[i, 0] * x + g[i, 1] * y - h[i] <= t:
            continue
        for p in range(q):  # every earlier row's violation at most row i's
            j = soft[p]
            nx[nh + p], ny[nh + p], b[nh + p] = g[j, 0] - g[i, 0], g[j, 1] - g[i, 1], h[j] - h[i]
        ok, x, y = _program2(g[i, 0], g[i, 1], vm, nx, ny, b, nh + q)
        if not ok:
            return False, 0.0, 0.0, 0.0
        t = g[i, 0] * x + g[i, 1] * y - h[i]
    return True, t, x, y


@kernel(types.boolean(_F2, _F2, _I1, _I, _I1, _I, types.boolean, _F, _F, _F))
def _pinned(a, g, gs, ngs, gh, ngh, circle, x, y, vm):
    """Whether the active rows pin the optimum ``(x, y)`` to one point: no direction keeps the level and the rows.

    Along a direction ``d`` the level changes as ``max g_m . d`` over the active soft rows, a hard row allows
    ``a_k . d <= 0``, the circle ``V . d < 0`` (a tangent leaves the disk). At the optimum no direction lowers
    the level, so a direction that keeps it lies on the edge of the cone ``{d : g_m . d <= 0, a_k . d <= 0}``:
    square to one of its normals. Each such direction is tried; within the slack, one that keeps every row is a
    flat optimum (or nearly one), where the vertex its far end makes need not be among the active rows.
    """
    tol = 1e-9
    for q in range(ngs + ngh):
        if q < ngs:
            nx, ny = g[gs[q], 0], g[gs[q], 1]
        else:
            nx, ny = a[gh[q - ngs], 0], a[gh[q - ngs], 1]
        nn = np.sqrt(nx * nx + ny * ny)
        if nn <= 1e-300:
            return False
        for sign in (1.0, -1.0):
            dx, dy = -sign * ny / nn, sign * nx / nn
            keeps = True
            for p in range(ngs + ngh):
                if p < ngs:
                    mx, my = g[gs[p], 0], g[gs[p], 1]
                else:
                    mx, my = a[gh[p - ngs], 0], a[gh[p - ngs], 1]
                if mx * dx + my * dy > tol * np.sqrt(mx * mx + my * my):
                    keeps = False
                    break
            if keeps and (not circle or x * dx + y * dy < -tol * vm):
                return False
    return True


@kernel(_F(_F, _F2, _F1, _F2, _F1, _I1, _I, _I1, _I, _I1, _I, types.boolean, _F, _F))
def _vertices_at(vm, a, beta, g, h, soft, ns, hard, nh, gh, ngh, circle, x, y):
    """The least level over the vertices that the full enumeration (:func:`_vertices`) makes at the point ``(x, y)``.

    Every vertex is where lines meet (two soft rows' line of equal violations, a hard row's line) or where one
    meets the circle, so a vertex at the point is made of lines through it: the pairs of soft rows whose line of
    equal violations passes within :data:`ACTIVE_TOL` of it, the active hard rows ``gh[:ngh]``, the circle if
    ``circle``, and a row whose least on the circle is the point. Those vertices are made as :func:`_vertices`
    makes them, in its order, and evaluated on every row, so their least level is the full enumeration's least
    level wherever that lies at the point.
    """
    through = np.zeros((ns, ns), dtype=np.bool_)
    for q in range(ns):
        i = soft[q]
        for p in range(q + 1, ns):
            j = soft[p]
            dx, dy, de = g[i, 0] - g[j, 0], g[i, 1] - g[j, 1], h[i] - h[j]
            scale = (np.sqrt(g[i, 0] * g[i, 0] + g[i, 1] * g[i, 1]) + np.sqrt(g[j, 0] * g[j, 0] + g[j, 1] * g[j, 1])) \
                * vm + abs(h[i]) + abs(h[j])  # fmt: skip
            through[q, p] = abs(dx * x + dy * y - de) <= ACTIVE_TOL * scale
    best = np.inf
    buf = np.empty((CHUNK + 2 * (ns + ngh) + 4, 3))  # checked a chunk at a time, as :func:`_vertices` does
    k = 0
    for q in range(ns):  # one row alone: its least on the circle, where that is the point
        m = soft[q]
        px, py = -vm * a[m, 0], -vm * a[m, 1]
        if circle and abs(px - x) + abs(py - y) <= ACTIVE_TOL * vm:
            k = _push(buf, k, px, py, g[m, 0] * px + g[m, 1] * py - h[m], best)
    best = _least_in(buf, k, vm, a, beta, g, h, soft, ns, hard, nh, best)
    k = 0
    for q in range(ns):
        i = soft[q]
        gx, gy, hi = g[i, 0], g[i, 1], h[i]
        for p in range(q + 1, ns):
            if not through[q, p]:
                continue
            j = soft[p]
            dx, dy, de = gx - g[j, 0], gy - g[j, 1], hi - h[j]
            if circle:
                ok, x1, y1, x2, y2 = _on_circle(dx, dy, de, vm)
                if ok:
                    k = _push(buf, k, x1, y1, gx * x1 + gy * y1 - hi, best)
                    k = _push(buf, k, x2, y2, gx * x2 + gy * y2 - hi, best)
            for s in range(p + 1, ns):
                if not through[q, s]:
                    continue
                m = soft[s]
                ok, x3, y3 = _crossing(dx, dy, de, gx - g[m, 0], gy - g[m, 1], hi - h[m])
                if ok:
                    k = _push(buf, k, x3, y3, gx * x3 + gy * y3 - hi, best)
            k = _push_pair_hard(buf, k, dx, dy, de, gx, gy, hi, a, beta, gh, ngh, best)
            if k >= CHUNK:
                best = _least_in(buf, k, vm, a, beta, g, h, soft, ns, hard, nh, best)
                k = 0
    for q in range(ngh):  # the active hard lines: with the circle and each other
        k = _push_hard(buf, k, vm, a, beta, gh, ngh, q, circle, best)
        if k >= CHUNK:
            best = _least_in(buf, k, vm, a, beta, g, h, soft, ns, hard, nh, best)
            k = 0
    return _least_in(buf, k, vm, a, beta, g, h, soft, ns, hard, nh, best)


@kernel(_F(_F, _F2, _F1, _F2, _F1, _I1, _I, _I1, _I))
def _least_one(vm, a, beta, g, h, soft, ns, hard, nh):
    """``min max_soft (g . V - h)`` over the disk and the hard rows, exactly: the least of the program's vertices.

    The incremental program (:func:`_least_incremental`) finds the optimum's point; the vertices made of the rows
    active there (each soft row within :data:`ACTIVE_TOL` of the level, each hard row of its line, the circle)
    are then evaluated as every vertex is, on every row, so the level is the vertex enumeration's to the bit. Where
    the point is not pinned by them (:func:`_pinned`: a flat optimum, whose far vertex need not be among them),
    where more than :data:`ACTIVE_MAX` rows are active, or where that finds none, every vertex is evaluated.
    """
    if ns == 0:
        return -np.inf
    ok, t, x, y = _least_incremental(vm, a, beta, g, h, soft, ns, hard, nh)
    if ok and np.isfinite(t):
        gs = np.empty(ns, dtype=np.int64)
        gh = np.empty(max(nh, 1), dtype=np.int64)
        ngs = ngh = 0
        for q in range(ns):
            m = soft[q]
            v = g[m, 0] * x + g[m, 1] * y - h[m]
            if t - v <= ACTIVE_TOL * (np.sqrt(g[m, 0] * g[m, 0] + g[m, 1] * g[m, 1]) * vm + abs(h[m]) + abs(t)):
                gs[ngs] = m
                ngs += 1
        for q in range(nh):
            m = hard[q]
            if beta[m] - (a[m, 0] * x + a[m, 1] * y) <= ACTIVE_TOL * (vm + abs(beta[m])):
                gh[ngh] = m
                ngh += 1
        circle = vm - np.sqrt(x * x + y * y) <= ACTIVE_TOL * vm
        if ngs >= 1 and ngs + ngh <= ACTIVE_MAX and _pinned(a, g, gs, ngs, gh, ngh, circle, x, y, vm):
            best = _vertices_at(vm, a, beta, g, h, soft, ns, hard, nh, gh, ngh, circle, x, y)
            if best < np.inf:
                return best
    return _vertices(vm, a, beta, g, h, soft, ns, hard, nh)


@kernel()
def least_all(v_max, a, beta, weight, active, hard_mask, every_vertex):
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
        if every_vertex:
            out[r] = _vertices(v_max[r], a[r], beta[r], g, h, soft, ns, hard, nh) if ns else -np.inf
        else:
            out[r] = _least_one(v_max[r], a[r], beta[r], g, h, soft, ns, hard, nh)
    return out


@kernel()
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
    shifted = False  # a tier before was relaxed: out_beta differs from beta
    done = False  # best is the projection onto every row with the current out_beta, in the order of rows
    for k in range(tiers):
        nc = 0
        for q in range(n):
            if tier[rows[q]] == k:
                cur[nc] = rows[q]
                nc += 1
        if nc == 0:
            continue
        full = nf + nc == n  # the trial holds every row: take them in the order of rows
        if full:
            trial = rows[:n]
        else:
            trial = np.empty(nf + nc, dtype=np.int64)
            for q in range(nf):  # element by element: an array's slice assignment compiles numba's shape errors
                trial[q] = fixed[q]
            for q in range(nc):
                trial[nf + q] = cur[q]
        zero = True  # V = 0 keeps every row of the trial: feasible without a projection
        for q in range(nf + nc):
            if out_beta[trial[q]] < 0.0:
                zero = False
                break
        done = False
        if not zero:
            if full and not shifted:  # every row, unmoved: the first projection above found no point
                best[0], best[1], best[2] = np.nan, np.nan, np.inf
            else:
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
                relaxed[k] = shifted = True
            done = full
        for q in range(nc):
            fixed[nf + q] = cur[q]
        nf += nc
    if not done:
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


@kernel()
def tiers_all(c, v_max, a, beta, active, tier, weight, tiers):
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


@kernel()
def _nearest_on(s0x, s0y, s1x, s1y):
    """The point of the segment ``[s0, s1]`` nearest the origin, and its norm."""
    dx, dy = s1x - s0x, s1y - s0y
    dd = dx * dx + dy * dy
    t = -(s0x * dx + s0y * dy) / dd if dd > 0 else 0.0
    t = min(max(t, 0.0), 1.0)
    qx, qy = s0x + dx * t, s0y + dy * t
    return qx, qy, np.hypot(qx, qy)


@kernel()
def separating_lines(p, v_i, v_j, rr, contact, dt, responsible, slack):
    """:func:`cca_opt.fleet.constraints.separating_line` of every row: the normals ``n`` (M, 2) and rooms ``g``."""
    m = len(rr)
    n_out, g_out = np.empty((m, 2)), np.empty(m)
    for r in range(m):
        px, py = p[r, 0], p[r, 1]
        vix, viy, vjx, vjy = v_i[r, 0] * dt, v_i[r, 1] * dt, v_j[r, 0] * dt, v_j[r, 1] * dt
        d = np.hypot(px, py)
        apart = d > contact[r] * (1 - slack)
        ux, uy = (px / d, py / d) if d > 0 else (1.0, 0.0)
        ax, ay, bx, by = px - vix, py - viy, px + vjx, py + vjy  # i alone, j alone
        qx, qy, nq = _nearest_on(px, py, ax + vjx, ay + vjy)  # the joint path
        if not responsible:  # the parallelogram's edges (its nearest point lies on one, unless it holds the origin)
            ex, ey, ne = _nearest_on(px, py, ax, ay)
            for s0x, s0y, s1x, s1y in ((px, py, bx, by), (ax, ay, ax + vjx, ay + vjy), (bx, by, bx - vix, by - viy)):
                fx, fy, nf = _nearest_on(s0x, s0y, s1x, s1y)
                if nf < ne:
                    ex, ey, ne = fx, fy, nf
            if ne >= rr[r]:
                qx, qy, nq = ex, ey, ne
        nx, ny = (qx / nq, qy / nq) if nq > 0 else (ux, uy)
        if apart:
            cos_max = min(rr[r] / (d if d > 0 else 1.0), 1.0)
            if nx * ux + ny * uy < cos_max:  # too far from the axis for the pair at rest to keep it
                ang = np.arccos(min(max(cos_max, -1.0), 1.0)) * (-1.0 if ux * ny - uy * nx < 0 else 1.0)
                c, s = np.cos(ang), np.sin(ang)
                nx, ny = ux * c - uy * s, ux * s + uy * c
            g_out[r] = max((nx * px + ny * py - rr[r]) / dt, 0.0)
        else:
            nx, ny = ux, uy
            g_out[r] = (d - contact[r]) / dt
        n_out[r, 0], n_out[r, 1] = nx, ny
    return n_out, g_out


@kernel()
def pair_programs(i_idx, j_idx, flip, coop, k, c, const, own, kn, cn, constn, ownn, v_max, velocities, n, valid, b,
                  order, tie_tol):  # fmt: skip
    """:func:`cca_opt.fleet.pieces.pair_pieces` after the geometry: each pair's programs as its A and B, solved.

    Row ``r`` is the pair (``i_idx[r]``, ``j_idx[r]``); ``flip``: j is the pair's A; a non-cooperative j is
    B at rest with each piece's offset shifted by ``n . v_j``. Returns the shifted offsets and, from
    :func:`cca_opt.pair._dual_kernel.choose_all`, the values, lower bounds, pick, safe and gap, with the pair's
    optimum in i's frame (``vi_star``, ``vj_star``: the own optima where they were safe) and the normals in it.
    Robot i's cost is ``(k, c, const)`` and own optimum ``own`` of robot i; j's, as i takes it, ``(kn, cn, constn)``
    and ``ownn`` of robot j.
    """
    m, npc = b.shape
    k_a, k_b, r_a, r_b, cst, scale = np.empty(m), np.empty(m), np.empty(m), np.empty(m), np.empty(m), np.empty(m)
    c_a, c_b, rel_own, own_a, own_b = np.empty((m, 2)), np.empty((m, 2)), np.empty((m, 2)), np.empty((m, 2)), \
        np.empty((m, 2))  # fmt: skip
    shifted = np.empty((m, npc))
    for r in range(m):
        i, j, f, co = i_idx[r], j_idx[r], flip[r], coop[r]
        vjx, vjy = velocities[j, 0], velocities[j, 1]
        kj = kn[j] if co else 1.0
        cjx, cjy = (cn[j, 0], cn[j, 1]) if co else (0.0, 0.0)
        rj = v_max[j] if co else 0.0
        ojx, ojy = (ownn[j, 0], ownn[j, 1]) if co else (vjx, vjy)
        if f:  # the pair's program with j as A
            k_a[r], k_b[r], r_a[r], r_b[r] = kj, k[i], rj, v_max[i]
            c_a[r, 0], c_a[r, 1], c_b[r, 0], c_b[r, 1] = cjx, cjy, c[i, 0], c[i, 1]
            rel_own[r, 0], rel_own[r, 1] = ojx - own[i, 0], ojy - own[i, 1]
            own_a[r, 0], own_a[r, 1], own_b[r, 0], own_b[r, 1] = ojx, ojy, own[i, 0], own[i, 1]
        else:
            k_a[r], k_b[r], r_a[r], r_b[r] = k[i], kj, v_max[i], rj
            c_a[r, 0], c_a[r, 1], c_b[r, 0], c_b[r, 1] = c[i, 0], c[i, 1], cjx, cjy
            rel_own[r, 0], rel_own[r, 1] = own[i, 0] - ojx, own[i, 1] - ojy
            own_a[r, 0], own_a[r, 1], own_b[r, 0], own_b[r, 1] = own[i, 0], own[i, 1], ojx, ojy
        w = 0.0 if co else 1.0
        for q in range(npc):
            shifted[r, q] = b[r, q] + w * (n[r, q, 0] * vjx + n[r, q, 1] * vjy)
        cst[r] = const[i] + (constn[j] if co else 0.0)
        scale[r] = v_max[i] + v_max[j]
    values, lowers, pick, safe, gap, v_a, v_b = choose_all(k_a, k_b, c_a, c_b, r_a, r_b, n, shifted, valid, rel_own,
                                                           scale, cst, order, tie_tol)  # fmt: skip
    vi, vj, n_out = np.empty((m, 2)), np.empty((m, 2)), np.empty_like(n)
    for r in range(m):
        for d in range(2):
            va = own_a[r, d] if safe[r] else v_a[r, d]
            vb = own_b[r, d] if safe[r] else v_b[r, d]
            vi[r, d], vj[r, d] = (vb, va) if flip[r] else (va, vb)
            for q in range(npc):  # in i's frame: V_i - V_j = -(V_A - V_B)
                n_out[r, q, d] = -n[r, q, d] if flip[r] else n[r, q, d]
    return shifted, values, lowers, pick, safe, gap, vi, vj, n_out
