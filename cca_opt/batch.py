"""Many encounters at once, for :func:`cca_opt.solve_many`.

The encounter data as arrays, and the geometry and evaluation of model §2-§3
vectorised over encounters.

Each function here is the array form of one in :mod:`cca_opt.geometry` or
:mod:`cca_opt.evaluation`; ``tests/test_batch.py`` checks them against those.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .geometry import SIDES, project_disk, wrap

_COLUMNS = (
    "p_a", "p_b", "v_a", "v_b", "r_a", "r_b", "radius_a", "radius_b", "v_max_a", "v_max_b", "w_v", "w_e",
)  # fmt: skip
_SLICES = {"p_a": slice(0, 2), "p_b": slice(2, 4), "v_a": slice(4, 6), "v_b": slice(6, 8)}


@dataclass(frozen=True)
class EncounterBatch:
    """N encounters as arrays: vectors of shape (N, 2), scalars of shape (N,)."""

    data: np.ndarray  # (N, 18): the fields in Encounter order

    @classmethod
    def of(cls, encounters) -> EncounterBatch:
        """Pack validated :class:`~cca_opt.Encounter` objects."""
        if not encounters:
            return cls(np.zeros((0, 18)))
        return cls(np.array([e._key for e in encounters], dtype=float))

    def __len__(self) -> int:
        return len(self.data)

    def __getattr__(self, name):
        if name in _SLICES:
            return self.data[:, _SLICES[name]]
        if name in _COLUMNS:
            return self.data[:, 8 + _COLUMNS.index(name) - 4]
        raise AttributeError(name)

    def take(self, index) -> EncounterBatch:
        """The encounters at ``index``."""
        return EncounterBatch(self.data[index])


def unit(theta) -> np.ndarray:
    """``e(theta)`` for an array of angles: shape ``theta.shape + (2,)``."""
    theta = np.asarray(theta, dtype=float)
    return np.stack([np.cos(theta), np.sin(theta)], axis=-1)


def dot(a, b) -> np.ndarray:
    """Row-wise dot product over the last axis."""
    return np.einsum("...k,...k->...", a, b)


@dataclass(frozen=True)
class CVOs:
    """The CVOs of N encounters (see :class:`cca_opt.geometry.CVO`)."""

    phi: np.ndarray
    alpha: np.ndarray
    distance: np.ndarray
    overlap: np.ndarray
    normals: dict  # side -> (N, 2)

    def edge_heading(self, side: str) -> np.ndarray:
        """Heading of each CVO's edge on ``side``."""
        return self.phi + self.alpha if side == "left" else self.phi - self.alpha

    def penetration(self, v) -> np.ndarray:
        """Distance of each relative velocity to its CVO's complement."""
        return np.maximum(0.0, np.minimum(dot(v, self.normals["left"]), dot(v, self.normals["right"])))

    def contains(self, v) -> np.ndarray:
        """Whether each relative velocity lies in its open CVO."""
        return np.minimum(dot(v, self.normals["left"]), dot(v, self.normals["right"])) > 0.0


def cvos(E: EncounterBatch) -> CVOs:
    """The CVO of every encounter."""
    p = E.p_b - E.p_a
    d = np.hypot(p[:, 0], p[:, 1])
    rr = E.radius_a + E.radius_b
    pos = d > 0
    alpha = np.where(pos, np.arcsin(np.minimum(1.0, rr / np.where(pos, d, 1.0))), np.pi / 2)
    phi = np.where(pos, np.arctan2(p[:, 1], p[:, 0]), 0.0)
    normals = {"left": unit(phi + alpha - np.pi / 2), "right": unit(phi - alpha + np.pi / 2)}
    return CVOs(phi, alpha, d, d <= rr, normals)


def robot_cost(E: EncounterBatch, robot: str, v) -> np.ndarray:
    """``J_i`` of each encounter's robot at ``v`` of shape (N, 2) or (N, M, 2)."""
    r, v_prev, v_max = (E.r_a, E.v_a, E.v_max_a) if robot == "a" else (E.r_b, E.v_b, E.v_max_b)
    v = np.asarray(v, dtype=float)
    extra = (None,) * (v.ndim - 2)
    e = unit(r)[(slice(None), *extra)]
    dv = v - v_prev[(slice(None), *extra)]
    vm = v_max[(slice(None), *extra)]
    nav = -dot(v, e) / vm
    return E.w_v[(slice(None), *extra)] * nav + E.w_e[(slice(None), *extra)] * dot(dv, dv) / (vm * vm)


def cost(E: EncounterBatch, v_a, v_b) -> np.ndarray:
    """FCCA cost ``J_A + J_B`` of each encounter."""
    return robot_cost(E, "a", v_a) + robot_cost(E, "b", v_b)


def own_optima(E: EncounterBatch) -> tuple[np.ndarray, np.ndarray]:
    """``(c*_A, c*_B)`` of each encounter."""
    out = []
    for r, v_prev, v_max in ((E.r_a, E.v_a, E.v_max_a), (E.r_b, E.v_b, E.v_max_b)):
        c = v_prev + (E.w_v * v_max / (2.0 * E.w_e))[:, None] * unit(r)
        out.append(project_disk(c, v_max))
    return out[0], out[1]


def desired_relative_heading(E: EncounterBatch) -> tuple[np.ndarray, np.ndarray]:
    """``theta_rel`` of each encounter and whether it is defined (non-zero desired relative velocity)."""
    w = E.v_max_a[:, None] * unit(E.r_a) - E.v_max_b[:, None] * unit(E.r_b)
    defined = (w[:, 0] != 0.0) | (w[:, 1] != 0.0)
    return np.where(defined, np.arctan2(w[:, 1], w[:, 0]), 0.0), defined


def residuals(E: EncounterBatch, geo: CVOs, v_a, v_b) -> np.ndarray:
    """Largest constraint residual of each pair [m/s] (see :func:`cca_opt.solution.residuals`)."""
    speed_a = np.maximum(0.0, np.hypot(v_a[:, 0], v_a[:, 1]) - E.v_max_a)
    speed_b = np.maximum(0.0, np.hypot(v_b[:, 0], v_b[:, 1]) - E.v_max_b)
    worst = np.maximum(np.maximum(speed_a, speed_b), geo.penetration(v_a - v_b))
    finite = np.isfinite(v_a).all(axis=1) & np.isfinite(v_b).all(axis=1)
    return np.where(finite, worst, np.inf)


def choose_sides(left, right, tie_break: str, tie_tol: float) -> np.ndarray:
    """:func:`cca_opt.geometry.choose_side` for arrays of side values: an array of side names."""
    left, right = np.asarray(left, float), np.asarray(right, float)
    fin_l, fin_r = (
        np.where(np.isfinite(left), np.abs(left), 0.0),
        np.where(np.isfinite(right), np.abs(right), 0.0),
    )
    scale = np.maximum(1.0, np.maximum(fin_l, fin_r))
    with np.errstate(invalid="ignore"):
        tie = (np.abs(left - right) <= tie_tol * scale) | (np.isinf(left) & np.isinf(right))
    pick_left = np.where(tie, tie_break == "left", left < right)
    return np.where(pick_left, SIDES[0], SIDES[1])


__all__ = [
    "CVOs", "EncounterBatch", "choose_sides", "cost", "cvos", "desired_relative_heading", "own_optima",
    "residuals", "robot_cost", "unit", "wrap",
]  # fmt: skip
