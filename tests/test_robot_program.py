"""The robot's program (``cca_opt/fleet/robot_program.py``) against CVXPY's, and batched against one at a time."""

import cvxpy as cp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cca_opt.fleet.robot_program import least_violation, project, solve_tiers


def _instance(seed, robots, m):
    """Random robots, each with up to ``m`` half-planes (the rest padding, inactive), some through the disk."""
    rng = np.random.default_rng(seed)
    th = rng.uniform(0, 2 * np.pi, (robots, m))
    a = np.stack([np.cos(th), np.sin(th)], axis=-1)
    v_max = rng.uniform(0.5, 2.0, robots)
    beta = rng.uniform(-0.8, 1.2, (robots, m)) * v_max[:, None]
    active = np.arange(m)[None, :] < rng.integers(1, m + 1, robots)[:, None]
    c = rng.uniform(-2.5, 2.5, (robots, 2))
    return c, v_max, a, beta, active


def _cvxpy_projection(c, v_max, a, beta):
    v = cp.Variable(2)
    prob = cp.Problem(cp.Minimize(cp.sum_squares(v - c)), [cp.norm(v) <= v_max, a @ v <= beta])
    prob.solve(solver=cp.CLARABEL)
    return prob.status, v.value


def _cvxpy_least_violation(v_max, a, beta, w):
    v, t = cp.Variable(2), cp.Variable()
    prob = cp.Problem(cp.Minimize(t), [cp.norm(v) <= v_max, (a @ v - beta) / w <= t])
    prob.solve(solver=cp.CLARABEL)
    return prob.value


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 8))
def test_the_projection_is_cvxpys(seed, m):
    c, v_max, a, beta, active = _instance(seed, 4, m)
    v, ok = project(c, v_max, a, beta, active)
    for r in range(len(c)):
        status, ref = _cvxpy_projection(c[r], v_max[r], a[r, active[r]], beta[r, active[r]])
        if status == "infeasible":
            assert not ok[r] and np.isnan(v[r]).all()
            continue
        assert status == "optimal" and ok[r]
        scale = 1.0 + np.hypot(*c[r])
        # the exact projection is feasible and no farther from c than the interior-point answer
        assert np.hypot(*v[r]) <= v_max[r] * (1 + 1e-9)
        assert np.all(a[r, active[r]] @ v[r] <= beta[r, active[r]] + 1e-9 * scale)
        assert np.hypot(*(v[r] - c[r])) <= np.hypot(*(ref - c[r])) + 1e-6 * scale
        assert np.allclose(v[r], ref, atol=1e-5 * scale)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 8))
def test_the_least_violation_is_cvxpys(seed, m):
    _, v_max, a, beta, active = _instance(seed, 4, m)
    w = np.random.default_rng(seed + 1).uniform(0.05, 1.0, beta.shape)
    t = least_violation(v_max, a, beta, w, active)
    for r in range(len(v_max)):
        ref = _cvxpy_least_violation(v_max[r], a[r, active[r]], beta[r, active[r]], w[r, active[r]])
        assert t[r] == pytest.approx(ref, abs=1e-6 * (1 + abs(ref)))


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(2, 8))
def test_many_robots_at_once_are_each_alone(seed, m):
    """Padding a robot's constraints to the batch's count changes nothing (projection and relaxation)."""
    c, v_max, a, beta, active = _instance(seed, 6, m)
    v, ok = project(c, v_max, a, beta, active)
    tier = np.random.default_rng(seed + 5).integers(0, 2, beta.shape)
    rv, _, rt = solve_tiers(c, v_max, a, beta, active, tier, np.ones_like(beta), 2)
    for r in range(len(c)):
        k = int(active[r].sum())
        v1, ok1 = project(c[r : r + 1], v_max[r : r + 1], a[r : r + 1, :k], beta[r : r + 1, :k], active[r : r + 1, :k])
        assert ok1[0] == ok[r] and np.array_equal(v1[0], v[r], equal_nan=True)
        rv1, _, rt1 = solve_tiers(c[r : r + 1], v_max[r : r + 1], a[r : r + 1, :k], beta[r : r + 1, :k],
                                  active[r : r + 1, :k], tier[r : r + 1, :k], np.ones((1, k)), 2)  # fmt: skip
        assert np.allclose(rt1[0], rt[r], atol=1e-12) and np.allclose(rv1[0], rv[r], atol=1e-9)


