"""Velocity-space geometry of a pair of robots (``formulations/model.md`` §2, §7).

The common velocity obstacle (CVO) of robots A and B is the open cone

    VO_AB = { v : v . e(phi) > |v| cos(alpha) },

with ``p = p_B - p_A``, ``phi = angle(p)`` and ``alpha = asin(min(1, R / |p|))``,
``R = R_A + R_B``. A collision is predicted when the relative velocity
``v = V_A - V_B`` lies in it. The admissible relative velocities are a union of
closed half-planes, the **pieces**, each written ``n . v <= b`` with ``|n| = 1``:

- ``"left"``:  ``n = e(phi + alpha - pi/2)``, ``b = 0`` (``u+ x v >= 0``, ``u+ = e(phi + alpha)``);
- ``"right"``: ``n = e(phi - alpha + pi/2)``, ``b = 0`` (``u- x v <= 0``, ``u- = e(phi - alpha)``);
- ``"front"``, with a finite horizon ``tau``: ``n = e(phi)``, ``b = (|p| - R) / tau``: no relative
  velocity in it closes the distance to ``R`` within ``tau`` (``formulations/horizon.md``);
- ``"apart"``, only when the robots already touch or overlap (``|p| <= R``): ``n = e(phi)``,
  ``b = -s``, relative velocities that separate them at least at the speed ``s``; it is then
  the only piece.

"right" means that each robot veers right and passes the other on its left. Every
piece is role-invariant: swapping A and B negates both ``n`` and ``v``.

Everything here works on one pair (floats, vectors of shape (2,)) and on arrays of
pairs (leading axes) alike; :class:`CVO` holds either.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..tolerances import TIE_TOL

#: The two legs of the cone, the sides of the paper's CVO. The first is not the default.
SIDES = ("left", "right")
#: Every piece of the CVO's complement, in the order in which ties are broken after the
#: preferred side: the preferred side, the other side, the front, then apart.
PIECES = ("left", "right", "front", "apart")
#: Default side when the two sides are equally good (keep-right rule).
DEFAULT_SIDE = "right"


def unit(theta, numpy: bool = False) -> np.ndarray:
    """``e(theta) = (cos theta, sin theta)``, vectorised: shape ``theta.shape + (2,)``.

    An array goes through NumPy's ``cos`` and ``sin``; a Python or NumPy float through :mod:`math`'s (the scalar
    hot path), or, with ``numpy``, through NumPy's as well. NumPy's may be vectorised code that differs from the
    C library's in the last bit on some CPUs: ``numpy=True`` keeps a plain-float twin of array code bit for bit
    that code (:func:`_one_pair`, the analytic backend's one encounter), and a result made with NumPy's as it was.
    """
    if isinstance(theta, (float, int)):  # the scalar hot path
        if numpy:
            return np.array((np.cos(theta), np.sin(theta)))
        return np.array((math.cos(theta), math.sin(theta)))
    theta = np.asarray(theta, dtype=float)
    return np.stack([np.cos(theta), np.sin(theta)], axis=-1)


def dot(a, b) -> np.ndarray:
    """Dot product over the last axis."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1]


def norm(v) -> np.ndarray:
    """Euclidean norm over the last axis."""
    v = np.asarray(v, dtype=float)
    return np.hypot(v[..., 0], v[..., 1])


def nan_to_zero(x) -> np.ndarray:
    """A copy of ``x`` with every NaN 0: ``np.nan_to_num`` for data that holds no infinity, at a fifth of its time."""
    out = np.array(x, dtype=float)
    out[np.isnan(out)] = 0.0
    return out


def cross(a, b) -> np.ndarray:
    """2-D cross product ``a x b = a_x b_y - a_y b_x`` over the last axis."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def wrap(angle):
    """Wrap angles to ``[-pi, pi)``."""
    if isinstance(angle, float):
        return (angle + math.pi) % (2.0 * math.pi) - math.pi
    return (np.asarray(angle, dtype=float) + np.pi) % (2.0 * np.pi) - np.pi


def heading(v) -> np.ndarray:
    """``angle(v)`` in ``[-pi, pi]`` (0 for the zero vector, whatever the signs of its zeros)."""
    v = np.asarray(v, dtype=float)
    zero = (v[..., 0] == 0.0) & (v[..., 1] == 0.0)
    return np.where(zero, 0.0, np.arctan2(v[..., 1], v[..., 0]))


def project_disk(v, radius, length=None) -> np.ndarray:
    """Euclidean projection of ``v`` onto ``{ |V| <= radius }``, vectorised over leading axes.

    ``v`` is scaled by ``radius / |v|`` where ``|v| > radius``, and kept as it is elsewhere. ``length``: ``|v|``
    when the caller has computed it already (its own way: ``math.hypot`` may differ from NumPy's in the last
    bit), else :func:`norm`'s.
    """
    v = np.asarray(v, dtype=float)
    if v.shape == (2,) and isinstance(radius, (float, int)):  # the scalar hot path
        x, y = float(v[0]), float(v[1])
        n = float(np.hypot(x, y)) if length is None else float(length)
        if n > radius and n > 0:
            k = radius / n
            return np.array((x * k, y * k))
        return v.copy()
    n = norm(v) if length is None else np.asarray(length, dtype=float)
    radius = np.asarray(radius, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        scale = np.where(n > radius, radius / np.where(n > 0, n, 1.0), 1.0)
    return v * scale[..., None]


@dataclass(frozen=True)
class CVO:
    """The pieces of the CVO's complement for one pair or for an array of pairs.

    Attributes
    ----------
    phi : float or ndarray
        ``angle(p_B - p_A)`` [rad]; 0 when the centres coincide.
    alpha : float or ndarray
        Half-angle ``asin(min(1, R / d))`` [rad]; ``pi/2`` on overlap.
    distance : float or ndarray
        Centre distance ``d`` [m].
    combined_radius : float or ndarray
        ``R = R_A + R_B`` [m].
    overlap : bool or ndarray
        ``d <= R``: the robots already touch or overlap; the only piece is ``"apart"``.
    horizon : float
        ``tau`` [s]; ``inf`` (the paper's cone) leaves out the front piece.
    normals, offsets, valid : dict
        Per piece: ``n`` (shape ``(..., 2)``), ``b`` and whether the piece exists.
    """

    phi: object
    alpha: object
    distance: object
    combined_radius: object
    overlap: object
    horizon: float
    normals: dict
    offsets: dict
    valid: dict

    @property
    def axis(self) -> np.ndarray:
        """``e(phi)``, the direction from A to B."""
        return self.normals["front"]

    @property
    def pieces(self) -> tuple[str, ...]:
        """The pieces that exist for this (single) pair, in :data:`PIECES` order."""
        return tuple(p for p in PIECES if bool(self.valid[p]))

    def edge_heading(self, side: str):
        """Heading of the cone's leg on ``side``: ``phi + alpha`` (left) or ``phi - alpha`` (right)."""
        return self.phi + self.alpha if side == "left" else self.phi - self.alpha

    def edge(self, side: str) -> np.ndarray:
        """Direction of the cone's leg on ``side``: ``u+`` (left) or ``u-`` (right)."""
        return unit(self.edge_heading(side))

    def normal(self, piece: str) -> np.ndarray:
        """Outward normal ``n`` of ``piece = { v : n . v <= b }``."""
        return self.normals[piece]

    def offset(self, piece: str):
        """Offset ``b`` of ``piece = { v : n . v <= b }``."""
        return self.offsets[piece]

    def values(self, v) -> dict:
        """Per piece, ``n . v - b`` (``inf`` where the piece does not exist): ``v`` is in it iff <= 0."""
        v = np.asarray(v, dtype=float)
        if v.shape == (2,) and isinstance(self.overlap, bool):  # one pair, one velocity: plain floats
            x, y = float(v[0]), float(v[1])
            out = {}
            for p in PIECES:
                if self.valid[p]:
                    n = self.normals[p]
                    out[p] = x * float(n[0]) + y * float(n[1]) - self.offsets[p]
                else:
                    out[p] = math.inf
            return out
        out = {}
        with np.errstate(invalid="ignore"):  # a non-finite velocity: nan or inf, judged infeasible by the callers
            for p in PIECES:
                val = dot(v, self.normals[p]) - self.offsets[p]
                out[p] = np.where(self.valid[p], val, np.inf)
        return out

    def _least(self, v):
        """The least of :meth:`values` over the pieces: a float for one velocity, else an array."""
        vals = self.values(v)
        if isinstance(vals["left"], float):
            return min(vals.values())
        return np.minimum.reduce([vals[p] for p in PIECES])

    def penetration(self, v):
        """Distance from ``v`` to the admissible set, the union of the pieces (0 outside the CVO)."""
        least = self._least(v)
        if isinstance(least, float):
            return max(0.0, least)
        out = np.maximum(0.0, least)
        return float(out) if out.ndim == 0 else out

    def contains(self, v):
        """Whether ``v`` lies in no piece: a collision is predicted."""
        least = self._least(v)
        if isinstance(least, float):
            return least > 0.0
        out = least > 0.0
        return bool(out) if out.ndim == 0 else out

    def holds(self, v, tol=0.0):
        """Whether ``v`` lies in a piece within ``tol`` (``n . v - b <= tol`` for some piece; ``tol`` may be per pair).

        ``holds(v)`` is the closure of ``not contains(v)``; the own optima's judge is
        :func:`cca_opt.pair.core.own_optima_safe`.
        """
        least = self._least(v)
        if isinstance(least, float):
            return least <= float(tol)
        out = least <= tol
        return bool(out) if out.ndim == 0 else out

    def piece_of(self, v, prefer: str = DEFAULT_SIDE, tol: float = 0.0) -> str | None:
        """The piece holding the (single) velocity ``v`` within ``tol``, in :func:`tie_order`; or None."""
        vals = self.values(v)
        for p in tie_order(prefer):
            if float(vals[p]) <= tol:
                return p
        return None


def nearest_on_segments(p, a, b) -> np.ndarray:
    """The point of each segment ``[a, b]`` nearest to ``p``, all broadcast over the leading axes.

    A segment of zero length is its end ``a``.
    """
    p, a, b = (np.asarray(x, dtype=float) for x in (p, a, b))
    d = b - a
    dd = dot(d, d)
    t = np.clip(dot(p - a, d) / np.where(dd > 0, dd, 1.0), 0.0, 1.0)
    return a + t[..., None] * d


def inside_convex(p, vertices) -> np.ndarray:
    """Whether each point of ``p`` (..., 2) lies in the closed convex polygon of counter-clockwise ``vertices``."""
    v = np.asarray(vertices, dtype=float)
    e = np.roll(v, -1, axis=0) - v
    return np.all(cross(e, np.asarray(p, dtype=float)[..., None, :] - v) >= 0, axis=-1)


def tie_order(prefer: str = DEFAULT_SIDE) -> tuple[str, ...]:
    """The pieces in the order ties are broken: ``prefer``, the other side, front, apart."""
    other = "left" if prefer == "right" else "right"
    return (prefer, other, "front", "apart")


def cone_pieces(phi, alpha, axis, gap, horizon: float = math.inf, separation=0.0, distance=None,
                combined_radius=None) -> CVO:  # fmt: skip
    """The pieces of a velocity obstacle given as a cone, for one or many.

    The cone has mid-heading ``phi`` and half-angle ``alpha`` (its legs at ``phi +/- alpha``);
    ``axis`` is the unit direction of the front and apart pieces and ``gap`` the distance
    left before contact along it (``d - R`` for a pair; to the nearest point of an
    obstacle inflated by the robot's radius). ``gap <= 0`` is an overlap: the only piece
    is then ``"apart"``, ``axis . v <= -separation``. One implementation for pairs
    (:func:`pair_geometry`) and obstacles (:mod:`cca_opt.fleet.obstacles`).
    """
    phi = np.asarray(phi, dtype=float)
    alpha = np.asarray(alpha, dtype=float)
    axis = np.asarray(axis, dtype=float)
    gap = np.asarray(gap, dtype=float)
    overlap = gap <= 0
    finite = math.isfinite(horizon)
    zeros = np.zeros_like(gap)
    normals = {
        "left": unit(phi + alpha - np.pi / 2),
        "right": unit(phi - alpha + np.pi / 2),
        "front": axis,
        "apart": axis,
    }
    offsets = {
        "left": zeros,
        "right": zeros,
        "front": gap / horizon if finite else np.full_like(gap, np.inf),
        "apart": -np.broadcast_to(np.asarray(separation, dtype=float), gap.shape),
    }
    not_overlap = ~overlap
    valid = {"left": not_overlap, "right": not_overlap, "front": not_overlap & finite, "apart": overlap}
    distance = gap if distance is None else np.asarray(distance, dtype=float)
    rr = zeros if combined_radius is None else np.asarray(combined_radius, dtype=float)
    if gap.ndim == 0:  # one: plain Python scalars where they are scalars
        return CVO(
            float(phi), float(alpha), float(distance), float(rr), bool(overlap), horizon,
            normals, {k: float(v) for k, v in offsets.items()}, {k: bool(v) for k, v in valid.items()},
        )  # fmt: skip
    return CVO(phi, alpha, distance, rr, overlap, horizon, normals, offsets, valid)


def pair_geometry(p, combined_radius, horizon: float = math.inf, separation=0.0) -> CVO:
    """The pieces of the CVO of relative position ``p = p_B - p_A`` (one pair or an array of pairs).

    Parameters
    ----------
    p : array_like, shape (..., 2)
        Position of B relative to A [m].
    combined_radius : float or array_like
        ``R = R_A + R_B`` [m].
    horizon : float
        ``tau`` [s], ``inf`` for the paper's cone.
    separation : float or array_like
        The separating speed ``s`` of the ``"apart"`` piece on overlap [m/s].
    """
    p = np.asarray(p, dtype=float)
    if p.shape == (2,) and isinstance(combined_radius, (float, int)) and isinstance(separation, (float, int)):
        return _one_pair(float(p[0]), float(p[1]), float(combined_radius), horizon, float(separation))
    d = norm(p)
    rr = np.asarray(combined_radius, dtype=float)
    pos = d > 0
    safe_d = np.where(pos, d, 1.0)
    alpha = np.where(pos, np.arcsin(np.minimum(1.0, rr / safe_d)), np.pi / 2)
    phi = np.where(pos, np.arctan2(p[..., 1], p[..., 0]), 0.0)
    return cone_pieces(phi, alpha, unit(phi), d - rr, horizon, separation, distance=d, combined_radius=rr)


def _one_pair(px: float, py: float, rr: float, horizon: float, separation: float) -> CVO:
    """:func:`pair_geometry` of one pair in plain floats: the hot path.

    The same formulas and NumPy's functions, so bit for bit the same.
    """
    d = float(np.hypot(px, py))
    if d > 0:
        alpha, phi = float(np.arcsin(min(1.0, rr / d))), float(np.arctan2(py, px))
    else:
        alpha, phi = math.pi / 2, 0.0
    gap = d - rr
    overlap = gap <= 0
    finite = math.isfinite(horizon)
    axis = unit(phi, numpy=True)
    left, right = phi + alpha - math.pi / 2, phi - alpha + math.pi / 2
    normals = {"left": unit(left, numpy=True), "right": unit(right, numpy=True), "front": axis, "apart": axis}
    offsets = {"left": 0.0, "right": 0.0, "front": gap / horizon if finite else math.inf, "apart": -separation}
    valid = {"left": not overlap, "right": not overlap, "front": (not overlap) and finite, "apart": overlap}
    return CVO(phi, alpha, d, rr, overlap, horizon, normals, offsets, valid)


#: Default separating speed of the ``"apart"`` piece, as a fraction of ``Vmax_A + Vmax_B``.
SEPARATION = 0.1


def cvo(encounter, horizon: float = math.inf, separation: float = SEPARATION) -> CVO:
    """The pieces of the CVO of ``encounter``.

    ``separation`` is the ``"apart"`` piece's separating speed as a fraction of
    ``Vmax_A + Vmax_B`` (used only when the robots touch or overlap).
    """
    speed = separation * (encounter.v_max_a + encounter.v_max_b)
    return pair_geometry(encounter.p_b - encounter.p_a, encounter.combined_radius, horizon, speed)


def min_distance(p_a, p_b, v_a, v_b, dt):
    """Minimum centre distance of two robots moving linearly over ``[0, dt]``.

    Robot i is at ``p_i + V_i t``. Vectorised over leading axes.
    """
    p = np.asarray(p_b, dtype=float) - np.asarray(p_a, dtype=float)
    w = np.asarray(v_b, dtype=float) - np.asarray(v_a, dtype=float)
    ww = np.sum(w * w, axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(ww > 0, -np.sum(p * w, axis=-1) / np.where(ww > 0, ww, 1.0), 0.0)
    t = np.clip(t, 0.0, dt)
    q = p + w * np.asarray(t)[..., None]
    return np.hypot(q[..., 0], q[..., 1])


def choose_piece(values: dict, tie_break: str = DEFAULT_SIDE, tie_tol: float = TIE_TOL) -> str:
    """The piece with the lowest value; of those within ``tie_tol`` of it, the first in :func:`tie_order`.

    ``values`` maps piece names to the optimal value of that piece's program (``inf``
    or a missing key: the piece does not exist or has no feasible point). Within ``tie_tol``
    means ``value - least <= tie_tol max(1, max |value|)`` over the finite values. If every
    value is infinite, ``tie_break``. The rule is compiled once
    (:func:`cca_opt.pair._dual_kernel.tie_picks`) and shared by every backend and the pair core.
    """
    from ._dual_kernel import tie_pick

    order = [p for p in tie_order(tie_break) if p in values]
    k = tie_pick(np.array([float(values[p]) for p in order]), float(tie_tol)) if order else -1
    return order[k] if k >= 0 else tie_break


def choose_pieces(values: dict, tie_break: str = DEFAULT_SIDE, tie_tol: float = TIE_TOL) -> np.ndarray:
    """:func:`choose_piece` for arrays of values: an array of piece names."""
    from ._dual_kernel import tie_picks

    order = [p for p in tie_order(tie_break) if p in values]
    if not order:
        return np.full(1, tie_break, dtype=object)
    vals = np.stack([np.asarray(values[p], dtype=float).reshape(-1) for p in order], axis=1)
    first = tie_picks(np.ascontiguousarray(vals), np.arange(len(order)), float(tie_tol))
    names = np.array(order + [tie_break], dtype=object)
    return names[first].reshape(np.shape(values[order[0]]))
