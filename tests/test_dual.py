"""The one-multiplier dual (cca_opt.pair.duality), the ``dual`` backend and the closed forms of cca_opt.pair.reference,
against a small independent driver written here."""

import numpy as np
import pytest
from conftest import colliding_encounters, encounters, extreme_encounters
from hypothesis import given, settings
from hypothesis import strategies as st

import cca_opt
from cca_opt.pair import duality as dual
from cca_opt.pair import reference
from cca_opt.pair.geometry import cvo
from cca_opt.pair.programs import quadratic_pair


def bisect_piece(k_a, k_b, c_a, c_b, r_a, r_b, n, b, iterations=300):
    """An independent driver: plain bisection on g(lam) with its own projections."""

    def proj(q, r):
        s = np.hypot(*q)
        return q * (r / s) if s > r else q

    def pair(lam):
        return proj(c_a - lam * n / (2 * k_a), r_a), proj(c_b + lam * n / (2 * k_b), r_b)

    def g(lam):
        a, bb = pair(lam)
        return n @ (a - bb) - b

    if g(0.0) <= 0:
        return pair(0.0)
    lo, hi = 0.0, 1.0
    while g(hi) > 0:
        lo, hi = hi, 2 * hi
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if g(mid) > 0 else (lo, mid)
    return pair(hi)


vec = st.tuples(st.floats(-5, 5), st.floats(-5, 5)).map(np.array)
pos = st.floats(-3, 3).map(lambda x: 10.0**x)


@settings(max_examples=200)
@given(pos, pos, vec, vec, pos, pos, st.floats(-np.pi, np.pi), st.floats(-2, 2))
def test_newton_equals_bisection_and_its_bound_holds(k_a, k_b, c_a, c_b, r_a, r_b, th, b):
    n = np.array([np.cos(th), np.sin(th)])
    sol = dual.solve_pieces(k_a, k_b, c_a, c_b, r_a, r_b, n, b)
    if not sol.feasible[0]:
        assert -r_a - r_b - b > 0  # the half-plane misses the disks' sum
        return
    a, bb = bisect_piece(k_a, k_b, c_a, c_b, r_a, r_b, n, b)
    value = k_a * np.sum((a - c_a) ** 2) + k_b * np.sum((bb - c_b) ** 2)
    scale = max(1.0, abs(value))
    assert sol.value[0] == pytest.approx(value, abs=1e-9 * scale)
    assert sol.lower[0] <= sol.value[0] + 1e-12 * scale and sol.value[0] - sol.lower[0] <= 1e-9 * scale
    assert n @ (sol.v_a[0] - sol.v_b[0]) <= b + 1e-12 * (r_a + r_b + abs(b))
    assert np.hypot(*sol.v_a[0]) <= r_a * (1 + 1e-12) and np.hypot(*sol.v_b[0]) <= r_b * (1 + 1e-12)


@given(pos, pos, vec, vec, pos, pos, st.floats(-np.pi, np.pi), st.floats(-2, 2), st.floats(0, 100))
def test_every_multiplier_gives_a_lower_bound(k_a, k_b, c_a, c_b, r_a, r_b, th, b, lam):
    n = np.array([np.cos(th), np.sin(th)])
    sol = dual.solve_pieces(k_a, k_b, c_a, c_b, r_a, r_b, n, b)
    if sol.feasible[0]:
        bound = dual.dual_bound(k_a, k_b, c_a, c_b, r_a, r_b, n, b, lam)[0]
        assert bound <= sol.value[0] + 1e-9 * max(1.0, abs(sol.value[0]))


def test_the_relaxed_bound_is_below_the_piece():
    rng = np.random.default_rng(0)
    for _ in range(200):
        k_a, k_b = 10 ** rng.uniform(-2, 2, 2)
        c_a, c_b = rng.normal(size=(2, 2)) * 2
        n = rng.normal(size=2)
        n /= np.hypot(*n)
        b = rng.normal()
        sol = dual.solve_pieces(k_a, k_b, c_a, c_b, 1.0, 1.0, n, b)
        if sol.feasible[0]:
            assert dual.relaxed_bound(k_a, k_b, c_a, c_b, n, b) <= sol.value[0] + 1e-12


