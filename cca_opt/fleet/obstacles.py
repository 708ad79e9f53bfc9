"""Velocity obstacles of static obstacles, as the same pieces as a pair's (``formulations/obstacles.md``).

A robot at ``p`` with radius ``R`` hits a static obstacle iff the ray ``p + V t``
meets the obstacle inflated by ``R``. For a disc of radius ``r`` at ``o`` that is the
pair cone with combined radius ``R + r`` (:func:`~cca_opt.pair.geometry.pair_geometry` of
``o - p``). For a convex polygon the inflated polygon is the convex hull of discs of
radius ``R`` at its vertices, so its cone is the smallest one holding every vertex
disc's cone: the legs are the outermost tangents. The front piece comes from the
nearest point ``q`` of the polygon: the polygon lies in ``u . (x - p) >= |q - p|``,
``u = (q - p) / |q - p|``, so ``u . V <= (|q - p| - R) / tau`` keeps the robot off it for
``tau``. Everything here is vectorised over robots.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import _validate
from ..exceptions import ProblemError
from ..pair.geometry import (
    CVO,
    cone_pieces,
    dot,
    inside_convex,
    nearest_on_segments,
    norm,
    pair_geometry,
    project_disk,
    unit,
    wrap,
)


@dataclass(frozen=True)
class Obstacle:
    """A static obstacle: a disc or a convex polygon (``formulations/obstacles.md``).

    Build with :meth:`disc` or :meth:`polygon`; its velocity is zero.
    """

    kind: str
    centre: np.ndarray
    radius: float = 0.0
    vertices: np.ndarray | None = None

    @classmethod
    def disc(cls, centre, radius: float) -> Obstacle:
        """A disc of ``radius`` > 0 [m] at ``centre``."""
        c = _validate.vector2("centre", centre)
        return cls("disc", c, _validate.real("radius", radius, low=0.0))

    @classmethod
    def polygon(cls, vertices) -> Obstacle:
        """A convex polygon from its vertices in order (either orientation, at least 3, none repeated)."""
        v = _validate.points("vertices", vertices)
        if len(v) < 3:
            raise ProblemError(f"vertices must hold at least 3 points, got {len(v)}")
        edges = np.roll(v, -1, axis=0) - v
        turn = edges[:, 0] * np.roll(edges, -1, axis=0)[:, 1] - edges[:, 1] * np.roll(edges, -1, axis=0)[:, 0]
        if np.any(norm(edges) == 0):
            raise ProblemError("vertices must not repeat a point")
        # strictly convex and simple: every turn the same way, and the turns add up to one full turn
        # (a pentagram turns the same way at every vertex, but twice round)
        angles = np.arctan2(turn, dot(edges, np.roll(edges, -1, axis=0)))
        if not (np.all(turn > 0) or np.all(turn < 0)) or abs(abs(angles.sum()) - 2 * np.pi) > 1e-6:
            raise ProblemError("vertices must be a strictly convex polygon, in order (every turn the same way, "
                               "once round: not self-intersecting)")  # fmt: skip
        if turn[0] < 0:
            v = v[::-1].copy()  # counter-clockwise
        v.setflags(write=False)
        return cls("polygon", v.mean(axis=0), 0.0, v)

    def outline(self, k: int = 16, outside: bool = False) -> np.ndarray:
        """The boundary as points: a polygon's vertices; a disc's ``k``-gon, on its circle, or ``outside`` it.

        ``outside``: the ``k``-gon whose edges touch the circle, so that it holds the disc (a map that takes
        polygons only, as RVO2's, keeps a robot off the disc with it).
        """
        if self.kind != "disc":
            return np.asarray(self.vertices, dtype=float)
        r = self.radius / np.cos(np.pi / k) if outside else self.radius
        return self.centre + r * unit(2 * np.pi * np.arange(k) / k)

    def nearest_point(self, p) -> np.ndarray:
        """The obstacle's point nearest to ``p`` (shape (2,)); ``p`` itself if inside."""
        p = np.asarray(p, dtype=float)
        if self.kind == "disc":
            return self.centre + project_disk(p - self.centre, self.radius)
        v = self.vertices
        if self.contains(p):
            return p.copy()
        q = nearest_on_segments(p, v, np.roll(v, -1, axis=0))
        return q[np.argmin(norm(q - p))]

    def contains(self, p) -> bool:
        """Whether ``p`` lies in the closed obstacle."""
        p = np.asarray(p, dtype=float)
        if self.kind == "disc":
            return bool(norm(p - self.centre) <= self.radius)
        return bool(inside_convex(p, self.vertices))

    def path_distance(self, start, end) -> np.ndarray:
        """The least distance from each segment ``[start, end]`` (arrays (M, 2)) to the obstacle; 0 where it enters.

        Exact: a disc's is the segment's least distance to the centre less the radius; a polygon's
        the least over its edges of the segment-to-edge distance, 0 where the segment crosses an
        edge or starts inside.
        """
        a = np.atleast_2d(np.asarray(start, dtype=float))
        b = np.atleast_2d(np.asarray(end, dtype=float))
        if self.kind == "disc":
            return np.maximum(_point_segment(self.centre[None, :], a, b) - self.radius, 0.0)
        v = self.vertices
        out = np.full(len(a), np.inf)
        for k in range(len(v)):
            out = np.minimum(out, segment_distance(a, b, v[k], v[(k + 1) % len(v)]))
        return np.where(inside_convex(a, v), 0.0, out)

    def to_dict(self) -> dict:
        """Plain-Python view."""
        if self.kind == "disc":
            return {"kind": "disc", "centre": self.centre.tolist(), "radius": self.radius}
        return {"kind": "polygon", "vertices": self.vertices.tolist()}

    @classmethod
    def from_dict(cls, data: dict) -> Obstacle:
        """The inverse of :meth:`to_dict`."""
        if not isinstance(data, dict) or data.get("kind") not in ("disc", "polygon"):
            raise ProblemError(f"an obstacle must be a dict with kind 'disc' or 'polygon', got {data!r}")
        if data["kind"] == "disc":
            return cls.disc(data.get("centre"), data.get("radius"))
        return cls.polygon(data.get("vertices"))


def _point_segment(p, a, b):
    """The distance from points ``p`` to the segments ``[a, b]`` (broadcast over leading axes)."""
    return norm(nearest_on_segments(p, a, b) - p)


def segment_distance(a, b, p0, p1):
    """The least distance between the segments ``[a, b]`` (arrays) and ``[p0, p1]`` (one); 0 where they cross."""
    p0, p1 = np.broadcast_to(p0, a.shape), np.broadcast_to(p1, a.shape)
    da, dp = b - a, p1 - p0
    den = da[..., 0] * dp[..., 1] - da[..., 1] * dp[..., 0]
    w = p0 - a
    with np.errstate(divide="ignore", invalid="ignore"):
        s = (w[..., 0] * dp[..., 1] - w[..., 1] * dp[..., 0]) / den
        u = (w[..., 0] * da[..., 1] - w[..., 1] * da[..., 0]) / den
    cross = (np.abs(den) > 1e-15) & (s >= 0) & (s <= 1) & (u >= 0) & (u <= 1)
    dist = np.minimum(np.minimum(_point_segment(a, p0, p1), _point_segment(b, p0, p1)),
                      np.minimum(_point_segment(p0, a, b), _point_segment(p1, a, b)))  # fmt: skip
    return np.where(cross, 0.0, dist)


def check_obstacles(obstacles) -> tuple[Obstacle, ...]:
    """``obstacles`` as a tuple of :class:`Obstacle`, or :class:`ProblemError` naming the bad one."""
    if obstacles is None:
        return ()
    if isinstance(obstacles, Obstacle):
        return (obstacles,)
    if isinstance(obstacles, (str, bytes, dict)) or not hasattr(obstacles, "__iter__"):
        raise ProblemError(f"obstacles must be a sequence of cca_opt.Obstacle (Obstacle.disc or .polygon), got "
                           f"{obstacles!r}")  # fmt: skip
    out = []
    for k, o in enumerate(obstacles):
        if not isinstance(o, Obstacle):
            raise ProblemError(f"obstacles[{k}] must be a cca_opt.Obstacle (Obstacle.disc or .polygon), got {o!r}")
        out.append(o)
    return tuple(out)


def _nearest_on_polygon(p: np.ndarray, vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For each point of ``p`` (M, 2): the nearest point of the polygon's boundary and whether ``p`` is inside."""
    q = nearest_on_segments(p[:, None, :], vertices[None, :, :], np.roll(vertices, -1, axis=0)[None, :, :])  # (M, V, 2)
    k = np.argmin(norm(q - p[:, None, :]), axis=1)
    return q[np.arange(len(p)), k], inside_convex(p, vertices)


def obstacle_geometry(obstacle: Obstacle, positions, radii, horizon: float = math.inf, separation=0.0) -> CVO:
    """The pieces of ``obstacle``'s velocity obstacle for robots at ``positions`` (M, 2) with ``radii`` (M,).

    The relative velocity is the robot's own (the obstacle is static). ``separation``:
    the ``"apart"`` piece's separating speed per robot, for a robot already touching.
    """
    p = np.atleast_2d(np.asarray(positions, dtype=float))
    r = np.broadcast_to(np.asarray(radii, dtype=float), (len(p),))
    if obstacle.kind == "disc":
        return pair_geometry(obstacle.centre[None, :] - p, r + obstacle.radius, horizon, separation)
    v = obstacle.vertices
    q, inside = _nearest_on_polygon(p, v)
    to_q = q - p
    dq = norm(to_q)
    away = np.where(inside[:, None], obstacle.centre[None, :] - p, to_q)  # inside: toward the centroid
    na = norm(away)
    axis = np.where(na[:, None] > 0, away / np.where(na > 0, na, 1.0)[:, None], np.array([1.0, 0.0]))
    gap = np.where(inside, -dq - r, dq - r)
    theta0 = np.arctan2(axis[:, 1], axis[:, 0])
    to_v = v[None, :, :] - p[:, None, :]  # (M, V, 2)
    dv = norm(to_v)
    half = np.arcsin(np.minimum(1.0, r[:, None] / np.where(dv > 0, dv, 1.0)))
    off = wrap(np.arctan2(to_v[..., 1], to_v[..., 0]) - theta0[:, None])
    left = theta0 + np.max(off + half, axis=1)
    right = theta0 + np.min(off - half, axis=1)
    phi, alpha = 0.5 * (left + right), 0.5 * (left - right)
    return cone_pieces(phi, alpha, axis, gap, horizon, separation, distance=dq, combined_radius=r)
