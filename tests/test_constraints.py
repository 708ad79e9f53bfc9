"""A robot's half-planes (cca_opt.fleet.constraints, formulations/decentralised.md), piece by piece."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from cca_opt.fleet import constraints as C
from cca_opt.pair.geometry import min_distance

finite = st.floats(-3.0, 3.0, allow_nan=False)


@given(st.floats(0.0, 5.0), finite, finite)
def test_the_split_keeps_both_observed_velocities_when_it_can_and_its_two_shares_add_up_to_the_room(g, a_i, a_j):
    """split(g, a_i, a_j) is robot i's share, g - split robot j's: both in [0, g], each keeping its own observed
    velocity (i: n . v_i <= share, j: -n . v_j <= g - share) whenever some share does, and the roles swapped give
    the complement."""
    beta = float(C.split(np.array(g), np.array(a_i), np.array(a_j)))
    assert -1e-12 <= beta <= g + 1e-12
    if max(0.0, a_i) <= min(g, g + a_j):  # a share keeps both
        assert a_i <= beta + 1e-12 and -a_j <= g - beta + 1e-12
    swapped = float(C.split(np.array(g), np.array(-a_j), np.array(-a_i)))
    assert abs(swapped - (g - beta)) <= 1e-12 * max(1.0, g)


def _pair(seed):
    rng = np.random.default_rng(seed)
    rr = rng.uniform(0.4, 3.0)
    th = rng.uniform(0, 2 * np.pi)
    p = (rr + rng.uniform(0.0, 3.0)) * np.array([np.cos(th), np.sin(th)])
    v_i, v_j = rng.uniform(-1.5, 1.5, 2), rng.uniform(-1.5, 1.5, 2)
    return p, v_i, v_j, rr, float(rng.choice([0.1, 0.5, 1.0]))


@settings(max_examples=300, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_the_separating_line_keeps_the_pair_apart_over_the_step(seed):
    """The line never cuts the contact disc (n . p - g dt >= rr, g >= 0), and any two velocities that keep it,
    n . (V_i - V_j) <= g, keep the pair at least rr apart over the step, in continuous time."""
    p, v_i, v_j, rr, dt = _pair(seed)
    n, g = C.separating_line(p[None], v_i[None], v_j[None], rr, dt)
    n, g = n[0], float(g[0])
    assert abs(np.hypot(*n) - 1) < 1e-12 and g >= 0
    assert n @ p - g * dt >= rr * (1 - 1e-12)
    rng = np.random.default_rng(seed)
    for _ in range(20):
        a, b = rng.uniform(-2, 2, 2), rng.uniform(-2, 2, 2)
        excess = n @ (a - b) - g
        if excess > 0:  # move the pair's relative velocity back onto the line
            a = a - excess * n
        assert min_distance(np.zeros(2), p, a, b, dt) >= rr * (1 - 1e-9)


@settings(max_examples=300, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_the_rows_of_a_pair_computed_by_each_of_its_robots_add_up_to_its_room(seed):
    """The exact rows: robot i's (from p_j - p_i) and robot j's (from p_i - p_j) lie on one line with opposite normals
    and shares that add up to the room, and keep both observed velocities whenever a split does; so the pair stays
    apart over the step whatever each does within its row."""
    p, v_i, v_j, rr, dt = _pair(seed)
    vm = np.array([1.5 * np.sqrt(2)] * 2)
    rows_i = C.safety_rows(np.array([0]), np.array([0]), np.array([1]), p[None], dt, rr, v_i[None], v_j[None], vm[:1],
                           vm[1:])  # fmt: skip
    rows_j = C.safety_rows(np.array([0]), np.array([0]), np.array([0]), -p[None], dt, rr, v_j[None], v_i[None],
                           vm[:1], vm[1:])  # fmt: skip
    (a_i,), (b_i,), (a_j,), (b_j,) = rows_i.a, rows_i.beta, rows_j.a, rows_j.beta
    assert np.allclose(a_i, -a_j, atol=1e-12)
    n, g = C.separating_line(p[None], v_i[None], v_j[None], rr, dt)
    assert abs(b_i + b_j - g[0]) <= 1e-12 * max(1.0, g[0]) and min(b_i, b_j) >= -1e-12
    if max(0.0, n[0] @ v_i) <= min(g[0], g[0] + n[0] @ v_j):
        assert a_i @ v_i <= b_i + 1e-12 and a_j @ v_j <= b_j + 1e-12
    rng = np.random.default_rng(seed)
    for _ in range(10):  # any velocities within the two rows
        x, y = rng.uniform(-2, 2, 2), rng.uniform(-2, 2, 2)
        x = x - max(0.0, a_i @ x - b_i) * a_i
        y = y - max(0.0, a_j @ y - b_j) * a_j
        assert min_distance(np.zeros(2), p, x, y, dt) >= rr * (1 - 1e-9)


@given(st.floats(0.5, 10.0), st.floats(0.0, 0.99), st.integers(0, 2**32 - 1))
def test_the_axis_error_bounds_every_truth_within_the_error_and_is_reached(d, frac, seed):
    delta = frac * d
    e = float(C.axis_error(np.array(d), np.array(delta)))
    rng = np.random.default_rng(seed)
    p_hat = np.array([d, 0.0])
    th = rng.uniform(0, 2 * np.pi, 200)
    truth = p_hat + delta * np.sqrt(rng.uniform(0, 1, (200, 1))) * np.stack([np.cos(th), np.sin(th)], axis=1)
    u = truth / np.hypot(*truth.T)[:, None]
    assert np.all(np.hypot(*(u - [1.0, 0.0]).T) <= e + 1e-12)
    tangent = np.array([d - delta**2 / d, delta * np.sqrt(1 - (delta / d) ** 2)])  # the truth at the widest angle
    assert abs(np.hypot(*(tangent / np.hypot(*tangent) - [1.0, 0.0])) - e) <= 1e-9


def test_the_axis_error_keeps_its_digits_for_small_errors():
    """2 sin(asin(s) / 2) to the last digits from s = 1e-15 to nearly 1: the form sqrt(2 - 2 cos) gave 0 below 1e-8,
    which let the latency bound fall short of a neighbour's motion (a case hypothesis found: 1e-10 m at 1 m)."""
    s = np.geomspace(1e-15, 0.999, 400)
    exact = 2.0 * np.sin(0.5 * np.arcsin(s))
    assert np.allclose(C.axis_error(np.ones_like(s), s), exact, rtol=1e-14, atol=0.0)


