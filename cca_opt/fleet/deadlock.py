"""The right of way: stalled pairs resolved by a rule both robots compute alike (``formulations/decentralised.md``).

A pair of goal robots within a step's reach of each other is stalled when their own optima
conflict (lie in no piece of the pair's CVO complement) and the robot with the right of way is
nearly at rest short of its goal. Everything in that test is the pair's own data, which both
robots perceive alike. The pair's first robot (by position, as in
:func:`cca_opt.fleet.pieces.first_is_a`) has the right of way, unless it is home and the other is
not (a robot at its goal makes way). The other yields: this step it heads away from every robot
it yields to, at its preferred speed, instead of toward its goal; in rounds, so that a robot
that yields can make the robots in its way yield in turn. The order is total, so yielding does
not cycle within a jam. The gap rule (:func:`open_gaps`): robots parked at their goals on both sides of a stalled
robot's way, too close together for it to pass between them, step off its way. Tests: ``tests/test_decision.py``.
"""

from __future__ import annotations

import numpy as np

from ..pair.core import own_optima_safe
from ..pair.geometry import nan_to_zero, norm, pair_geometry
from .neighbours import close_pairs, pair_reach
from .pieces import first_is_a
from .robots import robot_costs

#: Rounds of the right of way: a robot that yields can make the robots in its way yield in turn.
ROUNDS = 4
#: On the roadmap's open corridors (``persist``), a yield goes on while the robot that yields is seen heading away
#: from the one it yields to, its velocity within this cosine of the direction from that robot (faster than the
#: right of way's speed): the robot with the right of way, moving again, is not stopped again by the other's
#: turning back (two robots crossing between Blocks' blocks otherwise swap the yield every other step and dither
#: in place). Measured only there: in open crowds it slows the circles (the circle of 32 at 2.01x, from 1.31x).
YIELDING_COS = 0.7
#: The gap rule: the parked robots within this many combined radii of a stalled robot, ahead of it, are the ones
#: that can close its way between them.
GAP_NEAR = 2.0


def give_way(fleet, opts, radius_margin: float = 0.0, only: int | None = None, persist: bool = False):
    """The fleet with every yielding robot heading away from those it yields to (its waypoint), from its own data.

    The rule is applied in rounds: a robot that yields heads away, which can put it in conflict
    with the robots behind it, which then yield to it if it is stuck; at most :data:`ROUNDS`.
    ``only``: the one robot whose waypoint the caller reads (a robot applying the rule from its own view); the
    fleet is returned as it is when that robot yields to nobody, as only a robot that yields gets a waypoint.
    ``persist``: a yield goes on while the robot that yields is seen heading away (:data:`YIELDING_COS`; the
    roadmap's open corridors, :func:`cca_opt.fleet.decision._ways`).
    """
    n = len(fleet)
    theta = opts["right_of_way"]
    if not theta or n < 2:
        return fleet
    speed = norm(fleet.velocities)
    pref = norm(nan_to_zero(fleet.preferred_velocities()))
    home = pref <= theta * fleet.v_max
    goal = fleet.cooperative & fleet.has_goal
    slow = goal & (speed <= theta * fleet.v_max) & ~home
    idx = np.flatnonzero(goal)
    moving = goal & ~slow & ~home & persist  # a robot that may be yielding (:data:`YIELDING_COS`)
    if idx.size < 2 or not (slow.any() or (home[idx].any() and not home[idx].all()) or moving.any()):
        return fleet
    dt = opts["time_step"]
    if only is not None:  # the one robot read gets a waypoint only if it yields within some pair: else nothing to do
        if not (fleet.cooperative[only] and fleet.has_goal[only]):
            return fleet
        others = idx[idx != only]
        lo, hi = np.minimum(others, only), np.maximum(others, only)  # each pair in the order of the rule below
        keep, _, _, lo_first = _stalled(fleet, lo, hi, home, slow, moving, radius_margin, dt)
        if not np.any(keep & (np.where(lo_first, hi, lo) == only)):
            return fleet
    reach = pair_reach(float(fleet.radius.max()), float(fleet.v_max.max()), dt, radius_margin)
    pairs = close_pairs(fleet.positions[idx], reach)
    if not len(pairs):
        return fleet
    i, j = idx[pairs[:, 0]], idx[pairs[:, 1]]
    keep, p, rr, i_first = _stalled(fleet, i, j, home, slow, moving, radius_margin, dt)
    i, j, p, rr, i_first = i[keep], j[keep], p[keep], rr[keep], i_first[keep]
    if not len(i):
        return fleet
    giver = np.where(i_first, j, i)  # the second robot yields to the first
    geo, scale = pair_geometry(p, rr, opts["horizon"]), fleet.v_max[i] + fleet.v_max[j]
    away = np.where(i_first[:, None], p, -p)  # from the first robot to the second
    away = away / np.maximum(norm(away), 1e-12)[:, None]
    out, gives = fleet, np.zeros(len(i), dtype=bool)
    ids = np.unique(np.concatenate([i, j]))  # the robots of the pairs: each one's own optimum is its own data
    at_i, at_j = np.searchsorted(ids, i), np.searchsorted(ids, j)
    for _ in range(ROUNDS):
        own = robot_costs(out.moved(ids)).own_optima()
        rel = own[at_i] - own[at_j]
        conflict = ~own_optima_safe(geo, rel, scale)
        if np.array_equal(conflict | gives, gives):
            break
        gives |= conflict
        retreat = np.zeros((n, 2))
        np.add.at(retreat, giver[gives], away[gives])
        back = np.flatnonzero(norm(retreat) > 0)
        way = np.full((n, 2), np.nan) if fleet.waypoints is None else fleet.waypoints.copy()
        way[back] = fleet.positions[back] + 1e3 * (fleet.radius[back] / norm(retreat[back]))[:, None] * retreat[back]
        out = fleet.moved(waypoints=way)
    return out


