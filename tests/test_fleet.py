"""Fleets and obstacles as data (cca_opt.fleet.robots, cca_opt.fleet.obstacles; model.md §7, obstacles.md, goals.md)."""

import numpy as np
import pytest
from conftest import encounters
from hypothesis import given, settings
from hypothesis import strategies as st

import cca_opt
from cca_opt import Fleet, Obstacle, ProblemError
from cca_opt.fleet.obstacles import obstacle_geometry
from cca_opt.fleet.robots import robot_costs
from cca_opt.pair.geometry import cvo, min_distance, unit
from cca_opt.pair.programs import quadratic_pair


@given(encounters())
def test_an_encounter_is_a_fleet_of_two_both_ways(e):
    f = Fleet.from_encounter(e)
    assert len(f) == 2 and f.to_encounter() == e and f.to_encounter(1, 0) == e.swapped()
    c, q = robot_costs(f), quadratic_pair(e)
    assert np.allclose(c.k, [q.k_a, q.k_b]) and np.allclose(c.c, [q.c_a, q.c_b])
    assert c.const.sum() == pytest.approx(q.const, abs=1e-9 * max(1, abs(q.const)))
    v = np.random.default_rng(0).normal(size=(2, 2))
    assert c.value(v).sum() == pytest.approx(float(cca_opt.cost(e, v[0], v[1])), rel=1e-9, abs=1e-9)


def test_goal_costs_and_arrival():
    f = Fleet([[0, 0], [5, 0], [9.5, 0]], np.zeros((3, 2)), goals=[[10, 0], [10, 0], [10, 0]], pref_speed=1.0,
              v_max=2.0)  # fmt: skip
    u = f.preferred_velocities()
    assert np.allclose(u, [[1, 0], [1, 0], [0.5, 0]])  # a unit vector, shorter within 1 m
    c = robot_costs(f)
    assert np.allclose(c.c, u / 2) and np.allclose(c.k, 2 / 4)  # (w_v u + w_e v) / (w_v + w_e), (w_v + w_e) / Vmax^2
    v = np.array([[0.3, 0.1], [1.2, -0.5], [0.0, 0.0]])
    direct = (np.sum((v - u) ** 2, axis=1) + np.sum(v**2, axis=1)) / 4
    assert np.allclose(c.value(v), direct)


def test_mixed_objectives_and_flags():
    f = Fleet([[0, 0], [5, 0]], [[0, 0], [0, 0]], directions=[0.0, np.nan], goals=[[np.nan, np.nan], [0, 5]],
              cooperative=[True, False])  # fmt: skip
    assert f.has_goal.tolist() == [False, True] and f.cooperative.tolist() == [True, False]
    with pytest.raises(ProblemError, match="robot 1 has a goal"):
        f.to_encounter()


BAD = [
    (dict(positions=[[0, 0]], velocities=[[0, 0], [0, 0]], directions=[0]), "velocities must have shape"),
    (dict(positions=[[0, 0], [1, np.nan]], velocities=np.zeros((2, 2)), directions=[0, 0]), r"positions\[1\]"),
    (dict(positions=[[True, False], [False, True]], velocities=np.zeros((2, 2)), directions=[0, 0]),
     "positions must be an array of 2-vectors of numbers"),
    (dict(positions=np.zeros((2, 2)), velocities=[["0", "0"], ["1", "0"]], directions=[0, 0]), "velocities must be"),
    (dict(positions=np.zeros((2, 2)), velocities=np.zeros((2, 2)), directions=[0, 0], radius=[1, -1]), r"radius\[1\]"),
    (dict(positions=np.zeros((2, 2)), velocities=np.zeros((2, 2)), directions=[0, 0], v_max=[1, 0]), r"v_max\[1\]"),
    (dict(positions=np.zeros((2, 2)), velocities=np.zeros((2, 2)), directions=[0, 0], w_e=0), r"w_e\[0\]"),
    (dict(positions=np.zeros((2, 2)), velocities=np.zeros((2, 2)), directions=[0, 0], goals=[[1, 1], [np.nan] * 2]),
     "robot 0 has two objectives"),
    (dict(positions=np.zeros((2, 2)), velocities=np.zeros((2, 2)), directions=[0, 0], cooperative="yes"),
     "cooperative"),
    (dict(positions=np.zeros((0, 2)), velocities=np.zeros((0, 2)), directions=[]), "at least one robot"),
]  # fmt: skip


