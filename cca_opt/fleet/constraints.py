"""A robot's half-planes, one function per kind, stacked once (``formulations/decentralised.md``).

Robot i keeps rows ``a . V_i <= beta`` of five tiers, kept in this order (:mod:`cca_opt.fleet.robot_program`):

``SAFETY``
    against every cooperative robot that could reach it within the step, and every static
    obstacle it could reach: the pair's separating line over the step, its room split between
    the two robots so that ``V = 0`` keeps both (:func:`safety_rows`, :func:`obstacle_rows`). These
    always have a common point with the speed disk (``V = 0``) unless robots already overlap, and
    keep every pair apart over the whole step: the safety theorem.
``WALKER``
    against every non-cooperative agent that could reach it: the whole room, as a best effort
    (:func:`walker_rows`; ``V = 0`` keeps it unless the agent alone closes the gap).
``OBSTACLE``
    the piece of each obstacle's velocity obstacle that the robot's own program chose (the intent
    of going round it).
``ROOM``
    with the decision's ``keep_clearance``: the safety rows again, for the combined radius grown by the
    clearance (:func:`safety_rows` with ``tier=ROOM``), kept whenever they can be, so that pairs pass
    with room; where they cannot, the largest shortfall is least, and the safety rows still hold.
``INTENT``
    against each neighbour, the piece of the pair's CVO complement that the pair's FCCA chose,
    pinned at the pair's optimum with the pair's slack shared half each (:func:`intent_rows`):
    CCA's joint, side-consistent choice.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..pair.geometry import PIECES, dot, project_disk
from ..tolerances import CONTACT_SLACK

SAFETY, WALKER, OBSTACLE, ROOM, INTENT = 0, 1, 2, 3, 4
#: The tiers' names, in the order the robot's program keeps them.
TIERS = ("safety", "walker", "obstacle", "room", "intent")
#: The share of a pair's slack that each robot may use in its intent row.
SHARE = 0.5


@dataclass(frozen=True)
class HalfPlanes:
    """Rows ``a . V <= beta`` of many robots' programs, one row per (robot, constraint).

    Attributes
    ----------
    robot : ndarray of int, shape (M,)
        The deciding robot of each row (its slot among the deciders).
    a : ndarray, shape (M, 2)
        Unit normals.
    beta : ndarray, shape (M,)
        Offsets.
    tier : ndarray of int, shape (M,)
        :data:`SAFETY`, :data:`WALKER`, :data:`OBSTACLE` or :data:`INTENT`.
    weight : ndarray, shape (M,)
        When its tier cannot be kept whole, a row may be violated by ``t * weight`` (``t`` least).
    source : ndarray of object, shape (M,)
        The neighbour's index ``j``, or ``("obstacle", k)``.
    """

    robot: np.ndarray
    a: np.ndarray
    beta: np.ndarray
    tier: np.ndarray
    weight: np.ndarray
    source: np.ndarray

    @classmethod
    def of(cls, robot, a, beta, tier, weight=1.0, source=None) -> HalfPlanes:
        """Rows from arrays (``tier``, ``weight`` and ``source`` may be one value for all)."""
        robot = np.asarray(robot, dtype=int).reshape(-1)
        m = len(robot)
        src = np.empty(m, dtype=object)
        if source is not None:
            src[:] = list(source) if not isinstance(source, tuple) else [source] * m
        each = lambda x, kind: np.full(m, x, dtype=kind) if np.ndim(x) == 0 else np.array(x, dtype=kind).reshape(m)  # noqa: E731
        return cls(robot, np.asarray(a, dtype=float).reshape(m, 2), np.asarray(beta, dtype=float).reshape(m),
                   each(tier, int), each(weight, float), src)  # fmt: skip

    @classmethod
    def concat(cls, parts) -> HalfPlanes:
        """All rows of ``parts``, in order."""
        parts = [p for p in parts if p is not None]
        if not parts:
            return cls.of(np.zeros(0, int), np.zeros((0, 2)), np.zeros(0), SAFETY)
        return cls(*(np.concatenate([getattr(p, f) for p in parts]) for f in
                     ("robot", "a", "beta", "tier", "weight", "source")))  # fmt: skip

    def __len__(self) -> int:
        return len(self.robot)

    def stack(self, robots: int) -> Stacked:
        """Each robot's rows side by side, padded to a common count (tiers in order within each robot)."""
        order = np.lexsort((self.tier, self.robot))
        r = self.robot[order]
        counts = np.bincount(r, minlength=robots) if len(r) else np.zeros(robots, int)
        m = max(int(counts.max(initial=0)), 1)
        first = np.concatenate([[0], np.cumsum(counts)[:-1]])
        slot = np.arange(len(r)) - first[r]
        a = np.zeros((robots, m, 2))
        beta = np.ones((robots, m))
        active = np.zeros((robots, m), dtype=bool)
        tier = np.full((robots, m), INTENT)
        weight = np.ones((robots, m))
        row = np.full((robots, m), -1)
        a[r, slot], beta[r, slot], active[r, slot] = self.a[order], self.beta[order], True
        tier[r, slot], weight[r, slot], row[r, slot] = self.tier[order], self.weight[order], order
        return Stacked(a, beta, active, tier, weight, row, counts)


