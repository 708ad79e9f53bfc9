"""A stream's right of way through the narrow passages of a map (``formulations/decentralised.md``, liveness).

Where two obstacles leave a passage too narrow for two robots to pass each other in it (a door), two
streams that meet in it jam: every pair's CCA side is consistent, but the pairs are many and the
room is one robot wide. The rule: the passage is one-way at a time. Each robot computes, from the
map (known to all) and what it observes of the robots near the passage (their positions and the
side they head for), which direction has the passage:

1. the direction of the robots already in it (its *zone*: the passage and a robot's length beyond
   each mouth), the one farthest along its crossing deciding if both are there;
2. else the direction whose robot waiting to cross is nearest the passage, ties to the direction
   along the passage's normal ``n``.

A robot that wants to cross the other way yields: it waits clear of the zone, to its right of the
mouth, in a queue (nearest the passage first, each robot its own place), so that the stream comes
out past it and finds its way out of the mouth free. The queue's rows run along the wall, one behind
the other away from it, and its places are ranked in the order the robots are ranked, so that a
robot at its place keeps its rank (and its place); a robot anywhere in the queue's footprint counts
as waiting, however long the queue. Everything in the rule is what every robot
near the passage sees alike, so the robots of a stream agree on who goes; and it changes only where
robots head (their waypoints), never their safety rows: the safety theorem is untouched.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..pair.geometry import nan_to_zero, nearest_on_segments, norm

#: A passage narrower than this many robot diameters (with the intent's clearance) holds one stream at a time.
LANES = 2.0
#: How far before a passage's mouth a robot that wants to cross counts as waiting for it, in robot diameters.
APPROACH = 4.0
#: The waiting robots' queue beside a mouth: rows of this many places along the wall, the next row one behind it
#: away from the wall; the places this many robot diameters (with the clearance) apart.
QUEUE_DEPTH, QUEUE_PITCH = 3, 1.2
#: The queue's rank: a waiting robot's distance from the passage along its normal plus this share of its distance
#: across it (below ``1 / (QUEUE_DEPTH - 1)``: a row before the next, along the wall within a row), the places' order.
QUEUE_ACROSS = 0.3


@dataclass(frozen=True)
class Passage:
    """A narrow passage between two obstacles.

    Its middle ``m``, its direction ``n`` (unit), across it ``t``, its half length along ``n`` and its half width.
    """

    m: np.ndarray
    n: np.ndarray
    t: np.ndarray
    half_length: float
    half_width: float


def _closest(a_pts, b_pts):
    """The least distance between two closed polylines (each a polygon's boundary), and the pairs attaining it.

    Every pair of boundary points (vertex to edge) that attains it, to rounding.
    """
    pairs = []
    for src, dst in ((a_pts, b_pts), (b_pts, a_pts)):
        p0, p1 = dst, np.roll(dst, -1, axis=0)
        for p in src:
            q = nearest_on_segments(p, p0, p1)
            dist = norm(q - p)
            k = int(np.argmin(dist))
            pairs.append((float(dist[k]), p, q[k]))
    w = min(x[0] for x in pairs)
    close = [(p, q) for dist, p, q in pairs if dist <= w * (1 + 1e-9) + 1e-12]
    return w, close


def passages(obstacles, radius: float, clearance: float = 0.0) -> tuple[Passage, ...]:
    """The passages between pairs of obstacles that one robot of ``radius`` passes and two cannot pass each other in.

    A pair of obstacles whose least distance ``w`` lies in ``(2 R, LANES 2 R (1 + clearance))``; its middle is the
    mean of the midpoints of the boundary points that attain ``w``, ``t`` across (from one obstacle to the other),
    ``n`` along, and its half length the spread of those midpoints along ``n``.
    """
    out = []
    obstacles = tuple(obstacles)
    for a in range(len(obstacles)):
        for b in range(a + 1, len(obstacles)):
            w, close = _closest(obstacles[a].outline(), obstacles[b].outline())
            if not 2 * radius < w < LANES * 2 * radius * (1 + clearance):
                continue
            mids = np.array([(p + q) / 2 for p, q in close])
            across = np.array([q - p for p, q in close])
            t = across[0] / max(norm(across[0]), 1e-300)
            n = np.array([-t[1], t[0]])
            m = mids.mean(axis=0)
            along = (mids - m) @ n
            out.append(Passage(m, n, t, float(np.ptp(along) / 2 if len(along) > 1 else 0.0), w / 2))
    return tuple(out)


_CACHE: dict = {}


def _passages_of(obstacles, radius: float, clearance: float):
    key = (tuple(repr(o.to_dict()) for o in obstacles), round(radius, 12), round(clearance, 12))
    if key not in _CACHE:
        if len(_CACHE) > 64:
            _CACHE.clear()
        _CACHE[key] = passages(obstacles, radius, clearance)
    return _CACHE[key]


def narrow_passages(fleet, obstacles, opts) -> tuple[Passage, ...]:
    """The passages of ``obstacles`` narrow for the goal robots of ``fleet`` (:func:`passages`), cached; () if none."""
    goal_robots = np.flatnonzero(fleet.cooperative & fleet.has_goal)
    if not obstacles or not goal_robots.size:
        return ()
    return _passages_of(obstacles, float(fleet.radius[goal_robots].max()), opts.get("clearance", 0.0))


def _ranks(pos, wait, side, along) -> np.ndarray:
    """Each waiting robot's place in its side's queue: least ``|along|`` first (ties by position), as all see it."""
    idx = np.flatnonzero(wait)
    rank = np.zeros(len(idx), dtype=int)
    for s in (-1.0, 1.0):
        mine = np.flatnonzero(side[idx] == s)
        order = np.lexsort((pos[idx[mine], 1], pos[idx[mine], 0], np.abs(along[idx[mine]])))
        rank[mine[order]] = np.arange(len(mine))
    return rank


def take_turns(fleet, obstacles, opts):
    """The fleet with every robot that must wait for a passage heading for its waiting point (its waypoint).

    Applied to the goal robots of ``fleet`` as the deciding robots see them (their positions and goals; a
    robot whose goal is not given heads the way it moves). Returns ``fleet`` itself when no passage is
    narrow or nobody must wait.
    """
    if not opts.get("streams", True):
        return fleet
    ways = narrow_passages(fleet, obstacles, opts)
    if not ways:
        return fleet
    goal_robots = np.flatnonzero(fleet.cooperative & fleet.has_goal)
    r_max = float(fleet.radius[goal_robots].max())
    pos, goals = fleet.positions, fleet.goals
    way = np.full((len(fleet), 2), np.nan) if fleet.waypoints is None else np.array(fleet.waypoints)
    changed = False
    for pa in ways:
        rel = pos - pa.m
        along, across = rel @ pa.n, rel @ pa.t
        heading = np.sign(nan_to_zero(goals - pa.m) @ pa.n)  # the side each robot heads for
        side = np.sign(along)
        depth = pa.half_length + 2 * r_max * (1 + opts.get("clearance", 0.0))  # the zone beyond each mouth
        reach = depth + APPROACH * 2 * r_max
        near = fleet.cooperative & fleet.has_goal & (np.abs(across) <= pa.half_width + reach)
        wants = near & (heading != 0) & (heading != side)  # yet to cross
        pitch = QUEUE_PITCH * 2 * r_max * (1 + opts.get("clearance", 0.0))
        crossing = wants & (np.abs(along) <= reach)
        for _ in range(2):  # and the queue's footprint, its rows for those waiting on each side (a robot sent to a
            # place beyond the reach still waits there, rather than turn back for the door and queue again); two
            # rounds, not to a fixed point: that pulls the far group in too (the doorway of 32: 72 % home)
            rows = {s: -(-int(np.sum(crossing & (side == s))) // QUEUE_DEPTH) for s in (-1.0, 1.0)}
            extent = np.where(side > 0, rows[1.0], rows[-1.0]) * pitch + depth + 2 * r_max
            crossing = wants & (np.abs(along) <= np.maximum(reach, extent))
        inside = near & (np.abs(along) <= depth) & (np.abs(across) <= pa.half_width + fleet.radius) & (heading != 0)
        inside &= (heading != side) | (np.abs(along) <= pa.half_length + fleet.radius)  # in it, or still leaving it
        if inside.any():  # the direction of the robot farthest along its crossing keeps it
            progress = np.where(inside, heading * along, -np.inf)
            go = heading[int(np.argmax(progress))]
        elif crossing.any():  # else the nearest waiting robot's direction (ties: along n)
            dist = np.where(crossing, np.abs(along), np.inf)
            nearest = np.flatnonzero(dist <= dist.min() * (1 + 1e-12) + 1e-12)
            go = max(heading[nearest])
        else:
            continue
        wait = crossing & (heading != go) & ~inside
        if not wait.any():
            continue
        # each waits clear of the zone, to its right of the mouth (facing the passage), in a queue that leaves the
        # mouth and the way out of it free
        face = -side[wait][:, None] * pa.n  # toward the passage
        right = np.stack([face[:, 1], -face[:, 0]], axis=1)
        # row: away from the wall; col: along it. Ranked in the places' order, so that a robot keeps its place
        key = np.abs(along) + QUEUE_ACROSS * np.abs(across)
        row, col = np.divmod(_ranks(pos, wait, side, key), QUEUE_DEPTH)
        way[wait] = pa.m - face * (depth + fleet.radius[wait][:, None] + (row * pitch)[:, None]) + \
            right * (pa.half_width + 2 * r_max + ((col + 1) * pitch)[:, None])  # fmt: skip
        changed = True
    return fleet.moved(waypoints=way) if changed else fleet


__all__ = ["APPROACH", "LANES", "QUEUE_ACROSS", "QUEUE_DEPTH", "QUEUE_PITCH", "Passage", "narrow_passages", "passages",
           "take_turns"]
