"""A robot's half-planes, one function per kind, stacked once (``formulations/decentralised.md``).

Robot i keeps rows ``a . V_i <= beta`` of four tiers, kept in this order (:mod:`cca_opt.fleet.robot_program`):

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
``INTENT``
    against each neighbour, the piece of the pair's CVO complement that the pair's FCCA chose,
    pinned at the pair's optimum with the pair's slack shared half each (:func:`intent_rows`):
    CCA's joint, side-consistent choice.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..pair.geometry import PIECES, dot
from .pieces import CONTACT_SLACK

SAFETY, WALKER, OBSTACLE, INTENT = 0, 1, 2, 3
#: The tiers' names, in the order the robot's program keeps them.
TIERS = ("safety", "walker", "obstacle", "intent")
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
        return cls(robot, np.asarray(a, dtype=float).reshape(m, 2), np.asarray(beta, dtype=float).reshape(m),
                   np.broadcast_to(np.asarray(tier, dtype=int), (m,)).copy(),
                   np.broadcast_to(np.asarray(weight, dtype=float), (m,)).copy(), src)  # fmt: skip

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
    k = np.arange(len(pp["pick"]))[rows]
    n, b = pp["n"][k, pp["pick"][k]], pp["b"][k, pp["pick"][k]]
    vi, vj = pp["vi_star"][k], pp["vj_star"][k]
    slack = b - dot(n, vi - vj)
    beta = np.where(pp["coop"][k], dot(n, vi) + SHARE * np.maximum(slack, 0.0), b)
    return HalfPlanes.of(robot[rows], n, beta, INTENT, weight_of(k), j_idx[rows])


def safety_rows(pp, rows, robot, j_idx, rel, dt, rr, extra=0.0) -> HalfPlanes:
    """Each robot's share of the separating line of each cooperative pair at ``rows`` (``pp``: the pair pieces).

    The line and the split are computed in the pair's own orientation (its first robot as A,
    :func:`cca_opt.fleet.pieces.first_is_a`), so that both robots compute the same numbers; A keeps
    ``n . V_A <= beta``, B keeps ``-n . V_B <= g - beta``. ``rel`` is ``p_j - p_i`` and ``rr`` the
    combined radius of each row of ``pp``; ``extra`` (one per row, or a scalar) is added to it (a
    perception margin): where it alone makes the pair overlap, the pair keeps room 0 (no approach).
    """
    k = np.arange(len(pp["pick"]))[rows]
    flip = pp["flip"][k]
    vi, vj = pp["vi_star"][k], pp["vj_star"][k]
    v_a, v_b = np.where(flip[:, None], vj, vi), np.where(flip[:, None], vi, vj)
    p = np.where(flip[:, None], -rel[rows], rel[rows])  # B relative to A
    rr = rr[k]
    n, g = separating_line(p, v_a, v_b, rr + (extra[k] if np.ndim(extra) else extra), dt, contact=rr)
    beta_a = split(g, dot(n, v_a), dot(n, v_b))
    beta = np.where(flip, g - beta_a, beta_a)
    return HalfPlanes.of(robot[rows], np.where(flip[:, None], -n, n), beta, SAFETY, 1.0, j_idx[rows])


def walker_rows(pp, rows, robot, j_idx, rel, v_j, dt, rr, extra=0.0) -> HalfPlanes:
    """Each robot's row against each non-cooperative agent at ``rows``: the whole room, ``n . V_i <= g + n . v_j``.

    ``rr`` and ``extra`` as in :func:`safety_rows`.
    """
    k = np.arange(len(pp["pick"]))[rows]
    rr = rr[k]
    n, g = separating_line(rel[rows], pp["vi_star"][k], v_j[rows], rr + (extra[k] if np.ndim(extra) else extra), dt,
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
    rows = np.flatnonzero(~(op["clear"] > vm * horizon))
    piece = HalfPlanes.of(robots_slots[rows], op["n"][rows, op["pick"][rows]], op["b"][rows, op["pick"][rows]],
                          OBSTACLE, 1.0, ("obstacle", k))  # fmt: skip
    near = op["clear"] < vm * dt
    safe = HalfPlanes.of(robots_slots[near], op["axis"][near], op["clear"][near] / dt, SAFETY, 1.0, ("obstacle", k))
    return HalfPlanes.concat([piece, safe])


def chosen_pieces(pp) -> np.ndarray:
    """The chosen piece's name of each row of the pair pieces ``pp``."""
    return np.array(PIECES, dtype=object)[pp["pick"]]
