"""One robot's decentralised program, exactly: a projection onto a disk cut by half-planes.

``min k |V - c|^2`` subject to ``|V| <= Vmax`` and ``a_m . V <= beta_m`` (``formulations/decentralised.md``)
is the Euclidean projection of ``c`` onto a convex set whose boundary is made of
segments of the lines ``a_m . V = beta_m`` and arcs of the circle. The projection lies in
the relative interior of one face: the set's interior (then it is ``c``), an edge on a
line (the projection onto that line), an arc (the radial projection ``Vmax c / |c|``), or
a vertex (two lines, or a line and the circle, meeting). The feasible candidate nearest
``c`` among all of them is therefore the exact optimum. Vectorised over robots, with
each robot's constraints padded to a common count (``active`` marks the real ones).

A robot's rows come in tiers, kept in order (:func:`solve_tiers`): when a tier's rows have no
common point with the disk and the tiers before it, their largest weighted violation ``t`` is
minimised, exactly, by the vertices of that piecewise-linear program (:func:`least_violation`),
with the tiers before kept exactly, and the projection is taken onto that least level.
"""

from __future__ import annotations

import numpy as np

from ..pair.geometry import dot, norm

#: Relative slack of the feasibility test of a candidate (rounding at the data's scale).
FEAS_TOL = 1e-10


def _candidates(c, v_max, a, beta):
    """Every candidate point of every robot: (R, C, 2) (inactive constraints ``0 . V <= 1`` add harmless ones)."""
    R, M = beta.shape
    out = [c[:, None, :]]
    nc = norm(c)
    # the radial projection (it matters only for |c| > Vmax; a c too short to scale without overflow stays put)
    out.append((c * np.where(nc > 1e-290, v_max / np.where(nc > 1e-290, nc, 1.0), 1.0)[:, None])[:, None, :])
    # projections onto each line
    t = dot(a, c[:, None, :]) - beta  # (R, M)
    out.append(c[:, None, :] - t[..., None] * a)
    # each line's two points on the circle (foot +/- h tangent)
    foot = beta[..., None] * a
    h = np.sqrt(np.maximum(v_max[:, None] ** 2 - beta * beta, 0.0))
    tang = np.stack([-a[..., 1], a[..., 0]], axis=-1)
    out += [foot + h[..., None] * tang, foot - h[..., None] * tang]
    # pairwise intersections of the lines
    if M > 1:
        i, j = np.triu_indices(M, 1)
        ai, aj = a[:, i], a[:, j]
        det = ai[..., 0] * aj[..., 1] - ai[..., 1] * aj[..., 0]
        ok = np.abs(det) > 1e-14
        safe = np.where(ok, det, 1.0)
        x = (beta[:, i] * aj[..., 1] - beta[:, j] * ai[..., 1]) / safe
        y = (ai[..., 0] * beta[:, j] - aj[..., 0] * beta[:, i]) / safe
        pts = np.stack([x, y], axis=-1)
        out.append(np.where(ok[..., None], pts, np.nan))
    return np.concatenate(out, axis=1)


def _feasible(points, v_max, a, beta, slack):
    """(R, C): whether each candidate satisfies every constraint within ``slack``."""
    inside = norm(points) <= v_max[:, None] * (1 + FEAS_TOL)  # False for NaN
    return inside & (_max_violation(points, a, beta + slack[:, None]) <= 0.0)  # NaN (a NaN point) is not <= 0


def project(c, v_max, a, beta, active) -> tuple[np.ndarray, np.ndarray]:
    """The exact projection of each ``c`` (R, 2) onto ``{|V| <= v_max} cap {a . V <= beta}``.

    ``a`` (R, M, 2) unit normals, ``beta`` (R, M), ``active`` (R, M) bool. Returns
    ``(V, feasible)``; ``V`` is NaN where the set is empty.
    """
    c, v_max = np.asarray(c, float), np.asarray(v_max, float)
    a, beta, active = np.asarray(a, float), np.asarray(beta, float), np.asarray(active, bool)
    # an inactive constraint never binds: 0 . V <= 1
    a = np.where(active[..., None], a, 0.0)
    beta = np.where(active, beta, 1.0)
    pts = _candidates(c, v_max, a, beta)
    slack = FEAS_TOL * (v_max + np.max(np.abs(np.where(active, beta, 0.0)), axis=1, initial=0.0))
    ok = _feasible(pts, v_max, a, beta, slack)
    dist = np.where(ok, norm(pts - c[:, None, :]), np.inf)
    rows = np.arange(len(c))
    pick = np.argmin(dist, axis=1)
    feasible = np.isfinite(dist[rows, pick])
    best = pts[rows, pick]
    return np.where(feasible[:, None], best, np.nan), feasible


def _compact(mask, *arrays):
    """Each robot's columns where ``mask`` holds moved first, cut to the largest count: (mask, *arrays)."""
    k = int(mask.sum(axis=1).max(initial=0))
    order = np.argsort(~mask, axis=1, kind="stable")[:, :k]
    out = [np.take_along_axis(mask, order, axis=1)]
    for x in arrays:
        out.append(np.take_along_axis(x, order[..., None] if x.ndim == 3 else order, axis=1))
    return out


