"""Goal guidance round obstacles (cca_opt.fleet.roadmap; formulations/roadmap.md)."""

import itertools

import numpy as np
import pytest

from cca_opt import Fleet, Obstacle
from cca_opt.fleet.roadmap import Roadmap
from cca_opt.sim.fleet_scenarios import FleetScenario
from cca_opt.sim.simulate_fleet import simulate_fleet

WALLS = (Obstacle.polygon([[-1, -8], [1, -8], [1, 3], [-1, 3]]), Obstacle.disc([4.0, 5.0], 1.0))


def _clear(a, b, obstacles, radius):
    """Whether the segment [a, b] keeps ``radius`` from every obstacle, by dense sampling (an independent check)."""
    for t in np.linspace(0, 1, 400):
        x = a + t * (b - a)
        for o in obstacles:
            if o.contains(x) or np.hypot(*(o.nearest_point(x) - x)) < radius * (1 - 1e-6):
                return False
    return True


def test_the_waypoint_is_seen_and_starts_the_shortest_path():
    """The robot's waypoint is in sight, and the path through it is no longer than any path through up to three
    corners that a brute-force search finds with its own visibility test."""
    radius, start, goal = 0.5, np.array([-6.0, 0.0]), np.array([6.0, 1.0])
    rm = Roadmap(WALLS, radius, [goal])
    w = rm.waypoints(start[None], goal[None])[0]
    assert not np.allclose(w, goal) and _clear(start, w, WALLS, radius)
    pts = [start, *rm.nodes, goal]  # 0: the start, -1: the goal
    clear = {(a, b): _clear(pts[a], pts[b], WALLS, radius) for a in range(len(pts)) for b in range(a + 1, len(pts))}
    seen = lambda a, b: clear[(min(a, b), max(a, b))]  # noqa: E731
    best = np.inf
    for k in range(1, 4):
        for seq in itertools.permutations(range(1, len(pts) - 1), k):
            path = [0, *seq, len(pts) - 1]
            if all(seen(path[m], path[m + 1]) for m in range(len(path) - 1)):
                best = min(best, sum(np.hypot(*(pts[path[m + 1]] - pts[path[m]])) for m in range(len(path) - 1)))
    via = np.hypot(*(w - start)) + rm.to_goal[0][int(np.argmin(np.hypot(*(rm.nodes - w).T)))]
    assert via == pytest.approx(best, rel=1e-9)
    assert np.allclose(rm.waypoints(goal[None] + [0.5, 0.0], goal[None])[0], goal)  # in sight: the goal itself


def test_a_robot_in_a_cup_gets_home_with_the_guidance_and_not_without():
    """A cup of three walls opening away from the goal: heading straight for the goal, the robot stays in it."""
    fleet = Fleet([[-1.0, 0.0]], [[0.0, 0.0]], goals=[[6.0, 0.0]], radius=0.5, v_max=1.0)
    wall = (Obstacle.polygon([[1, -4], [2, -4], [2, 4], [1, 4]]), Obstacle.polygon([[-5, 3], [1, 3], [1, 4], [-5, 4]]),
            Obstacle.polygon([[-5, -4], [1, -4], [1, -3], [-5, -3]]))  # fmt: skip
    guided = simulate_fleet(FleetScenario(fleet, wall, dt=0.25, roadmap=True), "fcca").metrics
    straight = simulate_fleet(FleetScenario(fleet, wall, dt=0.25), "fcca").metrics
    assert guided["success_rate"] == 1.0 and guided["obstacle_collisions"] == 0
    assert straight["success_rate"] == 0.0 and straight["obstacle_collisions"] == 0


def test_a_disc_that_the_straight_path_clears_by_less_than_the_radius_blocks_it():
    """The straight path to the goal passes 0.3 m off a disc: a robot of radius 0.5 cannot take it, so its waypoint
    is a corner round the disc (one of radius 0.2 can, and heads straight for its goal)."""
    disc = Obstacle.disc([5.0, 1.3], 1.0)
    goal = np.array([[10.0, 0.0]])
    wide = Roadmap([disc], 0.5, goal).waypoints(np.zeros((1, 2)), goal)
    assert not np.allclose(wide, goal) and np.hypot(*(wide[0] - disc.centre)) >= 1.0 + 0.5
    thin = Roadmap([disc], 0.2, goal).waypoints(np.zeros((1, 2)), goal)
    assert np.allclose(thin, goal)
