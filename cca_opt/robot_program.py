"""One robot's decentralised program, exactly: a projection onto a disk cut by half-planes.

``min k |V - c|^2`` subject to ``|V| <= Vmax`` and ``a_m . V <= beta_m`` (``formulations/decentralised.md``)
is the Euclidean projection of ``c`` onto a convex set whose boundary is made of
segments of the lines ``a_m . V = beta_m`` and arcs of the circle. The projection lies in
the relative interior of one face: the set's interior (then it is ``c``), an edge on a
line (the projection onto that line), an arc (the radial projection ``Vmax c / |c|``), or
a vertex (two lines, or a line and the circle, meeting). The feasible candidate nearest
``c`` among all of them is therefore the exact optimum. Vectorised over robots, with
each robot's constraints padded to a common count (``active`` marks the real ones).

When the constraints have no common point, :func:`relaxed` minimises their largest
violation ``t`` (keeping the ``hard`` ones, the obstacles, exactly where they alone are
feasible), by bisection on ``t`` with the same exact feasibility test.
"""

from __future__ import annotations

import numpy as np

from .geometry import dot, norm

#: Relative slack of the feasibility test of a candidate (rounding at the data's scale).
FEAS_TOL = 1e-10
#: Bisection steps of the relaxation's least level with hard constraints kept (the bracket shrinks 2^-40).
BISECTIONS = 40


def _candidates(c, v_max, a, beta):
    """Every candidate point of every robot: (R, C, 2) (inactive constraints ``0 . V <= 1`` add harmless ones)."""
    R, M = beta.shape
    out = [c[:, None, :]]
    nc = norm(c)
    out.append((c * (v_max / np.where(nc > 0, nc, 1.0))[:, None])[:, None, :])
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


def least_violation(v_max, a, beta, weight, active) -> np.ndarray:
    """Per robot: ``t* = min over |V| <= Vmax of max_m (a_m . V - beta_m) / w_m`` (the active ``m``), exactly.

    ``t(V)`` is convex and piecewise linear, so its minimum over the disk is at a vertex of
    its pieces: where three weighted violations are equal, where two are and the circle is
    met, or where one alone is least on the circle (``V = -Vmax a_m``). Every candidate is
    evaluated; the least value is ``t*``.
    """
    a, beta, w = np.asarray(a, float), np.asarray(beta, float), np.asarray(weight, float)
    R, M = beta.shape
    g = np.where(active[..., None], a / w[..., None], 0.0)  # t >= g_m . V - h_m
    h = np.where(active, beta / w, 1e30)  # an inactive constraint never binds; its equal-violation loci lie far off
    cands = [-(v_max[:, None, None] * a)]  # one constraint alone: its least on the circle
    if M > 1:
        i, j = np.triu_indices(M, 1)
        d = g[:, i] - g[:, j]  # equal violations: d . V = h_i - h_j
        e = h[:, i] - h[:, j]
        nd = np.hypot(d[..., 0], d[..., 1])
        ok = nd > 1e-14
        u = d / np.where(ok, nd, 1.0)[..., None]
        off = np.where(ok, e / np.where(ok, nd, 1.0), 0.0)
        hh = np.sqrt(np.maximum(v_max[:, None] ** 2 - off**2, 0.0))
        tang = np.stack([-u[..., 1], u[..., 0]], axis=-1)
        foot = off[..., None] * u
        bad = ~ok[..., None] | ~np.isfinite(foot)
        side = hh[..., None] * tang
        cands += [np.where(bad, np.nan, foot + side), np.where(bad, np.nan, foot - side)]
    if M > 2:
        i, j, k = np.array([(x, y, z) for x in range(M) for y in range(x + 1, M) for z in range(y + 1, M)]).T
        d1, d2 = g[:, i] - g[:, j], g[:, i] - g[:, k]
        e1, e2 = h[:, i] - h[:, j], h[:, i] - h[:, k]
        det = d1[..., 0] * d2[..., 1] - d1[..., 1] * d2[..., 0]
        ok = np.abs(det) > 1e-14
        sd = np.where(ok, det, 1.0)
        x = (e1 * d2[..., 1] - e2 * d1[..., 1]) / sd
        y = (d1[..., 0] * e2 - d2[..., 0] * e1) / sd
        cands.append(np.where((ok & np.isfinite(x) & np.isfinite(y))[..., None], np.stack([x, y], -1), np.nan))
    pts = np.concatenate(cands, axis=1)  # (R, C, 2)
    inside = np.hypot(pts[..., 0], pts[..., 1]) <= v_max[:, None] * (1 + 1e-9)  # False for NaN
    return np.min(np.where(inside, _max_violation(pts, g, h), np.inf), axis=1)


