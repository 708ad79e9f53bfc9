import numpy as np
import pytest
from conftest import encounters
from hypothesis import given
from hypothesis import strategies as st

from cca_opt import Encounter
from cca_opt.geometry import (
    SIDES,
    choose_side,
    cross,
    cvo,
    min_distance,
    project_disk,
    reachable_velocity,
    relative_reachable_velocity,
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
    assert g.side_of([-1.0, 0.0]) == "right" and g.side_of([-1.0, 0.0], prefer="left") == "left"
    assert g.side_of([0.0, -1.0]) == "right" and g.side_of([0.0, 1.0]) == "left"
    assert g.side_of([1.0, 0.0]) is None


def test_half_planes_as_in_the_model():
    """H_left = {u+ x v >= 0}, H_right = {u- x v <= 0}."""
    g = cvo(enc((3.0, 4.0), radius_a=0.7, radius_b=1.1))
    v = np.random.default_rng(0).normal(size=(500, 2))
    assert np.array_equal(g.in_half_plane(v, "left"), cross(g.edge("left"), v) >= 0)
    assert np.array_equal(g.in_half_plane(v, "right"), cross(g.edge("right"), v) <= 0)


@given(encounters(overlap=False), vel)
def test_contains_is_the_cone_of_the_model(e, v):
    g = cvo(e)
    lhs, rhs = v @ g.axis, np.hypot(*v) * np.cos(g.alpha)
    if abs(lhs - rhs) > 1e-9 * (1 + np.hypot(*v)):
        assert bool(g.contains(v)) == bool(lhs > rhs)


@given(encounters(), vel)
def test_complement_is_the_union_of_the_half_planes(e, v):
    g = cvo(e)
    assert bool(g.contains(v)) == (not (g.in_half_plane(v, "left") or g.in_half_plane(v, "right")))


@given(encounters(), vel)
def test_penetration_is_the_distance_to_the_complement(e, v):
    g = cvo(e)
    pen = float(g.penetration(v))
    if not g.contains(v):
        assert pen == 0.0
        return
    # distance to each half-plane is n . v; moving by it along -n lands on the edge
    dists = []
    for side in SIDES:
        n = g.normal(side)
        w = v - (n @ v) * n
        assert g.in_half_plane(w, side, tol=1e-12)
        dists.append(np.hypot(*(v - w)))
    assert pen == pytest.approx(min(dists), rel=1e-9, abs=1e-12)


@given(encounters(overlap=False), vel)
def test_sides_are_role_invariant(e, v):
    g, s = cvo(e), cvo(e.swapped())
    for side in SIDES:
        assert np.allclose(g.normal(side), -s.normal(side), atol=1e-12)
        val, val_swapped = v @ g.normal(side), (-v) @ s.normal(side)
        assert val == pytest.approx(val_swapped, abs=1e-9)


def test_overlap_is_the_move_apart_half_plane():
    g = cvo(enc((1.5, 0.0)))
    assert g.overlap and g.alpha == pytest.approx(np.pi / 2)
    assert np.allclose(g.normal("left"), g.normal("right")) and np.allclose(g.normal("left"), g.axis)
    assert g.contains([0.1, 5.0]) and not g.contains([-0.1, 5.0])
    assert cvo(enc((2.0, 0.0))).overlap  # touching counts


def test_coincident_centres_do_not_crash():
    g = cvo(enc((0.0, 0.0)))
    assert g.overlap and g.phi == 0.0 and g.distance == 0.0


def test_reachable_sets():
    e = enc(v_max_a=0.5, v_max_b=2.0)
    assert reachable_velocity(e, "a").radius == 0.5 and reachable_velocity(e, "b").radius == 2.0
    assert relative_reachable_velocity(e).radius == 2.5
    disk = reachable_velocity(e, "a")
    assert disk.contains([0.3, 0.4]) and not disk.contains([0.3, 0.41])
    assert disk.excess([3.0, 4.0]) == pytest.approx(4.5)


@given(vel, st.floats(0.1, 3))
def test_project_disk(v, r):
    p = project_disk(v, r)
    assert np.hypot(*p) <= r * (1 + 1e-12)
    if np.hypot(*v) <= r:
        assert np.array_equal(p, v)
    else:
        assert np.allclose(p / np.hypot(*p), v / np.hypot(*v))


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


def test_choose_side_tie_break():
    assert choose_side({"left": 1.0, "right": 2.0}) == "left"
    assert choose_side({"left": 1.0, "right": 1.0 + 1e-9}) == "right"
    assert choose_side({"left": 1.0, "right": 1.0 + 1e-9}, tie_break="left") == "left"
    assert choose_side({"left": np.inf, "right": 3.0}) == "right"
    assert choose_side({"left": 5e6, "right": 5e6 + 1.0}, tie_tol=1e-6) == "right"
