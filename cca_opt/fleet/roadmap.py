"""Goal guidance around static obstacles: the shortest path on a visibility graph (``formulations/roadmap.md``).

A robot's preferred velocity points at its goal; with obstacles in the way that pushes it into
a wall. As RVO2's roadmap example does, each robot instead heads for the next point of its
shortest path to the goal among the obstacles inflated by its radius: the path runs through
the corners of the inflated obstacles (a disc: points on a circle around it), between any two
that see each other. The distances from every corner to every goal are computed once
(Dijkstra on the visibility graph, ``scipy.sparse.csgraph``); at each step a robot takes, among the corners it sees and
its goal if it sees it, the one that minimises the distance to it plus the distance from it
to the goal.

Vectorised over robots and corners. Tests: ``tests/test_roadmap.py``.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from ..pair.geometry import inside_convex, nearest_on_segments, norm, unit
from .obstacles import check_obstacles, segment_distance

#: A disc obstacle's corners: this many points on a circle around it.
DISC_CORNERS = 8
#: Corners stand this fraction of the radius beyond the inflated obstacle, so that a robot at one sees its neighbours.
CLEARANCE = 0.2


def _corners(obstacle, offset: float) -> np.ndarray:
    """Points around ``obstacle`` at least ``offset`` from it: its inflated corners (a disc: a circle of points)."""
    if obstacle.kind == "disc":
        k = DISC_CORNERS
        ang = 2 * np.pi * (np.arange(k) + 0.5) / k
        r = (obstacle.radius + offset) / np.cos(np.pi / k)  # the polygon's edges clear the inflated disc
        return obstacle.centre + r * unit(ang)
    v = obstacle.vertices  # counter-clockwise
    e_in = v - np.roll(v, 1, axis=0)
    e_out = np.roll(v, -1, axis=0) - v
    n_in = np.stack([e_in[:, 1], -e_in[:, 0]], axis=1) / norm(e_in)[:, None]  # outward normals
    n_out = np.stack([e_out[:, 1], -e_out[:, 0]], axis=1) / norm(e_out)[:, None]
    bis = n_in + n_out
    bis /= norm(bis)[:, None]
    cos_half = np.sum(bis * n_out, axis=1)
    return v + (offset / cos_half)[:, None] * bis


def _blocked(a, b, obstacles, radius) -> np.ndarray:
    """Whether each segment ``[a, b]`` (..., 2) passes within ``radius`` of an obstacle (touching counts)."""
    a, b = np.broadcast_arrays(np.asarray(a, float), np.asarray(b, float))
    out = np.zeros(a.shape[:-1], dtype=bool)
    for o in obstacles:
        if o.kind == "disc":
            out |= norm(nearest_on_segments(o.centre, a, b) - o.centre) < o.radius + radius
            continue
        v = o.vertices
        for k in range(len(v)):  # the segment's distance to each edge, and whether it crosses the polygon
            p0, p1 = v[k], v[(k + 1) % len(v)]
            out |= segment_distance(a, b, p0, p1) < radius
        out |= inside_convex(a, v)
    return out


class Roadmap:
    """Shortest paths round static obstacles for robots of one radius, toward a set of goals.

    Parameters
    ----------
    obstacles : sequence of Obstacle
    radius : float
        The robots' radius [m] (the obstacles are inflated by it).
    goals : array_like, shape (G, 2)
        The goals the robots head for.
    """

    def __init__(self, obstacles, radius: float, goals):
        self.obstacles = check_obstacles(obstacles)
        self.radius = float(radius)
        self.goals = np.unique(np.asarray(goals, dtype=float).reshape(-1, 2), axis=0)
        off = self.radius * (1 + CLEARANCE)
        nodes = [_corners(o, off) for o in self.obstacles]
        self.nodes = np.concatenate(nodes) if nodes else np.zeros((0, 2))
        # keep the corners that no other obstacle covers
        if len(self.nodes):
            free = ~_blocked(self.nodes, self.nodes, self.obstacles, self.radius)
            self.nodes = self.nodes[free]
        pts = np.concatenate([self.nodes, self.goals])
        m = len(pts)
        sees = ~_blocked(pts[:, None, :], pts[None, :, :], self.obstacles, self.radius)
        length = norm(pts[:, None, :] - pts[None, :, :])
        # corner -> goal distance: from each goal along visible edges through corners only (a goal's edges lead
        # out of it and none into it, so that no path passes through another goal)
        c = len(self.nodes)
        edge = sees & (np.arange(m)[:, None] != np.arange(m)[None, :])
        edge[:, c:] = False
        rows, cols = np.nonzero(edge)
        graph = csr_matrix((length[rows, cols], (rows, cols)), shape=(m, m))
        self.to_goal = dijkstra(graph, directed=True, indices=np.arange(c, m))[:, :c] if m > c else \
            np.full((0, c), np.inf)  # fmt: skip

    def waypoints(self, positions, goals) -> np.ndarray:
        """Each robot's next point on its path to its goal (the goal itself if it sees it or sees no corner)."""
        p = np.asarray(positions, dtype=float)
        goal = np.asarray(goals, dtype=float)
        out = goal.copy()
        if not len(self.nodes) or not len(p):
            return out
        g_idx = np.array([int(np.argmin(norm(self.goals - q))) for q in goal])
        direct = ~_blocked(p, goal, self.obstacles, self.radius)
        sees = ~_blocked(p[:, None, :], self.nodes[None, :, :], self.obstacles, self.radius)
        total = np.where(sees, norm(p[:, None, :] - self.nodes[None, :, :]) + self.to_goal[g_idx], np.inf)
        best = np.argmin(total, axis=1)
        ok = np.isfinite(total[np.arange(len(p)), best]) & ~direct
        out[ok] = self.nodes[best[ok]]
        return out