@dataclass(frozen=True)
class Stacked:
    """Every deciding robot's rows as padded arrays (R, m): what the robot's program takes."""

    a: np.ndarray  # (R, m, 2)
    beta: np.ndarray  # (R, m)
    active: np.ndarray  # (R, m) bool: a real row
    tier: np.ndarray  # (R, m)
    weight: np.ndarray  # (R, m)
    row: np.ndarray  # (R, m) the row of HalfPlanes in each slot (-1: padding)
    counts: np.ndarray  # (R,) rows per robot


def separating_line(p, v_i, v_j, rr, dt, responsible: bool = False, contact=None):
    """The line that keeps a pair apart over a step, chosen for the pair's intended velocities.

    ``p = p_j - p_i`` (M, 2), ``v_i``, ``v_j`` the intended velocities (M, 2), ``rr`` the combined
    radius, ``dt`` the step. Over the step the relative position is ``p + (V_j - V_i) t``. Each
    robot keeps its share of one line, so that both stay clear whatever the other does within its
    share: the line should separate from the disc of radius ``rr`` every relative position that
    either robot's intended velocity reaches with the other's anywhere between rest and its own,
    the parallelogram ``p + (s v_j - r v_i) dt``, ``r, s in [0, 1]``. The line through its point
    nearest the disc, normal to that point's direction ``n``, does so with the most room. When the
    parallelogram meets the disc, the line is taken for the joint path ``r = s`` alone, and ``n``
    is turned toward the centres' axis until ``n . p >= rr``, so that the pair at rest keeps it.
    ``responsible``: robot j keeps its velocity (a non-cooperative agent), so only the joint path
    counts. Returns ``n`` (unit) and the room ``g = (n . p - rr) / dt >= 0``: whenever
    ``n . (V_i - V_j) <= g``, the pair stays at least ``rr`` apart over the step. On overlap
    (``|p| <= rr``), ``n`` is the axis and ``g < 0``: the pair must separate at ``-g``. ``contact``
    (default ``rr``): the radius below which the pair overlaps; between it and ``rr`` the room is 0.
    Compiled, one row at a time (:func:`cca_opt.fleet._kernels.separating_lines`).
    """
    from ._kernels import separating_lines

    p, v_i, v_j = (np.ascontiguousarray(x, dtype=float).reshape(-1, 2) for x in (p, v_i, v_j))
    rr = np.ascontiguousarray(np.broadcast_to(np.asarray(rr, float), len(p)))
    contact = rr if contact is None else np.ascontiguousarray(np.broadcast_to(np.asarray(contact, float), len(p)))
    return separating_lines(p, v_i, v_j, rr, contact, float(dt), bool(responsible), CONTACT_SLACK)


def split(g, a_i, a_j):
    """Robot i's share ``beta_i`` of a pair's room ``g``; robot j's is ``g - beta_i``.

    ``a_i = n . V_i*`` and ``a_j = n . V_j*`` at the pair's intended velocities. The shares that keep
    both intended velocities, ``beta_i in [a_i, g + a_j]``, and ``V = 0`` for both,
    ``beta_i in [0, g]``: the midpoint of the two intervals' intersection; when it is empty, the
    midpoint of the first clipped to the second. Reversing the roles gives ``g - beta_i``.
    """
    lo = np.maximum(0.0, a_i)
    hi = np.minimum(g, g + a_j)
    return np.where(lo <= hi, 0.5 * (lo + hi), np.clip(0.5 * (a_i + g + a_j), np.minimum(g, 0.0), np.maximum(g, 0.0)))