def _pair_loci(g, h):
    """The equal-violation lines ``d . V = e`` of every pair of constraints: (R, P, 2), (R, P)."""
    i, j = np.triu_indices(g.shape[1], 1)
    return g[:, i] - g[:, j], h[:, i] - h[:, j]


def _line_points(v_max, n, b, each_other: bool = True):
    """Where lines ``n . V = b`` (R, L) meet the circle ``|V| = Vmax`` (two each) and each other; NaN if not."""
    nn = np.hypot(n[..., 0], n[..., 1])
    ok = nn > 1e-14
    u = n / np.where(ok, nn, 1.0)[..., None]
    off = np.where(ok, b / np.where(ok, nn, 1.0), np.nan)
    hh = np.sqrt(np.maximum(v_max[:, None] ** 2 - off**2, 0.0))  # a line that misses the disk: its foot, outside
    tang = np.stack([-u[..., 1], u[..., 0]], axis=-1)
    foot = off[..., None] * u
    out = [foot + hh[..., None] * tang, foot - hh[..., None] * tang]
    if each_other and n.shape[1] > 1:
        i, j = np.triu_indices(n.shape[1], 1)
        out.append(_meet(n[:, i], b[:, i], n[:, j], b[:, j]))
    return out


def _meet(n1, b1, n2, b2):
    """The intersections of the lines ``n1 . V = b1`` and ``n2 . V = b2`` (NaN where parallel)."""
    det = n1[..., 0] * n2[..., 1] - n1[..., 1] * n2[..., 0]
    ok = np.abs(det) > 1e-14
    sd = np.where(ok, det, 1.0)
    x = (b1 * n2[..., 1] - b2 * n1[..., 1]) / sd
    y = (n1[..., 0] * b2 - n2[..., 0] * b1) / sd
    return np.where((ok & np.isfinite(x) & np.isfinite(y))[..., None], np.stack([x, y], -1), np.nan)


def least_violation(v_max, a, beta, weight, active, hard=None) -> np.ndarray:
    """Per robot: ``t* = min max_m (a_m . V - beta_m) / w_m`` over the active soft ``m``, exactly.

    The minimum is over ``|V| <= Vmax`` and, with ``hard`` (R, M), the hard constraints
    ``a_k . V <= beta_k`` kept exactly. ``t(V)`` is convex and piecewise linear, so its
    minimum over that convex set is at a vertex: where three weighted violations are equal;
    where two are and the circle or a hard line is met; where one alone is least on the
    circle (``V = -Vmax a_m``); or a corner of the hard constraints and the circle. Every
    candidate is evaluated; the least value is ``t*`` (``-inf`` with no soft constraint).
    """
    a, beta, w = np.asarray(a, float), np.asarray(beta, float), np.asarray(weight, float)
    active = np.asarray(active, bool)
    hard = np.zeros_like(active) if hard is None else np.asarray(hard, bool) & active
    m_s, a_s, b_s, w_s = _compact(active & ~hard, a, beta, w)
    R, M = b_s.shape
    g = np.where(m_s[..., None], a_s / w_s[..., None], 0.0)  # t >= g_m . V - h_m
    h = np.where(m_s, b_s / w_s, 1e30)  # an inactive constraint never binds; its equal-violation loci lie far off
    cands = [-(v_max[:, None, None] * a_s)]  # one constraint alone: its least on the circle
    if M > 1:
        d, e = _pair_loci(g, h)  # equal violations: d . V = e
        cands += _line_points(v_max, d, e, each_other=False)  # (their meeting points are the triples below)
    if M > 2:
        i, j, k = np.array([(x, y, z) for x in range(M) for y in range(x + 1, M) for z in range(y + 1, M)]).T
        cands.append(_meet(g[:, i] - g[:, j], h[:, i] - h[:, j], g[:, i] - g[:, k], h[:, i] - h[:, k]))
    m_h, a_h, b_h = _compact(hard, a, beta)
    a_h, b_h = np.where(m_h[..., None], a_h, 0.0), np.where(m_h, b_h, 1.0)  # 0 . V <= 1: no line, never binds
    if m_h.any():  # the hard lines: with the circle, each other, and the soft pairs' equal-violation lines
        cands += _line_points(v_max, a_h, b_h)
        if M > 1:
            p, q = np.meshgrid(np.arange(d.shape[1]), np.arange(a_h.shape[1]), indexing="ij")
            p, q = p.ravel(), q.ravel()
            cands.append(_meet(d[:, p], e[:, p], a_h[:, q], b_h[:, q]))
    pts = np.concatenate(cands, axis=1)  # (R, C, 2)
    ok = np.hypot(pts[..., 0], pts[..., 1]) <= v_max[:, None] * (1 + 1e-9)  # False for NaN
    if m_h.any():
        slack = FEAS_TOL * (v_max + np.max(np.abs(np.where(m_h, b_h, 0.0)), axis=1, initial=0.0))
        ok &= _max_violation(pts, a_h, b_h + slack[:, None]) <= 0.0
    return np.min(np.where(ok, _max_violation(pts, g, h), np.inf), axis=1)


