import numpy as np
import pytest
from conftest import encounters
from hypothesis import given, settings
from hypothesis import strategies as st

from cca_opt import Encounter
from cca_opt.pair.geometry import (
    PIECES,
    SIDES,
    choose_piece,
    choose_pieces,
    cross,
    cvo,
    min_distance,
    pair_geometry,
    project_disk,
    tie_order,
    unit,
    wrap,
)

vel = st.tuples(st.floats(-5, 5), st.floats(-5, 5)).map(np.array)


def enc(p_b=(5.0, 0.0), **kw):
    return Encounter(p_a=[0, 0], p_b=p_b, v_a=[0, 0], v_b=[0, 0], r_a=0.0, r_b=0.0, **kw)


def test_cvo_angles_face_to_face():
    g = cvo(enc((10.0, 0.0)))
    assert g.phi == 0.0 and g.alpha == pytest.approx(np.arcsin(0.2)) and not g.overlap
    assert np.allclose(g.edge("left"), unit(np.arcsin(0.2)))
    assert np.allclose(g.edge("right"), unit(-np.arcsin(0.2)))


def test_membership_straight_ahead_and_behind():
    g = cvo(enc((10.0, 0.0)))
    assert g.contains([1.0, 0.0]) and not g.contains([-1.0, 0.0])
    assert not g.contains([0.0, 0.0])  # the apex is outside the open cone
    assert g.piece_of([-1.0, 0.0]) == "right" and g.piece_of([-1.0, 0.0], prefer="left") == "left"
    assert g.piece_of([0.0, -1.0]) == "right" and g.piece_of([0.0, 1.0]) == "left"
    assert g.piece_of([1.0, 0.0]) is None
    assert g.pieces == ("left", "right")


def test_half_planes_as_in_the_model():
    """H_left = {u+ x v >= 0}, H_right = {u- x v <= 0}."""
    g = cvo(enc((3.0, 4.0), radius_a=0.7, radius_b=1.1))
    v = np.random.default_rng(0).normal(size=(500, 2))
    vals = g.values(v)
    assert np.array_equal(vals["left"] <= 0, cross(g.edge("left"), v) >= 0)
    assert np.array_equal(vals["right"] <= 0, cross(g.edge("right"), v) <= 0)


@given(encounters(overlap=False), vel)
def test_contains_is_the_cone_of_the_model(e, v):
    g = cvo(e)
    lhs, rhs = v @ g.axis, np.hypot(*v) * np.cos(g.alpha)
    if abs(lhs - rhs) > 1e-9 * (1 + np.hypot(*v)):
        assert bool(g.contains(v)) == bool(lhs > rhs)


@given(encounters(), vel)
def test_complement_is_the_union_of_the_pieces(e, v):
    g = cvo(e)
    vals = g.values(v)
    assert bool(g.contains(v)) == (not any(vals[p] <= 0 for p in g.pieces))


@given(encounters(), vel)
def test_penetration_is_the_distance_to_the_complement(e, v):
    g = cvo(e)
    pen = float(g.penetration(v))
    if not g.contains(v):
        assert pen == 0.0
        return
    # distance to each piece is n . v - b; moving by it along -n lands on its edge
    dists = []
    for piece in g.pieces:
        n, b = g.normal(piece), g.offset(piece)
        w = v - (n @ v - b) * n
        assert g.values(w)[piece] <= 1e-12 * (1 + np.hypot(*v))
        dists.append(np.hypot(*(v - w)))
    assert pen == pytest.approx(min(dists), rel=1e-9, abs=1e-12)


@given(encounters(overlap=False), vel)
def test_sides_are_role_invariant(e, v):
    g, s = cvo(e), cvo(e.swapped())
    for side in SIDES:
        assert np.allclose(g.normal(side), -s.normal(side), atol=1e-12)
        val, val_swapped = v @ g.normal(side), (-v) @ s.normal(side)
        assert val == pytest.approx(val_swapped, abs=1e-9)