def intent_rows(pp, rows, robot, j_idx, weight_of) -> HalfPlanes:
    """Each robot's row against each neighbour at ``rows`` of the pair pieces ``pp``: CCA's intent.

    A cooperative neighbour: the pair's chosen piece ``n . (V_i - V_j) <= b`` pinned at the pair's
    optimum, ``n . V_i <= n . V_i* + s / 2`` with the slack ``s = b - n . (V_i* - V_j*) >= 0`` (robot j
    keeps ``-n . V_j <= -n . V_j* + s / 2``, so both together keep the piece). A non-cooperative
    one: the robot's own piece against it, whole.
    """
    k = np.arange(len(pp.pick))[rows]
    n, b = pp.n[k, pp.pick[k]], pp.b[k, pp.pick[k]]
    vi, vj = pp.vi_star[k], pp.vj_star[k]
    slack = b - dot(n, vi - vj)
    beta = np.where(pp.coop[k], dot(n, vi) + SHARE * np.maximum(slack, 0.0), b)
    return HalfPlanes.of(robot[rows], n, beta, INTENT, weight_of(k), j_idx[rows])


#: The split of a pair's room: ``"speed"`` (in proportion to the two speed limits: only what both robots know
#: exactly), ``"motion"`` (by the two robots' observed motions toward each other, with the room shrunk by how far
#: their two computations can differ), or ``"auto"`` (motion when that shrink is nothing or the disagreement is
#: bounded by the options alone, speed otherwise).
SPLITS = ("auto", "motion", "speed")
#: The robots' clocks, as the decision takes them: every robot decides at the same instants, or each at its own
#: phase of the period.
CLOCKS = ("synchronous", "unsynchronised")
#: Unsynchronised clocks: the fraction of its share a robot keeps. A pair's gap ``h`` closing at its two robots'
#: rates, each set from ``h`` as it was at most a period before, obeys ``h' >= -k h(t - dt)``, which keeps ``h > 0``
#: whenever ``k dt <= 1/e`` (the delay equation's non-oscillation bound); the synchronous shares give ``k dt = 1``.
UNSYNCHRONISED_SHARE = 1.0 / np.e


def motion_penalty(delta, delta_v, e, vm_i, vm_j, dt):
    """How far robot i's motion split can be from the split of the true data, as a speed [m/s].

    Its estimated room ``(|p^| - rr) / dt`` is within ``delta / dt`` of the true one; its axis within ``e``
    (:func:`axis_error`) of the true one, so its two approach rates within ``e Vmax_i`` (its own velocity is
    exact) and ``e Vmax_j + delta_v``. :func:`split` moves by at most the room's change and half the rates'
    changes. Each robot pays for its own errors only.
    """
    return delta / dt + 0.5 * (e * (vm_i + vm_j) + delta_v)


def axis_error(d, delta):
    """The most the estimated axis can be from the true one: ``max |u - u_true|`` over truths within ``delta``.

    The true relative position lies in the disc of radius ``delta`` round the estimate ``p``, ``|p| = d``; its
    direction is at most ``asin(delta / d)`` from ``p``'s, so ``|u - u_true| <= 2 sin(asin(delta / d) / 2)``;
    2 (any direction) when the disc holds the origin. Computed as ``s sqrt(2 / (1 + sqrt(1 - s^2)))``,
    ``s = delta / d``: the same number without the cancellation of ``sqrt(2 - 2 cos)``, which loses digits as ``s``
    falls (0 below ``s = 1e-8``: a bound then too small).
    """
    s = np.minimum(np.asarray(delta, dtype=float) / np.maximum(d, 1e-300), 1.0)
    return np.where(s < 1.0, s * np.sqrt(2.0 / (1.0 + np.sqrt(np.maximum(1.0 - s * s, 0.0)))), 2.0)


