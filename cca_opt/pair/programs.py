"""The data of the convex programs, shared by every backend that solves them.

Each FCCA/DCCA program lives on one piece ``{ v : n . v <= b }`` of the CVO's
complement (``formulations/model.md`` §2, §4). The functions here turn an encounter into the
numbers that define each program, and into the **scaled** data that the solver
backends see: each velocity in units of its own speed limit, the half-plane in
units of ``Vmax_A + Vmax_B``, the objective divided so that its largest term is
O(1) (``formulations/scaling.md``). The backends only hand these to a solver.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .duality import relaxed_bound
from .evaluation import centre, cost, curvature, desired_relative_heading, mean_speed, nearest_target
from .geometry import CVO, dot, norm, unit, wrap


@dataclass(frozen=True)
class QuadraticPair:
    """``J_A + J_B = k_A |V_A - c_A|^2 + k_B |V_B - c_B|^2 + const``: the FCCA cost."""

    k_a: float
    k_b: float
    c_a: np.ndarray
    c_b: np.ndarray
    v_max_a: float
    v_max_b: float
    const: float

    def value(self, v_a, v_b):
        """``k_A |V_A - c_A|^2 + k_B |V_B - c_B|^2`` (the cost without its constant)."""
        da, db = np.asarray(v_a) - self.c_a, np.asarray(v_b) - self.c_b
        return self.k_a * dot(da, da) + self.k_b * dot(db, db)


#: The last encounter's data and its quadratic pair, one tuple (read and replaced whole, so threads see one pair):
#: a decision's backend and its certificate both ask for it.
_LAST: tuple = (None, None)


def quadratic_pair(encounter) -> QuadraticPair:
    """The FCCA cost of ``encounter`` in completed-square form (``formulations/model.md`` §3).

    An encounter equal to the last one (the same data, ``Encounter.__eq__``) gets the last answer.
    """
    global _LAST
    key, last = getattr(encounter, "_key", None), _LAST
    if key is not None and key == last[0]:
        return last[1]
    q = _quadratic_pair(encounter)
    if key is not None:
        _LAST = (key, q)
    return q


def _quadratic_pair(encounter) -> QuadraticPair:
    c_a, c_b = centre(encounter, "a"), centre(encounter, "b")
    return QuadraticPair(
        curvature(encounter, "a"),
        curvature(encounter, "b"),
        c_a,
        c_b,
        encounter.v_max_a,
        encounter.v_max_b,
        float(cost(encounter, c_a, c_b)),
    )


def piece_bound(q: QuadraticPair, n: np.ndarray, b: float) -> float:
    """Closed-form lower bound on the FCCA cost over the piece ``n . (V_A - V_B) <= b``.

    The speed limits dropped (:func:`cca_opt.pair.duality.relaxed_bound`), plus the constant of the
    completed square (``formulations/fcca_exact.md``).
    """
    return q.const + float(relaxed_bound(q.k_a, q.k_b, q.c_a, q.c_b, n, b))


@dataclass(frozen=True)
class ScaledPair:
    """The per-piece FCCA program as a solver sees it (``formulations/scaling.md``).

    Variables ``x = (x_A, x_B)``, ``V_i = Vmax_i x_i``:

        minimise    w_A |x_A - t_A|^2 + w_B |x_B - t_B|^2
        subject to  |x_A| <= 1,  |x_B| <= 1,  n . (s_A x_A - s_B x_B) <= beta,

    with ``t_i = c_i / Vmax_i``, ``w_i = k_i Vmax_i^2 / W``, ``s_i = Vmax_i / S``,
    ``beta = b / S``, ``S = Vmax_A + Vmax_B`` and ``W`` the largest of
    ``k_i Vmax_i^2 max(1, |t_i|)^2``. The original cost is ``W`` times the scaled one
    (plus a constant), and a multiplier ``z`` of the scaled half-plane is
    ``lam = z W / S`` of the original.
    """

    w_a: float
    w_b: float
    t_a: np.ndarray
    t_b: np.ndarray
    s_a: float
    s_b: float
    n: np.ndarray
    beta: float
    objective_scale: float
    speed_scale: float

    def velocities(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(V_A, V_B)`` of the scaled solution ``x`` of shape (4,)."""
        s = self.speed_scale
        return x[:2] * (self.s_a * s), x[2:] * (self.s_b * s)

    def multiplier(self, z: float) -> float:
        """The original half-plane multiplier of the scaled multiplier ``z``."""
        return z * self.objective_scale / self.speed_scale


