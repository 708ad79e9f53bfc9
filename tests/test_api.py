"""The public entry points: solve(), available_backends() and the registry."""

import numpy as np
import pytest
from conftest import RUNS, run_id

import cca_opt
from cca_opt import BackendNotFound, Encounter, ProblemError
from cca_opt.pair import registry
from cca_opt.pair.encounter import paper_encounter
from cca_opt.pair.registry import AUTO_ORDER, BACKENDS, METHODS, Backend, options_of

PAPER = {"orthogonal": np.pi / 2, "face_to_face": np.pi, "aslant": 3 * np.pi / 4}


def test_available_backends_lists_everything_installed_by_the_test_extra():
    got = cca_opt.available_backends()
    assert set(got) == set(METHODS)
    assert got["fcca"] == ("clarabel", "cvxpy", "dual", "ipopt", "grid")
    assert got["dcca"] == ("clarabel", "cvxpy", "dual", "grid")
    assert got["scca"] == ("analytic",)


def test_auto_picks_the_first_installed_of_the_documented_order():
    e = paper_encounter(np.pi, distance=5.0)
    for method in METHODS:
        assert cca_opt.solve(e, method).backend == AUTO_ORDER[method][0]
    assert cca_opt.solve(e).method == "fcca"


@pytest.mark.parametrize("run", RUNS, ids=run_id)
@pytest.mark.parametrize("scenario", sorted(PAPER))
def test_every_method_solves_the_paper_encounters(run, scenario):
    method, backend, opts = run
    e = paper_encounter(PAPER[scenario], distance=5.0)
    sol = cca_opt.solve(e, method, backend, **opts)
    assert sol.method == method and sol.backend == backend
    assert sol.side in ("left", "right") and sol.status in cca_opt.pair.solution.STATUSES
    assert sol.is_feasible(e)
    best = cca_opt.solve(e, "fcca", "dual").cost  # the exact FCCA optimum: no method may beat it
    assert sol.cost >= best - 1e-7 * max(1.0, abs(best))
    if method == "fcca" and backend in ("clarabel", "cvxpy", "ipopt"):  # the exact (and the local) FCCA reach it
        assert sol.status == "optimal" and sol.cost == pytest.approx(best, abs=1e-6)
    if scenario == "face_to_face":  # symmetric: the keep-right tie-break
        assert sol.side == "right"
    assert sol.cost == pytest.approx(float(cca_opt.cost(e, sol.v_a, sol.v_b)))
    assert sol.solve_time > 0 and not sol.overlap


@pytest.mark.parametrize("run", RUNS, ids=run_id)
def test_far_apart_robots_keep_their_own_optima(run):
    method, backend, opts = run
    # 100 m apart, B crossing A's course far ahead: relative velocity well off the CVO
    e = Encounter([0, 0], [100, 0], [0.5, 0], [0, 0.5], 0.0, np.pi / 2)
    sol = cca_opt.solve(e, method, backend, **opts)
    assert sol.side is None and sol.extras["own_optimum"] is True
    assert sol.extras["certificate"]["gap"] == 0.0 and sol.status == "optimal"
    assert np.allclose(sol.v_a, [1.0, 0.0]) and np.allclose(sol.v_b, [0.0, 1.0])


@pytest.mark.parametrize("run", RUNS, ids=run_id)
def test_overlapping_robots_move_apart_and_report_it(run):
    method, backend, opts = run
    e = Encounter([0, 0], [1.5, 0.2], [1, 0], [-1, 0], 0.0, np.pi)
    sol = cca_opt.solve(e, method, backend, **opts)
    assert sol.overlap and sol.side == "apart" and sol.extras["overlap"] and sol.is_feasible(e)
    assert sol.relative_velocity @ cca_opt.cvo(e).axis <= -0.2 * (1 - 1e-9)


def test_not_an_encounter():
    with pytest.raises(ProblemError, match="Encounter"):
        cca_opt.solve({"p_a": [0, 0]})