def _stalled(fleet, i, j, home, slow, moving, radius_margin, dt):
    """The pairs ``(i, j)`` (``i < j``) whose robot with the right of way is stuck: ``keep, p, rr, i_first``.

    The pair's first robot has the right of way, unless it is home and the other is not; the pair is kept
    when that robot is stuck (or one robot is home and the other not: a robot at its goal makes way for one
    that is not, however fast that one still goes), or the other is yielding to it (seen heading away from it,
    :data:`YIELDING_COS`), and the two are within a step's reach.
    """
    p = fleet.positions[j] - fleet.positions[i]
    rr = fleet.radius[i] + fleet.radius[j] + radius_margin
    i_first = np.where(home[i] != home[j], home[j], first_is_a(fleet.positions[i], fleet.positions[j]))
    yielding = False
    if moving.any():
        giver = np.where(i_first, j, i)
        away = np.where(i_first[:, None], p, -p)  # from the first robot to the other
        v = fleet.velocities[giver]
        yielding = moving[giver] & (np.sum(v * away, axis=1) >= YIELDING_COS * norm(v) * norm(away))
    keep = (norm(p) - rr < (fleet.v_max[i] + fleet.v_max[j]) * dt) & (np.where(i_first, slow[i], slow[j]) |
                                                                       (home[i] != home[j]) | yielding)  # fmt: skip
    return keep, p, rr, i_first


def open_gaps(out, fleet, opts, radius_margin: float = 0.0, only: int | None = None):
    """``out`` with the parked robots that close a stalled robot's way between them stepping off it: the gap rule.

    A goal robot is parked within its ``arrival`` distance of its goal (where it slows in to it), and stalled
    beyond it and slower than the right of way's speed (``opts["right_of_way"]`` of its limit). Two parked robots
    ahead of a stalled one (within :data:`GAP_NEAR` combined radii, ``radius_margin`` added), one on each side of
    the line of its preferred velocity, close its way when the gap between them is narrower than its diameter
    (with ``radius_margin``). Each then heads away from that line, square to it and to its own side (its
    waypoint; the sum of such directions where it closes several ways). A robot that steps aside stays parked
    while it is within its arrival distance, so that it keeps the gap open while the stalled robot is still slow
    (the robots at their goals alone, who stop being so one step aside, let the gap close again at once, and a
    robot facing a row of them dithered). The pairs' rule (:func:`give_way`) sees one pair at a time, and neither
    robot beside a robot's way need conflict with it alone: the four-way crossing of 32 left one robot dithering in
    a pocket of robots at their goals. ``fleet``: the robots as the pairs' rule read them (their waypoints from the
    rules before); ``out``: its result. ``only``: as :func:`give_way`'s. Everything read is positions, velocities
    and the stalled robot's own objective; only waypoints change, so the safety theorem is untouched.
    """
    n = len(fleet)
    theta = opts["right_of_way"]
    if not theta or n < 3 or fleet.goals is None:
        return out
    goal = fleet.cooperative & fleet.has_goal
    slow = goal & (norm(fleet.velocities) <= theta * fleet.v_max)
    if not slow.any():  # no robot stalled (the common case): nothing to open
        return out
    parked = goal & (norm(nan_to_zero(fleet.goals - fleet.positions)) <= fleet.arrival)
    stalled = np.flatnonzero(slow & ~parked)
    homes = np.flatnonzero(parked)
    if not stalled.size or homes.size < 2:
        return out
    pref = nan_to_zero(fleet.preferred_velocities())
    speed = norm(pref)
    p, radius = fleet.positions, fleet.radius
    retreat = np.zeros((n, 2))
    for i in stalled.tolist():
        u = pref[i] / speed[i]
        rel = p[homes] - p[i]
        near = homes[(norm(rel) < GAP_NEAR * (radius[i] + radius[homes] + radius_margin)) & (rel @ u > 0)]
        if near.size < 2:
            continue
        r = p[near] - p[i]
        side = u[0] * r[:, 1] - u[1] * r[:, 0]  # > 0: left of the way
        left, right = near[side > 0], near[side <= 0]
        square = np.array([-u[1], u[0]])  # to the left of the way
        for j in left.tolist():
            for k in right.tolist():
                if norm(p[j] - p[k]) - radius[j] - radius[k] < 2.0 * radius[i] + radius_margin:
                    retreat[j] += square
                    retreat[k] -= square
    back = np.flatnonzero(norm(retreat) > 0)
    if only is not None:
        back = back[back == only]
    if not back.size:
        return out
    way = np.full((n, 2), np.nan) if out.waypoints is None else out.waypoints.copy()
    way[back] = p[back] + 1e3 * (radius[back] / norm(retreat[back]))[:, None] * retreat[back]
    return out.moved(waypoints=way)