def test_overlap_leaves_only_the_separating_piece():
    g = cvo(enc((1.5, 0.0), v_max_a=1.0, v_max_b=2.0), separation=0.1)
    assert g.overlap and g.alpha == pytest.approx(np.pi / 2) and g.pieces == ("apart",)
    assert np.allclose(g.normal("apart"), g.axis) and g.offset("apart") == pytest.approx(-0.3)
    assert g.contains([-0.2, 5.0]) and not g.contains([-0.31, 5.0])
    assert cvo(enc((2.0, 0.0))).overlap  # touching counts


def test_coincident_centres_do_not_crash():
    g = cvo(enc((0.0, 0.0)))
    assert g.overlap and g.phi == 0.0 and g.distance == 0.0


def test_horizon_adds_the_front_piece():
    g = cvo(enc((10.0, 0.0)), horizon=4.0)
    assert g.pieces == ("left", "right", "front")
    assert np.allclose(g.normal("front"), [1, 0]) and g.offset("front") == pytest.approx((10 - 2) / 4)
    # straight at B at 1.9 m/s: closes 7.6 m in 4 s, short of contact at 8 m: no collision within tau
    assert not g.contains([1.9, 0.0]) and g.piece_of([1.9, 0.0]) == "front"
    assert g.contains([2.1, 0.0]) and cvo(enc((10.0, 0.0))).contains([1.9, 0.0])


@given(encounters(overlap=False), vel, st.floats(0.1, 50.0))
def test_front_piece_never_reaches_contact_within_the_horizon(e, v, tau):
    """Moving at a relative velocity in the front piece, the robots stay apart for t <= tau."""
    g = cvo(e, horizon=tau)
    n, b = g.normal("front"), g.offset("front")
    v = v - max(0.0, n @ v - b) * n  # into the front piece
    d = min_distance(e.p_a, e.p_b, v, np.zeros(2), tau)
    assert d >= e.combined_radius * (1 - 1e-9)


@given(encounters(), vel, st.sampled_from([np.inf, 0.5, 3.0]))
def test_pieces_are_the_same_for_both_robots(e, v, tau):
    g, s = cvo(e, horizon=tau), cvo(e.swapped(), horizon=tau)
    assert g.pieces == s.pieces
    for piece in g.pieces:
        assert np.allclose(g.normal(piece), -s.normal(piece), atol=1e-12)
        assert g.offset(piece) == pytest.approx(s.offset(piece), abs=1e-12)
        assert g.values(v)[piece] == pytest.approx(s.values(-v)[piece], abs=1e-9)


@settings(max_examples=30)
@given(st.lists(encounters(), min_size=1, max_size=5), st.sampled_from([np.inf, 2.0]))
def test_one_pair_and_many_pairs_run_the_same_code(encs, tau):
    p = np.array([e.p_b - e.p_a for e in encs])
    rr = np.array([e.combined_radius for e in encs])
    sep = np.array([0.1 * (e.v_max_a + e.v_max_b) for e in encs])
    many = pair_geometry(p, rr, tau, sep)
    for k, e in enumerate(encs):
        one = cvo(e, horizon=tau)
        assert many.alpha[k] == one.alpha and bool(many.overlap[k]) == one.overlap
        for piece in PIECES:
            assert bool(many.valid[piece][k]) == one.valid[piece]
            assert np.array_equal(many.normals[piece][k], one.normal(piece))


@given(vel, st.floats(0.1, 3))
def test_project_disk(v, r):
    p = project_disk(v, r)
    assert np.hypot(*p) <= r * (1 + 1e-12)
    if np.hypot(*v) <= r:
        assert np.array_equal(p, v)
    else:
        assert np.allclose(p / np.hypot(*p), v / np.hypot(*v))


def test_project_disk_is_one_rule_for_one_velocity_and_for_rows_given_their_length_or_not():
    rng = np.random.default_rng(3)
    v, r = rng.normal(size=(400, 2)) * 2, rng.uniform(0.1, 3, 400)
    rows = project_disk(v, r)
    one = np.array([project_disk(x, float(ri)) for x, ri in zip(v, r)])
    given = np.array([project_disk(x, float(ri), float(np.hypot(*x))) for x, ri in zip(v, r)])
    assert np.array_equal(rows, one) and np.array_equal(rows, given)
    assert np.array_equal(rows, project_disk(v, r, np.hypot(v[:, 0], v[:, 1])))