def test_vectorised_over_many_programs_equals_one_by_one():
    rng = np.random.default_rng(1)
    m = 50
    k_a, k_b = 10 ** rng.uniform(-1, 1, (2, m))
    c_a, c_b = rng.normal(size=(2, m, 2))
    n = rng.normal(size=(m, 2))
    n /= np.hypot(*n.T)[:, None]
    b = rng.normal(size=m) * 0.3
    many = dual.solve_pieces(k_a, k_b, c_a, c_b, 1.0, 0.5, n, b)
    for i in range(m):
        one = dual.solve_pieces(k_a[i], k_b[i], c_a[i], c_b[i], 1.0, 0.5, n[i], b[i])
        assert np.allclose(many.v_a[i], one.v_a[0], atol=1e-12) and many.value[i] == pytest.approx(one.value[0])


def test_a_robot_at_rest_takes_the_whole_correction():
    """r_B = 0: B stays at 0 and A projects onto its disk cut by the half-plane."""
    sol = dual.solve_pieces(1.0, 1.0, [1.5, 0.0], [0.0, 0.0], 1.0, 0.0, [1.0, 0.0], 0.2)
    assert np.allclose(sol.v_b[0], 0) and np.allclose(sol.v_a[0], [0.2, 0.0])


def test_an_infeasible_piece_is_reported():
    sol = dual.solve_pieces(1.0, 1.0, [0, 0], [0, 0], 1.0, 1.0, [1.0, 0.0], -2.5)
    assert not sol.feasible[0] and sol.value[0] == np.inf and np.isnan(sol.v_a[0]).all()
    touch = dual.solve_pieces(1.0, 1.0, [0, 0], [0, 0], 1.0, 1.0, [1.0, 0.0], -2.0)
    assert touch.feasible[0] and np.allclose(touch.v_a[0], [-1, 0]) and np.allclose(touch.v_b[0], [1, 0])


@given(encounters(overlap=False), st.sampled_from([np.inf, 1.0, 5.0]))
def test_dual_backend_is_the_best_piece_by_enumeration(e, tau):
    sol = cca_opt.solve(e, "fcca", "dual", horizon=tau)
    g = cvo(e, horizon=tau)
    if sol.side is None:
        return
    q = quadratic_pair(e)
    costs = {}
    for p in g.pieces:
        a, b = bisect_piece(q.k_a, q.k_b, q.c_a, q.c_b, e.v_max_a, e.v_max_b, g.normal(p), g.offset(p))
        costs[p] = float(cca_opt.cost(e, a, b))
    best = min(costs.values())
    assert sol.cost == pytest.approx(best, abs=1e-8 * max(1, abs(best)))
    cert = sol.extras["certificate"]
    assert cert["lower_bound"] <= sol.cost + 1e-12 and cert["gap"] <= cert["tolerance"]


@settings(max_examples=100)
@given(extreme_encounters())
def test_dual_backend_at_the_edges_of_scale(e):
    sol = cca_opt.solve(e, "fcca", "dual")
    assert sol.status == "optimal" and sol.is_feasible(e)


@given(colliding_encounters())
def test_solve_many_dual_equals_solve(e):
    one = cca_opt.solve(e, "fcca", "dual")
    many = cca_opt.solve_many([e, e.swapped()], "fcca", "dual")
    assert many[0].side == one.side and np.allclose(many[0].v_a, one.v_a, atol=1e-12)
    assert np.allclose(many[1].v_a, one.v_b, atol=1e-9)  # the swapped encounter, in the same batch