def _relaxed_tiers(n, seed, degenerate):
    """Infeasible tiers: 4-30 soft rows, 0-10 hard rows that V = 0 keeps; ``degenerate``: rows repeated, opposite,
    of equal weights and offsets, normals on the axes and diagonals (optima where several lines meet)."""
    rng = np.random.default_rng(seed)
    m = 40
    vm = rng.uniform(1, 2, n)
    th = rng.uniform(-np.pi, np.pi, (n, m))
    beta = rng.uniform(-1.5, 0.3, (n, m)) * vm[:, None]
    w = rng.uniform(0.2, 1.0, (n, m))
    ns, nh = rng.integers(4, 31, n), rng.integers(0, 11, n)
    active = np.arange(m)[None, :] < (ns + nh)[:, None]
    hard = (np.arange(m)[None, :] >= ns[:, None]) & active
    beta = np.where(hard, rng.uniform(0.05, 1.0, (n, m)) * vm[:, None], beta)
    if degenerate:
        th[:, 1], beta[:, 1], w[:, 1] = th[:, 0], beta[:, 0], w[:, 0]
        th[:, 2] = th[:, 3] + np.pi
        w[:] = 1.0
        beta[:, :6] = -0.5 * vm[:, None]
        th = np.round(th / (np.pi / 4)) * (np.pi / 4)
    return vm, np.stack([np.cos(th), np.sin(th)], axis=-1), beta, w, active, hard


def _concurrent_tiers(n, seed, rows=30, active_rows=8):
    """Tiers whose first ``active_rows`` soft rows meet at the optimum ``V*`` at the level 0.3 and whose others are
    all 0.1 there: the lines of equal violations of every two of those pass through ``V*`` too (hundreds of
    vertices there, checked a chunk at a time)."""
    rng = np.random.default_rng(seed)
    vm = np.ones(n)
    th = rng.uniform(-np.pi, np.pi, (n, rows))
    a = np.stack([np.cos(th), np.sin(th)], axis=-1)
    w = rng.uniform(0.2, 1.0, (n, rows))
    v_star = rng.uniform(-0.4, 0.4, (n, 2))
    level = np.where(np.arange(rows) < active_rows, 0.3, 0.1)
    beta = np.einsum("nmk,nk->nm", a, v_star) - level * w  # (a . V* - beta) / w: the row's violation at V*
    active, hard = np.ones((n, rows), bool), np.zeros((n, rows), bool)
    return vm, a, beta, w, active, hard


@pytest.mark.parametrize("kind", ["random", "degenerate", "concurrent"])
def test_the_least_level_at_the_optimums_point_is_every_vertexs_to_the_bit(kind):
    """The incremental program finds the point, the vertices of the lines through it give the level: the least over
    every vertex, to the bit, where several lines meet at the optimum too (there a vertex made of rows not active at
    the point, whose line of equal violations happens to pass through it, can be the least by a last bit)."""
    if kind == "concurrent":
        data = _concurrent_tiers(200, 7)
    else:
        data = _relaxed_tiers(20000 if kind == "degenerate" else 5000, 7, kind == "degenerate")
    every = least_violation(*data, every_vertex=True)
    found = least_violation(*data)
    assert np.isfinite(every).mean() > 0.95  # programs with a level (some degenerate ones without: both)
    assert np.array_equal(every.view(np.int64), found.view(np.int64))


