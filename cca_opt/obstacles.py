"""Velocity obstacles of static obstacles, as the same pieces as a pair's (``formulations/obstacles.md``).

A robot at ``p`` with radius ``R`` hits a static obstacle iff the ray ``p + V t``
meets the obstacle inflated by ``R``. For a disc of radius ``r`` at ``o`` that is the
pair cone with combined radius ``R + r`` (:func:`~cca_opt.geometry.pair_geometry` of
``o - p``). For a convex polygon the inflated polygon is the convex hull of discs of
radius ``R`` at its vertices, so its cone is the smallest one holding every vertex
disc's cone: the legs are the outermost tangents. The front piece comes from the
nearest point ``q`` of the polygon: the polygon lies in ``u . (x - p) >= |q - p|``,
``u = (q - p) / |q - p|``, so ``u . V <= (|q - p| - R) / tau`` keeps the robot off it for
``tau``. Everything here is vectorised over robots.
"""

from __future__ import annotations

import math

import numpy as np

from .fleet import Obstacle
from .geometry import CVO, cone_pieces, dot, norm, pair_geometry, wrap


def _nearest_on_polygon(p: np.ndarray, vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For each point of ``p`` (M, 2): the nearest point of the polygon's boundary and whether ``p`` is inside."""
    a = vertices[None, :, :]
    ab = np.roll(vertices, -1, axis=0)[None, :, :] - a
    ap = p[:, None, :] - a
    t = np.clip(dot(ap, ab) / dot(ab, ab), 0.0, 1.0)
    q = a + t[..., None] * ab  # (M, V, 2)
    k = np.argmin(norm(q - p[:, None, :]), axis=1)
    nearest = q[np.arange(len(p)), k]
    inside = np.all(ab[..., 0] * ap[..., 1] - ab[..., 1] * ap[..., 0] >= 0, axis=1)  # counter-clockwise
    return nearest, inside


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
