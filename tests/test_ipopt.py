"""Backend ``ipopt``: the joint nonconvex NLP (formulations/fcca_nlp.md)."""

import numpy as np
import pytest
from conftest import seeded_encounters

import cca_opt
from cca_opt import ProblemError, SolverError, reference
from cca_opt.backends import ipopt_

ORTHOGONAL = cca_opt.paper_encounter(np.pi / 2, distance=5.0)


def test_nlp_is_built_once_per_option_set():
    first = ipopt_.solver()
    cca_opt.solve(ORTHOGONAL, "fcca", "ipopt")
    assert ipopt_.solver() is first and ipopt_.solver({}) is first
    other = ipopt_.solver({"max_iter": 50})
    assert other is not first and ipopt_.solver({"max_iter": 50}) is other


def test_default_starts_one_per_side():
    sol = cca_opt.solve(ORTHOGONAL, "fcca", "ipopt")
    assert [r["start"] for r in sol.extras["starts"]] == ["side:left", "side:right"]
    assert sol.extras["converged"] == 2
    assert sol.cost == pytest.approx(reference.solve(ORTHOGONAL).cost, abs=1e-6)


def test_warm_start_is_tried_first_and_custom_starts():
    ref = reference.solve(ORTHOGONAL)
    sol = cca_opt.solve(ORTHOGONAL, "fcca", "ipopt", warm_start=(ref.v_a, ref.v_b), starts="own")
    assert [r["start"] for r in sol.extras["starts"]] == ["warm_start", "own"]
    sol = cca_opt.solve(ORTHOGONAL, "fcca", "ipopt", starts=[([0, 0], [0, 0])])
    assert [r["start"] for r in sol.extras["starts"]] == ["start:0"]
    assert sol.is_feasible(ORTHOGONAL)


def test_smoothed_feasible_set_is_inside_the_exact_one():
    """Every IPOPT answer is exactly outside the CVO (no tolerance needed beyond IPOPT's own)."""
    for e in seeded_encounters(40, seed=13):
        sol = cca_opt.solve(e, "fcca", "ipopt")
        assert sol.residuals(e)["cvo"] <= 1e-8


def test_no_converged_start_is_a_solver_error_with_every_start():
    with pytest.raises(SolverError) as info:
        cca_opt.solve(ORTHOGONAL, "fcca", "ipopt", ipopt_options={"max_iter": 1})
    starts = info.value.extras["starts"]
    assert len(starts) == 2 and all(not s["converged"] for s in starts)
    assert "Maximum_Iterations_Exceeded" in str(info.value)


def test_ipopt_options_are_forwarded_and_checked():
    sol = cca_opt.solve(ORTHOGONAL, "fcca", "ipopt", ipopt_options={"max_iter": 100})
    assert sol.status == "optimal"
    with pytest.raises(ProblemError, match="nonsense"):
        cca_opt.solve(ORTHOGONAL, "fcca", "ipopt", ipopt_options={"nonsense": 1})
