"""The decentralised decision (cca_opt.decide; formulations/decentralised.md)."""

import numpy as np
import pytest
from conftest import colliding_encounters, encounters
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import cca_opt
from cca_opt import Controller, Fleet, Obstacle, ProblemError, decide, decide_many
from cca_opt.pair.geometry import min_distance, pair_geometry


@given(encounters())
def test_for_two_robots_the_decision_is_the_pairs_fcca(e):
    f = Fleet.from_encounter(e)
    sol = cca_opt.solve(e, "fcca", "dual")
    a, b = decide(f, 0), decide(f, 1)
    same = np.allclose(a.velocity, sol.v_a, atol=1e-9) and np.allclose(b.velocity, sol.v_b, atol=1e-9)
    if not same:
        # a degenerate optimum: a robot's half-plane tangent to its speed disk (overlapping robots at rest, say),
        # where the feasibility tolerance (1e-10) leaves a sliver of width sqrt(2e-10) Vmax along which both exact
        # answers may lie; then they agree to that width, and the decisions cost no more than the pair's optimum
        scale = max(e.v_max_a, e.v_max_b)
        assert np.allclose(a.velocity, sol.v_a, atol=2e-5 * scale)
        assert np.allclose(b.velocity, sol.v_b, atol=2e-5 * scale)
        assert cca_opt.cost(e, a.velocity, b.velocity) <= sol.cost + sol.extras["certificate"]["tolerance"]
        assert a.status == b.status == "optimal" and max(a.extras["residual"], b.extras["residual"]) <= 1e-9
    if sol.side is not None:
        assert a.pieces[1] == sol.side == b.pieces[0]


@given(colliding_encounters(), st.sampled_from([1.0, 4.0]))
def test_for_two_robots_with_a_horizon_too(e, tau):
    f = Fleet.from_encounter(e)
    sol = cca_opt.solve(e, "fcca", "dual", horizon=tau)
    assert np.allclose(decide(f, 0, horizon=tau).velocity, sol.v_a, atol=1e-9)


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


def _pairs_inside(fleet, decisions, obstacles=(), tau=np.inf):
    """Pairs inside their CVO among those whose robots kept the same kind of contract: both pinned at the
    pair's optimum ("optimal"), both anchored at the current velocities ("anchored"), or one of them passive."""
    v = np.array([d.velocity for d in decisions])
    status = [d.status for d in decisions]
    bad = []
    for i in range(len(fleet)):
        for j in range(i + 1, len(fleet)):
            kinds = {status[i], status[j]} - {"passive"}
            if "relaxed" in kinds or len(kinds) > 1 or not (fleet.cooperative[i] or fleet.cooperative[j]):
                continue
            g = pair_geometry(fleet.positions[j] - fleet.positions[i], fleet.radius[i] + fleet.radius[j], tau)
            if g.penetration(v[i] - v[j]) > 1e-9 * (fleet.v_max[i] + fleet.v_max[j]):
                bad.append((i, j))
    return bad


@settings(max_examples=60)
@given(fleets(), st.sampled_from([np.inf, 3.0]))
def test_identical_perception_keeps_every_pair_outside_its_cvo(fleet, tau):
    """The safety argument of formulations/decentralised.md: every pair whose two robots both found a
    feasible program ends in its piece."""
    ds = decide_many(fleet, horizon=tau)
    assert _pairs_inside(fleet, ds, tau=tau) == []
    assert all(d.status in ("optimal", "anchored", "relaxed") for d in ds)


def _kept_guards(d) -> bool:
    return d.status in ("optimal", "anchored", "passive") or bool(d.extras.get("obstacles_kept"))


@settings(max_examples=60)
@given(fleets(crowded=True), st.sampled_from([0.5, 2.0]))
def test_the_guard_keeps_every_pair_apart_within_it(fleet, guard):
    """Every pair whose two robots kept their guards does not meet within ``guard`` seconds at the new
    velocities, whatever kind of half-plane each kept against the other (formulations/decentralised.md):
    checked on crowds heading for the middle, where many decisions relax their pinned half-planes."""
    ds = decide_many(fleet, guard=guard, fallback=False)
    v = np.array([d.velocity for d in ds])
    checked = 0
    for i in range(len(fleet)):
        for j in range(i + 1, len(fleet)):
            relaxed = "relaxed" in (ds[i].status, ds[j].status)  # else the pinned half-planes alone keep them
            if not relaxed or not (_kept_guards(ds[i]) and _kept_guards(ds[j])):
                continue
            gap = min_distance(fleet.positions[i], fleet.positions[j], v[i], v[j], guard)
            assert gap >= fleet.radius[i] + fleet.radius[j] - 1e-9 * guard * (fleet.v_max[i] + fleet.v_max[j])
            checked += 1
    assume(checked > 0)  # an example where no pair kept its guards checks nothing


