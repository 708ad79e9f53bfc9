"""The joint FCCA of a fleet (cca_opt.solve_fleet; formulations/fleet_*.md)."""

import itertools

import numpy as np
import pytest
from conftest import colliding_encounters
from hypothesis import given, settings
from hypothesis import strategies as st
from test_decision import fleets

import cca_opt
from cca_opt import BackendNotFound, Fleet, Obstacle, ProblemError, solve_fleet
from cca_opt.fleet.robots import robot_costs

BACKENDS = ["clarabel", "cvxpy", "ipopt"]


@pytest.mark.parametrize("backend", BACKENDS)
@settings(max_examples=15)
@given(e=colliding_encounters())
def test_for_two_robots_the_joint_decision_is_the_fcca(backend, e):
    sol = solve_fleet(Fleet.from_encounter(e), backend=backend)
    ref = cca_opt.solve(e, "fcca", "dual")
    assert sol.cost == pytest.approx(ref.cost, abs=1e-6 * max(1, abs(ref.cost)))
    assert sol.pieces[(0, 1)] == ref.side and sol.status == "optimal"


@pytest.mark.parametrize("backend", ["clarabel", "cvxpy"])
@pytest.mark.parametrize("walker", [([8.0, 0.3], [-1.0, 0.2]), ([6.0, -3.0], [0.0, 1.0]), ([5.0, -4.0], [0.0, 1.2]),
                                    ([6.0, 3.0], [-0.5, -1.0])])  # fmt: skip
def test_a_walker_is_avoided_whole_by_the_joint_program(backend, walker):
    """One robot and a non-cooperative agent walking across or at it: the joint answer's velocity relative to the
    agent lies outside the agent's velocity obstacle (the cone from the robot round the agent), judged by the cone."""
    f = Fleet([[0.0, 0.0], walker[0]], [[1.0, 0.0], walker[1]], goals=[[16.0, 0.0], None], radius=1.0, v_max=1.5,
              cooperative=[True, False])  # fmt: skip
    sol = solve_fleet(f, backend=backend)
    w = sol.velocities[0] - f.velocities[1]
    p = f.positions[1] - f.positions[0]
    half = np.arcsin(2.0 / np.hypot(*p))
    off = abs(np.arctan2(w[0] * p[1] - w[1] * p[0], w @ p))  # the angle between w and p
    assert off >= half - 1e-7 and np.array_equal(sol.velocities[1], f.velocities[1])


@pytest.mark.parametrize("backend", ["clarabel", "cvxpy"])
@settings(max_examples=20)
@given(fleet=fleets(n_max=6, noncooperative=True))
def test_every_answer_is_verified_and_certified_for_its_assignment(backend, fleet):
    obstacles = [Obstacle.disc([0.5, 9.5], 1.0), Obstacle.polygon([[-9, -9], [-8, -9], [-8, -8]])]
    try:
        sol = solve_fleet(fleet, backend=backend, obstacles=obstacles)
    except cca_opt.SolverError as exc:  # non-cooperative agents can leave no feasible point
        assert exc.status == "infeasible"
        return
    res = sol.residuals(fleet, obstacles)
    assert res["max"] <= 1e-6 and len(res["pairs"]) == sum(
        fleet.cooperative[i] or fleet.cooperative[j] for i in range(len(fleet)) for j in range(i + 1, len(fleet))
    )
    cert = sol.extras["certificate"]
    assert cert["scope"] == "assignment" and cert["lower_bound"] <= sol.cost + 1e-9 and sol.status == "optimal"
    assert np.array_equal(sol.velocities[~fleet.cooperative], fleet.velocities[~fleet.cooperative])


def _enumerate(fleet, horizon=np.inf):
    """The exhaustive optimum, independently of cca_opt.fleet.joint: every assignment of a piece of its CVO's
    complement (cca_opt.pair.geometry) to every pair, each program written out and solved in CVXPY."""
    import cvxpy as cp

    from cca_opt.pair.geometry import PIECES, pair_geometry

    n = len(fleet)
    costs = robot_costs(fleet)
    pairs = [(i, j) for i in range(n) for j in range(i + 1, n)]
    options = []
    for i, j in pairs:
        g = pair_geometry(fleet.positions[j] - fleet.positions[i], fleet.radius[i] + fleet.radius[j], horizon)
        options.append([(g.normals[q], g.offsets[q]) for q in PIECES if g.valid[q]])
    best = np.inf
    for combo in itertools.product(*options):
        v = cp.Variable((n, 2))
        cons = [cp.norm(v[i]) <= fleet.v_max[i] for i in range(n)]
        cons += [nrm @ (v[i] - v[j]) <= b for (i, j), (nrm, b) in zip(pairs, combo)]
        cost = sum(costs.k[i] * cp.sum_squares(v[i] - costs.c[i]) + costs.const[i] for i in range(n))
        prob = cp.Problem(cp.Minimize(cost), cons)
        prob.solve(solver=cp.CLARABEL)
        if prob.status == "optimal":
            best = min(best, prob.value)
    return best


@settings(max_examples=12)
@given(fleet=fleets(n_max=3), tau=st.sampled_from([np.inf, 4.0]))
def test_branch_and_bound_equals_exhaustive_enumeration(fleet, tau):
    exact = solve_fleet(fleet, search="exact", horizon=tau)
    assert exact.cost == pytest.approx(_enumerate(fleet, horizon=tau), abs=1e-6 * max(1, abs(exact.cost)))
    assert exact.extras["certificate"]["scope"] == "global" and exact.status == "optimal"
    pieces = solve_fleet(fleet, horizon=tau)
    assert exact.cost <= pieces.cost + 1e-7 * max(1, abs(pieces.cost))  # the fixed pieces can only cost more


