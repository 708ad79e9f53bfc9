import numpy as np
import pytest
from conftest import encounters
from hypothesis import given
from hypothesis import strategies as st

from cca_opt import Encounter, ProblemError, cost
from cca_opt.pair.evaluation import (
    centre,
    curvature,
    desired_relative_heading,
    energy,
    navigation,
    own_optima,
    own_optimum,
    relative_evaluation,
    robot_cost,
)
from cca_opt.pair.lattice import polar_lattice

vel = st.tuples(st.floats(-3, 3), st.floats(-3, 3)).map(np.array)


def test_navigation_and_energy_values():
    assert navigation([1.0, 0.0], 0.0, 2.0) == pytest.approx(-0.5)
    assert navigation([0.0, 1.0], 0.0, 1.0) == pytest.approx(0.0)
    assert navigation([1.0, 1.0], np.pi / 4, 1.0) == pytest.approx(-np.sqrt(2))
    assert energy([1.0, 0.0], [0.0, 0.0], 2.0) == pytest.approx(0.25)


def test_paper_sign_convention():
    """Minimising J = -E: going faster along r and changing velocity less are better."""
    e = Encounter([0, 0], [9, 9], [1, 0], [0, 1], 0.0, np.pi / 2)
    assert robot_cost(e, "a", [1.0, 0.0]) < robot_cost(e, "a", [0.5, 0.0]) < robot_cost(e, "a", [0.0, 0.5])


@given(encounters(), vel, vel)
def test_completed_square(e, v, w):
    for robot in ("a", "b"):
        k, c = curvature(e, robot), centre(e, robot)
        lhs = robot_cost(e, robot, v) - robot_cost(e, robot, w)
        rhs = k * (np.sum((v - c) ** 2) - np.sum((w - c) ** 2))
        assert lhs == pytest.approx(rhs, rel=1e-9, abs=1e-9)


@given(encounters())
def test_own_optimum_minimises_over_the_disk(e):
    for robot, vmax in (("a", e.v_max_a), ("b", e.v_max_b)):
        best = own_optimum(e, robot)
        assert np.hypot(*best) <= vmax * (1 + 1e-12)
        lat = polar_lattice(12, vmax)
        assert robot_cost(e, robot, best) <= robot_cost(e, robot, lat).min() + 1e-12


def test_cost_is_vectorised_and_separable():
    e = Encounter([0, 0], [5, 0], [1, 0], [-1, 0], 0.0, np.pi)
    va = np.random.default_rng(0).normal(size=(7, 2))
    vb = np.random.default_rng(1).normal(size=(7, 2))
    c = cost(e, va, vb)
    assert c.shape == (7,)
    assert np.allclose(c, robot_cost(e, "a", va) + robot_cost(e, "b", vb))


def test_own_optima_of_steady_motion_are_the_previous_velocities():
    e = Encounter([0, 0], [5, 0], [1, 0], [0, -1], 0.0, -np.pi / 2)
    a, b = own_optima(e)
    assert np.allclose(a, [1, 0]) and np.allclose(b, [0, -1])


def test_relative_evaluations():
    e = Encounter([0, 0], [5, 0], [1, 0], [-1, 0], 0.0, np.pi)
    assert desired_relative_heading(e) == pytest.approx(0.0)
    v = np.array([[2.0, 0.0], [0.0, 2.0], [1.0, 0.0]])
    assert np.allclose(relative_evaluation(e, v, "paper"), [-2.0, -2.0 + 1.0, -1.0])
    # nearest: target c*_A - c*_B = (2, 0), Vbar = 1
    assert np.allclose(relative_evaluation(e, v, "nearest"), [0.0, 8.0, 1.0])
    with pytest.raises(ProblemError, match="relative"):
        relative_evaluation(e, v, "fastest")


@given(encounters(), vel)
def test_relative_evaluations_are_role_invariant(e, v):
    for kind in ("paper", "nearest"):
        here, there = relative_evaluation(e, v, kind), relative_evaluation(e.swapped(), -v, kind)
        assert here == pytest.approx(there, abs=1e-9)
