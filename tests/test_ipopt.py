"""Backend ``ipopt``: the joint nonconvex NLP (formulations/fcca_nlp.md)."""

import numpy as np
import pytest
from conftest import seeded_encounters

import cca_opt
from cca_opt import ProblemError, SolverError
from cca_opt.pair.backends import ipopt_

ORTHOGONAL = cca_opt.paper_encounter(np.pi / 2, distance=5.0)
EXACT = cca_opt.solve(ORTHOGONAL, "fcca", "dual")


def test_nlp_is_built_once_per_option_set():
    first = ipopt_.solver()
    cca_opt.solve(ORTHOGONAL, "fcca", "ipopt")
    assert ipopt_.solver() is first and ipopt_.solver({}) is first
    other = ipopt_.solver({"max_iter": 50})
    assert other is not first and ipopt_.solver({"max_iter": 50}) is other
    assert ipopt_.solver({}, front=True) is not first


def test_default_starts_one_per_piece():
    sol = cca_opt.solve(ORTHOGONAL, "fcca", "ipopt")
    assert [r["start"] for r in sol.extras["starts"]] == ["piece:left", "piece:right"]
    assert sol.extras["converged"] == 2 and sol.status == "optimal"
    assert sol.cost == pytest.approx(EXACT.cost, abs=1e-8)
    front = cca_opt.solve(ORTHOGONAL, "fcca", "ipopt", horizon=4.0)
    assert [r["start"] for r in front.extras["starts"]] == ["piece:left", "piece:right", "piece:front"]
    assert front.cost == pytest.approx(cca_opt.solve(ORTHOGONAL, "fcca", "dual", horizon=4.0).cost, abs=1e-7)


def test_warm_start_is_tried_first_and_custom_starts():
    sol = cca_opt.solve(ORTHOGONAL, "fcca", "ipopt", warm_start=(EXACT.v_a, EXACT.v_b), starts="own")
    assert [r["start"] for r in sol.extras["starts"]] == ["warm_start", "own"]
    sol = cca_opt.solve(ORTHOGONAL, "fcca", "ipopt", starts=[([0, 0], [0, 0])])
    assert [r["start"] for r in sol.extras["starts"]] == ["start:0"]
    assert sol.is_feasible(ORTHOGONAL)


def test_smoothed_feasible_set_is_inside_the_exact_one():
    """Every IPOPT answer is exactly outside the CVO (no tolerance needed beyond IPOPT's own)."""
    for e in seeded_encounters(40, seed=13):
        for tau in (np.inf, 3.0):
            sol = cca_opt.solve(e, "fcca", "ipopt", horizon=tau)
            assert sol.residuals(e)["cvo"] <= 1e-9


def test_a_local_optimum_is_labelled_inaccurate_with_its_gap():
    """Started only on the losing leg, IPOPT converges to that leg's optimum: a local optimum."""
    for e in seeded_encounters(20, seed=14):
        best = cca_opt.solve(e, "fcca", "dual")
        costs = best.extras["piece_costs"]
        if abs(costs["left"] - costs["right"]) > 0.1:
            break
    losing = "left" if best.side == "right" else "right"
    start = [s for s in ipopt_.piece_starts(e, cca_opt.cvo(e)) if s[0] == f"piece:{losing}"][0]
    sol = cca_opt.solve(e, "fcca", "ipopt", starts=[start[1:]])
    cert = sol.extras["certificate"]
    assert sol.side == losing and sol.status == "inaccurate" and cert["gap"] > cert["tolerance"]
    assert not cert["recovered"] and sol.cost > best.cost


def test_converged_but_infeasible_start_is_not_an_answer():
    """A start that IPOPT calls converged but fails the check (tol far below IPOPT's accuracy)
    is recorded as not converged; with none left, a SolverError names every start."""
    with pytest.raises(SolverError) as info:
        cca_opt.solve(ORTHOGONAL, "fcca", "ipopt", tol=1e-300, ipopt_options={"bound_relax_factor": 0.1})
    starts = info.value.extras["starts"]
    assert info.value.status == "failed" and all("infeasible" in s and not s["converged"] for s in starts)


def test_no_converged_start_is_a_solver_error_with_every_start():
    with pytest.raises(SolverError) as info:
        cca_opt.solve(ORTHOGONAL, "fcca", "ipopt", ipopt_options={"max_iter": 1})
    starts = info.value.extras["starts"]
    assert len(starts) == 2 and all(not s["converged"] for s in starts)
    assert "Maximum_Iterations_Exceeded" in str(info.value)


def test_ipopt_options_are_forwarded_and_checked():
    sol = cca_opt.solve(ORTHOGONAL, "fcca", "ipopt", ipopt_options={"max_iter": 100})
    assert sol.status == "optimal"
    with pytest.raises(ProblemError, match="nonsense") as info:
        cca_opt.solve(ORTHOGONAL, "fcca", "ipopt", ipopt_options={"nonsense": 1})
    # the cause on the message's one line (the command line prints one): CasADi's last line, not its source's place
    assert "No such IPOPT option: nonsense" in str(info.value).splitlines()[0]
