"""Agreement of every backend with the exact references, over seeded and generated encounters.

The exact FCCA optimum is that of ``fcca/clarabel``; ``cca_opt.reference`` solves the
same programs without a solver (dual bisection and closed-form projections), so
both are checked against each other and the rest against them.
"""

import numpy as np
import pytest
from conftest import RUNS, colliding_encounters, encounters, run_id, seeded_encounters
from hypothesis import given, settings

import cca_opt
from cca_opt import Encounter, reference

ENCS = seeded_encounters(200, seed=2004)
GAP_TOL = 1e-7  # slack of "never above/below" comparisons (solver accuracy, far below lattice gaps)


@pytest.fixture(scope="module")
def exact():
    return [cca_opt.solve(e, "fcca", "clarabel") for e in ENCS]


def test_clarabel_is_the_exact_fcca_optimum(exact):
    for e, sol in zip(ENCS, exact):
        ref = reference.solve(e, "fcca")
        assert sol.side == ref.side and sol.cost == pytest.approx(ref.cost, abs=1e-8)


@pytest.mark.parametrize("resolution", [8, 16, 32])
def test_clarabel_is_never_above_the_fcca_grid(exact, resolution):
    gaps = []
    for e, sol in zip(ENCS, exact):
        g = cca_opt.solve(e, "fcca", "grid", resolution=resolution)
        assert sol.cost <= g.cost + GAP_TOL
        gaps.append(g.cost - sol.cost)
    assert np.median(gaps) > 0  # the lattice really is coarser than the exact optimum


def test_fcca_grid_gap_shrinks_with_resolution(exact):
    med = [
        np.median(
            [cca_opt.solve(e, "fcca", "grid", resolution=a).cost - s.cost for e, s in zip(ENCS[:60], exact)]
        )
        for a in (4, 8, 16, 32)
    ]
    assert all(b < a for a, b in zip(med, med[1:])), med


def test_cvxpy_agrees_with_clarabel_on_fcca(exact):
    for e, sol in zip(ENCS, exact):
        c = cca_opt.solve(e, "fcca", "cvxpy")
        assert c.side == sol.side and c.cost == pytest.approx(sol.cost, abs=1e-6)


def test_ipopt_is_never_below_and_almost_always_equal(exact):
    equal = 0
    for e, sol in zip(ENCS, exact):
        ip = cca_opt.solve(e, "fcca", "ipopt")
        assert ip.cost >= sol.cost - GAP_TOL
        equal += ip.cost - sol.cost <= 1e-5
    assert equal >= 0.99 * len(ENCS), f"{equal}/{len(ENCS)}"


@pytest.mark.parametrize("relative", ["paper", "nearest"])
def test_dcca_clarabel_is_never_worse_than_the_grid_in_its_stage1_evaluation(relative):
    for e in ENCS:
        c = cca_opt.solve(e, "dcca", "clarabel", relative=relative)
        for a in (8, 16):
            g = cca_opt.solve(e, "dcca", "grid", resolution=a, relative=relative)
            best_c = min(v for v in c.extras["side_values"].values() if v is not None)
            assert best_c <= g.extras["stage1_value"] + 1e-7 * max(1, abs(best_c))


@pytest.mark.parametrize("relative", ["paper", "nearest"])
def test_dcca_grid_converges_to_clarabel(relative):
    encs = ENCS[:40]
    exact = [cca_opt.solve(e, "dcca", "clarabel", relative=relative) for e in encs]
    err = []
    for a in (4, 8, 16, 32, 64):
        d = [
            np.hypot(
                *(
                    cca_opt.solve(e, "dcca", "grid", resolution=a, relative=relative).relative_velocity
                    - x.relative_velocity
                )
            )
            for e, x in zip(encs, exact)
        ]
        err.append(np.median(d))
    assert all(b < a for a, b in zip(err, err[1:])), err
    assert err[-1] < 0.1


@pytest.mark.parametrize("backend", ["clarabel", "cvxpy"])
@pytest.mark.parametrize("relative", ["paper", "nearest"])
def test_dcca_matches_the_exact_reference(backend, relative):
    for e in ENCS:
        sol = cca_opt.solve(e, "dcca", backend, relative=relative)
        ref = reference.solve(e, "dcca", relative=relative)
        assert sol.side == ref.side
        assert sol.cost == pytest.approx(ref.cost, abs=1e-4 if relative == "paper" else 1e-6)


# --- every backend: feasibility and role symmetry on generated encounters -----------------


@pytest.mark.parametrize("run", RUNS, ids=run_id)
@settings(max_examples=40)
@given(e=encounters())
def test_every_answer_is_feasible(run, e):
    method, backend, opts = run
    sol = cca_opt.solve(e, method, backend, **opts)
    assert sol.is_feasible(e)  # solve() checked it already; this checks the check ran
    assert np.isfinite(sol.cost) and (sol.side is None) == (
        not cca_opt.cvo(e).contains(cca_opt.evaluation.nearest_target(e))
    )


