"""The closed-form SCCA (backend ``analytic``, formulations/scca.md)."""

import numpy as np
import pytest
from conftest import colliding_encounters, encounters
from hypothesis import given

import cca_opt
from cca_opt.pair.backends.analytic import candidates
from cca_opt.pair.geometry import SIDES, cross, cvo, heading, wrap


@given(encounters())
def test_scca_keeps_full_speed_and_grazes_a_cvo_edge(e):
    sol = cca_opt.solve(e, "scca", "analytic")
    assert sol.is_feasible(e)
    if sol.side is None or sol.overlap:  # overlap: the separating program of every method
        return
    assert np.hypot(*sol.v_a) == pytest.approx(e.v_max_a, rel=1e-12)
    assert np.hypot(*sol.v_b) == pytest.approx(e.v_max_b, rel=1e-12)
    v, u = sol.relative_velocity, cvo(e).edge(sol.side)
    scale = e.v_max_a + e.v_max_b
    assert abs(cross(u, v)) <= 1e-9 * scale and v @ u >= -1e-9 * scale  # on the edge's ray


@given(colliding_encounters())
def test_scca_turns_both_robots_by_the_same_angle(e):
    """The paper's condition r_A - angle(V_A) = r_B - angle(V_B)."""
    sol = cca_opt.solve(e, "scca", "analytic")
    turn_a = wrap(e.r_a - heading(sol.v_a))
    turn_b = wrap(e.r_b - heading(sol.v_b))
    assert wrap(turn_a - turn_b) == pytest.approx(0.0, abs=1e-9)
    assert turn_a == pytest.approx(sol.extras["delta"], abs=1e-9) or abs(abs(turn_a) - np.pi) < 1e-9


@given(colliding_encounters())
def test_scca_takes_the_cheaper_candidate(e):
    sol = cca_opt.solve(e, "scca", "analytic")
    costs = {s: float(cca_opt.cost(e, c[0], c[1])) for s, c in candidates(e, cvo(e)).items()}
    assert set(costs) == set(SIDES)
    assert sol.cost <= min(costs.values()) + 1e-7 * max(1, abs(sol.cost))


@given(encounters(overlap=False))
def test_scca_swapped_gives_the_swapped_pair(e):
    sol = cca_opt.solve(e, "scca", "analytic")
    swp = cca_opt.solve(e.swapped(), "scca", "analytic")
    assert swp.side == sol.side
    assert np.allclose(swp.v_a, sol.v_b, atol=1e-9) and np.allclose(swp.v_b, sol.v_a, atol=1e-9)


def test_face_to_face_hand_derived(face_to_face):
    """Symmetric head-on at d = 10: both turn right by alpha = asin(0.2)."""
    alpha = np.arcsin(0.2)
    sol = cca_opt.solve(face_to_face, "scca", "analytic")
    assert sol.side == "right"
    assert np.allclose(sol.v_a, [np.cos(alpha), -np.sin(alpha)])
    assert np.allclose(sol.v_b, [-np.cos(alpha), np.sin(alpha)])
    assert sol.cost == pytest.approx(2 * (2 - 3 * np.cos(alpha)))


def test_same_desired_velocity_keeps_it():
    """theta_rel undefined: V_A - V_B = 0 for every delta; delta = 0 is taken."""
    e = cca_opt.Encounter([0, 0], [3, 0], [1, 0], [0, 0], 0.0, 0.0)  # A catches up with B
    sol = cca_opt.solve(e, "scca", "analytic")
    assert sol.side == "right" and sol.extras["delta"] == 0.0
    assert np.allclose(sol.v_a, [1, 0]) and np.allclose(sol.v_b, [1, 0])
