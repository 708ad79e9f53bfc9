"""Evaluation functions of the CCA (``formulations/model.md`` §3 and §4); all minimised.

The paper maximises E; this package minimises ``J = -E``:

- navigation ``J_v,i(V) = -(V . e(r_i)) / Vmax_i``;
- energy ``J_e,i(V) = |V - v_i|^2 / Vmax_i^2``;
- per robot ``J_i = w_v J_v,i + w_e J_e,i = (w_e / Vmax_i^2) |V - c_i|^2 + const``,
  with centre ``c_i = v_i + (w_v Vmax_i / (2 w_e)) e(r_i)``;
- FCCA cost ``J = J_A(V_A) + J_B(V_B)`` (the collision term is the constraint
  ``V_A - V_B`` outside the CVO).

Lower is better; ``J`` is negative when the robots make progress along their desired
directions at little change of velocity (its least value is ``-w_v`` per robot,
reached at full speed along ``r_i`` from ``v_i = V``).

Every function takes an :class:`~cca_opt.Encounter` or an
:class:`~cca_opt.pair.batch.EncounterBatch` (the same fields as arrays over encounters),
and velocities with a trailing axis of length 2.
"""

from __future__ import annotations

import math

import numpy as np

from .. import _validate
from .geometry import dot, heading, project_disk, unit, wrap

#: Relative evaluations of the DCCA's first stage (``formulations/model.md`` §4).
RELATIVE_EVALUATIONS = ("paper", "nearest")


def _bcast(x, v):
    """``x`` (a scalar or an array over encounters) broadcast against velocities ``v``."""
    x = np.asarray(x, dtype=float)
    return x.reshape(x.shape + (1,) * (np.ndim(v) - 1 - x.ndim)) if x.ndim else x


def navigation(v, r, v_max) -> np.ndarray:
    """``J_v(V) = -(V . e(r)) / Vmax`` (the paper's ``-E_v``)."""
    return -dot(v, unit(r)) / v_max


def energy(v, v_prev, v_max) -> np.ndarray:
    """``J_e(V) = |V - v_prev|^2 / Vmax^2`` (the paper's ``-E_e``)."""
    dv = np.asarray(v, dtype=float) - np.asarray(v_prev, dtype=float)
    return dot(dv, dv) / (v_max * v_max)


def _robot(encounter, robot: str):
    if robot == "a":
        return encounter.r_a, encounter.v_a, encounter.v_max_a
    return encounter.r_b, encounter.v_b, encounter.v_max_b


def robot_cost(encounter, robot: str, v) -> np.ndarray:
    """``J_i(V) = w_v J_v,i(V) + w_e J_e,i(V)`` for ``robot`` in ``("a", "b")``.

    ``v`` has shape (2,) or (M, 2) for one encounter, (N, 2) or (N, M, 2) for N.
    """
    r, v_prev, v_max = _robot(encounter, robot)
    v = np.asarray(v, dtype=float)
    if v.shape == (2,) and isinstance(v_max, float):  # one velocity of one encounter: plain floats
        x, y = float(v[0]), float(v[1])
        dx, dy = x - float(v_prev[0]), y - float(v_prev[1])
        nav = -(x * float(np.cos(r)) + y * float(np.sin(r))) / v_max
        return encounter.w_v * nav + encounter.w_e * (dx * dx + dy * dy) / (v_max * v_max)
    if np.ndim(v_max) and v.ndim == 3:  # N encounters, M velocities each
        r, v_max = r[:, None], v_max[:, None]
        v_prev = v_prev[:, None, :]
        w_v, w_e = _bcast(encounter.w_v, v), _bcast(encounter.w_e, v)
    else:
        w_v, w_e = encounter.w_v, encounter.w_e
    return w_v * navigation(v, r, v_max) + w_e * energy(v, v_prev, v_max)


def cost(encounter, v_a, v_b) -> np.ndarray:
    """The FCCA cost ``J_A(V_A) + J_B(V_B)`` (lower is better)."""
    return robot_cost(encounter, "a", v_a) + robot_cost(encounter, "b", v_b)