def cut_disc_distance(q, n, a, rho):
    """The distance from each point ``q`` (M, 2) to the cut disc ``{x : |x| <= rho, n . x <= a}``.

    ``n`` unit, ``a >= 0``.

    The disc is convex, so the nearest point is the first of these that lies in it: ``q`` itself, ``q``'s projection
    onto the disc, onto the chord's line ``n . x = a``, or the nearer end of the chord; each candidate that lies in
    it bounds the distance from above, and the least of them is the distance.
    """
    q, n = np.asarray(q, dtype=float), np.asarray(n, dtype=float)
    a, rho = np.minimum(np.asarray(a, dtype=float), rho), np.asarray(rho, dtype=float)
    on_n = dot(n, q)
    ball = project_disk(q, rho)
    best = np.where(dot(n, ball) <= a * (1 + 1e-12) + 1e-15, np.hypot(*(q - ball).T), np.inf)
    line = q - np.maximum(on_n - a, 0.0)[:, None] * n
    best = np.where(np.hypot(line[:, 0], line[:, 1]) <= rho * (1 + 1e-12) + 1e-15,
                    np.minimum(best, np.hypot(*(q - line).T)), best)  # fmt: skip
    half = np.sqrt(np.maximum(rho * rho - a * a, 0.0))
    t = np.stack([-n[:, 1], n[:, 0]], axis=1)
    for sgn in (1.0, -1.0):
        end = a[:, None] * n + sgn * half[:, None] * t
        best = np.minimum(best, np.hypot(*(q - end).T))
    return best


def kept_motion(p_then, seen, rr, w, err, reach):
    """How far a cooperative neighbour, observed at ``seen`` one period ago, can have moved toward robot i since.

    The neighbour decided one period ago and kept its safety row against robot i: its approach along the true
    axis of that instant, ``n0 = (p_then - p_j) / |p_then - p_j|`` (``p_then``: robot i's own position then), was at
    most its share ``w`` (its speed split) of the room it had bounded from below, which is at most the true room
    then, ``|p_then - p_j| - rr``, whichever bound it took. Robot i knows the neighbour's position then within
    ``err`` (its estimate ``seen``): the true room is at most ``err`` more than the estimate's, and the estimated
    axis ``n0_hat`` within ``e0`` (:func:`axis_error`) of the true one, so a displacement ``u``, ``|u| <= reach``,
    has ``u . n0_hat <= u . n0 + reach e0``. Returns ``(n0_hat, a)``: every displacement the neighbour can have
    made lies in the cut disc ``{u : |u| <= reach, u . n0_hat <= a}``,
    ``a = w max(0, |p_then - seen| + err - rr) + e0 reach``.
    """
    back = p_then - seen
    d0 = np.hypot(back[:, 0], back[:, 1])
    n0 = back / np.maximum(d0, 1e-300)[:, None]
    a = w * np.maximum(d0 + err - rr, 0.0)
    return n0, a + axis_error(d0, err) * reach