def _brute_min(points, target):
    d = np.hypot(*(points - target).T)
    return points[np.argmin(d)], d.min()


@settings(max_examples=100)
@given(vec, st.floats(0.05, 3), vec.map(lambda v: v / 2), st.floats(1e-6, 3))
def test_project_lens_against_a_fine_sample(m, r1, c2, r2):
    if np.hypot(*c2) > r1 + r2:  # empty lens
        return
    got = reference.project_lens(m, r1, c2, r2)
    assert np.hypot(*got) <= r1 * (1 + 1e-9) + 1e-12 and np.hypot(*(got - c2)) <= r2 * (1 + 1e-9) + 1e-12
    th = np.linspace(0, 2 * np.pi, 4000)
    ring = np.concatenate([r1 * np.stack([np.cos(th), np.sin(th)], 1), c2 + r2 * np.stack([np.cos(th), np.sin(th)], 1)])
    inside = ring[(np.hypot(*ring.T) <= r1 * (1 + 1e-9)) & (np.hypot(*(ring - c2).T) <= r2 * (1 + 1e-9))]
    if len(inside):
        _, best = _brute_min(inside, m)
        assert np.hypot(*(got - m)) <= best + 1e-9


@given(vec, st.floats(0.05, 3), st.floats(-np.pi, np.pi), st.floats(-0.95, 1))
def test_project_disk_halfplane_against_a_fine_sample(t, radius, th, frac):
    n = np.array([np.cos(th), np.sin(th)])
    b = frac * radius
    got = reference.project_disk_halfplane(t, radius, n, b)
    assert np.hypot(*got) <= radius * (1 + 1e-12) and n @ got <= b + 1e-12
    rr, aa = np.meshgrid(np.linspace(0, radius, 300), np.linspace(0, 2 * np.pi, 600))
    pts = np.stack([rr.ravel() * np.cos(aa.ravel()), rr.ravel() * np.sin(aa.ravel())], 1)
    pts = pts[pts @ n <= b]
    _, best = _brute_min(pts, t)
    assert np.hypot(*(got - t)) <= best + 1e-9


def test_the_bound_is_the_lagrangian_at_the_multiplier():
    """dual_bound, one program and many, is d(lam) = f(V(lam)) + lam g(lam) with V(lam) projected here."""
    import math

    rng = np.random.default_rng(1)
    cases = []
    for _ in range(500):
        k_a, k_b, r_a, r_b = (float(x) for x in rng.uniform(0.1, 3.0, 4))
        r_a = 0.0 if rng.random() < 0.2 else r_a  # a robot at rest
        c_a, c_b = rng.normal(size=2), rng.normal(size=2)
        th = rng.uniform(0, 2 * math.pi)
        n, b, lam = np.array([math.cos(th), math.sin(th)]), float(rng.normal()), float(rng.exponential())
        lam = -lam if rng.random() < 0.1 else lam  # replaced by 0
        one = dual.dual_bound(k_a, k_b, c_a, c_b, r_a, r_b, n, b, lam)[0]
        mu = max(lam, 0.0)

        def proj(q, r):
            s = np.hypot(*q)
            return q * (r / s) if s > r else q

        v_a = proj(c_a - mu * n / (2 * k_a), r_a) if r_a > 0 else np.zeros(2)
        v_b = proj(c_b + mu * n / (2 * k_b), r_b)
        ref = k_a * np.sum((v_a - c_a) ** 2) * (r_a > 0) + k_b * np.sum((v_b - c_b) ** 2) + mu * (n @ (v_a - v_b) - b)
        assert one == pytest.approx(ref, rel=1e-12, abs=1e-12)
        cases.append((k_a, k_b, c_a, c_b, r_a, r_b, n, b, lam, one))
    many = dual.dual_bound(*(np.array([c[i] for c in cases]) for i in range(9)))
    assert np.allclose(many, [c[-1] for c in cases], rtol=1e-12, atol=1e-12)