def direction_centre(v_prev, r, v_max, w_v, w_e) -> np.ndarray:
    """``c = v_prev + (w_v Vmax / (2 w_e)) e(r)``, the centre of the paper's cost (arrays broadcast)."""
    if isinstance(v_max, float) and isinstance(r, float) and np.shape(v_prev) == (2,):  # the scalar hot path
        k = w_v * v_max / (2.0 * w_e)
        return np.array((float(v_prev[0]) + k * float(np.cos(r)), float(v_prev[1]) + k * float(np.sin(r))))
    k = np.asarray(w_v * np.asarray(v_max) / (2.0 * np.asarray(w_e)))
    return np.asarray(v_prev, dtype=float) + k[..., None] * unit(r)


def curvature_of(v_max, w_e):
    """``k = w_e / Vmax^2``, the curvature of the paper's cost."""
    return w_e / (v_max * v_max)


def centre(encounter, robot: str) -> np.ndarray:
    """``c_i = v_i + (w_v Vmax_i / (2 w_e)) e(r_i)``: ``J_i`` is a scaled ``|V - c_i|^2``."""
    r, v_prev, v_max = _robot(encounter, robot)
    return direction_centre(v_prev, r, v_max, encounter.w_v, encounter.w_e)


def curvature(encounter, robot: str):
    """``k_i = w_e / Vmax_i^2``: ``J_i(V) = k_i |V - c_i|^2 + J_i(c_i)``."""
    v_max = encounter.v_max_a if robot == "a" else encounter.v_max_b
    return curvature_of(v_max, encounter.w_e)


def own_optimum(encounter, robot: str) -> np.ndarray:
    """Robot i's own optimum ``c*_i``: the projection of ``c_i`` onto ``RV_i``."""
    v_max = encounter.v_max_a if robot == "a" else encounter.v_max_b
    return project_disk(centre(encounter, robot), v_max)


def own_optima(encounter) -> tuple[np.ndarray, np.ndarray]:
    """``(c*_A, c*_B)``, the unconstrained optimum of the FCCA cost."""
    return own_optimum(encounter, "a"), own_optimum(encounter, "b")


def mean_speed(encounter):
    """``Vbar = (Vmax_A + Vmax_B) / 2``."""
    return 0.5 * (encounter.v_max_a + encounter.v_max_b)


def desired_relative_heading(encounter):
    """``theta_rel = angle(Vmax_A e(r_A) - Vmax_B e(r_B))`` [rad].

    NaN when both robots desire the same velocity: the desired relative velocity is
    zero, so no relative heading is preferred and the ``paper`` evaluation drops its
    heading term (reading; it keeps the evaluation role-invariant).
    """
    if isinstance(encounter.v_max_a, float):  # one encounter
        wx = encounter.v_max_a * float(np.cos(encounter.r_a)) - encounter.v_max_b * float(np.cos(encounter.r_b))
        wy = encounter.v_max_a * float(np.sin(encounter.r_a)) - encounter.v_max_b * float(np.sin(encounter.r_b))
        return math.nan if wx == 0.0 and wy == 0.0 else float(np.arctan2(wy, wx))
    w = (np.asarray(encounter.v_max_a)[..., None] * unit(encounter.r_a)
         - np.asarray(encounter.v_max_b)[..., None] * unit(encounter.r_b))  # fmt: skip
    out = np.where((w[..., 0] == 0.0) & (w[..., 1] == 0.0), np.nan, np.arctan2(w[..., 1], w[..., 0]))
    return float(out) if out.ndim == 0 else out


def nearest_target(encounter) -> np.ndarray:
    """``c*_A - c*_B``, the target of the ``nearest`` relative evaluation."""
    a, b = own_optima(encounter)
    return a - b


def relative_evaluation(encounter, v, kind: str = "paper") -> np.ndarray:
    """The DCCA's first-stage evaluation ``J_rel(v)`` of relative velocities (one encounter).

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
        if math.isnan(theta):
            return -speed
        # the zero vector has no heading: its term is the mean over all headings
        off = np.where(speed > 0.0, np.abs(wrap(heading(v) - theta)), np.pi / 2)
        return -speed + (2.0 * vbar / np.pi) * off
    dv = v - nearest_target(encounter)
    return dot(dv, dv) / (vbar * vbar)