def test_branch_and_bound_finds_better_than_the_pairs_own_pieces():
    """A fleet where fixing each pair's own piece is not globally optimal (found by the property test's search)."""
    rng = np.random.default_rng(0)
    for _ in range(200):
        n = 4
        pos = rng.uniform(-5, 5, (n, 2))
        if min(np.hypot(*(pos[i] - pos[j])) for i in range(n) for j in range(i)) < 2.2:
            continue
        th = rng.uniform(-np.pi, np.pi, n)
        f = Fleet(pos, 0.8 * np.stack([np.cos(th), np.sin(th)], 1), directions=rng.uniform(-np.pi, np.pi, n))
        a, b = solve_fleet(f), solve_fleet(f, search="exact")
        if b.cost < a.cost - 1e-3:
            assert b.extras["nodes"] >= 2
            return
    pytest.fail("no fleet where the global optimum beats the pairs' own pieces")


@settings(max_examples=10)
@given(fleet=fleets(n_max=5))
def test_ipopt_is_a_local_method_no_worse_than_its_start(fleet):
    ip = solve_fleet(fleet, backend="ipopt")
    start = solve_fleet(fleet)
    assert ip.cost <= start.cost + 1e-6 * max(1, abs(start.cost)) and ip.residuals(fleet)["max"] <= 1e-6


@given(e=colliding_encounters())
def test_an_infinite_horizon_reproduces_the_paper_and_a_long_one_nearly(e):
    """horizon=inf is today's cone; a horizon of 1e9 s gives the same answer (its front piece is the legs' sliver)."""
    for backend in ("clarabel", "dual"):
        a = cca_opt.solve(e, "fcca", backend)
        b = cca_opt.solve(e, "fcca", backend, horizon=np.inf)
        c = cca_opt.solve(e, "fcca", backend, horizon=1e9)
        assert np.array_equal(a.v_a, b.v_a) and a.side == b.side
        assert c.cost == pytest.approx(a.cost, abs=1e-7)


def test_size_limits_and_bad_input():
    big = Fleet(np.arange(14).reshape(7, 2) * 3.0, np.zeros((7, 2)), directions=np.zeros(7))
    with pytest.raises(ProblemError, match="at most 6 cooperative robots"):
        solve_fleet(big, search="exact")
    with pytest.raises(ProblemError, match="search"):
        solve_fleet(big, search="global")
    with pytest.raises(ProblemError, match="backend 'clarabel' or 'cvxpy'"):
        solve_fleet(big.subset([0, 1]), backend="ipopt", search="exact")
    with pytest.raises(BackendNotFound, match="FCCA only"):
        solve_fleet(big, method="dcca")
    with pytest.raises(BackendNotFound, match="unknown fleet backend"):
        solve_fleet(big, backend="grid")
    with pytest.raises(ProblemError, match="unknown option"):
        solve_fleet(big, resolution=8)
    with pytest.raises(ProblemError, match="cca_opt.Fleet"):
        solve_fleet("fleet")


def test_ipopt_that_does_not_converge_keeps_its_certified_start():
    """A fleet on which IPOPT stops with Search_Direction_Becomes_Too_Small (found by the property test above): the
    answer is the start, the fixed-piece optimum, with IPOPT's status in the calls."""
    f = Fleet(positions=np.array([[1.70460855, -2.50942516], [0.87738654, -5.83907622], [2.78550786, 0.07589145],
                                  [-2.41405978, -2.60646393], [5.51596407, -4.07875072]]),
              velocities=np.array([[0.02874911, -0.39274301], [0.49616635, -0.591707], [0.84334788, -0.18896491],
                                   [-0.20728251, -0.62580905], [-0.65089813, 0.30148717]]),
              directions=np.array([-2.85437158e+00, -4.99427645e-04, -1.22770160e+00, -2.48166486e+00,
                                   -1.91213365e+00]))  # fmt: skip
    ip, start = solve_fleet(f, backend="ipopt"), solve_fleet(f)
    assert ip.cost <= start.cost + 1e-9 and ip.residuals(f)["max"] <= 1e-6
    assert any(c.get("not_converged") for c in ip.extras["solver_calls"])


def test_a_fleet_program_re_solved_in_place_is_the_fresh_solvers_to_the_bit():
    """Clarabel's fleet solver is kept while the program's structure stays and updated with the new data: the
    answer must be what a solver built for that fleet alone gives (no trace of the fleet solved before)."""
    from cca_opt.pair.backends import _pieces

    rng = np.random.default_rng(3)
    fleets_ = []
    for _ in range(6):
        pos = rng.uniform(-5, 5, (6, 2))
        fleets_.append(Fleet(pos, rng.normal(0, 1, (6, 2)), goals=-pos, radius=0.5, v_max=1.5))
    kept = _pieces.per_thread("clarabel_fleet", dict)
    for before, fleet in itertools.pairwise(fleets_):
        solve_fleet(before, backend="clarabel")
        key = kept.get("key")
        updated = solve_fleet(fleet, backend="clarabel")
        assert kept.get("key") == key  # the same structure: the solver was updated, not rebuilt
        kept.clear()
        fresh = solve_fleet(fleet, backend="clarabel")
        assert updated.velocities.tobytes() == fresh.velocities.tobytes()
        assert updated.extras["certificate"] == fresh.extras["certificate"]