def test_the_current_velocities_satisfy_the_guards_of_pairs_that_do_not_meet_within_it():
    """A pair that does not meet within the guard at its current velocities keeps room: both robots' current
    velocities satisfy their guards, so a robot's guards and its speed disk always have a common point then."""
    from cca_opt.fleet.decision import _guard_rows, check_decide_options

    rng = np.random.default_rng(7)
    opts = check_decide_options({"guard": 2.0})
    for _ in range(200):
        p = rng.uniform(-6, 6, (2, 2))
        v = rng.uniform(-1, 1, (2, 2)) * 0.7
        if np.hypot(*(p[1] - p[0])) <= 2.0:
            continue
        f = Fleet(p, v, directions=[0.0, np.pi])
        n, beta = _guard_rows(f, np.array([0, 1]), np.array([0, 1]), np.array([1, 0]), None, opts)
        if min_distance(p[0], p[1], v[0], v[1], 2.0) > 2.0 + 1e-6:
            assert np.all(np.einsum("ij,ij->i", n, v) <= beta + 1e-12)
        # both robots compute the same half-plane of the pair: any velocities keeping both guards don't meet
        assert np.allclose(n[0], -n[1])
        for w in rng.uniform(-2, 2, (20, 2)):
            if n[0] @ w <= beta[0] + beta[1]:
                assert min_distance(p[0], p[1], w, np.zeros(2), 2.0) >= 2.0 - 1e-9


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
                       ({"speed": 1}, "unknown option"), ({"guard": 0}, "guard"),
                       ({"guard": "1"}, "guard")]:  # fmt: skip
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
    v, info = ctrl.step(own, [other])
    f = Fleet([[0, 0], [6, 0.1]], [[1, 0], [-1, 0]], directions=[0, np.pi])
    assert np.allclose(v, decide(f, 0, horizon=10.0).velocity)
    assert info["status"] == "optimal" and info["neighbours"] == ["bob"] and ctrl.memory["bob"] == info["pieces"]["bob"]
    with pytest.raises(ProblemError, match="exactly one of 'goal' and 'direction'"):
        ctrl.step({"position": [0, 0], "velocity": [0, 0]})
    with pytest.raises(ProblemError, match="unknown field"):
        ctrl.step({**own, "colour": "red"})
    ctrl.reset()
    assert ctrl.memory == {}


@settings(max_examples=300, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(3, 12), st.sampled_from([1e-12, 1e-10, 1e-9, 1e-8]))
def test_the_relaxation_answers_when_the_half_planes_pinch_the_origin(seed, m, scale):
    """Half-planes through (nearly) the origin from every side: the least level's set is a point, up to rounding."""
    from cca_opt.fleet.robot_program import relaxed

    rng = np.random.default_rng(seed)
    th = rng.uniform(0, 2 * np.pi, m)
    a = np.stack([np.cos(th), np.sin(th)], axis=1)[None]
    beta = (scale * rng.standard_normal(m))[None]
    w = rng.uniform(0.05, 1.0, (1, m))
    c = rng.uniform(-1, 1, (1, 2))
    v, t, _ = relaxed(c, np.array([1.0]), a, beta, np.ones((1, m), bool), np.zeros((1, m), bool), w)
    assert np.isfinite(v).all() and np.hypot(*v[0]) <= 1 + 1e-9
    assert np.all(a[0] @ v[0] - beta[0] <= t[0] * w[0] + 1e-9)


def test_the_relaxation_of_a_robot_pinched_in_a_doorway():
    """A robot of the 16-robot doorway (walls kept hard): the least level's set is a point, which rounding emptied."""
    from cca_opt.fleet.robot_program import relaxed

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
    v, t, keep = relaxed(np.array([[0.4996278707049275, -0.01928705451878961]]), np.array([2.0]), a[None], beta[None],
                         active[None], hard[None], w[None])  # fmt: skip
    assert np.isfinite(v).all() and keep[0]
    assert np.all((a @ v[0] - beta)[active & ~hard] <= t[0] * w[active & ~hard] + 1e-12)
    assert np.all((a @ v[0] - beta)[hard] <= 1e-9)