def _max_violation(pts, g, h):
    """(R, C): ``max_m g_m . x - h_m`` at each point ``x`` (R, C, 2) of each robot; NaN at a NaN point."""
    px, py = pts[..., 0], pts[..., 1]
    if not g.shape[1]:
        return np.where(np.isnan(px), np.nan, -np.inf)
    out = px * g[:, None, 0, 0] + py * g[:, None, 0, 1] - h[:, None, 0]
    for m in range(1, g.shape[1]):  # one (R, C) pass per constraint: no (R, C, M) temporaries
        np.maximum(out, px * g[:, None, m, 0] + py * g[:, None, m, 1] - h[:, None, m], out=out)
    return out


def solve_tiers(c, v_max, a, beta, active, tier, weight, tiers: int):
    """Per robot: its program with its rows kept tier by tier (``formulations/decentralised.md``).

    ``minimise |V - c|^2`` over ``|V| <= Vmax`` and the rows ``a_m . V <= beta_m``, where the rows of
    tier 0 are kept first, then those of tier 1, and so on: a tier whose rows have no common point
    with the disk and the tiers before it is kept at its least largest weighted violation ``t``
    (each row ``m`` of it may then be violated by ``t w_m``; :func:`least_violation`, with the tiers
    before it kept exactly), and later tiers are kept within what is left. Arrays as
    :func:`project`, plus ``tier`` (R, M) ints in ``0..tiers-1`` and ``weight`` (R, M) > 0.

    Returns ``(V, beta_kept, level)``: the exact optimum of the program with the offsets
    ``beta_kept`` (each relaxed tier's rows moved out by their least level; rounding can add up to
    a few ``1e-9`` of it), and the level each tier's rows reach at ``V`` (R, tiers), 0 where the
    tier was kept whole.
    """
    c, v_max = np.asarray(c, float), np.asarray(v_max, float)
    a, active = np.asarray(a, float), np.asarray(active, bool)
    beta, weight, tier = np.array(beta, float), np.asarray(weight, float), np.asarray(tier)
    R = len(c)
    level = np.zeros((R, tiers))
    v, ok = project(c, v_max, a, beta, active)  # every row at once: most robots of most steps
    todo = np.flatnonzero(~ok)
    if not todo.size:
        return v, beta, level
    c_t, vm_t, a_t, act_t, tier_t, w_t = c[todo], v_max[todo], a[todo], active[todo], tier[todo], weight[todo]
    b_t, beta_orig = beta[todo], beta.copy()
    fixed = np.zeros_like(act_t)
    relaxed = np.zeros((todo.size, tiers), dtype=bool)
    for k in range(tiers):
        cur = act_t & (tier_t == k)
        rows = np.flatnonzero(cur.any(axis=1))
        if rows.size:
            trial = fixed | cur
            bad = rows[~project(c_t[rows], vm_t[rows], a_t[rows], b_t[rows], trial[rows])[1]]
            if bad.size:
                w = np.where(cur[bad], w_t[bad], 1.0)
                t = least_violation(vm_t[bad], a_t[bad], b_t[bad], w, trial[bad], fixed[bad])
                t = np.where(np.isfinite(t), np.maximum(t, 0.0), 0.0)
                done = np.zeros(bad.size, dtype=bool)
                shifted = b_t[bad]
                for grow in (1.0, 10.0, 1e2, 1e3, 1e4, 1e6):  # rounding can leave the least level's set empty
                    trial_b = b_t[bad] + np.where(cur[bad], ((1 + 1e-9 * grow) * t + 1e-9 * grow)[:, None] * w, 0.0)
                    ok_b = project(c_t[bad], vm_t[bad], a_t[bad], trial_b, trial[bad])[1] & ~done
                    shifted = np.where(ok_b[:, None], trial_b, shifted)
                    done |= ok_b
                    if done.all():
                        break
                b_t[bad] = np.where(done[:, None], shifted, trial_b)
                relaxed[bad, k] = True
        fixed |= cur
    v_t = project(c_t, vm_t, a_t, b_t, act_t)[0]
    v[todo], beta[todo] = v_t, b_t
    # each relaxed tier's level: the largest weighted violation the answer reaches (its least, up to rounding)
    excess = (v_t[:, None, 0] * a_t[..., 0] + v_t[:, None, 1] * a_t[..., 1] - beta_orig[todo]) / w_t
    for k in range(tiers):
        reach = np.max(np.where(act_t & (tier_t == k), excess, -np.inf), axis=1, initial=0.0)
        level[todo, k] = np.where(relaxed[:, k], np.maximum(reach, 0.0), 0.0)
    return v, beta, level