@settings(max_examples=200, deadline=None)
@given(st.floats(0.0, 1.8), st.floats(0.0, 2.5), st.floats(0.2, 2.0), st.integers(0, 2**32 - 1))
def test_the_chords_lie_inside_the_cone_row_and_keep_rest(e, beta_frac, vm, seed):
    """Every velocity of the speed disk that keeps the chords keeps u . V + e |V| <= beta; V = 0 keeps them; at
    beta = 0 and e < 1 the chords are the cone itself (its edges' points on the circle keep them)."""
    rng = np.random.default_rng(seed)
    th = rng.uniform(0, 2 * np.pi)
    u = np.array([[np.cos(th), np.sin(th)]])
    beta = beta_frac * vm * (1 + e) / 2.5
    a, b = C._chords(u, np.array([e]), np.array([beta]), np.array([vm]))
    a, b = a[0], b[0]
    assert np.all(b >= 0)  # V = 0 keeps every chord
    r = vm * np.sqrt(rng.uniform(0, 1, 4000))
    phi = rng.uniform(0, 2 * np.pi, 4000)
    v = np.stack([r * np.cos(phi), r * np.sin(phi)], axis=1)
    keep = np.all(v @ a.T <= b + 1e-12, axis=1)
    assert np.all(v[keep] @ u[0] + e * np.hypot(*v[keep].T) <= beta + 1e-9)
    if beta == 0 and e < 1:  # the cone's edges, where they meet the circle
        w = np.array([-u[0, 1], u[0, 0]])
        for s in (1, -1):
            edge = vm * (-e * u[0] + s * np.sqrt(1 - e * e) * w)
            assert np.all(a @ edge <= b + 1e-9)


def _most_along(m, n, a, rho):
    """max u . m over the cut disc {u : |u| <= rho, u . n <= a} (m, n unit, 0 <= a): closed form."""
    c, s = float(m @ n), abs(float(m[0] * n[1] - m[1] * n[0]))  # the angle's cosine and sine
    if rho * c <= a:
        return rho
    return a * c + np.sqrt(max(rho * rho - a * a, 0.0)) * s


@settings(max_examples=300, deadline=None)
@given(d=st.floats(0.5, 4.0), rr=st.floats(0.2, 1.0), w=st.floats(0.1, 0.9), err=st.floats(0.0, 0.3),
       rho=st.floats(0.05, 1.5), at=st.floats(0, 2 * np.pi), turn=st.floats(0, 2 * np.pi))  # fmt: skip
def test_the_kept_bound_holds_every_motion_the_neighbour_kept(d, rr, w, err, rho, at, turn):
    """kept_motion (formulations/decentralised.md, latency): a neighbour that approached robot i's position then along
    the true axis by at most its share of the true room, w max(0, |p_then - p_j| - rr), and moved at most rho, made a
    displacement within the cut disc robot i takes from its estimate, wherever within err that estimate lies. The
    worst displacement along the estimated axis is found in closed form; the estimate lies on the error's circle,
    where it hurts most. Fails without the room's err or the axis error's widening."""
    p_then = np.zeros((1, 2))
    p_j = d * np.array([[np.cos(at), np.sin(at)]])
    seen = p_j + err * np.array([[np.cos(turn), np.sin(turn)]])
    if np.hypot(*seen[0]) <= err:  # the estimate's disc holds robot i: any axis (e0 = 2), not this case's
        return
    n_true = -p_j[0] / d
    n_hat, a = C.kept_motion(p_then, seen, np.array([rr]), w, np.array([err]), rho)
    allowed = w * max(0.0, d - rr)
    worst = _most_along(n_hat[0], n_true, min(allowed, rho), rho)
    assert worst <= a[0] + 1e-12 * max(1.0, rho)
