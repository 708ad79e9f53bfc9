"""The paper's reference lattice searches (backend ``grid``, formulations/grid_references.md)."""

import numpy as np
import pytest
from conftest import colliding_encounters, encounters
from hypothesis import given
from hypothesis import strategies as st

import cca_opt
from cca_opt.pair.backends import grid
from cca_opt.pair.geometry import cvo
from cca_opt.pair.lattice import polar_lattice
from cca_opt.pair.sampling import random_encounter
from cca_opt.tolerances import TIE_TOL


@pytest.mark.parametrize("a", [1, 2, 5, 8])
def test_lattice_size_and_radii(a):
    lat = polar_lattice(a, 2.0)
    assert lat.shape == (a * a + 1, 2) and np.array_equal(lat[0], [0, 0])
    assert np.isclose(np.hypot(*lat.T).max(), 2.0)


@pytest.mark.parametrize("a", [1, 3, 4, 7])
def test_lattices_are_exactly_nested(a):
    coarse = {tuple(p) for p in polar_lattice(a, 1.3)}
    fine = {tuple(p) for p in polar_lattice(2 * a, 1.3)}
    assert coarse <= fine


def test_face_to_face_hand_derived():
    """At resolution 4 the lattice headings are multiples of 90 deg: the best admissible
    pair swerves both robots by 90 deg to the right, or slows one of them."""
    e = cca_opt.paper_encounter(np.pi, distance=5.0)
    sol = cca_opt.solve(e, "fcca", "grid", resolution=4)
    brute = min(
        (float(cca_opt.cost(e, va, vb)), tuple(va), tuple(vb))
        for va in polar_lattice(4, 1.0)
        for vb in polar_lattice(4, 1.0)
        if not cvo(e).contains(va - vb)
    )
    assert sol.cost == pytest.approx(brute[0])
    assert sol.extras["pairs_evaluated"] == 17 * 17


@given(colliding_encounters(), st.sampled_from([2, 3, 4, 6, 8]))
def test_fcca_grid_brute_force(e, a):
    """The chunked vectorised search equals a plain loop over every pair."""
    lat_a, lat_b = polar_lattice(a, e.v_max_a), polar_lattice(a, e.v_max_b)
    g = cvo(e)
    best = min(float(cca_opt.cost(e, va, vb)) for va in lat_a for vb in lat_b if not g.contains(va - vb))
    sol = cca_opt.solve(e, "fcca", "grid", resolution=a)
    assert sol.cost <= best + TIE_TOL * max(1, abs(best))
    assert sol.cost >= best - 1e-12


@given(encounters(), st.sampled_from([2, 3, 4, 5, 8]))
def test_fcca_grid_cost_never_increases_when_the_resolution_doubles(e, a):
    coarse = cca_opt.solve(e, "fcca", "grid", resolution=a)
    fine = cca_opt.solve(e, "fcca", "grid", resolution=2 * a)
    assert fine.cost <= coarse.cost + TIE_TOL * max(1.0, abs(coarse.cost))


@given(encounters(), st.sampled_from([3, 4, 8]))
def test_fcca_grid_is_never_below_the_exact_optimum(e, a):
    sol = cca_opt.solve(e, "fcca", "grid", resolution=a)
    assert sol.cost >= cca_opt.solve(e, "fcca", "dual").cost - 1e-9
    cert = sol.extras["certificate"]
    assert cert["gap"] >= -1e-9  # the lattice optimum; its gap is reported
    assert sol.status == ("optimal" if cert["gap"] <= cert["tolerance"] else "feasible")  # optimal only if certified


def test_a_coarse_grid_is_feasible_not_optimal_and_scca_is_never_certified():
    enc = cca_opt.Encounter(p_a=[-5, 0], p_b=[5, 0], v_a=[1, 0], v_b=[-1, 0], r_a=0.0, r_b=np.pi)
    sol = cca_opt.solve(enc, "fcca", "grid", resolution=1)
    assert sol.extras["certificate"]["gap"] > sol.extras["certificate"]["tolerance"] and sol.status == "feasible"
    assert cca_opt.solve(enc, "scca").status == "feasible" and "certificate" not in cca_opt.solve(enc, "scca").extras
    assert cca_opt.solve(enc, "dcca", "grid", resolution=8).status == "feasible"
    assert cca_opt.solve(enc, "fcca", "dual").status == "optimal"


