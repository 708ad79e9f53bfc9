"""Agreement of every backend with the exact references, over seeded and generated encounters.

The exact FCCA optimum is that of ``fcca/dual`` (the one-multiplier dual, no solver;
``tests/test_dual.py`` checks it against an independent bisection and against
enumeration); ``fcca/clarabel`` and ``fcca/cvxpy`` solve the same programs with a solver,
so all are checked against each other and the rest against them.
"""

import numpy as np
import pytest
from conftest import RUNS, colliding_encounters, encounters, extreme_encounters, run_id, seeded_encounters
from hypothesis import given, settings
from hypothesis import strategies as st

import cca_opt
from cca_opt import Encounter, ProblemError
from cca_opt.tolerances import SAFE_TOL

ENCS = seeded_encounters(200, seed=2004)
GAP_TOL = 1e-7  # slack of "never above/below" comparisons (solver accuracy, far below lattice gaps)


def ref(e, method="fcca", **opts):
    return cca_opt.solve(e, method, "dual", **opts)


@pytest.fixture(scope="module")
def exact():
    return [cca_opt.solve(e, "fcca", "clarabel") for e in ENCS]


def test_clarabel_is_the_exact_fcca_optimum(exact):
    for e, sol in zip(ENCS, exact):
        r = ref(e)
        assert sol.side == r.side and sol.cost == pytest.approx(r.cost, abs=1e-8)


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
            best_c = min(v for v in c.extras["piece_values"].values() if v is not None)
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
        r = ref(e, "dcca", relative=relative)
        assert sol.side == r.side
        assert sol.cost == pytest.approx(r.cost, abs=1e-4 if relative == "paper" else 1e-6)


# --- every backend: feasibility and role symmetry on generated encounters -----------------


@pytest.mark.parametrize("run", RUNS, ids=run_id)
@settings(max_examples=40)
@given(e=encounters())
def test_every_answer_is_feasible(run, e):
    """Checked here from the model's own definitions, not through the package's residuals."""
    method, backend, opts = run
    sol = cca_opt.solve(e, method, backend, **opts)
    tol = 1e-6
    assert np.hypot(*sol.v_a) <= e.v_max_a * (1 + tol) and np.hypot(*sol.v_b) <= e.v_max_b * (1 + tol)
    p = e.p_b - e.p_a
    d, rr, v = np.hypot(*p), e.combined_radius, sol.v_a - sol.v_b
    if d > rr:  # outside the open cone v . e(phi) > |v| cos(alpha)
        cos_alpha = np.sqrt(1 - (rr / d) ** 2)
        assert v @ (p / d) <= np.hypot(*v) * cos_alpha + tol * (e.v_max_a + e.v_max_b)
    else:  # overlap: they separate at 0.1 (Vmax_A + Vmax_B) at least
        assert v @ (p / max(d, 1e-300)) <= -0.1 * (e.v_max_a + e.v_max_b) * (1 - tol) or d == 0
    # no side: the own optima lie in a piece, within SAFE_TOL of the speed scale (cca_opt.tolerances)
    safe = cca_opt.cvo(e).holds(cca_opt.pair.evaluation.nearest_target(e), SAFE_TOL * (e.v_max_a + e.v_max_b))
    assert np.isfinite(sol.cost) and (sol.side is None) == safe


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
    assert abs(cca_opt.pair.evaluation.desired_relative_heading(e) - alpha) < 1e-15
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
    "huge_w_e": Encounter([0, 0], [5, 0], [1, 0], [-0.99, 0.1], 0.0, np.pi, w_e=1e4),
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
        rel = {"relative": opts["relative"]} if "relative" in opts else {}
        r = ref(e, method, **(rel if method == "dcca" else {}))
        tol = 1e-4 if method == "dcca" and opts.get("relative", "paper") == "paper" else 1e-5
        assert sol.cost == pytest.approx(r.cost, abs=tol * max(1.0, abs(r.cost)))
        assert sol.side == r.side


def test_relative_velocity_exactly_on_an_edge_predicts_no_collision():
    e = DEGENERATE["relative_velocity_on_edge"]
    a, b = cca_opt.pair.evaluation.own_optima(e)
    assert cca_opt.cvo(e).penetration(a - b) == pytest.approx(0.0, abs=1e-15)


# --- overlap, previous speeds, ties: one documented behaviour each ---------------------------


@pytest.mark.parametrize("run", RUNS, ids=run_id)
def test_overlapping_robots_take_the_cheapest_separating_pair_whatever_the_method(run):
    """On overlap every method returns the FCCA optimum over the piece 'apart',
    e(phi) . (V_A - V_B) <= -0.1 (Vmax_A + Vmax_B): the robots separate, and say so."""
    method, backend, opts = run
    e = DEGENERATE["overlapping"]
    sol = cca_opt.solve(e, method, backend, **opts)
    exact = cca_opt.solve(e, "fcca", "dual")
    assert sol.overlap and sol.side == "apart" and sol.extras["overlap"] is True
    assert np.allclose(sol.v_a, exact.v_a) and np.allclose(sol.v_b, exact.v_b)
    axis = (e.p_b - e.p_a) / e.distance
    assert sol.relative_velocity @ axis == pytest.approx(-0.2)  # they move apart, head on they back off
    assert sol.v_a @ axis < 0 < sol.v_b @ axis


