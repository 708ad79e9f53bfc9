"""The right of way: stalled pairs resolved by a rule both robots compute alike (``formulations/decentralised.md``).

A pair of goal robots is stalled when both are nearly at rest, neither is home, they are within a
step's reach of each other, and their own optima conflict (lie in no piece of the pair's CVO
complement). Everything in that test is the pair's own data, which both robots perceive alike.
The pair's first robot (by position, as in :func:`cca_opt.fleet.pieces.first_is_a`) has the right
of way; the other yields: this step it heads away from every robot it yields to, at its
preferred speed, instead of toward its goal. Because the order is total, yielding never
cycles within a jam. Tests: ``tests/test_decision.py``.
"""

from __future__ import annotations

import numpy as np

from ..pair.geometry import dot, norm, pair_geometry
from .pieces import first_is_a, stacked
from .robots import robot_costs


def yielding(fleet, opts, radius_margin: float = 0.0):
    """Each robot's retreat direction (N, 2) where it yields (zero elsewhere), from the fleet's own data."""
    n = len(fleet)
    out = np.zeros((n, 2))
    theta = opts["right_of_way"]
    if not theta or n < 2:
        return out
    speed = norm(fleet.velocities)
    pref = norm(np.nan_to_num(fleet.preferred_velocities()))
    slow = fleet.cooperative & fleet.has_goal & (speed <= theta * fleet.v_max) & (pref > theta * fleet.v_max)
    idx = np.flatnonzero(fleet.cooperative & fleet.has_goal)
    if not slow.any() or idx.size < 2:
        return out
    from scipy.spatial import cKDTree

    dt = opts["time_step"]
    reach = 2 * float(fleet.radius.max()) + radius_margin + 2 * float(fleet.v_max.max()) * dt
    pairs = np.array(sorted(cKDTree(fleet.positions[idx]).query_pairs(reach)), dtype=int).reshape(-1, 2)
    if not len(pairs):
        return out
    i, j = idx[pairs[:, 0]], idx[pairs[:, 1]]
    p = fleet.positions[j] - fleet.positions[i]
    rr = fleet.radius[i] + fleet.radius[j] + radius_margin
    near = norm(p) - rr < (fleet.v_max[i] + fleet.v_max[j]) * dt
    own = robot_costs(fleet).own_optima()
    geo = pair_geometry(p, rr, opts["horizon"])
    nn, valid, b = stacked(geo)
    rel = own[i] - own[j]
    conflict = ~(valid & (dot(nn, rel[:, None, :]) <= b)).any(axis=1)
    i_first = first_is_a(fleet.positions[i], fleet.positions[j])
    stalled = near & conflict & np.where(i_first, slow[i], slow[j])  # the robot with the right of way is stuck
    i, j, p, i_first = i[stalled], j[stalled], p[stalled], i_first[stalled]
    giver = np.where(i_first, j, i)  # the second robot yields to the first
    away = np.where(i_first[:, None], p, -p)  # from the first robot to the second
    np.add.at(out, giver, away / np.maximum(norm(away), 1e-12)[:, None])
    return out
