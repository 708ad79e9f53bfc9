"""Backend ``clarabel`` (formulations/fcca_exact.md, scaling.md, certificates.md, dcca_*.md)."""

import numpy as np
import pytest
from conftest import encounters, seeded_encounters
from hypothesis import given

import cca_opt
from cca_opt import ProblemError, SolverError
from cca_opt.pair import reference
from cca_opt.pair.backends import _pieces, clarabel_
from cca_opt.pair.geometry import SIDES, cvo
from cca_opt.pair.programs import piece_bound, quadratic_pair, relative_program

ENCS = seeded_encounters(60, seed=11)
ORTHOGONAL = cca_opt.paper_encounter(np.pi / 2, distance=5.0)


@pytest.mark.parametrize("relative", [None, "nearest"])
def test_matches_the_exact_reference(relative):
    method, opts = ("fcca", {}) if relative is None else ("dcca", {"relative": relative})
    for e in ENCS:
        sol = cca_opt.solve(e, method, "clarabel", **opts)
        ref = cca_opt.solve(e, method, "dual", **opts)
        assert sol.side == ref.side
        assert sol.cost == pytest.approx(ref.cost, abs=1e-8)
        assert np.allclose(sol.v_a, ref.v_a, atol=1e-5) and np.allclose(sol.v_b, ref.v_b, atol=1e-5)
        assert sol.status == "optimal" and not sol.extras["certificate"]["recovered"]


def test_fcca_answers_carry_a_certified_gap():
    for e in ENCS:
        cert = cca_opt.solve(e, "fcca", "clarabel").extras["certificate"]
        assert 0 <= cert["gap"] <= cert["tolerance"] and cert["bound_from"] == "solver multipliers"
        assert cert["lower_bound"] <= cca_opt.solve(e, "fcca", "dual").cost + 1e-12


def test_dcca_paper_matches_the_reference_to_the_socps_accuracy():
    """The paper stage-1 program is linear on a disk: an objective gap eps moves v* by
    about sqrt(eps) along the circle (formulations/dcca_stage1_paper.md)."""
    for e in ENCS:
        sol = cca_opt.solve(e, "dcca", "clarabel")
        ref = cca_opt.solve(e, "dcca", "dual")
        assert sol.side == ref.side
        assert np.allclose(sol.relative_velocity, ref.relative_velocity, atol=1e-4)
        assert sol.cost == pytest.approx(ref.cost, abs=1e-4)


def test_structures_are_built_once_and_updated():
    progs = clarabel_.programs()
    cca_opt.solve(ORTHOGONAL, "fcca", "clarabel")
    first = progs.fcca._solver
    for e in ENCS[:5]:
        cca_opt.solve(e, "fcca", "clarabel")
    assert clarabel_.programs() is progs and progs.fcca._solver is first


def test_solver_failure_is_a_solver_error_with_both_statuses():
    with pytest.raises(SolverError) as info:
        cca_opt.solve(ORTHOGONAL, "fcca", "clarabel", settings={"max_iter": 2})
    assert info.value.status == "failed" and info.value.extras["solver_status"] == "MaxIterations"
    assert "MaxIterations" in str(info.value)


LOOSE = {"max_iter": 3, **{f"reduced_tol_{k}": 1.0 for k in ("gap_abs", "gap_rel", "feas", "ktratio")}}


def test_a_poor_point_is_recovered_from_the_dual_and_says_so():
    """Three interior-point iterations with every reduced tolerance at 1: Clarabel calls its point
    AlmostSolved; the certificate finds the gap, and the exact dual's answer replaces it."""
    sol = cca_opt.solve(ORTHOGONAL, "fcca", "clarabel", settings=LOOSE)
    cert = sol.extras["certificate"]
    assert {c["solver_status"] for c in sol.extras["solver_calls"]} == {"AlmostSolved"}
    assert cert["recovered"] and cert["solver_gap"] > cert["tolerance"] and cert["gap"] <= cert["tolerance"]
    assert sol.status == "optimal" and sol.cost == pytest.approx(cca_opt.solve(ORTHOGONAL, "fcca", "dual").cost)
    # the next default solve rebuilds with the package's settings
    again = cca_opt.solve(ORTHOGONAL, "fcca", "clarabel")
    assert again.status == "optimal" and not again.extras["certificate"]["recovered"]


def test_dcca_poor_point_is_recovered_too():
    sol = cca_opt.solve(ORTHOGONAL, "dcca", "clarabel", relative="nearest", settings=LOOSE)
    cert = sol.extras["certificate"]
    assert cert["recovered"] and sol.status == "optimal"
    ref = cca_opt.solve(ORTHOGONAL, "dcca", "dual", relative="nearest")
    assert np.allclose(sol.v_a, ref.v_a) and np.allclose(sol.v_b, ref.v_b)