def test_unknown_method_names_the_methods():
    e = paper_encounter(np.pi)
    with pytest.raises(BackendNotFound) as info:
        cca_opt.solve(e, method="xcca")
    assert all(m in str(info.value) for m in METHODS)
    assert isinstance(info.value, LookupError)


def test_unknown_backend_names_the_backends():
    e = paper_encounter(np.pi)
    with pytest.raises(BackendNotFound) as info:
        cca_opt.solve(e, "fcca", "gurobi")
    assert "grid" in str(info.value) and "clarabel" in str(info.value) and "auto" in str(info.value)


def test_backend_without_the_method():
    with pytest.raises(BackendNotFound, match="does not implement 'dcca'"):
        cca_opt.solve(paper_encounter(np.pi), "dcca", "ipopt")
    with pytest.raises(BackendNotFound, match="does not implement 'fcca'"):
        cca_opt.solve(paper_encounter(np.pi), "fcca", "analytic")


def test_missing_package_names_the_pip_extra(monkeypatch):
    absent = Backend(
        "clarabel",
        "cca_opt.pair.backends.clarabel_",
        ("no_such_package_xyz",),
        "clarabel",
        BACKENDS["clarabel"].methods,
    )
    monkeypatch.setitem(BACKENDS, "clarabel", absent)
    assert "clarabel" not in cca_opt.available_backends()["fcca"]
    assert cca_opt.solve(paper_encounter(np.pi, distance=5.0)).backend == "cvxpy"
    with pytest.raises(BackendNotFound) as info:
        cca_opt.solve(paper_encounter(np.pi), "fcca", "clarabel")
    assert "pip install 'cca_opt[clarabel]'" in str(info.value)


def test_unknown_option_lists_the_allowed():
    with pytest.raises(ProblemError) as info:
        cca_opt.solve(paper_encounter(np.pi), "fcca", "grid", resolutoin=8)
    msg = str(info.value)
    assert "resolutoin" in msg and "resolution" in msg and "tie_break" in msg


@pytest.mark.parametrize(
    "method,backend,opts,field",
    [
        ("fcca", "grid", {"resolution": 0}, "resolution"),
        ("fcca", "grid", {"resolution": 2.5}, "resolution"),
        ("fcca", "grid", {"resolution": 10**6}, "resolution"),
        ("dcca", "grid", {"resolution": 1025}, "resolution"),
        ("dcca", "grid", {"relative": "closest"}, "relative"),
        ("dcca", "clarabel", {"relative": None}, "relative"),
        ("fcca", "clarabel", {"tie_break": "up"}, "tie_break"),
        ("fcca", "clarabel", {"tol": -1.0}, "tol"),
        ("fcca", "clarabel", {"tie_tol": np.nan}, "tie_tol"),
        ("fcca", "clarabel", {"tie_tol": 1.0}, "tie_tol"),
        ("fcca", "dual", {"horizon": 0.0}, "horizon"),
        ("fcca", "dual", {"horizon": -np.inf}, "horizon"),
        ("fcca", "dual", {"horizon": "-inf"}, "horizon"),
        ("fcca", "dual", {"horizon": "soon"}, "horizon"),
        ("fcca", "dual", {"separation": 1.0}, "separation"),
        ("fcca", "dual", {"gap_tol": 0}, "gap_tol"),
        ("fcca", "clarabel", {"settings": "fast"}, "settings"),
        ("fcca", "cvxpy", {"prune": "yes"}, "prune"),
        ("fcca", "ipopt", {"starts": []}, "starts"),
        ("fcca", "ipopt", {"starts": "many"}, "starts"),
        ("fcca", "ipopt", {"warm_start": ([0, 0],)}, "warm_start"),
        ("fcca", "ipopt", {"warm_start": ([0, np.nan], [0, 0])}, "warm_start"),
    ],
)
def test_bad_option_values(method, backend, opts, field):
    with pytest.raises(ProblemError, match=field):
        cca_opt.solve(paper_encounter(np.pi, distance=5.0), method, backend, **opts)


