"""Batch solving (cca_opt.solve_many) and the array forms of the model (cca_opt.batch)."""

import numpy as np
import pytest
from conftest import RUNS, encounters, run_id, seeded_encounters
from hypothesis import given, settings
from hypothesis import strategies as st

import cca_opt
from cca_opt import ProblemError, SolverError, batch
from cca_opt.evaluation import cost, desired_relative_heading, own_optima
from cca_opt.geometry import choose_side, cvo
from cca_opt.solution import residuals

MIXED = seeded_encounters(30, seed=5) + seeded_encounters(10, seed=6, collision=False)


@settings(max_examples=30)
@given(st.lists(encounters(), min_size=1, max_size=6))
def test_array_forms_match_the_scalar_model(encs):
    E = batch.EncounterBatch.of(encs)
    geo = batch.cvos(E)
    a, b = batch.own_optima(E)
    theta, defined = batch.desired_relative_heading(E)
    rng = np.random.default_rng(0)
    va, vb = rng.normal(size=(len(encs), 2)), rng.normal(size=(len(encs), 2))
    for k, e in enumerate(encs):
        g = cvo(e)
        assert np.array_equal(E.p_b[k], e.p_b) and E.w_e[k] == e.w_e and E.v_max_b[k] == e.v_max_b
        assert geo.alpha[k] == pytest.approx(g.alpha, abs=1e-12) and bool(geo.overlap[k]) == g.overlap
        for side in ("left", "right"):
            assert np.allclose(geo.normals[side][k], g.normal(side), atol=1e-12)
        oa, ob = own_optima(e)
        assert np.allclose(a[k], oa, atol=1e-12) and np.allclose(b[k], ob, atol=1e-12)
        th = desired_relative_heading(e)
        assert bool(defined[k]) == (th is not None)
        if th is not None:
            assert theta[k] == pytest.approx(th, abs=1e-12)
        assert batch.cost(E, va, vb)[k] == pytest.approx(float(cost(e, va[k], vb[k])), abs=1e-9)
        want = residuals(e, va[k], vb[k])["max"]
        assert batch.residuals(E, geo, va, vb)[k] == pytest.approx(want, abs=1e-12)


@given(
    st.lists(st.sampled_from([0.0, 1.0, 1.0 + 1e-9, -2.0, 5e6, np.inf]), min_size=2, max_size=2),
    st.sampled_from(["left", "right"]),
)
def test_choose_sides_matches_choose_side(vals, tie_break):
    left, right = vals
    want = choose_side({"left": left, "right": right}, tie_break)
    assert batch.choose_sides([left], [right], tie_break, 1e-7)[0] == want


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
        assert (m.extras == {"own_optimum": True}) == (s.extras == {"own_optimum": True})


def test_solve_many_grid_groups_and_row_chunks(monkeypatch):
    """Several encounters per group, and one encounter split into row blocks, give the same answers."""
    from cca_opt.backends import grid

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


def test_solve_many_checks_every_answer():
    """A tolerance below the solver's accuracy fails the check in both entry points."""
    encs = seeded_encounters(20, seed=9)
    with pytest.raises(SolverError) as one:
        for e in encs:
            cca_opt.solve(e, "fcca", "clarabel", tol=1e-15)
    with pytest.raises(SolverError, match=r"encounters\[\d+\]") as many:
        cca_opt.solve_many(encs, "fcca", "clarabel", tol=1e-15)
    assert "infeasible" in str(one.value) and many.value.extras["residual"] > 1e-15
