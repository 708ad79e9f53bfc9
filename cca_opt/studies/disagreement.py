"""One decision step under bounded disagreement, on dense random fleets with worst-case errors: pure data.

The bounded-disagreement theorem (``formulations/decentralised.md``) measured: every robot of a dense
random scene sees every neighbour with an error of its own, of the bound's size in the worst directions
(every neighbour nearer, farther, sideways, the two robots of a pair erring in opposite senses) or at
random within it, and keeps its rows for that bound; every cooperative pair is then checked in continuous
time from the TRUE positions over the step. ``tests/test_decision.py`` runs the same scenes as a property
test; ``cca-opt crowd-bench --noise`` reports this study's count as a target.
"""

from __future__ import annotations

import numpy as np

from ..fleet.decision import decide_many
from ..fleet.obstacles import Obstacle
from ..fleet.robots import Fleet
from ..pair.geometry import min_distance, unit

#: The error patterns: every neighbour seen nearer, farther, sideways (each observer its own side), the two robots
#: of a pair erring in opposite senses, or at random within the bound.
KINDS = ("nearer", "farther", "sideways", "opposite", "random")


def dense_scene(seed: int):
    """A dense random scene: ``(fleet, obstacles, dt)``.

    8-32 robots packed 0-0.6 m apart (mixed radii and speed limits, goals or directions), a few walkers,
    and convex obstacles, none overlapping at the start.
    """
    rng = np.random.default_rng(seed)
    n = int(rng.integers(8, 33))
    radius = rng.uniform(0.2, 1.0, n)
    v_max = rng.uniform(0.5, 2.0, n)
    pos = [np.zeros(2)]
    while len(pos) < n:  # each new robot 0-0.6 m from one already placed, clear of every other
        k = int(rng.integers(len(pos)))
        th = rng.uniform(0, 2 * np.pi)
        p = pos[k] + (radius[k] + radius[len(pos)] + rng.uniform(1e-3, 0.6)) * unit(th, numpy=True)
        if all(np.hypot(*(p - q)) > radius[m] + radius[len(pos)] + 1e-3 for m, q in enumerate(pos)):
            pos.append(p)
    pos = np.array(pos)
    th = rng.uniform(-np.pi, np.pi, n)
    vel = unit(th) * (v_max * rng.uniform(0, 1, n))[:, None]
    coop = rng.uniform(size=n) > 0.12
    goals = np.where((rng.uniform(size=n) < 0.5)[:, None], pos + rng.uniform(-10, 10, (n, 2)), np.nan)
    dirs = np.where(np.isnan(goals[:, 0]), rng.uniform(-np.pi, np.pi, n), np.nan)
    obstacles = []
    centre = pos.mean(axis=0)
    for _ in range(int(rng.integers(0, 3))):  # a disc or a square beyond the crowd's edge, 0-0.6 m off it
        th = rng.uniform(0, 2 * np.pi)
        e = unit(th, numpy=True)
        edge = np.max((pos - centre) @ e + radius)
        size = rng.uniform(0.3, 2.0)
        c = centre + (edge + size + rng.uniform(0.01, 0.6)) * e
        obs = Obstacle.disc(c, size) if rng.uniform() < 0.5 else Obstacle.polygon(
            c + size / np.sqrt(2) * np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]]))  # fmt: skip
        if all(float(obs.path_distance(p[None], p[None])[0]) > r for p, r in zip(pos, radius)):
            obstacles.append(obs)
    fleet = Fleet(pos, vel, directions=dirs, goals=goals, radius=radius, v_max=v_max, cooperative=coop)
    return fleet, obstacles, float(rng.choice([0.1, 0.25, 0.5, 1.0]))


def observed_with_errors(fleet, delta: float, kind: int, rng) -> np.ndarray:
    """Each robot's view of every robot (N, N, 2) with its own error of size ``delta`` in the pattern ``KINDS[kind]``.

    Its own row is exact.
    """
    n = len(fleet)
    views = np.broadcast_to(fleet.positions, (n, n, 2)).copy()
    for i in range(n):
        rel = fleet.positions - fleet.positions[i]
        u = rel / np.maximum(np.hypot(*rel.T), 1e-12)[:, None]
        side = np.stack([-u[:, 1], u[:, 0]], axis=1)
        if kind == 0:
            e = -u * delta
        elif kind == 1:
            e = u * delta
        elif kind == 2:
            e = side * delta * rng.choice([-1.0, 1.0])
        elif kind == 3:
            e = side * delta * np.where(np.arange(n) > i, 1.0, -1.0)[:, None]
        else:
            th = rng.uniform(0, 2 * np.pi, n)
            e = delta * rng.uniform(0, 1, (n, 1)) * unit(th)
        e[i] = 0.0
        views[i] = fleet.positions + e
    return views


def pair_overlaps(fleet, velocities, dt: float) -> list[tuple[int, int]]:
    """The cooperative pairs closer than their combined radius at some time of the step, from the true positions."""
    out = []
    for i in range(len(fleet)):
        for j in range(i + 1, len(fleet)):
            if fleet.cooperative[i] and fleet.cooperative[j]:
                rr = fleet.radius[i] + fleet.radius[j]
                d = min_distance(fleet.positions[i], fleet.positions[j], velocities[i], velocities[j], dt)
                if d < rr * (1 - 1e-9):
                    out.append((i, j))
    return out


def run(scenes: int = 300, seed: int = 2026) -> dict:
    """Every scene under every error pattern, each robot told its bound: the overlaps found, the pairs checked.

    Alternately by its perception margin (with the speed split) and by the option ``delta_p`` (with the motion
    split).
    """
    rng = np.random.default_rng(seed)
    overlaps, pairs = 0, 0
    for k in range(scenes):
        fleet, obstacles, dt = dense_scene(int(rng.integers(2**32)))
        kind = k % len(KINDS)
        delta = float(rng.uniform(0.02, 0.3))
        views = observed_with_errors(fleet, delta, kind, rng)
        n = len(fleet)
        told = ({"pair_margin": np.full((n, n), delta), "split": "speed"} if k % 2 else
                {"delta_p": delta, "split": "motion"})  # fmt: skip
        ds = decide_many(fleet, None, obstacles, perceived=views, time_step=dt, **told)
        overlaps += len(pair_overlaps(fleet, np.array([d.velocity for d in ds]), dt))
        coop = int(fleet.cooperative.sum())
        pairs += coop * (coop - 1) // 2
    return {"scenes": scenes, "seed": seed, "pairs": pairs, "overlaps": overlaps, "kinds": list(KINDS)}


__all__ = ["KINDS", "dense_scene", "observed_with_errors", "pair_overlaps", "run"]
