"""The neighbours of a robot's intent: the nearest ``max_neighbours`` within the reaction radius, nearest first.

One rule, from two views (``formulations/decentralised.md``, step 1 of the decision):

- :func:`neighbours`: from the positions as they are (identical perception), one k-d tree query
  (``scipy.spatial.cKDTree``) for every deciding robot, or for a few robots every pair's distance (the tree's
  lists exactly, :func:`_nearest_by_every_pair`); the decision's default;
- :func:`perceived_neighbours`: from each robot's own view of the fleet (its own row of the views), as the
  fleet simulator's robots take them (:func:`cca_opt.sim.simulate_fleet.simulate_fleet`).

Tests: ``tests/test_decision.py``, ``tests/test_simulate_fleet.py``.
"""

from __future__ import annotations

import functools
import itertools
import math

import numpy as np

from ..pair.geometry import norm


def pair_reach(radius: float, speed: float, dt: float, extra: float = 0.0) -> float:
    """How far apart two robots may be and still touch within a step: ``2 R + extra + 2 s dt``.

    ``radius`` and ``speed`` are the largest over the robots (``extra`` what a pair adds to its combined radius):
    the bound of every neighbour query of a step (the decision's reach, the give-way rule's pairs, the contact judge's
    candidates), each followed by its exact test.
    """
    return 2.0 * radius + extra + 2.0 * speed * dt


#: Up to this many candidate pairs, the pair queries below test every pair at once rather than build a k-d tree
#: (the tree's construction alone costs some 30 us; every pair of 16 robots, a few): the same pairs, in the same order.
BRUTE_PAIRS = 4096


@functools.lru_cache(maxsize=64)
def _upper_pairs(n: int) -> tuple[np.ndarray, np.ndarray]:
    i, j = np.triu_indices(n, 1)  # row by row: lexicographic
    i.setflags(write=False)
    j.setflags(write=False)
    return i, j


def close_pairs(points, within: float, brute: bool | None = None) -> np.ndarray:
    """Every pair ``(i, j)``, ``i < j``, of ``points`` at most ``within`` apart, in lexicographic order: (M, 2) int.

    One k-d tree query (``scipy.spatial.cKDTree.query_pairs``, as an array), sorted as the pairs' tuples would be;
    or, up to :data:`BRUTE_PAIRS` pairs (``brute`` None) or with ``brute`` True, every pair tested. The two can
    differ only for a pair within rounding of ``within``; every caller follows with its own exact test.
    """
    points = np.asarray(points, dtype=float)
    n = len(points)
    if brute is None:
        brute = n * (n - 1) // 2 <= BRUTE_PAIRS
    if brute:
        i, j = _upper_pairs(n)
        d = points[j] - points[i]
        near = np.flatnonzero(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1] <= within * within)
        return np.stack([i[near], j[near]], axis=1)
    from scipy.spatial import cKDTree

    pairs = cKDTree(points).query_pairs(within, output_type="ndarray").astype(int, copy=False).reshape(-1, 2)
    return pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]


