"""Backend ``clarabel`` (formulations/fcca_exact.md, dcca_*.md)."""

import numpy as np
import pytest
from conftest import encounters, seeded_encounters
from hypothesis import given

import cca_opt
from cca_opt import ProblemError, SolverError, reference
from cca_opt.backends import _halfplanes, clarabel_
from cca_opt.evaluation import cost
from cca_opt.geometry import SIDES, cvo
from cca_opt.programs import half_plane_bound, quadratic_pair, relative_program

ENCS = seeded_encounters(60, seed=11)
ORTHOGONAL = cca_opt.paper_encounter(np.pi / 2, distance=5.0)


@pytest.mark.parametrize("relative", [None, "nearest"])
def test_matches_the_exact_reference(relative):
    method, opts = ("fcca", {}) if relative is None else ("dcca", {"relative": relative})
    for e in ENCS:
        sol = cca_opt.solve(e, method, "clarabel", **opts)
        ref = reference.solve(e, method, **opts)
        assert sol.side == ref.side
        assert sol.cost == pytest.approx(ref.cost, abs=1e-8)
        assert np.allclose(sol.v_a, ref.v_a, atol=1e-5) and np.allclose(sol.v_b, ref.v_b, atol=1e-5)
        assert sol.status == "optimal"


def test_dcca_paper_matches_the_reference_to_the_socps_accuracy():
    """The paper stage-1 program is linear on a disk: an objective gap eps moves v* by
    about sqrt(eps) along the circle (formulations/dcca_stage1_paper.md)."""
    for e in ENCS:
        sol = cca_opt.solve(e, "dcca", "clarabel")
        ref = reference.solve(e, "dcca")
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


def test_solver_failure_is_a_solver_error_with_the_status():
    with pytest.raises(SolverError) as info:
        cca_opt.solve(ORTHOGONAL, "fcca", "clarabel", settings={"max_iter": 2})
    assert info.value.status == "MaxIterations" and "MaxIterations" in str(info.value)


def test_reduced_accuracy_is_reported_as_inaccurate():
    loose = {"max_iter": 5, **{f"reduced_tol_{k}": 1.0 for k in ("gap_abs", "gap_rel", "feas", "ktratio")}}
    sol = cca_opt.solve(ORTHOGONAL, "fcca", "clarabel", settings=loose)
    assert sol.status == "inaccurate" and sol.is_feasible(ORTHOGONAL)
    assert sol.extras["sides"]["left"]["solver_status"] == "AlmostSolved"
    # the next default solve rebuilds with the package's settings
    assert cca_opt.solve(ORTHOGONAL, "fcca", "clarabel").status == "optimal"


def test_unknown_setting_lists_the_allowed():
    with pytest.raises(ProblemError) as info:
        cca_opt.solve(ORTHOGONAL, "fcca", "clarabel", settings={"speed": "max"})
    assert "speed" in str(info.value) and "tol_gap_abs" in str(info.value)


def test_extras_report_each_side():
    sol = cca_opt.solve(ORTHOGONAL, "dcca", "clarabel", relative="nearest")
    assert set(sol.extras["sides"]) == {"left", "right"}
    assert sol.extras["stage2"]["iterations"] > 0


def test_paper_stage2_on_the_outer_circle_has_a_single_point():
    sol = cca_opt.solve(ORTHOGONAL, "dcca", "clarabel")
    assert sol.extras["stage2"] == {"single_feasible_point": True}
    assert np.hypot(*sol.relative_velocity) == pytest.approx(2.0)
    assert np.allclose(sol.v_a, -sol.v_b)


@given(encounters())
def test_half_plane_bound_is_below_each_sides_exact_optimum(e):
    q, geo = quadratic_pair(e), cvo(e)
    const = float(cost(e, q.c_a, q.c_b))
    for s in SIDES:
        a, b = reference.fcca_side(q, geo.normal(s))
        assert const + half_plane_bound(q, geo.normal(s)) <= float(cost(e, a, b)) + 1e-12


def test_half_plane_bound_is_exact_when_the_speed_limits_are_slack():
    e = cca_opt.Encounter([-5, 0], [5, 0], [0.2, 0], [-0.2, 0], 0.0, np.pi, w_v=0.1)  # centres well inside
    q, geo = quadratic_pair(e), cvo(e)
    sol = cca_opt.solve(e, "fcca", "clarabel", prune=False)
    s = sol.side
    assert sol.extras["side_costs"][s] == pytest.approx(
        float(cost(e, q.c_a, q.c_b)) + half_plane_bound(q, geo.normal(s))
    )


@given(encounters())
@pytest.mark.parametrize("kind", ["paper", "nearest"])
def test_relative_bound_is_below_each_sides_exact_optimum(kind, e):
    geo = cvo(e)
    for s in SIDES:
        prog = relative_program(e, geo, s, kind)
        assert prog.bound() <= prog.value(reference.relative_side(prog)) + 1e-12


PRUNED_RUNS = [
    ("fcca", {}, "side_costs"),
    ("dcca", {}, "side_values"),
    ("dcca", {"relative": "nearest"}, "side_values"),
]


@pytest.mark.parametrize("method,opts,key", PRUNED_RUNS)
@pytest.mark.parametrize("tie_tol", [1e-7, 0.05])
def test_pruning_changes_nothing_but_the_work(method, opts, key, tie_tol):
    pruned = 0
    for e in ENCS:
        a = cca_opt.solve(e, method, "clarabel", tie_tol=tie_tol, **opts)
        b = cca_opt.solve(e, method, "clarabel", tie_tol=tie_tol, prune=False, **opts)
        assert a.side == b.side and np.array_equal(a.v_a, b.v_a) and np.array_equal(a.v_b, b.v_b)
        assert b.extras["pruned"] == [] and None not in b.extras[key].values()
        for s in a.extras["pruned"]:
            assert a.extras[key][s] is None and s not in a.extras["sides"] and s != a.side
            assert a.extras["side_bounds"][s] <= b.extras[key][s] + 1e-9
        pruned += bool(a.extras["pruned"])
    assert pruned > len(ENCS) / 2  # the bound does rule out most second sides


def test_a_tie_is_never_pruned():
    for tie_break in SIDES:
        sol = cca_opt.solve(
            cca_opt.paper_encounter(np.pi, distance=5.0), "fcca", "clarabel", tie_break=tie_break
        )
        assert sol.extras["pruned"] == [] and sol.side == tie_break


def test_cannot_win():
    assert _halfplanes.cannot_win(1.0 + 1e-6, 1.0, 1e-7)
    assert not _halfplanes.cannot_win(1.0 + 1e-8, 1.0, 1e-7)  # within the tie tolerance
    assert not _halfplanes.cannot_win(150.0, 100.0, 0.5)  # relative to max(1, |value|): a tie
    assert not _halfplanes.cannot_win(1e9, 0.0, 1.0)  # tie_tol >= 1: every pair may tie
    assert _halfplanes.cannot_win(-1.0, -1.5, 0.1) and not _halfplanes.cannot_win(-1.0, -1.05, 0.1)