def test_an_observed_speed_above_the_limit_is_taken_at_the_limit_and_an_objective_may_be_inferred():
    f = Fleet(np.array([[0.0, 0.0], [3.0, 0.0]]), [[0, 0], [-2.0, 0.005]], directions=[0, np.nan])
    assert np.allclose(f.velocities[1], np.array([-2.0, 0.005]) / np.hypot(2.0, 0.005))  # its projection on the disk
    assert list(f.has_objective) == [True, False]
    assert cca_opt.decide(f, 0).status in cca_opt.STATUSES  # decided, never refused


@pytest.mark.parametrize("fields,match", BAD)
def test_bad_fleets_name_the_robot_and_the_field(fields, match):
    with pytest.raises(ProblemError, match=match):
        Fleet(**fields)


@pytest.mark.parametrize("value,message", [([1.0, -1.0], r"radius\[1\] must be > 0, got -1.0"),
                                           (True, r"radius\[0\] must be a real number, got True"),
                                           ([1.0, "a"], r"radius\[1\] must be a real number, got 'a'"),
                                           ([1.0, 1.0, 1.0], r"radius must be one number or 2 \(one per robot\)"),
                                           ([1.0, np.inf], r"radius\[1\] must be finite, got inf")])  # fmt: skip
def test_every_per_robot_field_is_checked_by_one_rule(value, message):
    """A fleet, a pair's scenario and a unicycle's fields: one check (cca_opt._validate.per_robot), one message."""
    from cca_opt.sim.scenario import Scenario

    z = np.zeros((2, 2))
    with pytest.raises(ProblemError, match=message):
        Fleet(z + [[0, 0], [5, 0]], z, directions=[0, 0], radius=value)
    with pytest.raises(ProblemError, match=message):
        Scenario(z + [[0, 0], [5, 0]], z, [0, 0], radius=value)
    with pytest.raises(ProblemError, match=message.replace("radius", "look_ahead")):
        Fleet(z + [[0, 0], [5, 0]], z, directions=[0, 0], kinematics="unicycle", headings=0.0, look_ahead=value)


@pytest.mark.parametrize(
    "make,match",
    [(lambda: Obstacle.disc([0, 0], 0), "radius"), (lambda: Obstacle.disc([0, np.inf], 1), "centre"),
     (lambda: Obstacle.polygon([[0, 0], [1, 0]]), "at least 3"),
     (lambda: Obstacle.polygon([[0, 0], [2, 0], [1, 1], [1, -1]]), "convex"),
     (lambda: Obstacle.polygon([[0, 0], [0, 0], [1, 1]]), "repeat"),
     (lambda: cca_opt.decide(Fleet([[0, 0]], [[0, 0]], directions=[0]), 0, obstacles=["wall"]), r"obstacles\[0\]")],
)  # fmt: skip
def test_bad_obstacles(make, match):
    with pytest.raises(ProblemError, match=match):
        make()


def test_polygon_orientation_and_nearest_point():
    cw = Obstacle.polygon([[0, 0], [0, 1], [1, 1], [1, 0]])
    ccw = Obstacle.polygon([[0, 0], [1, 0], [1, 1], [0, 1]])
    assert np.allclose(np.sort(cw.vertices, axis=0), np.sort(ccw.vertices, axis=0))
    assert np.allclose(cw.nearest_point([3, 0.5]), [1, 0.5]) and cw.contains([0.5, 0.5]) and not cw.contains([2, 2])
    assert Obstacle.from_dict(cw.to_dict()).vertices.tolist() == cw.vertices.tolist()