def points_within(points, queries, within: float, brute: bool | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Every (query, point) pair at most about ``within`` apart: ``(q, j)``, by query, each query's points by index.

    One k-d tree query (``scipy.spatial.cKDTree.query_ball_point``, whose lists are sorted for many queries), or, up
    to :data:`BRUTE_PAIRS` pairs (``brute`` None) or with ``brute`` True, every pair: a superset of the pairs
    within ``within`` for the caller's exact test (the two can differ only within rounding of ``within``).
    """
    points, queries = np.asarray(points, dtype=float), np.asarray(queries, dtype=float).reshape(-1, 2)
    n, m = len(points), len(queries)
    if brute is None:
        brute = n * m <= BRUTE_PAIRS
    if brute:
        q, j = np.divmod(np.arange(m * n), n)
        d = points[j] - queries[q]
        near = np.flatnonzero(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1] <= within * within)
        return q[near], j[near]
    from scipy.spatial import cKDTree

    lists = cKDTree(points).query_ball_point(queries, within)
    counts = np.fromiter(map(len, lists), dtype=int, count=len(lists))
    q = np.repeat(np.arange(m), counts)
    j = np.fromiter(itertools.chain.from_iterable(lists), dtype=int, count=int(counts.sum()))
    return q, j


def neighbours(positions, robots, reaction_radius: float, max_neighbours: int) -> list[np.ndarray]:
    """Per deciding robot, its neighbours within the reaction radius, nearest first, at most ``max_neighbours``.

    A k-d tree (``scipy.spatial.cKDTree``) over the positions, one query for all robots; up to
    :data:`BRUTE_PAIRS` (robot, robot) pairs, the same lists from every pair's distance, unless two distances
    tie (:func:`_nearest_by_every_pair`).
    """
    positions = np.asarray(positions, dtype=float)
    robots = np.asarray(robots, dtype=int)
    n = len(positions)
    k = min(max_neighbours + 1, n)
    if max_neighbours == 0 or n == 1:
        return [np.zeros(0, dtype=int) for _ in robots]
    bound = reaction_radius if math.isfinite(reaction_radius) else np.inf
    if len(robots) * n <= BRUTE_PAIRS:
        found = _nearest_by_every_pair(positions, robots, k, bound * (1 + 1e-12))
        if found is not None:
            return found
    from scipy.spatial import cKDTree

    tree = cKDTree(positions)
    dist, idx = tree.query(positions[robots], k=k, distance_upper_bound=bound * (1 + 1e-12))
    idx = np.atleast_2d(idx)
    keep = (idx < n) & (idx != robots[:, None])  # found within the radius, and not the robot itself
    keep &= np.cumsum(keep, axis=1) <= max_neighbours  # the nearest max_neighbours of them
    flat, ends = idx[keep], np.cumsum(keep.sum(axis=1)).tolist()
    return [flat[a:b] for a, b in zip([0, *ends[:-1]], ends)]


#: Two distances closer than this (relative) are a tie whose order only the k-d tree's own search decides.
NEAR_TIE = 1e-9


def _nearest_by_every_pair(positions, robots, k: int, bound: float) -> list[np.ndarray] | None:
    """:func:`neighbours`' lists from every pair's distance, or None where the k-d tree's order could differ.

    The tree returns each robot's ``k`` nearest (itself first) nearer than ``bound``, nearest first. Sorted by
    distance, every pair gives the same lists unless two of a robot's ``k + 1`` nearest distances, or one of them
    and the bound, are within :data:`NEAR_TIE` of each other (ties, or the last bits of the two distances' rounding,
    which the tree settles its own way): then None, and the tree decides.
    """
    d = np.hypot(positions[None, :, 0] - positions[robots, None, 0], positions[None, :, 1] - positions[robots, None, 1])
    order = np.argsort(d, axis=1, kind="stable")
    first = np.take_along_axis(d, order[:, : k + 1], axis=1)
    if first.shape[1] > 1 and np.any(np.diff(first, axis=1) <= NEAR_TIE * first[:, 1:]):
        return None
    if np.any(order[:, 0] != robots):  # the robot itself first (at 0, with no other robot on it)
        return None
    if math.isfinite(bound) and np.any(np.abs(first - bound) <= NEAR_TIE * bound):
        return None
    near = order[:, 1:k]
    inside = np.take_along_axis(d, near, axis=1) < bound
    return [row[ok] for row, ok in zip(near, inside)]


def perceived_neighbours(views, reaction_radius: float, max_neighbours: int, cooperative) -> list[np.ndarray]:
    """Each robot's neighbours as it perceives them: :func:`neighbours`' rule, from its own row of ``views``.

    ``views`` (N, N, 2): row i is where robot i perceives every robot, its own entry where it is. Its
    neighbours lie within ``reaction_radius``, nearest first (ties by index), at most ``max_neighbours``;
    a non-cooperative robot (``cooperative[i]`` False) takes none.
    """
    n = len(views)
    if max_neighbours == 0 or n == 0:
        return [np.zeros(0, int) for _ in range(n)]
    own = np.arange(n)
    d = norm(views - views[own, own][:, None, :])  # (n, n): row i as robot i sees the others
    d[own, own] = np.inf
    rows, cols = np.nonzero(d <= reaction_radius)  # row by row, each row's by index
    order = np.lexsort((d[rows, cols], rows))  # by row, then nearest first, ties by index (a stable sort)
    cols = cols[order]
    ends = np.cumsum(np.bincount(rows, minlength=n)).tolist()
    return [cols[a : min(b, a + max_neighbours)] if cooperative[i] else np.zeros(0, int)
            for i, (a, b) in enumerate(zip([0, *ends[:-1]], ends))]  # fmt: skip


__all__ = ["close_pairs", "neighbours", "pair_reach", "perceived_neighbours", "points_within"]