SYMMETRIC = [r for r in RUNS if r[1] not in ("grid", "ipopt")] + [("fcca", "grid", {"resolution": 6})]


@pytest.mark.parametrize("run", SYMMETRIC, ids=run_id)
@settings(max_examples=30)
@given(e=colliding_encounters())
def test_swapped_gives_the_swapped_pair_and_the_same_side(run, e):
    method, backend, opts = run
    sol = cca_opt.solve(e, method, backend, **opts)
    swp = cca_opt.solve(e.swapped(), method, backend, **opts)
    assert swp.side == sol.side
    tol = 2e-4 if opts.get("relative", "paper") == "paper" and method == "dcca" else 1e-5
    assert np.allclose(swp.v_a, sol.v_b, atol=tol) and np.allclose(swp.v_b, sol.v_a, atol=tol)


def test_ipopt_swapped_gives_the_swapped_pair():
    agree = 0
    encs = ENCS[:100]
    for e in encs:
        sol, swp = cca_opt.solve(e, "fcca", "ipopt"), cca_opt.solve(e.swapped(), "fcca", "ipopt")
        agree += swp.side == sol.side and np.allclose(swp.v_a, sol.v_b, atol=1e-5)
    assert agree >= 0.98 * len(encs)


# --- degenerate encounters ------------------------------------------------------------------


def _on_edge():
    """Own optima whose relative velocity lies exactly on a CVO edge: A at rest heading
    along the edge, B standing still with w_v = 0."""
    d, alpha = 5.0, np.arcsin(2.0 / 5.0)
    e = Encounter([0, 0], [d, 0], [np.cos(alpha), np.sin(alpha)], [0, 0], alpha, 0.0, w_v=0.0)
    return e


def _desired_on_edge():
    """theta_rel exactly on the left edge: e(r_A) - e(r_B) = 2 cos(0.3) e(alpha)."""
    alpha = np.arcsin(2.0 / 5.0)
    e = Encounter([0, 0], [5, 0], [1, 0], [-1, 0], alpha + 0.3, alpha - 0.3 + np.pi)
    assert abs(cca_opt.evaluation.desired_relative_heading(e) - alpha) < 1e-15
    return e


DEGENERATE = {
    "overlapping": Encounter([0, 0], [1.2, 0.3], [1, 0], [-1, 0], 0.0, np.pi),
    "touching": Encounter([0, 0], [2.0, 0.0], [1, 0], [-1, 0], 0.0, np.pi),
    "zero_previous_velocity": Encounter([0, 0], [5, 0], [0, 0], [0, 0], 0.0, np.pi),
    "identical_directions": Encounter([0, 0], [4, 0.5], [1, 0], [0.2, 0], 0.0, 0.0),
    "same_desired_velocity": Encounter([0, 0], [3, 0], [1, 0], [0, 0], 0.0, 0.0),
    "far_apart_head_on": Encounter([0, 0], [1000, 0], [1, 0], [-1, 0], 0.0, np.pi),
    "relative_velocity_on_edge": _on_edge(),
    "desired_relative_velocity_on_edge": _desired_on_edge(),
    "tiny_w_e": Encounter([0, 0], [5, 0], [1, 0], [-1, 0], 0.0, np.pi, w_e=1e-4),
    "huge_w_e": Encounter([0, 0], [5, 0], [1, 0], [-1, 0.1], 0.0, np.pi, w_e=1e4),
    "zero_w_v": Encounter([0, 0], [5, 0], [1, 0], [-1, 0], 0.0, np.pi, w_v=0.0),
    "huge_w_v": Encounter([0, 0], [5, 0], [1, 0], [-1, 0], 0.0, np.pi, w_v=1e4),
    "unequal_robots": Encounter(
        [0, 0], [6, 1], [0.2, 0], [-2, 0], 0.0, np.pi, radius_a=0.2, radius_b=2.5, v_max_a=0.3, v_max_b=3.0
    ),
}


@pytest.mark.parametrize("name", sorted(DEGENERATE))
@pytest.mark.parametrize("run", RUNS, ids=run_id)
def test_degenerate_encounters(name, run):
    e = DEGENERATE[name]
    method, backend, opts = run
    sol = cca_opt.solve(e, method, backend, **opts)
    assert sol.is_feasible(e)
    if method in ("fcca", "dcca") and backend != "grid":
        ref = reference.solve(e, method, relative=opts.get("relative", "paper"))
        tol = 1e-4 if method == "dcca" and opts.get("relative", "paper") == "paper" else 1e-5
        assert sol.cost == pytest.approx(ref.cost, abs=tol * max(1.0, abs(ref.cost)))
        assert sol.side == ref.side


def test_relative_velocity_exactly_on_an_edge_predicts_no_collision():
    e = DEGENERATE["relative_velocity_on_edge"]
    a, b = cca_opt.evaluation.own_optima(e)
    assert cca_opt.cvo(e).penetration(a - b) == pytest.approx(0.0, abs=1e-15)
