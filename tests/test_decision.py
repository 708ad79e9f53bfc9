"""The decentralised decision (cca_opt.decide; formulations/decentralised.md)."""

import math

import numpy as np
import pytest
from conftest import colliding_encounters, encounters
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import cca_opt
from cca_opt import Controller, Fleet, Obstacle, ProblemError, decide, decide_many
from cca_opt.pair.geometry import min_distance, pair_geometry
from cca_opt.studies.disagreement import dense_scene, observed_with_errors, pair_overlaps

DT = (0.1, 0.5, 2.0)


@given(encounters(overlap=False), st.sampled_from(DT))
def test_for_two_robots_the_decision_is_the_pairs_fcca_unless_it_would_close_the_gap(e, dt):
    """For two robots the decision is exactly the pair's FCCA whenever the optimum cannot close the gap within
    the step (the pair farther than twice what the optimum's speeds cover in it); and always keeps them apart.
    Without a clearance, the paper's FCCA; with the default clearance, the FCCA of the radii grown by it."""
    import dataclasses

    from cca_opt.fleet.decision import CLEARANCE

    f = Fleet.from_encounter(e)
    gap = np.hypot(*(e.p_b - e.p_a)) - e.combined_radius
    grown = dataclasses.replace(e, radius_a=e.radius_a * (1 + CLEARANCE), radius_b=e.radius_b * (1 + CLEARANCE))
    for enc, opts in ((e, {"clearance": 0.0}), (grown, {})):
        sol = cca_opt.solve(enc, "fcca", "dual")
        a, b = decide(f, 0, time_step=dt, **opts), decide(f, 1, time_step=dt, **opts)
        if gap >= 2 * (np.hypot(*sol.v_a) + np.hypot(*sol.v_b)) * dt and enc.combined_radius < np.hypot(
                *(e.p_b - e.p_a)):  # fmt: skip
            assert np.allclose(a.velocity, sol.v_a, atol=1e-9) and np.allclose(b.velocity, sol.v_b, atol=1e-9)
            assert a.status == b.status == "optimal" and max(a.extras["residual"], b.extras["residual"]) <= 1e-9
            if sol.side is not None:
                assert a.pieces[1] == sol.side == b.pieces[0]
        assert min_distance(e.p_a, e.p_b, a.velocity, b.velocity, dt) >= e.combined_radius * (1 - 1e-9)


@given(colliding_encounters(), st.sampled_from([1.0, 4.0]))
def test_for_two_robots_with_a_horizon_too(e, tau):
    f = Fleet.from_encounter(e)
    sol = cca_opt.solve(e, "fcca", "dual", horizon=tau)
    assume(np.hypot(*(e.p_b - e.p_a)) - e.combined_radius >= 2 * (e.v_max_a + e.v_max_b) * 0.5)
    assert np.allclose(decide(f, 0, horizon=tau, clearance=0.0).velocity, sol.v_a, atol=1e-9)


@st.composite
def fleets(draw, n_max=8, noncooperative=False, goals=False, crowded=False):
    n = draw(st.integers(6 if crowded else 3, n_max))
    seed = draw(st.integers(0, 2**31))
    rng = np.random.default_rng(seed)
    pos = []
    half = 4.5 if crowded else 7.0
    while len(pos) < n:  # robots at least 2.2 m apart (radius 1): no overlap at the start
        p = rng.uniform(-half, half, 2)
        if all(np.hypot(*(p - q)) > 2.2 for q in pos):
            pos.append(p)
    th = rng.uniform(-np.pi, np.pi, n)
    vel = np.stack([np.cos(th), np.sin(th)], 1) * rng.uniform(0, 1, (n, 1))
    if crowded:  # everyone heading for the middle, as in a circle swap
        vel = -np.array(pos) / np.linalg.norm(pos, axis=1, keepdims=True) * rng.uniform(0.6, 1.0, (n, 1))
    kw = {"goals": rng.uniform(-8, 8, (n, 2))} if goals else {"directions": rng.uniform(-np.pi, np.pi, n)}
    coop = rng.uniform(size=n) > 0.3 if noncooperative else True
    return Fleet(np.array(pos), vel, cooperative=coop, **kw)


def _segment_distance(a0, a1, b0, b1):
    """Least distance between the segments [a0, a1] and [b0, b1] (0 if they cross)."""
    def point_segment(p, s0, s1):
        d = s1 - s0
        t = np.clip(np.dot(p - s0, d) / max(np.dot(d, d), 1e-300), 0.0, 1.0)
        return np.hypot(*(s0 + t * d - p))

    da, db = a1 - a0, b1 - b0
    den = da[0] * db[1] - da[1] * db[0]
    if abs(den) > 1e-15:
        s = ((b0 - a0)[0] * db[1] - (b0 - a0)[1] * db[0]) / den
        u = ((b0 - a0)[0] * da[1] - (b0 - a0)[1] * da[0]) / den
        if 0 <= s <= 1 and 0 <= u <= 1:
            return 0.0
    return min(point_segment(a0, b0, b1), point_segment(a1, b0, b1), point_segment(b0, a0, a1),
               point_segment(b1, a0, a1))  # fmt: skip


def _obstacle_distance(obs, p, v, dt):
    """The least distance from the path p + v t, t in [0, dt], to the obstacle (0 if it enters it)."""
    if obs.kind == "disc":
        return max(0.0, float(min_distance(p, obs.centre, v, np.zeros(2), dt)) - obs.radius)
    if obs.contains(p) or obs.contains(p + v * dt):
        return 0.0
    vs = obs.vertices
    return min(_segment_distance(p, p + v * dt, vs[k], vs[(k + 1) % len(vs)]) for k in range(len(vs)))