def test_overlap_separation_is_an_option():
    e = DEGENERATE["overlapping"]
    fast = cca_opt.solve(e, "fcca", "clarabel", separation=0.5)
    axis = (e.p_b - e.p_a) / e.distance
    assert fast.relative_velocity @ axis == pytest.approx(-1.0) and fast.separation == 0.5
    assert fast.is_feasible(e) and cca_opt.solve(e, "fcca", "clarabel").is_feasible(e.replace(), tol=1e-9) is True


def test_a_previous_velocity_above_the_speed_limit_is_rejected():
    with pytest.raises(ProblemError, match="v_b has speed 1.5"):
        Encounter([0, 0], [5, 0], [1, 0], [-1.5, 0], 0.0, np.pi)
    Encounter([0, 0], [5, 0], [1, 0], [-1.0 - 1e-7, 0], 0.0, np.pi)  # within the check's tolerance


@pytest.mark.parametrize("tie_tol", [1.0, 5.0, -0.1])
def test_a_tie_tolerance_of_one_or_more_is_rejected(tie_tol):
    with pytest.raises(ProblemError, match=r"tie_tol must be a number in \[0, 1\)"):
        cca_opt.solve(DEGENERATE["touching"], "fcca", "clarabel", tie_tol=tie_tol)


# --- the edges of scale: certified or honestly labelled ---------------------------------------

#: The encounters of the bug report: B nearly static (Vmax_B = 1e-6 .. 1e-4).
NEAR_STATIC = [Encounter([-5, 0.2], [0, 0], [1, 0], [0, 0], 0, 0, v_max_b=vb) for vb in (1e-6, 1e-5, 1e-4, 1e-9)]
EXACT_BACKENDS = ("clarabel", "cvxpy", "dual")


@pytest.mark.parametrize("e", NEAR_STATIC, ids=lambda e: f"vmax_b={e.v_max_b:g}")
@pytest.mark.parametrize("backend", [*EXACT_BACKENDS, "ipopt"])
def test_near_static_robot_gets_the_certified_optimum(e, backend):
    sol = cca_opt.solve(e, "fcca", backend)
    # as B's speed limit vanishes, A alone turns to the CVO's nearer edge at full speed, J_A = 2 - 3 cos(edge), and B
    # takes its own optimum, half its speed limit forward, J_B = -1/4 (formulations/model.md §3)
    p = e.p_b - e.p_a
    edge = np.arctan2(p[1], p[0]) + np.arcsin(e.combined_radius / np.hypot(*p))
    assert sol.cost == pytest.approx(2 - 3 * np.cos(edge) - 0.25, abs=10 * e.v_max_b + 1e-9)
    assert sol.cost == pytest.approx(ref(e).cost, abs=1e-6)
    cert = sol.extras["certificate"]
    assert sol.status == "optimal" and 0 <= cert["gap"] <= cert["tolerance"]
    assert not cert["recovered"]  # the scaled programs are solved well, not rescued by the dual


def _agree_or_flagged(e, method, backend, **opts):
    sol = cca_opt.solve(e, method, backend, **opts)
    r = ref(e, method, **opts)
    assert sol.is_feasible(e)
    if sol.status == "optimal":
        scale = max(1.0, abs(r.cost))
        assert sol.cost == pytest.approx(r.cost, abs=2e-6 * scale), (sol.extras.get("certificate"), r.cost)
        if method == "fcca":
            cert = sol.extras["certificate"]
            assert cert["lower_bound"] <= r.cost + 1e-9 * scale and cert["gap"] <= cert["tolerance"]
    return sol


@pytest.mark.parametrize("backend", [*EXACT_BACKENDS, "ipopt"])
@settings(max_examples=80)
@given(e=extreme_encounters())
def test_extreme_scales_fcca(backend, e):
    """Speed ratios 1e-6..1e6, radii and weights 1e-3..1e3, contact within 1e-6: every exact
    answer labelled optimal equals the dual's optimum; the exact backends never return another."""
    sol = _agree_or_flagged(e, "fcca", backend)
    if backend in EXACT_BACKENDS:
        assert sol.status == "optimal"


@pytest.mark.parametrize("backend", EXACT_BACKENDS)
@settings(max_examples=40)
@given(e=extreme_encounters())
def test_extreme_scales_dcca_nearest(backend, e):
    assert _agree_or_flagged(e, "dcca", backend, relative="nearest").status == "optimal"


@pytest.mark.parametrize("backend", ["clarabel", "cvxpy"])
@settings(max_examples=40)
@given(e=extreme_encounters(), tau=st.sampled_from([0.1, 1.0, 10.0]))
def test_extreme_scales_with_a_horizon(backend, e, tau):
    sol = _agree_or_flagged(e, "fcca", backend, horizon=tau)
    assert sol.status == "optimal"