def _cvxpy_least_violation_hard(v_max, a, beta, w, a_hard, b_hard):
    v, t = cp.Variable(2), cp.Variable()
    cons = [cp.norm(v) <= v_max, (a @ v - beta) / w <= t]
    if len(b_hard):
        cons.append(a_hard @ v <= b_hard)
    prob = cp.Problem(cp.Minimize(t), cons)
    prob.solve(solver=cp.CLARABEL)
    return prob.value


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 6), st.integers(1, 4))
def test_the_least_violation_with_hard_constraints_kept_is_cvxpys(seed, m, k):
    """Soft constraints relaxed, hard ones (through or around the origin, so the disk keeps them) exact."""
    _, v_max, a, beta, active = _instance(seed, 4, m + k)
    active[:, 0] = True
    hard = np.zeros_like(active)
    hard[:, m:] = True
    hard &= active
    beta = np.where(hard, np.abs(beta) * 0.5, beta)  # the origin keeps every hard constraint
    w = np.random.default_rng(seed + 2).uniform(0.05, 1.0, beta.shape)
    t = least_violation(v_max, a, beta, w, active, hard)
    for r in range(len(v_max)):
        s, h = active[r] & ~hard[r], hard[r]
        ref = _cvxpy_least_violation_hard(v_max[r], a[r, s], beta[r, s], w[r, s], a[r, h], beta[r, h])
        assert t[r] == pytest.approx(ref, abs=1e-6 * (1 + abs(ref)))
    v, _, level = solve_tiers(np.zeros((len(v_max), 2)), v_max, a, beta, active, np.where(hard, 0, 1), w, 2)
    assert np.all(level[:, 0] == 0)  # the hard tier kept wherever it is (all keepable)
    for r in range(len(v_max)):  # the answer keeps the hard ones and reaches the least level
        assert np.all(a[r, hard[r]] @ v[r] <= beta[r, hard[r]] + 1e-9)
        assert level[r, 1] == pytest.approx(max(t[r], 0.0), abs=1e-7)


def _cvxpy_tiers(c, v_max, a, beta, w, tier):
    """The tiered program by CVXPY, tier by tier: each tier's least largest weighted violation with the tiers before
    kept at theirs, then the projection of ``c`` onto what is left."""
    level = {}
    for k in sorted(set(tier.tolist())):
        v, t = cp.Variable(2), cp.Variable()
        cons = [cp.norm(v) <= v_max]
        for q, lv in level.items():
            cons.append(a[tier == q] @ v - beta[tier == q] <= lv * w[tier == q])
        cons.append((a[tier == k] @ v - beta[tier == k]) / w[tier == k] <= t)
        cp.Problem(cp.Minimize(t), cons).solve(solver=cp.CLARABEL)
        level[k] = max(float(t.value), 0.0)
    v = cp.Variable(2)
    cons = [cp.norm(v) <= v_max] + [a[tier == q] @ v - beta[tier == q] <= lv * w[tier == q] for q, lv in level.items()]
    cp.Problem(cp.Minimize(cp.sum_squares(v - c)), cons).solve(solver=cp.CLARABEL)
    return v.value, level


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(2, 7))
def test_the_tiered_program_is_cvxpys_tier_by_tier(seed, m):
    """solve_tiers against an independent lexicographic reference: every tier's level, and the answer."""
    c, v_max, a, beta, active = _instance(seed, 4, m)
    rng = np.random.default_rng(seed + 3)
    tier = rng.integers(0, 3, beta.shape)
    w = rng.uniform(0.05, 1.0, beta.shape)
    v, _, level = solve_tiers(c, v_max, a, beta, active, tier, w, 3)
    for r in range(len(c)):
        ref_v, ref_level = _cvxpy_tiers(c[r], v_max[r], a[r, active[r]], beta[r, active[r]], w[r, active[r]],
                                        tier[r, active[r]])  # fmt: skip
        for k, lv in ref_level.items():
            assert level[r, k] == pytest.approx(lv, abs=1e-6 * (1 + lv))
        scale = (1.0 + np.hypot(*c[r])) * (1 + max(ref_level.values(), default=0.0))
        # no farther from c than the interior-point answer, and the same point up to its accuracy
        assert np.hypot(*(v[r] - c[r])) <= np.hypot(*(ref_v - c[r])) + 1e-6 * scale
        assert np.allclose(v[r], ref_v, atol=1e-5 * scale)
