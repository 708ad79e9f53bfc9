"""Backend ``cvxpy``: the readable reference formulation (DPP, compiled once)."""

import numpy as np
import pytest
from conftest import seeded_encounters

import cca_opt
from cca_opt import ProblemError, SolverError
from cca_opt.pair.backends import cvxpy_

ENCS = seeded_encounters(40, seed=12)
FACE = cca_opt.paper_encounter(np.pi, distance=5.0)


@pytest.mark.parametrize(
    "method,opts", [("fcca", {}), ("dcca", {"relative": "nearest"}), ("dcca", {"relative": "paper"}),
                    ("fcca", {"horizon": 2.0})]
)  # fmt: skip
def test_agrees_with_clarabel(method, opts):
    for e in ENCS:
        a = cca_opt.solve(e, method, "cvxpy", **opts)
        b = cca_opt.solve(e, method, "clarabel", **opts)
        assert a.side == b.side and a.status == b.status == "optimal"
        if opts.get("relative") == "paper":  # see test_clarabel: v* is known to ~sqrt(tol)
            assert a.extras["piece_values"][a.side] == pytest.approx(b.extras["piece_values"][b.side], abs=1e-6)
            assert a.cost == pytest.approx(b.cost, abs=1e-4)
        else:
            assert a.cost == pytest.approx(b.cost, abs=1e-6)
            assert np.allclose(a.v_a, b.v_a, atol=1e-5) and np.allclose(a.v_b, b.v_b, atol=1e-5)


def test_fcca_certificate_uses_cvxpys_multiplier():
    for e in ENCS[:10]:
        cert = cca_opt.solve(e, "fcca", "cvxpy").extras["certificate"]
        assert cert["bound_from"] == "solver multipliers" and 0 <= cert["gap"] <= cert["tolerance"]


def test_problems_are_dpp_and_compiled_once():
    cca_opt.solve(FACE, "fcca", "cvxpy")
    prob = cvxpy_.programs()._get("fcca")
    assert prob.problem.is_dcp(dpp=True)
    for e in ENCS[:3]:
        cca_opt.solve(e, "fcca", "cvxpy")
    assert cvxpy_.programs()._get("fcca") is prob


def test_failure_and_bad_settings():
    with pytest.raises(SolverError, match="user_limit") as info:
        cca_opt.solve(FACE, "fcca", "cvxpy", settings={"max_iter": 2})
    assert info.value.status == "failed" and info.value.extras["solver_status"] == "user_limit"
    with pytest.raises(ProblemError, match="bogus"):
        cca_opt.solve(FACE, "fcca", "cvxpy", settings={"bogus": 1})
