"""Velocity-space geometry of an encounter (model §2).

The common velocity obstacle (CVO) of robots A and B is the open cone

    VO_AB = { v : v . e(phi) > |v| cos(alpha) },

with ``p = p_B - p_A``, ``phi = angle(p)`` and ``alpha = asin(min(1, (R_A + R_B)/|p|))``.
A collision is predicted when the relative velocity ``v = V_A - V_B`` lies in it.
Its complement is the union of two closed half-planes through the origin, each
written here as ``n_side . v <= 0``:

- ``"left"``:  ``H_left  = { v : u+ x v >= 0 }``, ``u+ = e(phi + alpha)``,
  ``n_left = e(phi + alpha - pi/2)``;
- ``"right"``: ``H_right = { v : u- x v <= 0 }``, ``u- = e(phi - alpha)``,
  ``n_right = e(phi - alpha + pi/2)``.

"right" means that each robot veers right and passes the other on its left. The
side is role-invariant: the swapped encounter maps ``H_left`` to ``H_left``.
All functions accept arrays of velocities with a trailing axis of length 2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .encounter import Encounter

#: The two half-planes of the CVO's complement. The first is not the default.
SIDES = ("left", "right")
#: Default side when the two sides are equally good (keep-right rule).
DEFAULT_SIDE = "right"


def unit(theta) -> np.ndarray:
    """``e(theta) = (cos theta, sin theta)``, vectorised: shape ``theta.shape + (2,)``."""
    if isinstance(theta, (float, int, np.floating)):  # the scalar hot path
        return np.array((math.cos(theta), math.sin(theta)))
    theta = np.asarray(theta, dtype=float)
    return np.stack([np.cos(theta), np.sin(theta)], axis=-1)


def cross(a, b) -> np.ndarray:
    """2-D cross product ``a x b = a_x b_y - a_y b_x`` over the last axis."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def wrap(angle):
    """Wrap angles to ``[-pi, pi)``."""
    return (np.asarray(angle, dtype=float) + np.pi) % (2.0 * np.pi) - np.pi


def heading(v) -> np.ndarray:
    """``angle(v)`` in ``[-pi, pi]`` (0 for the zero vector, whatever the signs of its zeros)."""
    v = np.asarray(v, dtype=float)
    zero = (v[..., 0] == 0.0) & (v[..., 1] == 0.0)
    return np.where(zero, 0.0, np.arctan2(v[..., 1], v[..., 0]))


def other_side(side: str) -> str:
    """The side that is not ``side``."""
    return "left" if side == "right" else "right"


@dataclass(frozen=True)
class CVO:
    """The common velocity obstacle of an encounter.

    Attributes
    ----------
    phi : float
        ``angle(p_B - p_A)`` [rad]; 0 when the centres coincide.
    alpha : float
        Half-angle ``asin(min(1, (R_A + R_B)/d))`` [rad]; ``pi/2`` on overlap.
    distance : float
        Centre distance ``d`` [m].
    overlap : bool
        ``d <= R_A + R_B``: the robots already touch or overlap. The cone is then
        the open half-plane ``v . e(phi) > 0`` and both sides of its complement are
        the single half-plane ``v . e(phi) <= 0`` (move apart).
    """

    phi: float
    alpha: float
    distance: float
    overlap: bool

    @cached_property
    def axis(self) -> np.ndarray:
        """``e(phi)``, the direction from A to B."""
        return unit(self.phi)

    @cached_property
    def _normals(self) -> dict[str, np.ndarray]:
        return {
            "left": unit(self.phi + self.alpha - np.pi / 2),
            "right": unit(self.phi - self.alpha + np.pi / 2),
        }

    def edge(self, side: str) -> np.ndarray:
        """Edge direction of the cone on ``side``: ``u+`` (left) or ``u-`` (right)."""
        return unit(self.edge_heading(side))

    def edge_heading(self, side: str) -> float:
        """Heading of the edge on ``side``: ``phi + alpha`` (left) or ``phi - alpha`` (right)."""
        return self.phi + self.alpha if side == "left" else self.phi - self.alpha

    def normal(self, side: str) -> np.ndarray:
        """Outward normal ``n`` of the half-plane ``H_side = { v : n . v <= 0 }``."""
        return self._normals[side]

    def side_values(self, v) -> tuple[np.ndarray, np.ndarray]:
        """``(n_left . v, n_right . v)``: v is in ``H_side`` iff its value is <= 0."""
        nl, nr = self._normals["left"], self._normals["right"]
        if isinstance(v, np.ndarray) and v.shape == (2,):  # scalar hot path
            x, y = float(v[0]), float(v[1])
            return x * float(nl[0]) + y * float(nl[1]), x * float(nr[0]) + y * float(nr[1])
        v = np.asarray(v, dtype=float)
        return v @ self.normal("left"), v @ self.normal("right")

    def in_half_plane(self, v, side: str, tol: float = 0.0) -> np.ndarray:
        """Whether ``v`` lies in the closed half-plane ``H_side`` (within ``tol``)."""
        return np.asarray(v, dtype=float) @ self.normal(side) <= tol

    def penetration(self, v) -> np.ndarray:
        """Euclidean distance from ``v`` to the CVO's complement (0 outside the CVO) [m/s]."""
        left, right = self.side_values(v)
        if isinstance(left, float):
            return max(0.0, min(left, right))
        return np.maximum(0.0, np.minimum(left, right))

    def contains(self, v) -> np.ndarray:
        """Whether ``v`` lies in the open cone (a collision is predicted)."""
        left, right = self.side_values(v)
        if isinstance(left, float):
            return min(left, right) > 0.0
        return np.minimum(left, right) > 0.0

    def side_of(self, v, prefer: str = DEFAULT_SIDE, tol: float = 0.0) -> str | None:
        """The side whose half-plane holds ``v`` (``prefer`` if both), or None."""
        left, right = self.side_values(v)
        in_left, in_right = left <= tol, right <= tol
        if in_left and in_right:
            return prefer
        if in_left:
            return "left"
        if in_right:
            return "right"
        return None