def _hits(obstacle, p, radius, v, duration):
    t = np.linspace(0.0, duration, 4001)
    path = p[None, :] + t[:, None] * v[None, :]
    if obstacle.kind == "disc":
        return np.min(np.hypot(*(path - obstacle.centre).T)) < obstacle.radius + radius - 1e-9
    return any(obstacle.contains(x) or np.hypot(*(obstacle.nearest_point(x) - x)) < radius - 1e-9 for x in path)


SQUARE = Obstacle.polygon([[2, -1], [4, -1], [4, 1], [2, 1]])
TRIANGLE = Obstacle.polygon([[3, -2], [5, 1], [1.5, 2]])
DISC = Obstacle.disc([4, 0.5], 1.5)


@settings(max_examples=60)
@given(st.sampled_from([SQUARE, TRIANGLE, DISC]), st.floats(-np.pi, np.pi), st.floats(0.05, 1.0),
       st.sampled_from([np.inf, 2.0, 8.0]), st.floats(0.2, 1.0))  # fmt: skip
def test_a_velocity_in_a_piece_never_enters_the_obstacle_within_the_horizon(obs, heading, speed, tau, radius):
    """A robot outside the inflated obstacle, moving at any velocity that lies in one of the pieces, stays off it."""
    p = np.array([-1.5, 0.0])
    g = obstacle_geometry(obs, p[None], [radius], tau)
    v = speed * 3 * unit(heading)
    pieces = [q for q in ("left", "right", "front") if g.valid[q][0]]
    inside = [q for q in pieces if float(g.normals[q][0] @ v) <= g.offsets[q][0]]
    if inside:
        assert not _hits(obs, p, radius, v, tau if np.isfinite(tau) else 60.0)
    if not np.isfinite(tau) and not inside:  # in the cone: it does hit, sooner or later
        assert _hits(obs, p, radius, v, 200.0) or float(np.linalg.norm(v)) == 0


def test_a_disc_obstacle_is_the_pair_cone():
    p = np.array([[0.0, 0.0]])
    g = obstacle_geometry(Obstacle.disc([5, 0], 1.0), p, [1.0])
    e = cca_opt.Encounter([0, 0], [5, 0], [0, 0], [0, 0], 0, 0)
    assert g.alpha[0] == pytest.approx(cvo(e).alpha) and np.allclose(g.normals["left"][0], cvo(e).normal("left"))


def test_min_distance_agrees_for_a_walker():
    assert min_distance(np.zeros(2), np.array([5.0, 0]), np.zeros(2), np.array([-1.0, 0]), 10.0) == 0.0


def test_a_paths_distance_to_an_obstacle_is_exact():
    """Obstacle.path_distance against dense sampling of the path: never above it, and within the sampling's step."""
    rng = np.random.default_rng(11)
    shapes = [Obstacle.disc([0.5, -0.2], 1.3), Obstacle.polygon([[-1, -1], [2, -0.5], [1.5, 2], [-0.5, 1.5]])]
    for o in shapes:
        a = rng.uniform(-4, 4, (60, 2))
        b = a + rng.uniform(-3, 3, (60, 2))
        exact = o.path_distance(a, b)
        for k in range(60):
            pts = a[k] + np.linspace(0, 1, 601)[:, None] * (b[k] - a[k])
            sampled = min(0.0 if o.contains(x) else np.hypot(*(o.nearest_point(x) - x)) for x in pts)
            step = np.hypot(*(b[k] - a[k])) / 600
            assert exact[k] <= sampled + 1e-12 and sampled <= exact[k] + step