@settings(max_examples=200, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_the_safety_theorem_every_cooperative_pair_and_obstacle_stays_clear_over_the_step(seed):
    """formulations/decentralised.md, the theorem: from a state where nothing overlaps, one decision step of every
    robot (identical perception) keeps every cooperative pair at least its combined radius apart and every robot off
    every obstacle, over the whole step (continuous time), judged from the positions alone. Walkers are counted apart:
    a robot is only sure to keep clear of one that does not alone close the gap."""
    fleet, obstacles, dt = dense_scene(seed)
    gaps = [np.hypot(*(fleet.positions[j] - fleet.positions[i])) - fleet.radius[i] - fleet.radius[j]
            for i in range(len(fleet)) for j in range(i + 1, len(fleet))]  # fmt: skip
    margin = 0.5 * min(gaps) if seed % 3 == 2 else 0.0  # the option margin (no pair starts within it): the pairs
    # then stay that much farther apart
    ds = decide_many(fleet, None, obstacles, time_step=dt, margin=margin)
    v = np.array([d.velocity for d in ds])
    assert all(d.status in ("optimal", "relaxed", "exposed", "passive") for d in ds)
    n = len(fleet)
    for i in range(n):
        assert np.hypot(*v[i]) <= fleet.v_max[i] * (1 + 1e-9)
        for j in range(i + 1, n):
            rr = fleet.radius[i] + fleet.radius[j] + margin
            sep = min_distance(fleet.positions[i], fleet.positions[j], v[i], v[j], dt)
            if fleet.cooperative[i] and fleet.cooperative[j]:
                assert sep >= rr * (1 - 1e-9), (i, j, sep, rr)
            elif fleet.cooperative[i] != fleet.cooperative[j]:  # a walker: kept clear unless the robot could not
                robot = i if fleet.cooperative[i] else j
                if ds[robot].extras["levels"]["walker"] == 0:
                    assert sep >= rr * (1 - 1e-9), (i, j, sep, rr)
        if fleet.cooperative[i]:
            for o in obstacles:
                assert _obstacle_distance(o, fleet.positions[i], v[i], dt) >= fleet.radius[i] * (1 - 1e-9)


def test_the_safety_theorem_fails_on_a_broken_split(monkeypatch):
    """The theorem's test catches a split whose shares add up to more than the pair's room."""
    import cca_opt.fleet.constraints as constraints

    good = constraints.split
    monkeypatch.setattr(constraints, "split", lambda g, a_i, a_j: good(g, a_i, a_j) + 0.3 * np.abs(g))
    broken = 0
    for seed in range(40):
        fleet, obstacles, dt = dense_scene(seed)
        ds = decide_many(fleet, None, obstacles, time_step=dt)
        v = np.array([d.velocity for d in ds])
        for i in range(len(fleet)):
            for j in range(i + 1, len(fleet)):
                if fleet.cooperative[i] and fleet.cooperative[j]:
                    rr = fleet.radius[i] + fleet.radius[j]
                    broken += min_distance(fleet.positions[i], fleet.positions[j], v[i], v[j], dt) < rr * (1 - 1e-9)
    assert broken > 0


def _pairs_inside(fleet, decisions, obstacles=(), tau=np.inf):
    """Pairs inside their CVO among those whose two robots kept their intent rows exactly (both "optimal"), or
    against a non-cooperative agent."""
    v = np.array([d.velocity for d in decisions])
    status = [d.status for d in decisions]
    bad = []
    for i in range(len(fleet)):
        for j in range(i + 1, len(fleet)):
            kinds = {status[i], status[j]} - {"passive"}
            if kinds != {"optimal"}:
                continue
            g = pair_geometry(fleet.positions[j] - fleet.positions[i], fleet.radius[i] + fleet.radius[j], tau)
            if g.penetration(v[i] - v[j]) > 1e-9 * (fleet.v_max[i] + fleet.v_max[j]):
                bad.append((i, j))
    return bad


@settings(max_examples=60)
@given(fleets(), st.sampled_from([np.inf, 3.0]))
def test_identical_perception_keeps_every_pair_that_kept_its_intent_outside_its_cvo(fleet, tau):
    """The intent's argument of formulations/decentralised.md: every pair whose two robots kept their intent rows
    exactly ends in its piece."""
    ds = decide_many(fleet, horizon=tau)
    assert _pairs_inside(fleet, ds, tau=tau) == []
    assert all(d.status in ("optimal", "relaxed") for d in ds)


@settings(max_examples=40)
@given(fleets(noncooperative=True))
def test_against_non_cooperative_agents_the_robot_takes_the_whole_correction(fleet):
    ds = decide_many(fleet)
    for i, d in enumerate(ds):
        if not fleet.cooperative[i]:
            assert d.status == "passive" and np.array_equal(d.velocity, fleet.velocities[i])
    assert _pairs_inside(fleet, ds) == []


def test_shared_slack_for_pairs_already_safe():
    """Robots 0 and 1 head apart (their own optima are safe); robot 2 pushes robot 0 toward 1: without the
    slack constraint robot 0 could turn into robot 1's path."""
    f = Fleet([[0, 0], [3, 0], [-1.5, -3]], [[-0.5, 0], [1, 0], [0, 1]], directions=[np.pi, 0.0, np.pi / 2])
    ds = decide_many(f)
    assert ds[0].pieces[1] in ("left", "right") and ds[1].pieces[0] == ds[0].pieces[1]
    assert _pairs_inside(f, ds) == []


def test_options_and_neighbours():
    f = Fleet([[0, 0], [3, 0], [30, 0], [0, 4]], np.zeros((4, 2)), directions=[0, np.pi, np.pi, 0])
    d = decide(f, 0, reaction_radius=10.0)
    assert d.neighbours.tolist() == [1, 3]  # nearest first, 30 m away is beyond the reaction radius
    assert decide(f, 0, max_neighbours=1).neighbours.tolist() == [1]
    assert decide(f, 0, max_neighbours=0).pieces == {}
    for bad, match in [({"horizon": -1}, "horizon"), ({"max_neighbours": -1}, "max_neighbours"),
                       ({"reaction_radius": 0}, "reaction_radius"), ({"margin": -1}, "margin"),
                       ({"speed": 1}, "unknown option"), ({"time_step": 0}, "time_step"),
                       ({"time_step": "1"}, "time_step"), ({"guard": 1.0}, "unknown option")]:  # fmt: skip
        with pytest.raises(ProblemError, match=match):
            decide(f, 0, **bad)
    with pytest.raises(ProblemError, match="robot index"):
        decide(f, "0")
    with pytest.raises(ProblemError, match="robots must be indices"):
        decide_many(f, [7])


def _run(fleet, steps, dt, obstacles=(), **options):
    """A minimal closed loop: every robot decides, all move at once. Returns positions (K+1, N, 2) and velocities."""
    pos = [fleet.positions.copy()]
    vel = [fleet.velocities.copy()]
    f = fleet
    for _ in range(steps):
        ds = decide_many(f, obstacles=obstacles, **options)
        v = np.array([d.velocity for d in ds])
        v = np.where(f.cooperative[:, None], cca_opt.pair.geometry.project_disk(v, f.v_max), f.velocities)
        p = f.positions + v * dt
        pos.append(p)
        vel.append(v)
        f = f.replace(positions=p, velocities=v)
    return np.array(pos), np.array(vel)


def test_a_goal_robot_stops_within_its_tolerance():
    f = Fleet([[0, 0]], [[0, 0]], goals=[[8, 3]], v_max=2.0, pref_speed=1.0)
    pos, vel = _run(f, 80, 0.25)
    assert np.hypot(*(pos[-1, 0] - [8, 3])) < 0.05 and np.hypot(*vel[-1, 0]) < 0.05


def test_no_contact_with_a_non_cooperative_walker():
    """A person walks straight at the robot, which takes the whole avoidance (RVO2 units)."""
    f = Fleet([[0, 0], [12, 0.3]], [[0, 0], [-1, 0]], goals=[[20, 0], [np.nan, np.nan]], directions=[np.nan, np.pi],
              radius=1.0, v_max=2.0, pref_speed=1.0, cooperative=[True, False])  # fmt: skip
    pos, vel = _run(f, 60, 0.25)
    sep = min_distance(pos[:-1, 0], pos[:-1, 1], vel[1:, 0], vel[1:, 1], 0.25)
    assert sep.min() >= 2.0 - 1e-6 and np.allclose(vel[1:, 1], [-1, 0])


def test_a_disc_and_a_polygon_are_never_entered():
    obstacles = [Obstacle.disc([6, 0.2], 1.0), Obstacle.polygon([[12, -2.5], [14, -2.5], [14, -0.3], [12, -0.3]])]
    f = Fleet([[0, 0]], [[0, 0]], goals=[[20, 0]], radius=0.5, v_max=1.0)
    pos, vel = _run(f, 120, 0.25, obstacles=obstacles, horizon=4.0)
    for o in obstacles:
        for a, v in zip(pos[:-1, 0], vel[1:, 0]):
            for t in np.linspace(0, 0.25, 26):
                x = a + v * t
                assert not o.contains(x) and np.hypot(*(o.nearest_point(x) - x)) >= 0.5 - 1e-6
    assert pos[-1, 0, 0] > 14  # and it got past both


def test_controller_in_a_users_loop():
    ctrl = Controller(radius=1.0, v_max=1.0, horizon=10.0, hysteresis=0.05)
    own = {"position": [0, 0], "velocity": [1, 0], "direction": 0.0}
    other = {"position": [6, 0.1], "velocity": [-1, 0], "direction": np.pi, "id": "bob"}
    cmd = ctrl.step(own, [other])
    f = Fleet([[0, 0], [6, 0.1]], [[1, 0], [-1, 0]], directions=[0, np.pi])
    assert np.allclose(cmd.velocity, decide(f, 0, horizon=10.0).velocity) and cmd.wheels is None
    assert cmd.status == "optimal" and cmd.neighbours == ["bob"] and ctrl.memory["bob"] == cmd.pieces["bob"]
    with pytest.raises(ProblemError, match="exactly one of 'goal'.*and 'direction'"):
        ctrl.step({"position": [0, 0], "velocity": [0, 0]})
    with pytest.raises(ProblemError, match="unknown field"):
        ctrl.step({**own, "colour": "red"})
    ctrl.reset()
    assert ctrl.memory == {}


@settings(max_examples=300, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(3, 12), st.sampled_from([1e-12, 1e-10, 1e-9, 1e-8]))
def test_the_tiers_answer_when_the_half_planes_pinch_the_origin(seed, m, scale):
    """Half-planes through (nearly) the origin from every side: the least level's set is a point, up to rounding."""
    from cca_opt.fleet.robot_program import solve_tiers

    rng = np.random.default_rng(seed)
    th = rng.uniform(0, 2 * np.pi, m)
    a = np.stack([np.cos(th), np.sin(th)], axis=1)[None]
    beta = (scale * rng.standard_normal(m))[None]
    w = rng.uniform(0.05, 1.0, (1, m))
    c = rng.uniform(-1, 1, (1, 2))
    tier = np.full((1, m), 3)
    v, kept, level = solve_tiers(c, np.array([1.0]), a, beta, np.ones((1, m), bool), tier, w, 4)
    assert np.isfinite(v).all() and np.hypot(*v[0]) <= 1 + 1e-9
    assert np.all(a[0] @ v[0] - beta[0] <= level[0, 3] * w[0] + 1e-9)
    assert np.all(a[0] @ v[0] <= kept[0] + 1e-9)


def test_the_tiers_of_a_robot_pinched_in_a_doorway():
    """A robot of the 16-robot doorway (walls kept first): the least level's set is a point, which rounding emptied."""
    from cca_opt.fleet.robot_program import solve_tiers

    a = np.array([[0.48342727328835533, 0.8753845277596503], [-0.8130600561211614, 0.5821798219968242],
                  [-0.9293619821405976, 0.3691697524875238], [0.23508138615945934, 0.9719756899641817],
                  [0.32271941410348093, 0.9464946802601196], [0.24488671425382297, 0.9695516990764167],
                  [-0.06101896271341168, 0.9981366069779123], [0.2257583504455403, -0.9741833334666061],
                  [-0.0062463449798215425, 0.9999804913969037], [-0.33952526813355105, 0.9405969340258559],
                  [0.07837000725386588, -0.9969243411428116], [0.0, 0.0]])
    beta = np.array([-1.1139152763113929e-09, -1.9704747827405353e-10, -9.367838924636699e-10, -2.038775334338881e-10,
                     1.1882975107807867e-10, -2.069848777831035e-10, 8.989836378373078e-10, 3.2409114223156022e-09,
                     -3.4525930054493334e-10, 0.0, 0.0, 1.0])
    w = np.array([0.147867792588159, 0.273753118088832, 0.6207868694431262, 1, 1, 1, 1, 1, 1, 0.01, 0.01, 0.01])
    active = np.arange(12) < 11
    hard = (np.arange(12) >= 9) & active
    tier = np.where(hard, 0, 3)
    v, kept, level = solve_tiers(np.array([[0.4996278707049275, -0.01928705451878961]]), np.array([2.0]), a[None],
                                 beta[None], active[None], tier[None], w[None], 4)  # fmt: skip
    assert np.isfinite(v).all() and level[0, 0] == 0
    assert np.all((a @ v[0] - beta)[active & ~hard] <= level[0, 3] * w[active & ~hard] + 1e-12)
    assert np.all((a @ v[0] - beta)[hard] <= 1e-9)


def test_the_symmetric_circle_of_32_arrives_and_its_deadlock_rule_is_what_frees_it():
    """The symmetric circle of 32 (which froze before the safety theorem) arrives with no contact. Two rules break
    its symmetry, both computed alike by the two robots of a pair: every head-on pair picks a side of its cone (the
    same one, keep-right), and a stalled pair gives the right of way to its first robot. Offered the front piece (a
    horizon), head-on pairs stop instead of choosing a side: the right of way still gets every robot home, and
    without it (and without the roundabout, which turns the ring before it meets) the circle freezes."""
    from cca_opt.sim.simulate_fleet import simulate_fleet

    m = simulate_fleet("circle", "fcca", n=32).metrics
    assert m["success_rate"] == 1.0 and m["collisions"] == 0 and m["makespan_ratio"] < 2.0
    stops = simulate_fleet("circle", "fcca", n=32, horizon=10.0).metrics
    assert stops["success_rate"] == 1.0 and stops["collisions"] == 0
    frozen = simulate_fleet("circle", "fcca", n=32, horizon=10.0, right_of_way=0.0, roundabout=0.0).metrics
    assert frozen["success_rate"] < 0.25 and frozen["collisions"] == 0  # nearly every robot frozen


def test_the_right_of_way_and_the_streams_rule_unjam_the_doorway():
    """Two goal robots at rest nose to nose: the pair's first robot (by position) keeps its way and the other heads
    away, whichever order the fleet lists them in; a robot at home makes way for one that is not. In the doorway,
    where the two groups jam in the gap, the rule gets most robots through; without it none."""
    from cca_opt.fleet.deadlock import give_way
    from cca_opt.fleet.decision import check_decide_options
    from cca_opt.sim.simulate_fleet import simulate_fleet

    opts = check_decide_options({"time_step": 0.25})
    f = Fleet([[-1.05, 0.0], [1.05, 0.0]], np.zeros((2, 2)), goals=[[8.0, 0.0], [-8.0, 0.0]], radius=1.0, v_max=1.0)
    guided = give_way(f, opts)
    assert np.isnan(guided.waypoints[0]).all() and guided.waypoints[1][0] > f.positions[1][0]  # robot 1 backs off
    mirrored = give_way(f.subset([1, 0]), opts)
    assert np.isnan(mirrored.waypoints[1]).all() and np.allclose(mirrored.waypoints[0], guided.waypoints[1])
    home = f.replace(goals=[[8.0, 0.0], [1.05, 0.0]])  # robot 1 is home: it makes way although it comes second...
    assert np.isnan(give_way(home, opts).waypoints[0]).all()
    home = f.replace(goals=[[-1.05, 0.0], [-8.0, 0.0]])  # ... and robot 0, home, makes way though it comes first
    assert give_way(home, opts).waypoints[0][0] < -1.05
    assert give_way(f, {**opts, "right_of_way": 0.0}) is f
    with_rules = simulate_fleet("doorway", "fcca", n=16).metrics
    without = simulate_fleet("doorway", "fcca", n=16, right_of_way=0.0).metrics
    no_streams = simulate_fleet("doorway", "fcca", n=16, streams=False).metrics
    assert with_rules["collisions"] == without["collisions"] == no_streams["collisions"] == 0
    assert with_rules["obstacle_collisions"] == 0 and with_rules["success_rate"] == 1.0
    # each rule is needed: the stream's right of way through the door, and the pairs' (a robot home makes way)
    assert without["success_rate"] <= 0.25 and no_streams["success_rate"] <= 0.5


def _blocks_pair(tmp_path):
    """Two robots of Blocks-100 (seed 0) met east of its lower-right block, at step 2400 of the run before the
    corridors' rules: they dithered there to the timeout."""
    import json

    blocks = [[[10, 10], [40, 10], [40, 40], [10, 40]], [[-10, 40], [-40, 40], [-40, 10], [-10, 10]],
              [[10, -40], [40, -40], [40, -10], [10, -10]], [[-10, -10], [-40, -10], [-40, -40], [-10, -40]]]
    sc = {"name": "blocks_pair", "fleet": {"positions": [[50.29259316721726, -10.110321941030273],
                                                         [52.62380988689272, -14.15764857242631]],
                                           "velocities": [[0.054561502579175115, 0.07086097391197954],
                                                          [-0.43859913523387506, 0.03639643940234344]],
                                           "goals": [[75.0, -75.0], [-75.0, 75.0]], "radius": 2.0, "v_max": 2.0,
                                           "pref_speed": 1.0},
          "obstacles": [{"kind": "polygon", "vertices": v} for v in blocks], "horizon": 5.0, "goal_tolerance": 20.0,
          "roadmap": True}  # fmt: skip
    path = tmp_path / "blocks_pair.json"
    path.write_text(json.dumps(sc))
    return str(path)


def test_a_yield_goes_on_while_the_robot_heads_away_on_the_roadmaps_open_corridors(tmp_path):
    """deadlock.give_way(persist=True), where the map has obstacles and no narrow passage: the robot that yields
    keeps yielding while it is seen heading away, so the one with the right of way, moving again, is not stopped
    again by the other turning back. The pair of Blocks that dithered to the timeout (both 'optimal', the yield
    swapping every other step) is home within the ideal time; with YIELDING_COS above 1 (the rule removed) it is
    not home at all. Blocks-100 went from 78 % to 100 % with this and the roundabout's turn of roadmap robots
    (formulations/decentralised.md)."""
    from cca_opt.sim.simulate_fleet import simulate_fleet

    m = simulate_fleet(_blocks_pair(tmp_path), "fcca").metrics
    assert m["collisions"] == m["obstacle_collisions"] == 0 and m["success_rate"] == 1.0
    assert m["makespan_ratio"] <= 1.2


def test_the_roundabout_turns_roadmap_robots_on_an_open_map_only():
    """decision._roundabout(road=...): a robot whose waypoint is the roadmap's turns about it as about its goal where
    no passage is narrow (Blocks' corridors); beside a door (a narrow passage) it keeps the roadmap's waypoint, the
    stream's rule governing there."""
    from cca_opt.fleet.decision import _ways, check_decide_options

    opts = check_decide_options({})
    pos = np.array([[0.0, 0.0], [6.0, 0.5]])
    way = np.array([[20.0, 0.0], [-20.0, 0.5]])  # the roadmap's waypoints: head on
    f = Fleet(pos, np.zeros((2, 2)), goals=[[40.0, 30.0], [-40.0, 30.0]], radius=1.0, v_max=1.0, waypoints=way)
    wide = [Obstacle.polygon([[-5, 20], [5, 20], [5, 30], [-5, 30]])]  # far off, no narrow passage
    turned = _ways(f, np.arange(2), wide, opts).waypoints
    for k in range(2):  # each turned right of its waypoint by the roundabout's angle
        a, b = way[k] - pos[k], turned[k] - pos[k]
        assert np.isclose(np.arctan2(a[0] * b[1] - a[1] * b[0], a @ b), -opts_angle(opts))
    door = [Obstacle.polygon([[12, 1.6], [14, 1.6], [14, 30], [12, 30]]),
            Obstacle.polygon([[12, -30], [14, -30], [14, -1.6], [12, -1.6]])]  # one lane wide, ahead  # fmt: skip
    from cca_opt.fleet.passages import narrow_passages

    assert narrow_passages(f, door, opts)
    kept = _ways(f, np.arange(2), door, opts).waypoints
    assert not np.isclose(kept, turned).all(axis=1).any()  # neither turned by the roundabout
    assert np.allclose(_ways(f, np.arange(2), (), opts).waypoints, way)  # no obstacle: no roadmap, user's waypoints


def opts_angle(opts):
    from cca_opt.fleet.decision import ROUNDABOUT

    return ROUNDABOUT["holonomic"] if opts["roundabout"] == "auto" else opts["roundabout"]


def test_the_robots_waiting_for_a_door_queue_beside_it_each_in_its_own_place():
    """passages.take_turns: the robots that must wait queue to their right of the mouth, each at its own place
    (nearest the door first: along its normal, ties by position), every place clear of the zone and of the way out of
    the mouth; and the doorway of 32,
    where the waiting group stood in the way out before (69 % home), and its queue reshuffled (31 of 32 home), now
    gets all of its 32 home."""
    from cca_opt.fleet.decision import check_decide_options
    from cca_opt.fleet.passages import QUEUE_ACROSS, QUEUE_PITCH, passages, take_turns
    from cca_opt.sim.simulate_fleet import simulate_fleet

    walls = [Obstacle.polygon([[-1, 3], [1, 3], [1, 40], [-1, 40]]), Obstacle.polygon([[-1, -40], [1, -40], [1, -3],
                                                                                        [-1, -3]])]  # fmt: skip
    crossing = [[-1.5, 0.0]]  # in the door, heading right: the door is its way
    waiting = [[7.0 + 3.5 * k, y] for k in range(3) for y in (-4.0, 0.0, 4.0)]  # nine wanting to cross the other way
    pos = np.array(crossing + waiting)
    goals = np.array([[30.0, 0.0]] + [[-30.0, p[1]] for p in waiting])
    f = Fleet(pos, np.zeros_like(pos), goals=goals, radius=1.5, v_max=2.0)
    opts = check_decide_options({})
    way = take_turns(f, walls, opts).waypoints
    assert np.isnan(way[0]).all()  # the robot in the door keeps its way
    pa = passages(walls, 1.5, opts["clearance"])[0]
    spots = way[1:]
    along, across = (spots - pa.m) @ pa.n, (spots - pa.m) @ pa.t
    assert np.all(along > pa.half_length + 2 * 1.5)  # clear of the zone, on their own side
    assert np.all(np.abs(across) >= pa.half_width + 2 * 1.5 + QUEUE_PITCH * 3.0 * (1 + opts["clearance"]) - 1e-9)
    assert len(np.unique(np.round(spots, 9), axis=0)) == len(spots)  # each its own place
    assert np.all(np.sign(across) == np.sign(across[0]))  # all to the same side: their right
    key = np.abs((pos[1:] - pa.m) @ pa.n) + QUEUE_ACROSS * np.abs((pos[1:] - pa.m) @ pa.t)  # the queue's order
    first = np.lexsort((pos[1:, 1], pos[1:, 0], key))[0]
    assert np.argmin(np.hypot(*(spots - pa.m).T)) == first  # the nearest robot takes the nearest place
    # robots standing at their places keep them (the places are ranked as the robots are), however long the queue:
    # the ones sent beyond the approach still wait there
    many = [[-1.5, 0.0]] + [[7.0 + 3.5 * (k % 4), -4.0 - 4.0 * (k // 4)] for k in range(15)]
    f = Fleet(np.array(many), np.zeros((16, 2)), goals=[[30.0, 0.0]] + [[-30.0, 0.0]] * 15, radius=1.5, v_max=2.0)
    places = take_turns(f, walls, opts).waypoints[1:]
    assert not np.isnan(places).any()
    there = f.replace(positions=np.concatenate([f.positions[:1], places]))
    assert np.allclose(take_turns(there, walls, opts).waypoints[1:], places)
    m = simulate_fleet("doorway", "fcca", n=32).metrics
    assert m["collisions"] == m["obstacle_collisions"] == 0 and m["success_rate"] == 1.0


def test_per_robot_objectives_need_no_padding_and_a_walker_needs_none():
    f = Fleet([[0, 0], [5, 0], [9, 1]], [[0, 0], [0, 0], [-1, 0]], goals=[[8, 3], None, None],
              directions=[None, 0.5, None], cooperative=[True, True, False])  # fmt: skip
    padded = Fleet([[0, 0], [5, 0], [9, 1]], [[0, 0], [0, 0], [-1, 0]], goals=[[8, 3], [np.nan] * 2, [np.nan] * 2],
                   directions=[np.nan, 0.5, np.pi], cooperative=[True, True, False])  # fmt: skip
    assert np.allclose(decide(f, 0).velocity, decide(padded, 0).velocity)
    assert f.directions[2] == pytest.approx(np.pi)  # the walker's heading
    with pytest.raises(ProblemError, match="robot 1 has two objectives"):
        Fleet([[0, 0], [5, 0]], np.zeros((2, 2)), goals=[[8, 3], [1, 1]], directions=[None, 0.5])
    unknown = Fleet([[0, 0], [5, 0]], [[0, 0], [-0.5, 0.1]], goals=[[8, 3], None])  # robot 1: inferred from its motion
    assert list(unknown.has_objective) == [True, False]
    from cca_opt.fleet.robots import observed_costs, robot_costs

    assert np.allclose(robot_costs(unknown).c[1], observed_costs(unknown).c[1])  # the way it goes (its direction)
    assert observed_costs(unknown).own_optima()[1] @ np.array([-0.5, 0.1]) > 0.5
    ctrl = Controller(radius=0.5, v_max=1.0, dt=0.1)
    cmd = ctrl.step({"position": [0, 0], "velocity": [0, 0], "goal": [10, 0]},
                    [{"position": [3, 0.2], "velocity": [-1, 0], "cooperative": False, "id": "walker"}])
    assert cmd.status == "optimal"
    with pytest.raises(ProblemError, match="same id 'a'"):
        ctrl.step({"position": [0, 0], "velocity": [0, 0], "goal": [10, 0]},
                  [{"position": [3, 0.2], "velocity": [-1, 0], "id": "a", "direction": 0.0},
                   {"position": [4, 0.2], "velocity": [-1, 0], "id": "a", "direction": 0.0}])  # fmt: skip


def test_identical_positions_and_a_robot_inside_an_obstacle_are_flagged_overlap():
    f = Fleet([[0, 0], [0, 0]], np.zeros((2, 2)), goals=[[5, 0], [-5, 0]])
    d = decide(f, 0)
    assert d.status == "overlap" and np.hypot(*d.velocity) > 0  # it moves out, and says why
    inside = decide(Fleet([[0, 0]], [[0, 0]], goals=[[5, 0]]), 0, [Obstacle.disc([0.3, 0.0], 1.0)])
    assert inside.status == "overlap" and inside.velocity[0] < 0  # away from the disc's centre
    clear = decide(Fleet([[0, 0]], [[0, 0]], goals=[[5, 0]]), 0, [Obstacle.disc([0.0, 5.0], 1.0)])
    assert clear.status == "optimal"


def test_rotated_symmetric_head_on_pairs_take_the_pairs_side():
    """300 exactly symmetric head-on encounters, rotated: each robot's decision takes the side solve() takes (the
    keep-right tie of two equal pieces, within tie_tol), and the two robots agree."""
    rng = np.random.default_rng(3)
    agree = 0
    for th in rng.uniform(-np.pi, np.pi, 300):
        u = np.array([np.cos(th), np.sin(th)])
        e = cca_opt.Encounter(-5 * u, 5 * u, u, -u, th, th + np.pi)
        sol = cca_opt.solve(e, "fcca", "dual")
        f = Fleet.from_encounter(e)
        a, b = decide(f, 0, clearance=0.0), decide(f, 1, clearance=0.0)  # the paper's program: no clearance
        agree += a.pieces[1] == b.pieces[0] == sol.side == "right"
        assert np.allclose(a.velocity, sol.v_a, atol=1e-9) and np.allclose(b.velocity, sol.v_b, atol=1e-9)
    assert agree == 300


@settings(max_examples=60)
@given(fleets(), st.sampled_from([np.inf, 3.0]))
def test_the_two_intent_rows_of_a_pair_add_up_to_its_piece(fleet, tau):
    """Robot i keeps n . V_i <= beta_i and robot j keeps -n . V_j <= beta_j against each other: together exactly
    the pair's piece n . (V_i - V_j) <= b (the slack shared, no more), b from the pair's CVO geometry alone."""
    from cca_opt.fleet.constraints import INTENT
    from cca_opt.fleet.decision import CLEARANCE

    ds = decide_many(fleet, horizon=tau)
    rows = {}
    for i, d in enumerate(ds):
        c = d.extras["constraints"]
        for a, beta, tier, src in zip(c["a"], c["beta"], c["tier"], c["source"]):
            if tier == INTENT and isinstance(src, (int, np.integer)):
                rows[(i, int(src))] = (a, beta)
    checked = 0
    for (i, j), (a, beta) in rows.items():
        if i < j and (j, i) in rows:
            a2, beta2 = rows[(j, i)]
            rr = (fleet.radius[i] + fleet.radius[j]) * (1 + CLEARANCE)  # the intent keeps its clearance
            g = pair_geometry(fleet.positions[j] - fleet.positions[i], rr, tau)
            b = g.offsets[ds[i].pieces[j]]
            assert np.allclose(a, -a2, atol=1e-12) and beta + beta2 == pytest.approx(b, abs=1e-9)
            checked += 1
    assume(checked > 0)


def test_obstacles_beyond_their_horizon_leave_the_intent_alone():
    """RVO2's range of obstacles: a wall the robot cannot reach within the obstacles' horizon at its speed limit
    adds no intent row. With the paper's cone every wall in sight adds a leg through the origin; four far
    walls on either side leave only a sliver of the speed disk, and the robot freezes (Blocks froze so)."""
    walls = [Obstacle.polygon([[x0, y0], [x0 + 30, y0], [x0 + 30, y0 + 30], [x0, y0 + 30]])
             for x0, y0 in ((-40, 10), (10, 10), (-40, -40), (10, -40))]  # fmt: skip
    f = Fleet([[-95.0, -95.0]], [[0.0, 0.0]], goals=[[75.0, 75.0]], radius=2.0, v_max=2.0, pref_speed=1.0)
    f = f.replace(waypoints=[[-42.4, -7.6]])  # the roadmap's next corner, between the two left blocks
    cone = decide_many(f, None, walls, time_step=0.25)[0]
    near = decide_many(f, None, walls, time_step=0.25, obstacle_horizon=5.0)[0]
    rows = lambda d: [s for s, t in zip(d.extras["constraints"]["source"], d.extras["constraints"]["tier"])  # noqa: E731
                      if isinstance(s, tuple) and t == 2]  # fmt: skip
    assert len(rows(cone)) == 4 and len(rows(near)) == 0
    from cca_opt.fleet.robots import robot_costs

    own = robot_costs(f).own_optima()[0]  # the robot's own optimum: toward its waypoint
    assert np.allclose(near.velocity, own) and np.hypot(*cone.velocity) < 0.5 * np.hypot(*own)


@settings(max_examples=150, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(0, 4), st.sampled_from(["delta_p", "margin"]))
def test_the_bounded_disagreement_theorem_every_cooperative_pair_stays_clear(seed, kind, how):
    """formulations/decentralised.md, the theorem under bounded disagreement: every robot sees every neighbour's
    position with its own error, of the bound's size in the worst directions (or at random within it), and keeps
    its rows for that bound, told as the option delta_p (with the motion split) or as its own perception margin
    (with the speed split). One step of every robot; judged from the true positions, in
    continuous time."""
    fleet, obstacles, dt = dense_scene(seed)
    rng = np.random.default_rng(seed)
    gaps = [np.hypot(*(fleet.positions[j] - fleet.positions[i])) - fleet.radius[i] - fleet.radius[j]
            for i in range(len(fleet)) for j in range(i + 1, len(fleet))]  # fmt: skip
    delta = float(rng.uniform(0.02, 0.3)) * (1.0 if kind != 4 else 1.0)
    views = observed_with_errors(fleet, delta, kind, rng)
    n = len(fleet)
    told = {"delta_p": delta, "split": "motion"} if how == "delta_p" else {"pair_margin": np.full((n, n), delta),
                                                                              "split": "speed"}  # fmt: skip
    ds = decide_many(fleet, None, obstacles, perceived=views, time_step=dt, **told)
    v = np.array([d.velocity for d in ds])
    assert all(d.status in ("optimal", "relaxed", "exposed", "passive") for d in ds), min(gaps)
    assert pair_overlaps(fleet, v, dt) == []
    for i in range(n):
        if fleet.cooperative[i]:
            for o in obstacles:
                assert _obstacle_distance(o, fleet.positions[i], v[i], dt) >= fleet.radius[i] * (1 - 1e-9)


def test_the_bounded_theorem_fails_without_its_inflation(monkeypatch):
    """The same errors, with the rows not told of them, told of the radius but not of the axis's turn, or with the
    motion split not paying for its errors: overlaps."""
    import cca_opt.fleet.constraints as constraints

    def overlaps(kind, **told):
        count = 0
        for seed in range(30):
            fleet, obstacles, dt = dense_scene(seed)
            views = observed_with_errors(fleet, 0.25, kind, np.random.default_rng(seed))
            # no clearance: the intent then keeps no more room than the rows, which alone keep the pairs apart
            ds = decide_many(fleet, None, obstacles, perceived=views, time_step=dt, clearance=0.0, **told)
            count += len(pair_overlaps(fleet, np.array([d.velocity for d in ds]), dt))
        return count

    assert overlaps(1) > 0  # every neighbour seen farther than it is, and the rows not told
    assert overlaps(1, delta_p=0.25) == overlaps(3, delta_p=0.25) == 0  # told: none
    with monkeypatch.context() as m:
        m.setattr(constraints, "motion_penalty", lambda *args: 0.0)
        assert overlaps(1, delta_p=0.25, split="motion") > 0  # the split's own errors not paid for
    monkeypatch.setattr(constraints, "axis_error", lambda d, delta: 0.0 * np.asarray(d))
    assert overlaps(3, delta_p=0.25, split="speed") > 0  # the radius grown, the axis's turn ignored


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.sampled_from([1, 2]), st.booleans())
def test_latency_keeps_every_pair_apart_whatever_the_neighbours_did_since(seed, periods, toward):
    """Each robot sees its neighbours as they were `latency` ago (itself as it is): since then every neighbour moved
    at some velocity within its limit (toward the robot that observes it, or at random). Told the latency, every
    cooperative pair stays clear over the step, judged from the true positions."""
    fleet, obstacles, dt = dense_scene(seed)
    rng = np.random.default_rng(seed)
    n, tau = len(fleet), periods * dt
    views = np.broadcast_to(fleet.positions, (n, n, 2)).copy()
    for i in range(n):
        rel = fleet.positions - fleet.positions[i]
        u = rel / np.maximum(np.hypot(*rel.T), 1e-12)[:, None]
        th = rng.uniform(0, 2 * np.pi, n)
        moved = -u if toward else np.stack([np.cos(th), np.sin(th)], axis=1)  # the way each came since
        speed = np.where(fleet.cooperative, fleet.v_max, np.hypot(*fleet.velocities.T)) * rng.uniform(0.5, 1.0, n)
        views[i] = fleet.positions - moved * (speed * tau)[:, None]  # where it was when observed
        views[i, i] = fleet.positions[i]
    ds = decide_many(fleet, None, obstacles, perceived=views, time_step=dt, latency=tau)
    assert pair_overlaps(fleet, np.array([d.velocity for d in ds]), dt) == []


@pytest.mark.parametrize("v_ahead, turns", [((1.0, 0.0), False), ((0.6, 0.3), False), ((0.4, 0.0), True),
                                             ((0.0, 0.0), True), ((-1.0, 0.0), True), ((0.0, 1.0), True)])
def test_the_roundabout_turns_for_a_robot_in_the_way_not_for_one_leading_it(v_ahead, turns):
    """formulations/decentralised.md, the roundabout: a goal robot with a robot close ahead heads right of its goal,
    unless that robot leads the way (its observed velocity along the goal direction at least half its speed
    limit, ``ROUNDABOUT_LEAD``); for unicycles (no lead rule) every robot ahead counts."""
    from cca_opt.fleet.decision import ROUNDABOUT_LEAD, _roundabout, check_decide_options

    fleet = Fleet([[0.0, 0.0], [2.5, 0.2]], [[1.0, 0.0], v_ahead], goals=[[20.0, 0.0], [30.0, 0.0]], radius=0.5,
                  v_max=1.0)  # fmt: skip
    opts = {**check_decide_options({}), "roundabout": 0.3, "roundabout_lead": ROUNDABOUT_LEAD["holonomic"]}
    way = _roundabout(fleet, opts).waypoints
    assert (way is not None and not np.isnan(way[0]).any()) == turns
    if turns:  # to the right of the goal, by the angle
        assert math.isclose(math.atan2(*(way[0] - fleet.positions[0])[::-1]), -0.3, abs_tol=1e-12)
    plain = _roundabout(fleet, {**opts, "roundabout_lead": ROUNDABOUT_LEAD["unicycle"]}).waypoints
    assert plain is not None and not np.isnan(plain[0]).any()


def test_the_neighbours_velocities_are_read_as_observed():
    """``observed_velocities``: a decider reads its neighbours' velocities from it and its own from the fleet, as if
    the fleet held the observed velocities but its own; and they matter (the walkers', the intent's). Without the
    liveness rules' waypoints: where every view is the truth they are set for every robot in one pass, from a view of
    the robot's own for itself alone."""
    differ, rules = 0, {"roundabout": 0.0, "right_of_way": 0.0}
    for seed in range(6):
        fleet, obstacles, dt = dense_scene(seed)
        rng = np.random.default_rng(seed)
        n = len(fleet)
        th = rng.uniform(0, 2 * np.pi, n)
        seen = np.stack([np.cos(th), np.sin(th)], axis=1) * (fleet.v_max * rng.uniform(0, 1, n))[:, None]
        for r in np.flatnonzero(fleet.cooperative)[:3].tolist():
            mine = seen.copy()
            mine[r] = fleet.velocities[r]
            got = decide_many(fleet, [r], obstacles, time_step=dt, observed_velocities=seen, **rules)[0].velocity
            want = decide_many(fleet.replace(velocities=mine), [r], obstacles, time_step=dt, **rules)[0].velocity
            np.testing.assert_array_equal(got, want)
            differ += not np.array_equal(got, decide_many(fleet, [r], obstacles, time_step=dt, **rules)[0].velocity)
    assert differ > 0


def _worst_within_safety_rows(d, v_max, toward, rng):
    """The velocity within a decision's safety rows and speed limit that approaches ``toward`` (unit) the most."""
    from cca_opt.fleet.constraints import SAFETY

    c = d.extras["constraints"]
    safe = np.asarray(c["tier"]) == SAFETY
    a, beta = np.asarray(c["a"])[safe], np.asarray(c["beta"])[safe]
    r = v_max * np.sqrt(rng.uniform(0, 1, 4000))
    th = rng.uniform(0, 2 * np.pi, 4000)
    cand = np.vstack([np.zeros(2), np.stack([r * np.cos(th), r * np.sin(th)], axis=1)])
    ok = np.all(cand @ a.T <= beta + 1e-12 * np.maximum(1.0, np.abs(beta)), axis=1)
    return cand[ok][np.argmax(cand[ok] @ toward)]


def _kept_rows_steps(seed, err=0.0, steps=3, **opts):
    """Steps of a dense scene under one period of latency, every cooperative robot taking the velocity within its
    safety rows that heads most for its nearest cooperative neighbour (the walkers keeping theirs), each robot
    seeing the others as they were one period before, each with an error of its own within ``err`` (told so,
    ``delta_p``): the pairs closer than their combined radius in the steps after the first, judged from the true
    positions. From the second step on each robot is given its own position one period before
    (``past_positions``), its neighbours having kept their rows with theirs (the induction)."""
    fleet, _, dt = dense_scene(seed)
    rng = np.random.default_rng(seed)
    n, coop = len(fleet), fleet.cooperative
    th = rng.uniform(0, 2 * np.pi, n)
    prev = np.stack([np.cos(th), np.sin(th)], axis=1) * (fleet.v_max * rng.uniform(0, 1, n))[:, None]
    prev = np.where(coop[:, None], prev, fleet.velocities)
    seen, past, fleet = fleet.positions - prev * dt, None, fleet.replace(velocities=prev)
    found = []
    for k in range(steps):
        views = np.broadcast_to(seen, (n, n, 2)).copy()
        if err:
            ang, rad = rng.uniform(0, 2 * np.pi, (n, n)), err * np.sqrt(rng.uniform(0, 1, (n, n)))
            views += rad[..., None] * np.stack([np.cos(ang), np.sin(ang)], axis=-1)
        views[np.arange(n), np.arange(n)] = fleet.positions
        ds = decide_many(fleet, None, (), perceived=views, time_step=dt, latency=dt, past_positions=past,
                         delta_p=err, **opts)  # fmt: skip
        v = fleet.velocities.copy()
        for i in np.flatnonzero(coop):
            rel = np.where(coop[:, None], fleet.positions - fleet.positions[i], np.inf)
            rel[i] = np.inf
            j = int(np.argmin(np.hypot(*rel.T)))
            v[i] = _worst_within_safety_rows(ds[i], fleet.v_max[i], rel[j] / np.hypot(*rel[j]), rng)
        bad = pair_overlaps(fleet, v, dt)
        if k == 0 and bad:  # the reach's theorem failed: not this test's
            return None
        found += bad if k else []
        seen, past = fleet.positions, fleet.positions
        fleet = fleet.replace(positions=fleet.positions + v * dt, velocities=v)
    return found


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**32 - 1), st.sampled_from([0.0, 0.05]))
def test_latency_with_the_rows_the_neighbours_kept_keeps_every_pair_apart(seed, err):
    """formulations/decentralised.md, latency: a cooperative neighbour observed one period ago moved since within the
    safety row it kept, so robot i bounds the pair's room by the distance to that cut disc, from its own position
    one period before. Every cooperative robot taking the worst velocity its rows allow, three steps running (the
    neighbours' rows kept with the same bound), exactly observed or within 5 cm, no cooperative pair comes within
    its combined radius, judged from the true positions in continuous time."""
    assert _kept_rows_steps(seed, err) in (None, [])


def test_the_kept_rows_bound_fails_when_the_neighbours_approach_is_ignored(monkeypatch):
    """The latency test can fail: taking every neighbour as having not approached at all since it was observed
    (the kept motion 0) brings pairs within their combined radius in the same scenes."""
    import cca_opt.fleet.constraints as constraints

    real = constraints.kept_motion
    monkeypatch.setattr(constraints, "kept_motion", lambda *a: (real(*a)[0], 0.0 * real(*a)[1]))
    assert sum(len(_kept_rows_steps(seed, steps=2) or []) for seed in range(30)) > 0


def test_the_kept_motion_room_is_the_distance_to_the_cut_disc():
    """The cut disc's distance (:func:`cca_opt.fleet.constraints.cut_disc_distance`) equals a dense sampling's."""
    from cca_opt.fleet.constraints import cut_disc_distance

    rng = np.random.default_rng(3)
    m = 200
    q = rng.uniform(-3, 3, (m, 2))
    th = rng.uniform(0, 2 * np.pi, m)
    n = np.stack([np.cos(th), np.sin(th)], axis=1)
    rho = rng.uniform(0.1, 1.5, m)
    a = rho * rng.uniform(0, 1.2, m)
    got = cut_disc_distance(q, n, a, rho)
    r, phi = np.sqrt(rng.uniform(0, 1, 20000)), rng.uniform(0, 2 * np.pi, 20000)
    disc = np.stack([r * np.cos(phi), r * np.sin(phi)], axis=1)
    ring = np.stack([np.cos(phi), np.sin(phi)], axis=1)
    for k in range(m):
        pts = np.vstack([disc, ring]) * rho[k]
        half = np.sqrt(max(rho[k] ** 2 - min(a[k], rho[k]) ** 2, 0.0))
        t = np.array([-n[k, 1], n[k, 0]])
        chord = min(a[k], rho[k]) * n[k] + np.linspace(-half, half, 2001)[:, None] * t
        pts = np.vstack([pts[pts @ n[k] <= a[k]], chord])
        brute = np.min(np.hypot(*(pts - q[k]).T))
        assert got[k] <= brute + 1e-9
        assert got[k] >= brute - 0.03 * rho[k]  # the sampling's spacing


def _room_kept(seed, **opts):
    """One step of a dense scene: the cooperative pairs that start beyond their grown radius and end within it, of
    those whose two robots both kept their room rows whole; and how many pairs were judged."""
    from cca_opt.fleet.decision import CLEARANCE

    fleet, obstacles, dt = dense_scene(seed)
    ds = decide_many(fleet, None, obstacles, time_step=dt, **opts)
    v = np.array([d.velocity for d in ds])
    kept = [d.extras["levels"].get("room", 0.0) == 0 for d in ds]
    broken, judged = 0, 0
    for i in range(len(fleet)):
        for j in range(i + 1, len(fleet)):
            grown = (fleet.radius[i] + fleet.radius[j]) * (1 + CLEARANCE)
            if not (fleet.cooperative[i] and fleet.cooperative[j] and kept[i] and kept[j]):
                continue
            if np.hypot(*(fleet.positions[j] - fleet.positions[i])) < grown:
                continue
            judged += 1
            broken += min_distance(fleet.positions[i], fleet.positions[j], v[i], v[j], dt) < grown * (1 - 1e-9)
    return broken, judged


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_kept_room_rows_keep_every_pair_beyond_its_grown_radius(seed):
    """formulations/decentralised.md, the room tier (keep_clearance): the safety theorem at the combined radius
    grown by the clearance. A pair beyond it whose two robots both keep their room rows stays beyond it over the
    step, judged from the positions in continuous time."""
    assert _room_kept(seed, keep_clearance=True)[0] == 0


def test_without_the_room_rows_pairs_pass_within_the_clearance():
    """The room tier's test can fail: without it (the default), the same scenes bring pairs within the clearance."""
    assert sum(_room_kept(seed)[0] for seed in range(20)) > 0


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_auto_split_is_the_speed_limits_under_any_error_and_the_motions_without(seed):
    """formulations/decentralised.md, the share: ``split="auto"`` takes the motions where both robots compute the
    same numbers, and the speed limits under an error bound, a perception margin or latency (the motion split pays
    each error in full, and under the paper's noise leaves a pair no share within reach)."""
    fleet, obstacles, dt = dense_scene(seed)
    n = len(fleet)
    v = lambda **kw: np.array([d.velocity for d in decide_many(fleet, None, obstacles, time_step=dt, **kw)])  # noqa: E731
    for told in ({"pair_margin": np.full((n, n), 0.05)}, {"delta_p": 0.05}, {"latency": 0.5 * dt}):
        assert np.array_equal(v(**told), v(**told, split="speed")), told
    assert np.array_equal(v(), v(split="motion"))
    assert any(not np.array_equal(v(**told), v(**told, split="motion"))
               for told in ({"pair_margin": np.full((n, n), 0.05)}, {"delta_p": 0.05}))  # the two differ here


def _row_of_parked_robots(tmp_path, x: float) -> str:
    """Eleven robots parked at their goals in a row 3.2 m apart (gaps of 0.2 m, radius 1.5 m) and one at rest
    4.5 m before the row, at ``x`` along it, its goal 12 m beyond (``cca-opt crowd --scenario``'s format)."""
    import json

    row = [[3.2 * k, 4.5] for k in range(-5, 6)]
    sc = {"name": "parked_row", "fleet": {"positions": row + [[x, 0.0]], "velocities": [[0.0, 0.0]] * 12,
                                          "goals": row + [[x, 12.0]], "radius": 1.5, "v_max": 2.0, "pref_speed": 1.0},
          "goal_tolerance": 1.5, "horizon": "inf", "timeout_factor": 10}  # fmt: skip
    path = tmp_path / f"parked_row_{x:g}.json"
    path.write_text(json.dumps(sc))
    return str(path)


def test_the_gap_rule_moves_the_parked_robots_on_both_sides_of_a_stalled_robots_way_square_to_it():
    """deadlock.open_gaps: a robot at rest whose way runs between two robots parked at their goals, 0.2 m apart
    (less than its diameter), makes both step off its way, square to it, each to its own side; a gap it can pass,
    a robot not stalled, or a single parked robot makes none."""
    from cca_opt.fleet.deadlock import open_gaps
    from cca_opt.fleet.decision import check_decide_options

    opts = check_decide_options({})
    pos = np.array([[-1.6, 4.5], [1.6, 4.5], [0.3, 0.0]])
    f = Fleet(pos, np.zeros((3, 2)), goals=[[-1.6, 4.5], [1.6, 4.5], [0.3, 12.0]], radius=1.5, v_max=2.0,
              pref_speed=1.0)  # fmt: skip
    way = open_gaps(f, f, opts).waypoints
    u = (f.goals[2] - pos[2]) / np.linalg.norm(f.goals[2] - pos[2])
    for k, side in ((0, 1.0), (1, -1.0)):  # left of the way (as it heads), and right
        step = (way[k] - pos[k]) / np.linalg.norm(way[k] - pos[k])
        assert np.allclose(step, side * np.array([-u[1], u[0]]))
    assert np.isnan(way[2]).all()
    wide = f.replace(positions=[[-3.1, 4.5], [3.1, 4.5], [0.3, 0.0]], goals=[[-3.1, 4.5], [3.1, 4.5], [0.3, 12.0]])
    assert open_gaps(wide, wide, opts) is wide  # 3.2 m between them: it passes
    moving = f.replace(velocities=[[0.0, 0.0], [0.0, 0.0], [0.0, 1.0]])
    assert open_gaps(moving, moving, opts) is moving
    one = f.replace(goals=[[-1.6, 4.5], [1.6, -9.0], [0.3, 12.0]])  # robot 1 is not parked
    assert open_gaps(one, one, opts) is one


def test_the_gap_rule_brings_a_robot_through_a_row_of_parked_robots_sooner_and_keeps_the_gap_open(tmp_path):
    """The gap rule in closed loop (option gaps, on for holonomic robots where no passage is narrow): the robot
    facing a row of parked robots, its way between two of them 0.2 m apart, is home at 3.4x the ideal time, against
    5.6x without the rule (the pairs' right of way alone: the robot in line with a parked one, pushing it); in line
    with the gap itself it is home too (it was not, with the rule reading robots at their goals only: one step
    aside they were no longer at it, the gap closed again, and the robot dithered). The four-way crossing of 32
    got every robot home with the rule (1.70x; 31 of 32 without), formulations/decentralised.md."""
    from cca_opt.sim.simulate_fleet import simulate_fleet

    with_rule = simulate_fleet(_row_of_parked_robots(tmp_path, 1.6), "fcca").metrics
    without = simulate_fleet(_row_of_parked_robots(tmp_path, 1.6), "fcca", gaps=False).metrics
    for m in (with_rule, without):
        assert m["collisions"] == 0 and m["success_rate"] == 1.0
    assert with_rule["makespan_ratio"] <= 4.5 < without["makespan_ratio"]
    centred = simulate_fleet(_row_of_parked_robots(tmp_path, 0.0), "fcca").metrics
    assert centred["collisions"] == 0 and centred["success_rate"] == 1.0


@settings(max_examples=60, deadline=None)
@given(st.integers(1, 40), st.integers(1, 6), st.floats(0.1, 30.0), st.integers(0, 2**31 - 1))
def test_the_pair_queries_find_the_same_pairs_in_the_same_order_by_tree_and_by_testing_every_pair(n, m, within, seed):
    """close_pairs and points_within: the k-d tree and the test of every pair (a few robots' path) give the same pairs
    in the same order, each the pairs within the distance, and the decision's reach finds every pair that can meet
    (its exact test on every pair)."""
    from cca_opt.fleet.decision import check_decide_options, within_reach
    from cca_opt.fleet.neighbours import close_pairs, points_within

    rng = np.random.default_rng(seed)
    pts = rng.uniform(-20, 20, (n, 2))
    queries = pts[rng.integers(0, n, m)]
    tree, every = close_pairs(pts, within, brute=False), close_pairs(pts, within, brute=True)
    assert tree.dtype.kind == every.dtype.kind == "i" and np.array_equal(tree, every)
    d = np.hypot(*(pts[:, None] - pts[None]).transpose(2, 0, 1))
    within_pairs = {(i, j) for i in range(n) for j in range(i + 1, n) if d[i, j] <= within}
    assert {tuple(p) for p in every.tolist()} == within_pairs
    assert every.tolist() == sorted(every.tolist())
    qt, jt = points_within(pts, queries, within, brute=False)
    qb, jb = points_within(pts, queries, within, brute=True)
    assert np.array_equal(qt, qb) and np.array_equal(jt, jb)
    dq = np.hypot(*(queries[:, None] - pts[None]).transpose(2, 0, 1))
    assert list(zip(qb.tolist(), jb.tolist())) == [(q, j) for q in range(m) for j in range(n) if dq[q, j] <= within]
    f = Fleet(pts, rng.uniform(-0.5, 0.5, (n, 2)), goals=-pts, radius=rng.uniform(0.2, 1.5, n), v_max=1.0)
    opts = check_decide_options({"time_step": 0.5})
    robots = np.unique(rng.integers(0, n, m))
    r, j = within_reach(f, robots, None, None, opts)
    i = robots[r]
    gap = np.hypot(*(f.positions[j] - f.positions[i]).T) - f.radius[i] - f.radius[j]
    assert np.all(gap < 2.0 * 0.5) and np.all(i != j)
    expect = [(s, k) for s, a in enumerate(robots.tolist()) for k in range(n)
              if k != a and d[a, k] - f.radius[a] - f.radius[k] < 2.0 * 0.5]  # fmt: skip
    assert list(zip(r.tolist(), j.tolist())) == expect


@settings(max_examples=60, deadline=None)
@given(st.integers(2, 40), st.integers(0, 12), st.sampled_from([3.0, 8.0, 15.0, math.inf]), st.booleans(),
       st.integers(0, 2**31 - 1))  # fmt: skip
def test_the_intents_neighbours_are_the_k_d_trees_when_every_pair_is_tested(n, k, radius, lattice, seed):
    """neighbours: a few robots' lists from every pair's distance are the k-d tree's (the same robots, nearest first),
    on random crowds and on lattices whose equal distances the tree alone orders (there the tree decides)."""
    from cca_opt.fleet import neighbours as nb

    rng = np.random.default_rng(seed)
    pts = np.stack(np.meshgrid(np.arange(7.0), np.arange(6.0)), -1).reshape(-1, 2)[:n] * 2.0 if lattice else \
        rng.uniform(-20, 20, (n, 2))  # fmt: skip
    robots = np.unique(rng.integers(0, n, 5))
    fast = nb.neighbours(pts, robots, radius, k)
    brute, nb.BRUTE_PAIRS = nb.BRUTE_PAIRS, -1  # the k-d tree for every query
    try:
        tree = nb.neighbours(pts, robots, radius, k)
    finally:
        nb.BRUTE_PAIRS = brute
    assert len(fast) == len(tree) == len(robots)
    assert all(a.dtype.kind == "i" and np.array_equal(a, b) for a, b in zip(fast, tree))
    if not lattice:  # no tie: the lists come from every pair's distance
        assert nb._nearest_by_every_pair(pts, robots, min(k + 1, n), radius * (1 + 1e-12)) is not None or k == 0


def test_decide_manys_lists_and_flags_are_checked_at_the_boundary():
    """neighbour_lists, prefer, robots, pair_margin and reciprocal: a clear ProblemError naming the field, never an
    IndexError or a silently misread value (a robot its own neighbour, a neighbour twice, an index truncated)."""
    f = Fleet([[0, 0], [3, 0], [0, 3]], np.zeros((3, 2)), goals=[[5, 0], [-3, 0], [0, -3]], radius=0.5, v_max=1.0)
    for kw, match in [({"neighbour_lists": [[5], [0], [0]]}, r"neighbour_lists\[0\] must be robot indices in 0..2"),
                      ({"neighbour_lists": [[1]]}, "one sequence of robot indices per deciding robot"),
                      ({"neighbour_lists": [["a"], [0], [0]]}, r"neighbour_lists\[0\] must be a sequence"),
                      ({"neighbour_lists": [[1.5], [0], [0]]}, r"neighbour_lists\[0\] must be a sequence"),
                      ({"neighbour_lists": [[0], [0], [0]]}, "itself"),
                      ({"neighbour_lists": [[1, 1], [0], [0]]}, "twice"),
                      ({"prefer": "x"}, "prefer must hold"),
                      ({"prefer": [{1: "sideways"}] * 3, "hysteresis": 0.2}, "left, right"),
                      ({"prefer": [{7: "left"}, None, None], "hysteresis": 0.2}, "keys must be robot indices"),
                      ({"pair_margin": "a"}, "pair_margin"), ({"robots": "01"}, "robots must be a sequence"),
                      ({"robots": [0, 0]}, "distinct"), ({"robots": [True]}, "robots"),
                      ({"reciprocal": "no"}, "reciprocal")]:  # fmt: skip
        with pytest.raises(ProblemError, match=match):
            decide_many(f, **kw)
    given = decide_many(f, neighbour_lists=[np.array([1, 2]), [0], []], prefer=[{1: "left"}, None, {}])
    assert [d.neighbours.tolist() for d in given] == [[1, 2], [0], []]


def test_two_robots_on_one_centre_separate_by_a_rule_both_compute_alike():
    """Coincident centres: the pair orders itself by velocities, then fleet indices, and the two take opposite axes
    (each taking its own, both moved the same way and never separated); within a few steps they are apart. Each
    robot with its own Controller agrees too where the two velocities differ."""
    goals = [[5.0, 0.0], [-5.0, 0.0]]
    pos, vel = np.zeros((2, 2)), np.zeros((2, 2))
    for step in range(8):
        ds = decide_many(Fleet(pos, vel, goals=goals, radius=0.5, v_max=1.0), time_step=0.5)
        new = np.array([d.velocity for d in ds])
        if step == 0:
            assert ds[0].status == ds[1].status == "overlap" and new[0] @ new[1] < 0
        gap = min_distance(pos[0], pos[1], new[0], new[1], 0.5)  # separating while they overlap, then kept apart
        assert gap >= min(np.hypot(*(pos[1] - pos[0])), 1.0) - 1e-9
        pos, vel = pos + 0.5 * new, new
    assert np.hypot(*(pos[1] - pos[0])) >= 1.0
    a, b = Controller(radius=0.5, dt=0.5), Controller(radius=0.5, dt=0.5)
    va = a.step({"position": [0, 0], "velocity": [0.1, 0], "goal": [5, 0]},
                [{"position": [0, 0], "velocity": [0, 0], "id": "b"}]).velocity  # fmt: skip
    vb = b.step({"position": [0, 0], "velocity": [0, 0], "goal": [-5, 0]},
                [{"position": [0, 0], "velocity": [0.1, 0], "id": "a"}]).velocity  # fmt: skip
    assert (va[0] - vb[0]) > 0.5  # a to +x, b to -x: apart