def _chords(u, e, beta, vm):
    """Half-planes whose intersection with the speed disk lies in ``{V : u . V + e |V| <= beta}``.

    ``u`` (M, 2) unit, ``e >= 0``, ``beta >= 0``, ``vm`` the speed limit (M,). The set is convex (a cone's
    section), so a polygon with its vertices on its boundary lies inside it. In the frame ``x = u . V``,
    ``y = u_perp . V``: for ``e < 1``, the chords from ``c = (beta / (1 + e), 0)`` to the two points where the
    boundary meets the circle, ``x = beta - e vm``; for ``e >= 1`` (a bounded set), the triangle on the
    boundary at the polar angles 0 and +-2 pi / 3. At ``beta = 0`` and ``e < 1`` this is the set exactly (a
    wedge at the origin); ``V = 0`` is in it whenever ``beta >= 0``. Returns normals (M, k, 2) and offsets
    (M, k), ``k = 3`` (an unused chord repeats one of the others).
    """
    m = len(beta)
    w = np.stack([-u[:, 1], u[:, 0]], axis=1)  # u_perp
    to_v = lambda x, y: x[..., None] * u[:, None, :] + y[..., None] * w[:, None, :]  # noqa: E731 - frame -> V
    small = e < 1.0
    xs = np.clip(beta - e * vm, -vm, vm)
    ys = np.sqrt(np.maximum(vm * vm - xs * xs, 0.0))
    cx = beta / (1.0 + e)
    # e < 1: vertices c, s+, s-; e >= 1: the boundary r = beta / (e + cos th) (within the disk) at 0, +-2 pi / 3
    r_side = np.minimum(beta / np.maximum(e - 0.5, 1e-300), vm)  # cos(2 pi / 3) = -1/2
    r_tip = np.minimum(cx, vm)
    px = np.where(small[:, None], np.stack([cx, xs, xs], 1), np.stack([r_tip, -0.5 * r_side, -0.5 * r_side], 1))
    py = np.where(small[:, None], np.stack([0 * cx, ys, -ys], 1),
                  np.stack([0 * cx, np.sqrt(0.75) * r_side, -np.sqrt(0.75) * r_side], 1))  # fmt: skip
    pts = to_v(px, py)  # (M, 3, 2): vertices 0, 1, 2
    edges = ((0, 1), (0, 2), (1, 2))
    a = np.zeros((m, 3, 2))
    b = np.zeros((m, 3))
    for q, (s0, s1) in enumerate(edges):
        d = pts[:, s1] - pts[:, s0]
        nrm = np.stack([d[:, 1], -d[:, 0]], axis=1)
        length = np.hypot(nrm[:, 0], nrm[:, 1])
        nrm = np.where(length[:, None] > 1e-300, nrm / np.maximum(length, 1e-300)[:, None], u)
        inner = -u * np.where(small, 0.5 * vm, 0.0)[:, None]  # a point of the set: -u vm / 2, or (e >= 1) the origin
        inner = np.where(small[:, None], inner, pts.mean(axis=1))  # the triangle's centroid (the origin at beta 0)
        flip = np.sum(nrm * (inner - pts[:, s0]), axis=1) > 0
        nrm = np.where(flip[:, None], -nrm, nrm)
        a[:, q], b[:, q] = nrm, np.maximum(np.sum(nrm * pts[:, s0], axis=1), 0.0)
        if q == 2:  # the third chord is the circle's (e < 1): repeat the first there
            a[small, q], b[small, q] = a[small, 0], b[small, 0]
    degenerate = (e >= 1.0) & (beta <= 0.0)  # the set is V = 0 alone: three rows through the origin pin it
    if degenerate.any():
        th = np.array([0.0, 2 * np.pi / 3, -2 * np.pi / 3])
        c, s_ = np.cos(th), np.sin(th)
        a[degenerate] = to_v(np.broadcast_to(c, (m, 3)), np.broadcast_to(s_, (m, 3)))[degenerate]
        b[degenerate] = 0.0
    return a, b