@given(encounters(overlap=False), st.sampled_from([3, 4, 8]))
def test_fcca_grid_swapped_gives_the_swapped_pair(e, a):
    sol = cca_opt.solve(e, "fcca", "grid", resolution=a)
    swp = cca_opt.solve(e.swapped(), "fcca", "grid", resolution=a)
    assert swp.side == sol.side
    assert np.allclose(swp.v_a, sol.v_b, atol=1e-12) and np.allclose(swp.v_b, sol.v_a, atol=1e-12)


def test_pairs_at_the_apex_are_admissible_in_both_robots_searches():
    """A's ring 1 and B's ring 3 share the point (-0.25, 0.433) (1.5 * 1/3 = 0.5 * 3/3), so
    V_A = V_B is a lattice pair up to an ulp; found by the explore profile, where the two
    robots' rounding put it on different sides and they chose different pairs."""
    e = cca_opt.Encounter([0, 0], [2.99743904, -0.96843132], [0, 0], [0, 0], 0.0, 2.0,
                          radius_b=2.0, v_max_a=1.5, v_max_b=0.5, w_v=2.0)  # fmt: skip
    sol = cca_opt.solve(e, "fcca", "grid", resolution=3)
    swp = cca_opt.solve(e.swapped(), "fcca", "grid", resolution=3)
    assert np.allclose(sol.v_a, [-0.25, np.sqrt(3) / 4]) and np.allclose(sol.v_a, sol.v_b)
    assert swp.side == sol.side and np.array_equal(swp.v_a, sol.v_b) and np.array_equal(swp.v_b, sol.v_a)
    assert sol.extras["piece_costs"]["left"] == sol.extras["piece_costs"]["right"]  # the apex is in both


def test_chunking_does_not_change_the_answer(monkeypatch):
    rng = np.random.default_rng(3)
    encs = [random_encounter(rng) for _ in range(10)]
    whole = [cca_opt.solve(e, "fcca", "grid", resolution=6) for e in encs]
    monkeypatch.setattr(grid, "CHUNK_PAIRS", 50)  # a few rows per chunk
    for e, w in zip(encs, whole):
        s = cca_opt.solve(e, "fcca", "grid", resolution=6)
        assert s.cost == w.cost and np.array_equal(s.v_a, w.v_a) and s.side == w.side


@given(colliding_encounters(), st.sampled_from([2, 4, 6, 8]), st.sampled_from(["paper", "nearest"]))
def test_dcca_grid_stage1_is_role_invariant_for_even_resolutions(e, a, relative):
    """The lattice of RV_AB is symmetric under v -> -v when a is even, so both robots
    find the same v* and side. Stage 2 searches the solving robot's own lattice, so
    the two robots' pairs realise the same v* but may differ (formulations/grid_references.md)."""
    sol = cca_opt.solve(e, "dcca", "grid", resolution=a, relative=relative)
    swp = cca_opt.solve(e.swapped(), "dcca", "grid", resolution=a, relative=relative)
    assert swp.side == sol.side
    assert np.allclose(
        swp.extras["relative_velocity"], -np.array(sol.extras["relative_velocity"]), atol=1e-12
    )
    assert np.allclose(swp.relative_velocity, -sol.relative_velocity, atol=1e-12)


@given(colliding_encounters(), st.sampled_from([1, 2, 3, 5, 8]), st.sampled_from(["paper", "nearest"]))
def test_dcca_grid_stage2_always_finds_a_lattice_point_for_the_first_v_star(e, a, relative):
    """The point of RV_A's lattice at v*'s own (m, n) is within Vmax_B of v*."""
    sol = cca_opt.solve(e, "dcca", "grid", resolution=a, relative=relative)
    assert sol.extras["stage1_candidates_tried"] == 1


@given(colliding_encounters(), st.sampled_from([2, 4, 8]), st.sampled_from(["paper", "nearest"]))
def test_dcca_grid_stage1_is_the_best_admissible_lattice_point(e, a, relative):
    sol = cca_opt.solve(e, "dcca", "grid", resolution=a, relative=relative)
    lat = polar_lattice(a, e.v_max_a + e.v_max_b)
    ok = ~cvo(e).contains(lat)
    vals = cca_opt.pair.evaluation.relative_evaluation(e, lat[ok], relative)
    assert sol.extras["stage1_value"] <= vals.min() + TIE_TOL * max(1, abs(vals.min()))
    assert np.allclose(sol.relative_velocity, sol.extras["relative_velocity"])
