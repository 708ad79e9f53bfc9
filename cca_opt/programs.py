"""The data of the convex programs, shared by every backend that solves them.

Each FCCA/DCCA program lives on one half-plane ``H_side = { v : n . v <= 0 }`` of
the CVO's complement (model §2, §4). The functions here turn an encounter into
the numbers that define each program; the backends only hand them to a solver.
The programs are written out in ``formulations/``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .encounter import Encounter
from .evaluation import (
    centre,
    curvature,
    desired_relative_heading,
    mean_speed,
    nearest_target,
)
from .geometry import CVO, unit, wrap


@dataclass(frozen=True)
class QuadraticPair:
    """``k_A |V_A - c_A|^2 + k_B |V_B - c_B|^2``: the FCCA cost up to a constant."""

    k_a: float
    k_b: float
    c_a: np.ndarray
    c_b: np.ndarray
    v_max_a: float
    v_max_b: float


def quadratic_pair(encounter: Encounter) -> QuadraticPair:
    """The FCCA cost of ``encounter`` in completed-square form (model §3)."""
    return QuadraticPair(
        curvature(encounter, "a"),
        curvature(encounter, "b"),
        centre(encounter, "a"),
        centre(encounter, "b"),
        encounter.v_max_a,
        encounter.v_max_b,
    )


def half_plane_bound(q: QuadraticPair, n: np.ndarray) -> float:
    """Lower bound on ``k_A |V_A - c_A|^2 + k_B |V_B - c_B|^2`` over ``n . (V_A - V_B) <= 0``.

    The speed limits dropped, the program is a projection onto a half-plane in the
    metric ``diag(k_A, k_A, k_B, k_B)``, with the closed form
    ``max(0, n . (c_A - c_B))^2 / (1/k_A + 1/k_B)`` (``|n| = 1``). The FCCA program of
    that side, which adds the speed limits, can only cost more (``formulations/fcca_exact.md``).
    """
    t = float(n[0]) * float(q.c_a[0] - q.c_b[0]) + float(n[1]) * float(q.c_a[1] - q.c_b[1])
    if t <= 0.0:
        return 0.0
    return t * t / (1.0 / q.k_a + 1.0 / q.k_b)


def admissible_heading(theta: float | None, geometry: CVO, side: str) -> float:
    """The heading of ``H_side`` closest to ``theta`` (model §4, ``paper`` evaluation).

    ``H_left`` holds the headings ``[phi + alpha, phi + alpha + pi]`` and ``H_right``
    those of ``[phi - alpha - pi, phi - alpha]``. With no preferred heading
    (``theta`` None) every heading ties; the middle of the arc, ``angle(-n_side)``,
    is taken (a role-invariant choice).
    """
    start = geometry.edge_heading("left") if side == "left" else geometry.edge_heading("right") - np.pi
    if theta is None:
        return start + np.pi / 2
    off = float(wrap(theta - start))  # in [-pi, pi)
    if 0.0 <= off <= np.pi:
        return theta
    # outside the arc [start, start + pi]: nearest end
    return start if off > -np.pi / 2 else start + np.pi


@dataclass(frozen=True)
class RelativeProgram:
    """Stage 1 of the DCCA on one side: minimise over ``|v| <= radius``, ``n . v <= 0``.

    ``paper``: ``-e(psi) . v`` (``P`` zero); ``nearest``: ``|v - target|^2 * scale``.
    """

    kind: str
    radius: float
    n: np.ndarray
    psi: float | None = None
    penalty: float = 0.0
    target: np.ndarray | None = None
    scale: float | None = None

    def value(self, v: np.ndarray) -> float:
        """The side's value ``J_rel`` at this program's solution ``v``, for comparing sides.

        ``nearest``: the objective itself. ``paper``: ``-e(psi) . v + penalty`` with
        ``penalty = (2 Vbar / pi) |wrap(psi - theta_rel)|``, which equals ``J_rel(v)`` at
        the exact optimum ``v = radius e(psi)`` but, unlike ``J_rel``, is as accurate
        as the solver's objective: ``J_rel``'s heading term has a kink at ``theta_rel``
        and would turn the solver's error in ``v*``'s direction into an error in the
        value of the same order.
        """
        if self.kind == "paper":
            return float(-(unit(self.psi) @ v) + self.penalty)
        d = v - self.target
        return float(self.scale * (d @ d))

    def bound(self) -> float:
        """A lower bound on this side's optimal :meth:`value`, in closed form.

        ``paper``: ``-radius + penalty``, since ``|v| <= radius`` (it is the optimum, at
        ``v = radius e(psi)``). ``nearest``: with the disk dropped, the scaled squared
        distance of the target to the half-plane ``n . v <= 0``,
        ``scale * max(0, n . target)^2``.
        """
        if self.kind == "paper":
            return -self.radius + self.penalty
        t = max(0.0, float(self.n @ self.target))
        return float(self.scale * t * t)


def relative_program(encounter: Encounter, geometry: CVO, side: str, kind: str) -> RelativeProgram:
    """The stage-1 program of ``side`` for the relative evaluation ``kind``."""
    radius = encounter.v_max_a + encounter.v_max_b
    n = geometry.normal(side)
    if kind == "paper":
        theta = desired_relative_heading(encounter)
        psi = admissible_heading(theta, geometry, side)
        k = 2.0 * mean_speed(encounter) / np.pi
        penalty = 0.0 if theta is None else k * abs(float(wrap(psi - theta)))
        return RelativeProgram(kind, radius, n, psi=psi, penalty=penalty)
    vbar = mean_speed(encounter)
    return RelativeProgram(kind, radius, n, target=nearest_target(encounter), scale=1.0 / (vbar * vbar))


def paper_direction(program: RelativeProgram) -> np.ndarray:
    """``e(psi)``, the direction the ``paper`` stage-1 program maximises."""
    return unit(program.psi)