def safety_rows(rows, robot, j_idx, rel, dt, rr, v_i, v_j, vm_i, vm_j, delta=0.0, delta_v=0.0, lam=1.0,
                contact=None, scale=1.0, tier=SAFETY, kept=None) -> HalfPlanes:  # fmt: skip
    """Each robot's share of the room of each cooperative pair at ``rows``, from what both robots observe.

    The theorem's rows (``formulations/decentralised.md``): positions, observed velocities, radii and speed
    limits, never a neighbour's objective. Robot i knows its own position and velocity ``v_i`` exactly and
    its neighbour's through its estimates: ``rel = p_j - p_i`` to within ``delta`` [m] of the truth, ``v_j``
    to within ``delta_v``. All per row of ``rows`` (``rel``, ``rr``, ``v_i``, ``v_j``, ``vm_i``, ``vm_j``,
    ``delta``, ``lam``: one value per row, or one for all).

    - Where the two robots compute the same numbers (``delta`` and ``delta_v`` 0, the motion split,
      ``lam = 1``): the separating line of the observed velocities (:func:`separating_line`), its room
      ``g`` split by :func:`split` in the pair's own orientation (its first robot as A), so that both
      compute it bit for bit. One half-plane.
    - Otherwise the line is the estimated axis ``u = rel / |rel|``. The true gap is at least
      ``|rel| - delta - rr``, so the room is at least ``G = (|rel| - delta - rr) / dt``, and robot i keeps
      its share ``beta_i`` along the true axis, ``u_true . V_i <= beta_i``: since ``|u - u_true| <= e``
      (:func:`axis_error`), the row ``u . V_i + e |V_i| <= beta_i`` implies it, kept through its chords
      (:func:`_chords`). The share: ``lam`` times the motion split (:func:`split` of the estimated room by
      the approach rates ``u . v_i`` and ``u . v_j``, less :func:`motion_penalty`, how far it can be from the
      true data's split) plus ``1 - lam`` times the speed split ``G Vmax_i / (Vmax_i + Vmax_j)``.

    ``scale`` (in ``(0, 1]``): each robot keeps only this fraction of its share (unsynchronised clocks).
    ``tier``: :data:`SAFETY`, or :data:`ROOM` for the same rows at a grown ``rr`` (the clearance).
    ``kept`` (under latency, optional): ``(n0, a, rho, err)`` per row, NaN in ``a`` where unknown: the neighbour
    has moved since it was observed by at most ``rho``, and toward robot i, along ``n0``, by at most ``a`` (the
    rows it kept, :func:`kept_motion`), its observed position within ``err`` of the truth; the room's lower bound
    is then the distance to that cut disc (:func:`cut_disc_distance`), where it is larger.
    Every share lies in ``[0, G]``, so ``V = 0`` keeps every row. A pair known to overlap (``delta`` 0,
    nearer than ``contact``, default ``rr`` less the rounding slack) separates, each its speed share of
    the overlap; under an error an estimate within it of contact has room 0.
    """
    rel, v_i, v_j = rel[rows], v_i[rows], v_j[rows]
    take = lambda x: np.broadcast_to(np.asarray(x, dtype=float), (len(robot),))[rows]  # noqa: E731
    rr, vm_i, vm_j, delta, lam, dv = take(rr), take(vm_i), take(vm_j), take(delta), take(lam), take(delta_v)
    contact = rr if contact is None else take(contact)
    m = len(rows)
    a_all, b_all, count = np.zeros((m, 3, 2)), np.zeros((m, 3)), np.ones(m, dtype=int)
    exact = (delta <= 0) & (dv <= 0) & (lam >= 1)
    if exact.any():  # the pair's own orientation: both robots compute the same numbers
        from .pieces import first_is_a

        x = np.flatnonzero(exact)
        flip = ~first_is_a(np.zeros_like(rel[x]), rel[x])  # j comes first: j is A
        p = np.where(flip[:, None], -rel[x], rel[x])  # B relative to A
        v_a, v_b = np.where(flip[:, None], v_j[x], v_i[x]), np.where(flip[:, None], v_i[x], v_j[x])
        n, g = separating_line(p, v_a, v_b, rr[x], dt, contact=contact[x])
        beta_a = split(g, dot(n, v_a), dot(n, v_b))
        beta = np.where(flip, g - beta_a, beta_a)
        a_all[x, 0], b_all[x, 0] = np.where(flip[:, None], -n, n), np.where(beta > 0, scale * beta, beta)
    y = np.flatnonzero(~exact)
    if y.size:
        gap = None
        if kept is not None:  # the room's bound from the neighbour's kept rows, where it has them
            n0, a, rho, err = (np.asarray(x, dtype=float)[rows][y] for x in kept)
            gap = np.where(np.isnan(a), -np.inf, cut_disc_distance(-rel[y], n0, np.nan_to_num(a), rho) - err)
        a_all[y], b_all[y], count[y] = _robust_rows(rel[y], rr[y], contact[y], dt, v_i[y], v_j[y], vm_i[y], vm_j[y],
                                                    delta[y], dv[y], lam[y], scale, gap)  # fmt: skip
    keep = np.arange(3)[None, :] < count[:, None]
    src = np.repeat(j_idx[rows][:, None], 3, axis=1)
    rob = np.repeat(robot[rows][:, None], 3, axis=1)
    return HalfPlanes.of(rob[keep], a_all[keep], b_all[keep], tier, 1.0, src[keep])


