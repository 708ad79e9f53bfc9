import numpy as np
import pytest

from cca_opt import Encounter, ProblemError, Solution, SolverError
from cca_opt.pair.solution import FEASIBILITY_TOL, residuals

E = Encounter([0, 0], [5, 0], [1, 0], [-1, 0], 0.0, np.pi)


def sol(v_a, v_b):
    return Solution(np.array(v_a, float), np.array(v_b, float), 0.0, "right", "optimal", "fcca", "test")


def test_residuals_zero_for_feasible_pair():
    r = residuals(E, [0.5, -0.5], [-0.5, 0.5])
    assert r == {"speed_a": 0.0, "speed_b": 0.0, "cvo": 0.0, "max": 0.0}


def test_residuals_measure_each_violation():
    r = residuals(E, [1.2, 0.0], [0.0, 0.0])
    assert r["speed_a"] == pytest.approx(0.2) and r["speed_b"] == 0.0
    # V_A - V_B = (1.2, 0) straight at B: distance to the CVO's complement, over Vmax_A + Vmax_B
    assert r["cvo"] == pytest.approx(1.2 * np.sin(np.arcsin(0.4)) / 2)
    assert r["max"] == pytest.approx(max(0.2, r["cvo"]))


def test_verify_passes_feasible_and_raises_on_infeasible():
    s = sol([0.5, -0.5], [-0.5, 0.5])
    assert s.verify(E) is s and s.is_feasible(E)
    bad = sol([1.0, 0.0], [-1.0, 0.0])
    assert not bad.is_feasible(E)
    with pytest.raises(SolverError) as info:
        bad.verify(E)
    assert "infeasible" in str(info.value) and info.value.extras["residuals"]["cvo"] > 0


def test_tolerance_is_applied_relative_to_the_speeds():
    s = sol([1.0 + FEASIBILITY_TOL / 2, 0.0], [0.0, 1.0])
    assert s.is_feasible(E) and not s.is_feasible(E, tol=0.0)
    slow = Encounter([0, 0], [5, 0], [1e-6, 0], [-1e-6, 0], 0.0, np.pi, v_max_a=1e-6, v_max_b=1e-6)
    tiny = sol([1e-6 * (1 + 1e-3), 0.0], [0.0, 0.0])  # 1e-9 m/s over the limit: 1e-3 of it
    assert tiny.residuals(slow)["speed_a"] == pytest.approx(1e-3) and not tiny.is_feasible(slow)


def test_to_dict_is_plain():
    import json

    d = sol([0.5, -0.5], [-0.5, 0.5]).to_dict()
    assert json.loads(json.dumps(d))["v_a"] == [0.5, -0.5]


@pytest.mark.parametrize("bad", [[np.nan, 0.0], [np.inf, 0.0], [0.0, -np.inf]])
def test_non_finite_velocities_never_pass(bad):
    s = sol(bad, [0.0, 0.0])
    assert s.residuals(E)["max"] == np.inf and not s.is_feasible(E)
    with pytest.raises(SolverError):
        s.verify(E)
    from cca_opt.pair import batch

    B = batch.EncounterBatch.of([E])
    assert batch.residuals(B, batch.cvos(B), np.array([bad]), np.zeros((1, 2)))[0] == np.inf


def test_a_candidates_known_cost_is_read_only_while_its_velocities_are_those():
    """A backend hands back the cost it computed; a recovery that moves the velocities must not keep it."""
    from cca_opt.pair.candidate import Candidate
    from cca_opt.pair.evaluation import cost

    v_a, v_b = np.array([0.5, -0.5]), np.array([-0.5, 0.5])
    cand = Candidate(v_a, v_b, "right", known_cost=Candidate.known(v_a, v_b, float(cost(E, v_a, v_b))))
    assert cand.cost_of(E) == float(cost(E, v_a, v_b))
    cand.known_cost = Candidate.known(v_a, v_b, -1.0)  # a marker: read while the velocities are those
    assert cand.cost_of(E) == -1.0
    cand.v_a = np.array([0.3, 0.1])  # moved, as a recovery moves them
    assert cand.cost_of(E) == float(cost(E, cand.v_a, v_b))


def test_a_solutions_residuals_need_an_encounter():
    with pytest.raises(ProblemError, match="encounter must be a cca_opt.Encounter"):
        sol([0.5, -0.5], [-0.5, 0.5]).residuals(None)
