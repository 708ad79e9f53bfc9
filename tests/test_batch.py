"""Batch solving (cca_opt.solve_many) and the array forms of the model (cca_opt.pair.batch)."""

import numpy as np
import pytest
from conftest import RUNS, encounters, run_id, seeded_encounters
from hypothesis import given, settings
from hypothesis import strategies as st

import cca_opt
from cca_opt import ProblemError, SolverError
from cca_opt.pair import batch
from cca_opt.pair.evaluation import cost, desired_relative_heading, own_optima
from cca_opt.pair.geometry import cvo
from cca_opt.pair.solution import residuals

MIXED = seeded_encounters(30, seed=5) + seeded_encounters(10, seed=6, collision=False)


@settings(max_examples=30)
@given(st.lists(encounters(), min_size=1, max_size=6))
def test_the_model_runs_on_a_batch_unchanged(encs):
    """Geometry and evaluation, written once, give the same numbers on a batch as one by one."""
    E = batch.EncounterBatch.of(encs)
    geo = batch.cvos(E)
    a, b = own_optima(E)
    theta = desired_relative_heading(E)
    rng = np.random.default_rng(0)
    va, vb = rng.normal(size=(len(encs), 2)), rng.normal(size=(len(encs), 2))
    for k, e in enumerate(encs):
        g = cvo(e)
        assert np.array_equal(E.p_b[k], e.p_b) and E.w_e[k] == e.w_e and E.v_max_b[k] == e.v_max_b
        assert geo.alpha[k] == g.alpha and bool(geo.overlap[k]) == g.overlap
        for piece in g.pieces:
            assert np.array_equal(geo.normals[piece][k], g.normal(piece))
        oa, ob = own_optima(e)
        assert np.allclose(a[k], oa, atol=1e-12) and np.allclose(b[k], ob, atol=1e-12)
        th = desired_relative_heading(e)
        assert np.isnan(theta[k]) == np.isnan(th) and (np.isnan(th) or theta[k] == pytest.approx(th, abs=1e-12))
        assert cost(E, va, vb)[k] == pytest.approx(float(cost(e, va[k], vb[k])), abs=1e-9)
        want = residuals(e, va[k], vb[k])["max"]
        assert batch.residuals(E, geo, va, vb)[k] == pytest.approx(want, abs=1e-12)


@pytest.mark.parametrize("run", RUNS, ids=run_id)
def test_solve_many_equals_solve_one_by_one(run):
    method, backend, opts = run
    encs = MIXED[:12] if backend in ("ipopt", "cvxpy") else MIXED
    many = cca_opt.solve_many(encs, method, backend, **opts)
    assert len(many) == len(encs)
    for e, m in zip(encs, many):
        s = cca_opt.solve(e, method, backend, **opts)
        assert m.side == s.side and m.status == s.status and m.overlap == s.overlap
        assert np.allclose(m.v_a, s.v_a, atol=1e-12) and np.allclose(m.v_b, s.v_b, atol=1e-12)
        assert m.cost == pytest.approx(s.cost, abs=1e-12)
        assert m.method == method and m.backend == backend and m.is_feasible(e)
        assert m.extras.get("own_optimum") == s.extras.get("own_optimum")
        assert (m.extras.get("certificate") is None) == (s.extras.get("certificate") is None)


def test_solve_many_grid_groups_and_row_chunks(monkeypatch):
    """Several encounters per group, and one encounter split into row blocks, give the same answers."""
    from cca_opt.pair.backends import grid

    encs = seeded_encounters(9, seed=8)
    whole = cca_opt.solve_many(encs, "fcca", "grid", resolution=5)
    monkeypatch.setattr(grid, "CHUNK_PAIRS", 60)  # 26 x 26 pairs per encounter: row blocks of 2
    split = cca_opt.solve_many(encs, "fcca", "grid", resolution=5)
    for a, b in zip(whole, split):
        assert np.array_equal(a.v_a, b.v_a) and np.array_equal(a.v_b, b.v_b) and a.side == b.side


def test_solve_many_edge_cases():
    assert cca_opt.solve_many([], "scca", "analytic") == []
    with pytest.raises(ProblemError, match=r"encounters\[1\]"):
        cca_opt.solve_many([MIXED[0], "not an encounter"], "scca")
    for one in (MIXED[0], 3):
        with pytest.raises(ProblemError, match="encounters must be an iterable"):
            cca_opt.solve_many(one, "scca")
    with pytest.raises(ProblemError, match="resolution"):
        cca_opt.solve_many(MIXED, "fcca", "grid", resolution=-1)
    sols = cca_opt.solve_many(iter(MIXED[:3]), "fcca", "clarabel")
    assert len(sols) == 3 and all(s.solve_time > 0 for s in sols)


def test_both_entry_points_check_every_answer(monkeypatch):
    """A backend that returns a point outside the speed disk fails the check in solve and solve_many."""
    from cca_opt.pair.backends import analytic

    real = analytic.solve

    def too_fast(method, encounter, geometry, options):
        found = real(method, encounter, geometry, options)
        found.v_a = found.v_a * (1 + 1e-3)
        return found

    monkeypatch.setattr(analytic, "solve", too_fast)
    monkeypatch.delattr(analytic, "solve_batch")
    encs = seeded_encounters(5, seed=9)
    with pytest.raises(SolverError, match="infeasible") as one:
        cca_opt.solve(encs[0], "scca", "analytic")
    assert one.value.status == "infeasible" and one.value.extras["residuals"]["speed_a"] > 1e-4
    with pytest.raises(SolverError, match=r"encounters\[0\]") as many:
        cca_opt.solve_many(encs, "scca", "analytic")
    assert many.value.status == "infeasible" and many.value.extras["residual"] > 1e-4
    assert cca_opt.solve(encs[0], "scca", "analytic", tol=1e-2).is_feasible(encs[0], tol=1e-2)