def test_unit_through_numpys_functions_is_the_array_path_bit_for_bit():
    theta = np.random.default_rng(4).uniform(-10, 10, 500)
    rows = unit(theta)
    assert np.array_equal(np.array([unit(float(t), numpy=True) for t in theta]), rows)
    assert np.array_equal(np.array([unit(t, numpy=True) for t in theta]), rows)  # NumPy's floats too
    assert np.allclose(np.array([unit(float(t)) for t in theta]), rows, rtol=0, atol=1e-15)  # math's, to the last bit


@given(st.tuples(vel, vel, vel, vel), st.floats(0.01, 2.0))
def test_min_distance_matches_dense_sampling(pv, dt):
    p_a, p_b, v_a, v_b = pv
    t = np.linspace(0, dt, 2001)[:, None]
    sampled = np.hypot(*((p_b + v_b * t) - (p_a + v_a * t)).T).min()
    d = float(min_distance(p_a, p_b, v_a, v_b, dt))
    assert d <= sampled + 1e-12
    assert d >= sampled - (np.hypot(*(v_b - v_a)) * dt / 2000) - 1e-12


def test_min_distance_vectorised():
    p_a = np.zeros((3, 2))
    p_b = np.array([[4.0, 0.0], [4.0, 1.0], [4.0, 0.0]])
    v_a = np.array([[1.0, 0.0], [1.0, 0.0], [0.0, 0.0]])
    v_b = np.array([[-1.0, 0.0], [-1.0, 0.0], [0.0, 0.0]])
    assert np.allclose(min_distance(p_a, p_b, v_a, v_b, 10.0), [0.0, 1.0, 4.0])
    assert np.allclose(min_distance(p_a, p_b, v_a, v_b, 1.0), [2.0, np.hypot(2, 1), 4.0])


def test_wrap():
    assert np.allclose(wrap([0.0, 3 * np.pi, -3 * np.pi / 2, np.pi]), [0.0, -np.pi, np.pi / 2, -np.pi])


def test_choose_piece_tie_break():
    assert choose_piece({"left": 1.0, "right": 2.0}) == "left"
    assert choose_piece({"left": 1.0, "right": 1.0 + 1e-9}) == "right"
    assert choose_piece({"left": 1.0, "right": 1.0 + 1e-9}, tie_break="left") == "left"
    assert choose_piece({"left": np.inf, "right": 3.0}) == "right"
    assert choose_piece({"left": 5e6, "right": 5e6 + 1.0}, tie_tol=1e-6) == "right"
    # ties: the preferred side, the other side, then the front
    assert choose_piece({"left": 1.0, "right": 2.0, "front": 1.0}) == "left"
    assert choose_piece({"left": 2.0, "right": 2.0, "front": 1.0}) == "front"
    assert choose_piece({"left": 1.0, "right": 1.0, "front": 1.0}, "left") == "left"
    assert choose_piece({"left": np.inf, "right": np.inf}, "left") == "left" and choose_piece({}) == "right"


@given(
    st.lists(st.sampled_from([0.0, 1.0, 1.0 + 1e-9, -2.0, 5e6, np.inf]), min_size=3, max_size=3),
    st.sampled_from(["left", "right"]),
)
def test_choose_piece_and_choose_pieces_follow_the_rule(vals, tie_break):
    """Both apply the rule as documented, written out here: the least finite value; of those within
    tie_tol max(1, max |finite|) of it, the first in the tie order; none finite: the tie-break side."""
    values = dict(zip(("left", "right", "front"), vals))
    order = [p for p in tie_order(tie_break) if p in values]
    finite = {p: v for p, v in values.items() if np.isfinite(v)}
    if finite:
        least, scale = min(finite.values()), max(1.0, *map(abs, finite.values()))
        want = next(p for p in order if p in finite and finite[p] - least <= 1e-7 * scale)
    else:
        want = tie_break
    assert choose_piece(values, tie_break) == want
    assert choose_pieces({k: [v, v] for k, v in values.items()}, tie_break).tolist() == [want, want]