def _robust_rows(rel, rr, contact, dt, v_i, v_j, vm_i, vm_j, delta, dv, lam, scale=1.0, reach=None):
    """The rows of :func:`safety_rows` on the estimated axis, robust to the errors ``delta``, ``dv``: (a, b, count).

    ``reach`` (optional): a lower bound of the distance between the pair's centres now, other than ``|rel| - delta``
    (the cut disc's); the larger is taken.
    """
    d = np.hypot(rel[:, 0], rel[:, 1])
    u = np.where(d[:, None] > 0, rel / np.maximum(d, 1e-300)[:, None], np.array([1.0, 0.0]))
    # known positions that overlap: separate; under an error the truth is taken not to overlap (the theorem's premise,
    # kept by every step before), and an estimate within the error of contact has room 0
    overlap = (delta <= 0) & (d < contact * (1.0 - CONTACT_SLACK))
    e = np.where(overlap | (delta <= 0), 0.0, axis_error(d, delta))
    w_speed = vm_i / (vm_i + vm_j)
    near = d - delta if reach is None else np.maximum(d - delta, reach)  # the distance's lower bound
    speed = w_speed * np.maximum((near - rr) / dt, 0.0)  # a share of the room's lower bound
    # the split of the estimated room by the estimated approach rates, less how far it can be from the true split
    motion = split(np.maximum((d - rr) / dt, 0.0), dot(u, v_i), dot(u, v_j)) - motion_penalty(delta, dv, e, vm_i,
                                                                                                vm_j, dt)  # fmt: skip
    beta = scale * (lam * np.maximum(motion, 0.0) + (1.0 - lam) * speed)
    beta = np.where(overlap, w_speed * (d - contact) / dt, beta)  # separate, each its share of the overlap
    a_all = np.repeat(u[:, None, :], 3, axis=1)
    b_all = np.repeat(beta[:, None], 3, axis=1)
    cut = (e > 0) & (beta < vm_i * (1.0 + e))  # else the whole speed disk keeps the row: u . V <= beta is implied
    if cut.any():
        a_all[cut], b_all[cut] = _chords(u[cut], e[cut], beta[cut], vm_i[cut])
    return a_all, b_all, np.where(~cut, 1, np.where(e < 1.0, 2, 3))


def walker_rows(pp, rows, robot, j_idx, rel, v_j, dt, rr, extra=0.0) -> HalfPlanes:
    """Each robot's row against each non-cooperative agent at ``rows``: the whole room, ``n . V_i <= g + n . v_j``.

    ``rr`` and ``extra`` as in :func:`safety_rows`.
    """
    if not len(rows):  # no agent within reach (the common case)
        return HalfPlanes.of(robot[rows], np.zeros((0, 2)), np.zeros(0), WALKER, 1.0, j_idx[rows])
    k = np.arange(len(pp.pick))[rows]
    rr = rr[k]
    n, g = separating_line(rel[rows], pp.vi_star[k], v_j[rows], rr + (extra[k] if np.ndim(extra) else extra), dt,
                           responsible=True, contact=rr)  # fmt: skip
    return HalfPlanes.of(robot[rows], n, g + dot(n, v_j[rows]), WALKER, 1.0, j_idx[rows])


def obstacle_rows(op, k: int, robots_slots, vm, dt, horizon: float = np.inf) -> HalfPlanes:
    """Each robot's rows against obstacle ``k`` (``op``: its pieces): the chosen piece, and the step's safety row.

    The piece is kept only by robots that could reach the obstacle within the obstacles' time
    ``horizon`` at their speed limit (RVO2's range of obstacles): beyond it the truncated velocity
    obstacle lies outside the speed disk, and a leg through the origin would cut half the disk for
    nothing. The safety row is the obstacle's supporting line at its point nearest the robot,
    ``axis . V <= clear / dt``: the obstacle lies beyond it, and the robot does not reach it
    within the step. It is kept only by robots that could reach the obstacle within the step.
    """
    rows = np.flatnonzero(~(op.clear > vm * horizon))
    piece = HalfPlanes.of(robots_slots[rows], op.n[rows, op.pick[rows]], op.b[rows, op.pick[rows]],
                          OBSTACLE, 1.0, ("obstacle", k))  # fmt: skip
    near = op.clear < vm * dt
    safe = HalfPlanes.of(robots_slots[near], op.axis[near], op.clear[near] / dt, SAFETY, 1.0, ("obstacle", k))
    return HalfPlanes.concat([piece, safe])


def chosen_pieces(pp) -> np.ndarray:
    """The chosen piece's name of each row of the pair pieces ``pp``."""
    return np.array(PIECES, dtype=object)[pp.pick]