def cvo(encounter: Encounter) -> CVO:
    """The common velocity obstacle ``VO_AB`` of ``encounter`` (model §2), computed once per encounter."""
    cached = encounter.__dict__.get("_cvo")
    if cached is not None:
        return cached
    px, py = float(encounter.p_b[0] - encounter.p_a[0]), float(encounter.p_b[1] - encounter.p_a[1])
    d = math.hypot(px, py)
    rr = encounter.combined_radius
    alpha = math.asin(min(1.0, rr / d)) if d > 0 else math.pi / 2
    phi = math.atan2(py, px) if d > 0 else 0.0
    out = CVO(phi=phi, alpha=alpha, distance=d, overlap=d <= rr)
    object.__setattr__(encounter, "_cvo", out)  # the encounter is immutable, and so is its CVO
    return out


@dataclass(frozen=True)
class Disk:
    """A reachable-velocity set ``{ V : |V| <= radius }`` (model §2)."""

    radius: float

    def contains(self, v, tol: float = 0.0) -> np.ndarray:
        """Whether ``|v| <= radius + tol``."""
        v = np.asarray(v, dtype=float)
        return np.hypot(v[..., 0], v[..., 1]) <= self.radius + tol

    def excess(self, v) -> np.ndarray:
        """``max(0, |v| - radius)``: how far ``v`` lies outside [m/s]."""
        if isinstance(v, np.ndarray) and v.shape == (2,):
            return max(0.0, math.hypot(v[0], v[1]) - self.radius)
        v = np.asarray(v, dtype=float)
        return np.maximum(0.0, np.hypot(v[..., 0], v[..., 1]) - self.radius)

    def project(self, v) -> np.ndarray:
        """Euclidean projection of ``v`` onto the disk."""
        return project_disk(v, self.radius)


def project_disk(v, radius) -> np.ndarray:
    """Vectorised Euclidean projection of ``v`` onto ``{ |V| <= radius }``."""
    if isinstance(v, np.ndarray) and v.shape == (2,) and isinstance(radius, float):  # scalar hot path
        n = math.hypot(v[0], v[1])
        return v * (radius / n) if n > radius else v.astype(float, copy=True)
    v = np.asarray(v, dtype=float)
    n = np.hypot(v[..., 0], v[..., 1])
    with np.errstate(over="ignore", divide="ignore"):
        scale = np.where(n > radius, np.asarray(radius, dtype=float) / np.where(n > 0, n, 1.0), 1.0)
    return v * scale[..., None]


def reachable_velocity(encounter: Encounter, robot: str) -> Disk:
    """``RV_i = { V : |V| <= Vmax_i }`` for ``robot`` in ``("a", "b")``."""
    return Disk(encounter.v_max_a if robot == "a" else encounter.v_max_b)


def relative_reachable_velocity(encounter: Encounter) -> Disk:
    """``RV_AB = RV_A (+) RV_B = { v : |v| <= Vmax_A + Vmax_B }`` (Minkowski sum)."""
    return Disk(encounter.v_max_a + encounter.v_max_b)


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


#: Default tolerance under which the two sides' values count as equal (relative to
#: ``max(1, |value|)``); above the accuracy of every backend, so that both robots,
#: each solving with itself as A, take the same side of a tie.
TIE_TOL = 1e-7


def choose_side(values: dict[str, float], tie_break: str = DEFAULT_SIDE, tie_tol: float = TIE_TOL) -> str:
    """Pick the side with the lower value; ``tie_break`` when they agree within ``tie_tol``.

    ``values`` maps ``"left"`` and ``"right"`` to the optimal value of that side's
    program (``inf`` if it has no feasible point).
    """
    left, right = float(values["left"]), float(values["right"])
    if np.isinf(left) and np.isinf(right):
        return tie_break
    scale = max(1.0, abs(left) if np.isfinite(left) else 0.0, abs(right) if np.isfinite(right) else 0.0)
    if abs(left - right) <= tie_tol * scale:
        return tie_break
    return "left" if left < right else "right"