def test_an_infinite_horizon_may_be_written_as_the_packages_json_writes_it():
    """``cca-opt solve`` writes an infinite horizon as the text ``inf`` (strict JSON has no infinity): read back."""
    e = paper_encounter(np.pi, distance=5.0)
    ref = cca_opt.solve(e, "fcca", "dual")
    for text in ("inf", "Infinity", " +inf "):
        assert cca_opt.solve(e, "fcca", "dual", horizon=text).cost == ref.cost


def test_every_registered_option_has_a_valid_default():
    for name, backend in BACKENDS.items():
        for method in backend.methods:
            checked = registry.check_options(method, name, {})
            assert set(checked) == set(options_of(method, name))


def test_tie_break_decides_a_symmetric_encounter():
    e = paper_encounter(np.pi, distance=5.0)
    for method, backend, opts in RUNS:
        right = cca_opt.solve(e, method, backend, **opts)
        left = cca_opt.solve(e, method, backend, tie_break="left", **opts)
        assert right.side == "right" and left.side == "left", (method, backend)
        # right: A (heading +x) veers to -y, passing B on its left
        assert right.v_a[1] < 0 < left.v_a[1]


def test_the_readme_example_runs_and_says_what_it_shows():
    import re
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    block = re.search(r"## Use\n\n```python\n(.*?)```", text, re.S).group(1)
    ns: dict = {}
    exec(compile(block, "README.md", "exec"), ns)
    sol, enc, swp, run = ns["sol"], ns["enc"], ns["swp"], ns["run"]
    assert sol.side == "right" and sol.status == "optimal"  # as the comments say
    # both turn right by the CVO's half-angle at full speed: J_i = 2 - 3 cos(asin(2 / 10)) each (hand-derived:
    # at full speed s = 1 < 1.5 cos(alpha), the cost s^2 - 3 s cos(alpha) + 1 along the edge is least)
    assert sol.cost == pytest.approx(2 * (2 - 3 * np.cos(np.arcsin(0.2))), abs=1e-9) and round(sol.cost, 2) == -1.88
    assert sol.extras["certificate"]["gap"] < 1e-9
    assert sol.residuals(enc) == {"speed_a": 0.0, "speed_b": 0.0, "cvo": 0.0, "max": 0.0}
    assert np.allclose(swp.v_a, sol.v_b) and np.allclose(swp.v_b, sol.v_a)
    assert str(cca_opt.available_backends()).replace(" ", "") in block.replace("#", "").replace(
        "\n", ""
    ).replace(" ", "")
    assert run.metrics["collided"] is False and f"{run.metrics['progress']:.2f}" == "0.95"
    safe = ns["safe"]
    assert safe.metrics["collided"] is False and f"{safe.metrics['progress']:.3f}" == "0.977"


def test_the_readme_fleet_example_runs_and_says_what_it_shows():
    import re
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    block = re.search(r"Fleets, jointly or each robot for itself:\n\n```python\n(.*?)```", text, re.S).group(1)
    ns: dict = {"np": np}
    exec(compile(block, "README.md", "exec"), ns)
    joint, best, d, cmd, run = ns["joint"], ns["best"], ns["d"], ns["cmd"], ns["run"]
    assert (joint.status, joint.extras["certificate"]["scope"]) == ("optimal", "assignment")
    assert (best.status, best.extras["certificate"]["scope"]) == ("optimal", "global")
    assert f"{best.cost:.4f}" == "3.0464" and best.cost <= joint.cost + 1e-9
    assert d.status == "optimal" and ("obstacle", 0) in d.pieces
    assert (cmd.status, cmd.pieces) == ("optimal", {"b": "right"}) and cmd.wheels is None
    v, omega = ns["w"]  # the differential-drive robot's wheel speeds, toward a goal straight ahead
    assert 0.4 < v <= 1.0 and omega == 0.0
    m = run.metrics
    assert (m["success_rate"], m["collisions"], f"{m['makespan_ratio']:.2f}") == (1.0, 0, "1.09")