def scaled_pair(q: QuadraticPair, n: np.ndarray, b: float) -> ScaledPair:
    """The scaled data of the FCCA program on the piece ``n . (V_A - V_B) <= b``."""
    t_a, t_b = q.c_a / q.v_max_a, q.c_b / q.v_max_b
    wa, wb = q.k_a * q.v_max_a**2, q.k_b * q.v_max_b**2
    big = max(wa * max(1.0, float(norm(t_a))) ** 2, wb * max(1.0, float(norm(t_b))) ** 2)
    s = q.v_max_a + q.v_max_b
    return ScaledPair(wa / big, wb / big, t_a, t_b, q.v_max_a / s, q.v_max_b / s, np.asarray(n), b / s, big, s)


def admissible_heading(theta: float, geometry: CVO, side: str) -> float:
    """The heading of the leg ``side`` closest to ``theta`` (``formulations/model.md`` §4, ``paper`` evaluation).

    ``H_left`` holds the headings ``[phi + alpha, phi + alpha + pi]`` and ``H_right``
    those of ``[phi - alpha - pi, phi - alpha]``. With no preferred heading
    (``theta`` NaN) every heading ties; the middle of the arc, ``angle(-n_side)``,
    is taken (a role-invariant choice).
    """
    start = geometry.edge_heading("left") if side == "left" else geometry.edge_heading("right") - np.pi
    if math.isnan(theta):
        return start + np.pi / 2
    off = float(wrap(theta - start))  # in [-pi, pi)
    if 0.0 <= off <= np.pi:
        return theta
    # outside the arc [start, start + pi]: nearest end
    return start if off > -np.pi / 2 else start + np.pi


@dataclass(frozen=True)
class RelativeProgram:
    """Stage 1 of the DCCA on one piece: minimise over ``|v| <= radius``, ``n . v <= b``.

    ``paper``: ``-e(psi) . v`` (on a leg, ``b = 0``); ``nearest``: ``|v - target|^2 * scale``.
    """

    kind: str
    radius: float
    n: np.ndarray
    b: float = 0.0
    psi: float | None = None
    penalty: float = 0.0
    target: np.ndarray | None = None
    scale: float | None = None

    def value(self, v: np.ndarray) -> float:
        """The piece's value ``J_rel`` at this program's solution ``v``, for comparing pieces.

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
        """A lower bound on this piece's optimal :meth:`value`, in closed form.

        ``paper``: ``-radius + penalty``, since ``|v| <= radius`` (it is the optimum, at
        ``v = radius e(psi)``). ``nearest``: with the disk dropped, the scaled squared
        distance of the target to the half-plane ``n . v <= b``,
        ``scale * max(0, n . target - b)^2``.
        """
        if self.kind == "paper":
            return -self.radius + self.penalty
        t = max(0.0, float(self.n @ self.target) - self.b)
        return float(self.scale * t * t)


def relative_program(encounter, geometry: CVO, piece: str, kind: str) -> RelativeProgram:
    """The stage-1 program of ``piece`` for the relative evaluation ``kind``."""
    radius = encounter.v_max_a + encounter.v_max_b
    n, b = geometry.normal(piece), float(geometry.offset(piece))
    if kind == "paper":
        theta = desired_relative_heading(encounter)
        psi = admissible_heading(theta, geometry, piece)
        k = 2.0 * mean_speed(encounter) / np.pi
        penalty = 0.0 if math.isnan(theta) else k * abs(float(wrap(psi - theta)))
        return RelativeProgram(kind, radius, n, b, psi=psi, penalty=penalty)
    vbar = mean_speed(encounter)
    return RelativeProgram(kind, radius, n, b, target=nearest_target(encounter), scale=1.0 / (vbar * vbar))


#: The pieces on which each relative evaluation has a convex stage-1 program: the
#: ``paper`` evaluation's optimum lies on the outer circle only on the legs, whose
#: half-planes hold whole rays (``formulations/horizon.md``).
RELATIVE_PIECES = {"paper": ("left", "right"), "nearest": ("left", "right", "front")}


def paper_direction(program: RelativeProgram) -> np.ndarray:
    """``e(psi)``, the direction the ``paper`` stage-1 program maximises."""
    return unit(program.psi)