def test_unknown_setting_lists_the_allowed():
    with pytest.raises(ProblemError) as info:
        cca_opt.solve(ORTHOGONAL, "fcca", "clarabel", settings={"speed": "max"})
    assert "speed" in str(info.value) and "tol_gap_abs" in str(info.value)


def test_extras_report_each_call():
    sol = cca_opt.solve(ORTHOGONAL, "dcca", "clarabel", relative="nearest", prune=False)
    programs = [c["program"] for c in sol.extras["solver_calls"]]
    assert programs == ["left", "right", "stage2"] or programs == ["right", "left", "stage2"]
    assert all(c["iterations"] > 0 and c["time"] > 0 for c in sol.extras["solver_calls"])
    assert sol.extras["solver_time"] == pytest.approx(sum(c["time"] for c in sol.extras["solver_calls"]))


def test_paper_stage2_on_the_outer_circle_has_a_single_point():
    sol = cca_opt.solve(ORTHOGONAL, "dcca", "clarabel")
    assert sol.extras["solver_calls"][-1]["single_feasible_point"]
    assert np.hypot(*sol.relative_velocity) == pytest.approx(2.0)
    assert np.allclose(sol.v_a, -sol.v_b)


@given(encounters(overlap=False))
def test_piece_bound_is_below_each_pieces_exact_optimum(e):
    q, geo = quadratic_pair(e), cvo(e, horizon=3.0)
    exact = reference.fcca_pieces(q, geo)
    for p in geo.pieces:
        assert piece_bound(q, geo.normal(p), geo.offset(p)) <= exact[p][2] + 1e-12 * max(1, abs(exact[p][2]))


def test_piece_bound_is_exact_when_the_speed_limits_are_slack():
    e = cca_opt.Encounter([-5, 0], [5, 0], [0.2, 0], [-0.2, 0], 0.0, np.pi, w_v=0.1)  # centres well inside
    q, geo = quadratic_pair(e), cvo(e)
    sol = cca_opt.solve(e, "fcca", "clarabel", prune=False)
    s = sol.side
    assert sol.extras["piece_costs"][s] == pytest.approx(piece_bound(q, geo.normal(s), 0.0))


@given(encounters(overlap=False))
@pytest.mark.parametrize("kind", ["paper", "nearest"])
def test_relative_bound_is_below_each_pieces_exact_optimum(kind, e):
    geo = cvo(e)
    for s in SIDES:
        prog = relative_program(e, geo, s, kind)
        assert prog.bound() <= prog.value(reference.relative_side(prog)) + 1e-12


PRUNED_RUNS = [
    ("fcca", {}, "piece_costs"),
    ("dcca", {}, "piece_values"),
    ("dcca", {"relative": "nearest"}, "piece_values"),
    ("fcca", {"horizon": 3.0}, "piece_costs"),
]


@pytest.mark.parametrize("method,opts,key", PRUNED_RUNS)
@pytest.mark.parametrize("tie_tol", [1e-7, 0.05])
def test_pruning_changes_nothing_but_the_work(method, opts, key, tie_tol):
    pruned = decided = 0
    for e in ENCS:
        a = cca_opt.solve(e, method, "clarabel", tie_tol=tie_tol, **opts)
        b = cca_opt.solve(e, method, "clarabel", tie_tol=tie_tol, prune=False, **opts)
        assert a.side == b.side and np.array_equal(a.v_a, b.v_a) and np.array_equal(a.v_b, b.v_b)
        if a.side is None:
            continue
        decided += 1
        assert b.extras["pruned"] == [] and None not in b.extras[key].values()
        solved = [c["program"] for c in a.extras["solver_calls"]]
        for s in a.extras["pruned"]:
            assert a.extras[key][s] is None and s not in solved and s != a.side
            assert a.extras["piece_bounds"][s] <= b.extras[key][s] + 1e-9
        pruned += bool(a.extras["pruned"])
    assert decided > 20 and pruned > decided / 2  # the bound does rule out most further pieces


def test_a_tie_is_never_pruned():
    for tie_break in SIDES:
        sol = cca_opt.solve(cca_opt.paper_encounter(np.pi, distance=5.0), "fcca", "clarabel", tie_break=tie_break)
        assert sol.extras["pruned"] == [] and sol.side == tie_break


def test_cannot_win():
    assert _pieces.cannot_win(1.0 + 1e-6, 1.0, 1e-7)
    assert not _pieces.cannot_win(1.0 + 1e-8, 1.0, 1e-7)  # within the tie tolerance
    assert not _pieces.cannot_win(150.0, 100.0, 0.5)  # relative to max(1, |value|): a tie
    assert _pieces.cannot_win(-1.0, -1.5, 0.1) and not _pieces.cannot_win(-1.0, -1.05, 0.1)
