"""The fleet's fixed-piece program as data (``formulations/fleet_fixed_piece.md``).

Built by :mod:`cca_opt.fleet.joint` from the fleet's pieces, scaled as the pair's programs are
(:mod:`cca_opt.pair.programs`). The pair's solver backends only read its fields (through
:mod:`cca_opt.pair.solvers`) and never import it: the pair does not depend on the fleet.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..pair.geometry import dot, norm, project_disk


@dataclass(frozen=True)
class FleetProgram:
    """The fleet's fixed-piece program, scaled (``formulations/fleet_fixed_piece.md``).

    Variables ``x_i`` (one 2-vector per cooperative robot, ``V_i = Vmax_i x_i``):

        minimise    sum_i w_i |x_i - t_i|^2
        subject to  |x_i| <= 1                          for every cooperative robot,
                    g_r . x_{i_r} - h_r . x_{j_r} <= beta_r   for every row r,

    with ``w_i = k_i Vmax_i^2 / W``, ``t_i = c_i / Vmax_i``; a row of a pair of cooperative
    robots on piece ``n . (V_i - V_j) <= b`` has ``g = n Vmax_i / S``, ``h = n Vmax_j / S``,
    ``beta = b / S`` (``S = Vmax_i + Vmax_j``); a row against a non-cooperative agent or an
    obstacle has ``j_r = -1``, ``g = n``, ``beta = (b + n . v_other) / Vmax_i``. The original
    cost is ``W`` times the scaled one plus ``const``.
    """

    w: np.ndarray  # (Nc,)
    t: np.ndarray  # (Nc, 2)
    i: np.ndarray  # (Rw,) row -> variable of robot i
    j: np.ndarray  # (Rw,) row -> variable of robot j, or -1
    g: np.ndarray  # (Rw, 2)
    h: np.ndarray  # (Rw, 2)
    beta: np.ndarray  # (Rw,)
    scale: float  # W
    const: float

    @property
    def size(self) -> int:
        """Number of cooperative robots (2-vector variables)."""
        return len(self.w)

    @cached_property
    def _matrix(self) -> np.ndarray:
        a = np.zeros((len(self.beta), 2 * self.size))
        r = np.arange(len(self.beta))
        a[r, 2 * self.i], a[r, 2 * self.i + 1] = self.g[:, 0], self.g[:, 1]
        pair = self.j >= 0
        a[r[pair], 2 * self.j[pair]] -= self.h[pair, 0]
        a[r[pair], 2 * self.j[pair] + 1] -= self.h[pair, 1]
        a.setflags(write=False)
        return a

    def matrix(self) -> np.ndarray:
        """The rows as a dense (Rw, 2 Nc) matrix ``A`` of ``A x <= beta`` (read-only, built once)."""
        return self._matrix

    def dual_bound(self, z) -> float:
        """The Lagrangian dual value at row multipliers ``z`` (negatives as 0): a lower bound on the scaled optimum.

        ``min_{|x_i| <= 1} sum_i w_i |x_i - t_i|^2 + z . (A x - beta)`` separates into one
        projection per robot, in closed form.
        """
        z = np.where(np.isfinite(z) & (np.asarray(z) > 0), z, 0.0)
        grad = (self.matrix().T @ z).reshape(-1, 2) if len(z) else np.zeros_like(self.t)
        x = project_disk(self.t - grad / (2 * self.w[:, None]), 1.0)  # each row onto the unit disk
        d = x - self.t
        return float(np.sum(self.w * dot(d, d)) + np.sum(grad * x) - z @ self.beta)

    def value(self, x) -> float:
        """The scaled objective at ``x`` (Nc, 2)."""
        d = np.asarray(x) - self.t
        return float(np.sum(self.w * dot(d, d)))

    def violation(self, x) -> float:
        """The largest violation of the rows and the unit disks at ``x`` (scaled units)."""
        x = np.asarray(x)
        rows = dot(self.g, x[self.i]) - np.where(self.j >= 0, dot(self.h, x[np.maximum(self.j, 0)]), 0.0)
        return float(max(np.max(rows - self.beta, initial=0.0), np.max(norm(x) - 1.0, initial=0.0)))


def fleet_program(k, c, const, v_max, i, j, n, b, v_other) -> FleetProgram:
    """The scaled fixed-piece program of cooperative robots with costs ``k_i |V - c_i|^2 + const_i``.

    One row per entry of ``i``, ``j`` (the cooperative robots' numbering; ``j = -1`` for a non-cooperative agent
    of velocity ``v_other`` or an obstacle, ``v_other = 0``), on the piece ``n . (V_i - V_j) <= b`` (``n`` (R, 2)).
    """
    k, c, v_max = np.asarray(k, float), np.asarray(c, float), np.asarray(v_max, float)
    t = c / v_max[:, None]
    wk = k * v_max**2
    big = float(np.max(wk * np.maximum(1.0, norm(t)) ** 2))
    i, j = np.asarray(i, dtype=int), np.asarray(j, dtype=int)
    n, b = np.asarray(n, dtype=float).reshape(-1, 2), np.asarray(b, dtype=float)
    v_other = np.asarray(v_other, dtype=float).reshape(-1, 2)
    rows = len(i)
    pair = j >= 0
    s = np.where(pair, v_max[i] + v_max[np.maximum(j, 0)], v_max[i]) if rows else np.zeros(0)
    g = n * (v_max[i] / s)[:, None] if rows else np.zeros((0, 2))
    h = np.where(pair[:, None], n * (v_max[np.maximum(j, 0)] / s)[:, None], 0.0) if rows else np.zeros((0, 2))
    beta = np.where(pair, b, b + dot(n, v_other)) / s if rows else np.zeros(0)
    return FleetProgram(wk / big, t, i, j, g, h, beta, big, float(np.sum(const)))


__all__ = ["FleetProgram", "fleet_program"]
