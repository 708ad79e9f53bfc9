"""Evaluation functions of the CCA (model §3 and §4); all minimised.

The paper maximises E; this package minimises ``J = -E``:

- navigation ``J_v,i(V) = -(V . e(r_i)) / Vmax_i``;
- energy ``J_e,i(V) = |V - v_i|^2 / Vmax_i^2``;
- per robot ``J_i = w_v J_v,i + w_e J_e,i = (w_e / Vmax_i^2) |V - c_i|^2 + const``,
  with centre ``c_i = v_i + (w_v Vmax_i / (2 w_e)) e(r_i)``;
- FCCA cost ``J = J_A(V_A) + J_B(V_B)`` (the collision term is the constraint
  ``V_A - V_B`` outside the CVO).

Every function is vectorised over a trailing axis of length 2.
"""

from __future__ import annotations

import math

import numpy as np

from . import _validate
from .encounter import Encounter
from .geometry import heading, project_disk, unit, wrap

#: Relative evaluations of the DCCA's first stage (model §4).
RELATIVE_EVALUATIONS = ("paper", "nearest")


def navigation(v, r, v_max) -> np.ndarray:
    """``J_v(V) = -(V . e(r)) / Vmax`` (the paper's ``-E_v``)."""
    return -(np.asarray(v, dtype=float) @ unit(r)) / v_max


def energy(v, v_prev, v_max) -> np.ndarray:
    """``J_e(V) = |V - v_prev|^2 / Vmax^2`` (the paper's ``-E_e``)."""
    dv = np.asarray(v, dtype=float) - np.asarray(v_prev, dtype=float)
    return np.sum(dv * dv, axis=-1) / (v_max * v_max)


def _robot(encounter: Encounter, robot: str):
    if robot == "a":
        return encounter.r_a, encounter.v_a, encounter.v_max_a
    return encounter.r_b, encounter.v_b, encounter.v_max_b


def robot_cost(encounter: Encounter, robot: str, v) -> np.ndarray:
    """``J_i(V) = w_v J_v,i(V) + w_e J_e,i(V)`` for ``robot`` in ``("a", "b")``."""
    r, v_prev, v_max = _robot(encounter, robot)
    if isinstance(v, np.ndarray) and v.shape == (2,):  # one velocity: plain floats are faster
        x, y = float(v[0]), float(v[1])
        dx, dy = x - float(v_prev[0]), y - float(v_prev[1])
        nav = -(x * math.cos(r) + y * math.sin(r)) / v_max
        return np.float64(encounter.w_v * nav + encounter.w_e * (dx * dx + dy * dy) / (v_max * v_max))
    return encounter.w_v * navigation(v, r, v_max) + encounter.w_e * energy(v, v_prev, v_max)


def cost(encounter: Encounter, v_a, v_b) -> np.ndarray:
    """The FCCA cost ``J_A(V_A) + J_B(V_B)`` (lower is better)."""
    return robot_cost(encounter, "a", v_a) + robot_cost(encounter, "b", v_b)


def centre(encounter: Encounter, robot: str) -> np.ndarray:
    """``c_i = v_i + (w_v Vmax_i / (2 w_e)) e(r_i)``: ``J_i`` is a scaled ``|V - c_i|^2``."""
    r, v_prev, v_max = _robot(encounter, robot)
    k = encounter.w_v * v_max / (2.0 * encounter.w_e)
    return np.array((float(v_prev[0]) + k * math.cos(r), float(v_prev[1]) + k * math.sin(r)))


def curvature(encounter: Encounter, robot: str) -> float:
    """``w_e / Vmax_i^2``: ``J_i(V) = curvature * |V - c_i|^2 + const``."""
    v_max = encounter.v_max_a if robot == "a" else encounter.v_max_b
    return encounter.w_e / (v_max * v_max)


def own_optimum(encounter: Encounter, robot: str) -> np.ndarray:
    """Robot i's own optimum ``c*_i``: the projection of ``c_i`` onto ``RV_i``."""
    v_max = encounter.v_max_a if robot == "a" else encounter.v_max_b
    return project_disk(centre(encounter, robot), v_max)


def own_optima(encounter: Encounter) -> tuple[np.ndarray, np.ndarray]:
    """``(c*_A, c*_B)``, the unconstrained optimum of the FCCA cost."""
    return own_optimum(encounter, "a"), own_optimum(encounter, "b")


def mean_speed(encounter: Encounter) -> float:
    """``Vbar = (Vmax_A + Vmax_B) / 2``."""
    return 0.5 * (encounter.v_max_a + encounter.v_max_b)


def desired_relative_heading(encounter: Encounter) -> float | None:
    """``theta_rel = angle(Vmax_A e(r_A) - Vmax_B e(r_B))`` [rad].

    None when both robots desire the same velocity: the desired relative velocity is
    zero, so no relative heading is preferred and the ``paper`` evaluation drops its
    heading term (reading; it keeps the evaluation role-invariant).
    """
    e = encounter
    wx = e.v_max_a * math.cos(e.r_a) - e.v_max_b * math.cos(e.r_b)
    wy = e.v_max_a * math.sin(e.r_a) - e.v_max_b * math.sin(e.r_b)
    if wx == 0.0 and wy == 0.0:
        return None
    return math.atan2(wy, wx)


def nearest_target(encounter: Encounter) -> np.ndarray:
    """``c*_A - c*_B``, the target of the ``nearest`` relative evaluation."""
    a, b = own_optima(encounter)
    return a - b


def relative_evaluation(encounter: Encounter, v, kind: str = "paper") -> np.ndarray:
    """The DCCA's first-stage evaluation ``J_rel(v)`` of relative velocities.

    Parameters
    ----------
    encounter : Encounter
    v : array_like, shape (..., 2)
        Relative velocities ``V_A - V_B``.
    kind : {"paper", "nearest"}
        ``"paper"``: ``-|v| + (2 Vbar / pi) |wrap(angle(v) - theta_rel)|`` (the
        paper's ``-E_rel``; ``-|v|`` when ``theta_rel`` is undefined, and ``Vbar`` at
        ``v = 0``, whose heading is undefined: the term's mean over all headings);
        ``"nearest"``: ``|v - (c*_A - c*_B)|^2 / Vbar^2``.
    """
    kind = _validate.choice("relative", kind, RELATIVE_EVALUATIONS)
    v = np.asarray(v, dtype=float)
    vbar = mean_speed(encounter)
    if kind == "paper":
        speed = np.hypot(v[..., 0], v[..., 1])
        theta = desired_relative_heading(encounter)
        if theta is None:
            return -speed
        # the zero vector has no heading: its term is the mean over all headings
        off = np.where(speed > 0.0, np.abs(wrap(heading(v) - theta)), np.pi / 2)
        return -speed + (2.0 * vbar / np.pi) * off
    dv = v - nearest_target(encounter)
    return np.sum(dv * dv, axis=-1) / (vbar * vbar)