def _max_violation(pts, g, h):
    """(R, C): ``max_m g_m . x - h_m`` at each point ``x`` (R, C, 2) of each robot; NaN at a NaN point."""
    px, py = pts[..., 0], pts[..., 1]
    if not g.shape[1]:
        return np.where(np.isnan(px), np.nan, -np.inf)
    out = px * g[:, None, 0, 0] + py * g[:, None, 0, 1] - h[:, None, 0]
    for m in range(1, g.shape[1]):  # one (R, C) pass per constraint: no (R, C, M) temporaries
        np.maximum(out, px * g[:, None, m, 0] + py * g[:, None, m, 1] - h[:, None, m], out=out)
    return out


def relaxed(c, v_max, a, beta, active, hard, weight=None):
    """Per robot: the point nearest ``c`` among those minimising the largest weighted violation of the soft constraints.

    Arrays as :func:`project`, plus ``hard`` (R, M): the hard constraints (obstacles) are
    kept exactly where they alone have a common point with the disk, else relaxed too;
    ``weight`` (R, M) > 0: constraint m may be violated by ``t weight_m`` (default 1). The
    least ``t`` comes from :func:`least_violation` over the soft constraints; where the hard
    ones are kept and that level admits no point keeping them, by a bisection on ``t`` (the
    exact test of :func:`project` at each step) between it and the level of the hard
    constraints' own projection, which keeps them. Returns ``(V, t, hard_kept)``.
    """
    c, v_max = np.asarray(c, float), np.asarray(v_max, float)
    a, beta = np.asarray(a, float), np.asarray(beta, float)
    active, hard = np.asarray(active, bool), np.asarray(hard, bool) & np.asarray(active, bool)
    keep = hard.any(axis=1)
    p_hard = np.full_like(c, np.nan)
    if keep.any():  # the hard constraints alone: can they be kept? (and a point that keeps them)
        p_hard, kept = project(c, v_max, a, beta, hard)
        keep &= kept
    w = np.ones_like(beta) if weight is None else np.asarray(weight, float)
    soft_mask = active & ~(hard & keep[:, None])
    soft = np.where(soft_mask, w, 0.0)
    t = np.maximum(least_violation(v_max, a, beta, np.where(soft_mask, w, 1.0), soft_mask), 0.0)
    t = np.where(np.isfinite(t), t, 0.0)
    need = np.flatnonzero(keep)  # hard constraints too: the least t with them kept
    if need.size:

        def feasible_at(rows, tt):
            return project(c[rows], v_max[rows], a[rows], beta[rows] + tt[:, None] * soft[rows], active[rows])[1]

        # most often the soft constraints' least level already admits a point that keeps the hard ones
        need = need[~feasible_at(need, t[need] * (1 + 1e-12) + 1e-15)]
    if need.size:  # else bisection on t, from the soft least level up to the level of a point keeping the hard ones
        p = p_hard[need]
        at_p = (np.einsum("rk,rmk->rm", p, a[need]) - beta[need]) / np.where(soft_mask[need], w[need], 1.0)
        lo = t[need].copy()
        hi = np.maximum(np.max(np.where(soft_mask[need], at_p, -np.inf), axis=1, initial=0.0), lo) * (1 + 1e-12) + 1e-15
        for _ in range(BISECTIONS):
            mid = 0.5 * (lo + hi)
            ok = feasible_at(need, mid)
            hi, lo = np.where(ok, mid, hi), np.where(ok, lo, mid)
        t[need] = hi
    slack = 1e-9 * (1.0 + t)
    v, ok = project(c, v_max, a, beta + (t + slack)[:, None] * soft, active)
    for grow in (10.0, 1e2, 1e3, 1e4, 1e6):  # rounding can leave the least level's set empty: widen it a little
        if ok.all():
            break
        slack = np.where(ok, slack, grow * 1e-9 * (1.0 + t))
        v2, ok2 = project(c, v_max, a, beta + (t + slack)[:, None] * soft, active)
        v, ok = np.where(ok[:, None], v, v2), ok | ok2
    return v, t + slack, keep