def test_one_pair_in_plain_floats_equals_the_array_path():
    """pair_geometry's scalar path (one pair) and its array path build the same pieces."""
    rng = np.random.default_rng(2)
    p = rng.normal(scale=3.0, size=(300, 2))
    p[:5] = 0.0  # coincident centres
    rr = rng.uniform(0.1, 3.0, 300)
    for horizon in (np.inf, 4.0):
        many = pair_geometry(p, rr, horizon, 0.2)
        for k in range(len(p)):
            one = pair_geometry(p[k], float(rr[k]), horizon, 0.2)
            assert one.overlap == bool(many.overlap[k]) and one.phi == pytest.approx(float(many.phi[k]), abs=1e-15)
            for piece in PIECES:
                assert one.valid[piece] == bool(many.valid[piece][k])
                if one.valid[piece]:
                    assert np.allclose(one.normals[piece], many.normals[piece][k], atol=1e-15)
                    assert one.offsets[piece] == pytest.approx(float(many.offsets[piece][k]), abs=1e-15)
            v = rng.normal(size=2)
            assert one.contains(v) == bool(many.contains(v[None].repeat(len(p), 0))[k])


@given(st.integers(0, 2**32 - 1))
def test_the_nearest_point_of_a_segment_is_no_farther_than_any_of_its_points(seed):
    """nearest_on_segments: on the segment, and no farther from p than 200 points along it (nor than its ends); a
    segment of zero length is its end."""
    from cca_opt.pair.geometry import nearest_on_segments

    rng = np.random.default_rng(seed)
    p, a, b = rng.normal(0, 3, (3, 5, 2))
    b[0] = a[0]  # one degenerate
    q = nearest_on_segments(p, a, b)
    s = np.linspace(0.0, 1.0, 201)
    pts = a[:, None, :] + s[None, :, None] * (b - a)[:, None, :]
    brute = np.min(np.hypot(*(pts - p[:, None, :]).transpose(2, 0, 1)), axis=1)
    assert np.all(np.hypot(*(q - p).T) <= brute + 1e-12)
    assert np.allclose(q[0], a[0])
    assert np.allclose(cross(q - a, b - a), 0.0, atol=1e-9)  # on the line, between its ends
    assert np.all(np.sum((q - a) * (q - b), axis=1) <= 1e-9)


@given(st.integers(0, 2**32 - 1))
def test_inside_a_convex_polygon_agrees_with_its_hull_inequalities(seed):
    """inside_convex against scipy's convex hull (its facets' inequalities), on a random counter-clockwise hull."""
    from scipy.spatial import ConvexHull

    from cca_opt.pair.geometry import inside_convex

    rng = np.random.default_rng(seed)
    hull = ConvexHull(rng.normal(0, 2, (12, 2)))
    v = hull.points[hull.vertices]  # counter-clockwise in 2-D
    p = rng.normal(0, 2.5, (300, 2))
    slack = p @ hull.equations[:, :2].T + hull.equations[:, 2]
    clear = np.abs(slack).min(axis=1) > 1e-9  # not on an edge, to rounding
    assert np.array_equal(inside_convex(p[clear], v), np.all(slack[clear] <= 0, axis=1))
    assert inside_convex(v, v).all()  # the vertices themselves: closed


def test_nan_to_zero_is_numpys_nan_to_num_for_finite_data():
    from cca_opt.pair.geometry import nan_to_zero

    x = np.array([[1.5, np.nan], [-0.0, 2.0], [np.nan, np.nan]])
    out = nan_to_zero(x)
    assert np.array_equal(out, np.nan_to_num(x)) and np.signbit(out[1, 0]) and out is not x
    assert np.isnan(x[0, 1])  # the input is left as it was