def test_a_discs_outline_lies_on_its_circle_or_holds_it():
    """Obstacle.outline: a polygon's vertices; a disc's k-gon on its circle, or (outside) the k-gon whose edges
    touch it, which holds the disc (what RVO2, taking polygons, is given)."""
    from cca_opt.pair.geometry import nearest_on_segments

    square = Obstacle.polygon([[0, 0], [1, 0], [1, 1], [0, 1]])
    assert np.array_equal(square.outline(), square.vertices)
    disc = Obstacle.disc([2.0, -1.0], 0.5)
    on = disc.outline(12)
    assert on.shape == (12, 2) and np.allclose(np.hypot(*(on - disc.centre).T), 0.5)
    out = disc.outline(16, outside=True)
    edges = nearest_on_segments(disc.centre, out, np.roll(out, -1, axis=0))
    assert np.allclose(np.hypot(*(edges - disc.centre).T), 0.5)  # every edge touches the circle
    assert all(Obstacle.polygon(out).contains(disc.centre + 0.5 * np.array([np.cos(a), np.sin(a)]))
               for a in np.linspace(0, 2 * np.pi, 50))  # fmt: skip


def test_a_fleets_preferred_velocities_are_computed_once_and_follow_its_moves():
    """preferred_velocities: a new, writable array each call (the fleet's own unchanged by a caller's writes), and a
    moved fleet's (new positions, waypoints, a subset) its own, not the fleet's it was moved from."""
    f = Fleet([[0.0, 0.0], [4.0, 0.0], [0.0, 3.0]], np.zeros((3, 2)), goals=[[8.0, 0.0], [-4.0, 0.0], [0.0, 3.5]],
              radius=0.5, v_max=1.0, arrival=1.0)  # fmt: skip
    first = f.preferred_velocities()
    assert np.allclose(first, [[1.0, 0.0], [-1.0, 0.0], [0.0, 0.5]])
    first[:] = 7.0
    assert np.allclose(f.preferred_velocities(), [[1.0, 0.0], [-1.0, 0.0], [0.0, 0.5]])
    moved = f.moved(positions=[[8.0, 0.5], [4.0, 0.0], [0.0, 0.0]])
    assert np.allclose(moved.preferred_velocities(), [[0.0, -0.5], [-1.0, 0.0], [0.0, 1.0]])
    way = f.moved(waypoints=[[0.0, 2.0], [np.nan, np.nan], [np.nan, np.nan]])
    assert np.allclose(way.preferred_velocities()[0], [0.0, 1.0])
    sub = f.moved([2, 0])
    assert np.allclose(sub.preferred_velocities(), [[0.0, 0.5], [1.0, 0.0]])
    assert np.allclose(f.preferred_velocities(), [[1.0, 0.0], [-1.0, 0.0], [0.0, 0.5]])


def test_a_fleet_of_checked_arrays_is_the_constructors():
    """Fleet._of_arrays (the Controller's, without a second check) makes what the constructor makes of the same arrays,
    a non-cooperative agent's heading taken as its direction included."""
    from cca_opt.fleet.robots import _FIELDS

    rng = np.random.default_rng(4)
    n = 7
    goals = rng.normal(0, 5, (n, 2))
    directions = np.full(n, np.nan)
    goals[[2, 5]] = np.nan
    directions[2] = 0.7  # robot 5: no objective, and not cooperative
    coop = np.ones(n, bool)
    coop[[4, 5]] = False
    fields = dict(positions=rng.normal(0, 5, (n, 2)), velocities=rng.normal(0, 0.5, (n, 2)), directions=directions,
                  goals=goals, radius=rng.uniform(0.2, 1, n), v_max=rng.uniform(1, 2, n), w_v=np.ones(n),
                  w_e=rng.uniform(0.5, 1, n), pref_speed=rng.uniform(0.5, 1, n), arrival=np.ones(n),
                  cooperative=coop)
    made = Fleet._of_arrays(**{k: np.array(v) for k, v in fields.items()})
    checked = Fleet(**fields)
    for k in _FIELDS:
        a, b = getattr(made, k), getattr(checked, k)
        same = (a is None and b is None) or (isinstance(a, str) and a == b) or np.array_equal(a, b, equal_nan=True)
        assert same, k
    assert np.isfinite(made.directions[5])
    assert np.array_equal(made.preferred_velocities(), checked.preferred_velocities(), equal_nan=True)
