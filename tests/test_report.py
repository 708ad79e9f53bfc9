"""The validation report (cca-opt report) and its executor."""

import json

import numpy as np
import pytest

from cca_opt.studies import closed_loop, fleets, perception, render, report
from cca_opt.studies.executor import Executor
from cca_opt.studies.paper_figures import verdict
from cca_opt.studies.tasks import sim_task

#: Keys whose values are measured in seconds (or say when and where): everything else must repeat.
#: The tests of this file on one worker of pytest-xdist (``--dist loadgroup``): the tiny report is built once.
pytestmark = pytest.mark.xdist_group("report")

TIME_KEYS = {"median_time", "p90_time", "seconds", "elapsed_seconds", "date", "executor", "fit", "command",
             "decision_time_mean", "decision_time_median", "decision_time_p90", "decision_time_max",
             "decision_time_p99", "step_time_mean", "step_time_median", "seconds_per_step", "exponent",
             "scaling"}  # fmt: skip


def strip_times(obj, path=()):
    """The results without anything measured in seconds; ``fig8.backends`` holds seconds too."""
    if isinstance(obj, dict):
        return {k: strip_times(v, (*path, k)) for k, v in obj.items()
                if k not in TIME_KEYS and (*path, k) != ("fig8", "backends")}  # fmt: skip
    if isinstance(obj, list):
        return [strip_times(v, path) for v in obj]
    return obj


def test_strip_times_keeps_the_agreement_table():
    results = {"agreement": {"backends": {"fcca/clarabel": {"median_gap": 1e-9}}},
               "fig8": {"backends": {"fcca/clarabel": 0.01}, "fcca": {"seconds": [1.0], "resolutions": [2]}}}
    assert strip_times(results) == {"agreement": {"backends": {"fcca/clarabel": {"median_gap": 1e-9}}},
                                    "fig8": {"fcca": {"resolutions": [2]}}}  # fmt: skip


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    results = report.build(out, "tiny", workers=2, progress=False, command="test")
    return out, results


def test_report_end_to_end(built):
    out, results = built
    data = json.loads((out / "results.json").read_text())
    assert tuple(data) == render.RESULT_KEYS
    assert data["meta"]["config"]["closed_loop_seeds"] == 2 and data["meta"]["versions"]["cca_opt"]
    assert all(c["passed"] for c in data["agreement"]["checks"]), [
        c for c in data["agreement"]["checks"] if not c["passed"]
    ]
    assert set(data["fig8"]) >= {"fcca", "dcca", "backends", "paper"}
    assert data["fig7"]["check_runs"] == 3 and len(data["fig7"]["claims"]) == 7
    for c in data["fig7"]["claims"]:  # each verdict is what its interval says
        if c["kind"] == "std":
            assert c["verdict"] == verdict(c["ci95_check"]) and c["holds"] == (c["verdict"] == "agrees")
    b = data["fig8"]["fcca"]["fit"]["b"]
    assert f"| exponent b of the FCCA grid fit | 3.59 | {b:.2f} |" in (out / "report.md").read_text()
    acc = data["accuracy_time"]["results"]
    assert acc["fcca/dual"]["min_gap"] == 0.0 and acc["fcca/clarabel"]["optimal_rate"] == 1.0
    assert abs(acc["fcca/clarabel"]["min_gap"]) < 1e-8 and acc["fcca/grid-4"]["min_gap"] > 0
    md = (out / "report.md").read_text()
    for heading in (
        "## 1. Agreement",
        "## 2. The paper's figures",
        "## 3. Accuracy against time",
        "## 4. Closed loop under noise",
        "## 5. Fleets",
        "## 6. Perception",
        "| exponent b of the FCCA grid fit | 3.59 |",
    ):
        assert heading in md


def test_fleet_part_tables_what_its_runs_measured(built):
    """Each row is what ``simulate_fleet`` gives for its run, rerun here; each family's table aggregates its rows."""
    from cca_opt.sim.simulate_fleet import simulate_fleet

    out, results = built
    part = results["fleets"]
    md = (out / "report.md").read_text()
    cfg = results["meta"]["config"]["fleets"]
    assert {r["label"] for r in part["rows"]} == set(fleets.crowd.METHODS)
    assert {(r["family"], r["n"]) for r in part["rows"]} == {
        ("circle", 2), ("circle", 4), ("circle_jittered", 2), ("circle_jittered", 4), ("robotarium", 4)}
    assert set(part["pictures"]) == set(fleets.PICTURED) and cfg["picture"]["n"] == 4
    for r in [r for r in part["rows"] if r["label"] in ("fcca/dual", "orca/pyrvo") and r["n"] == 4]:
        m = simulate_fleet(r["scenario"], r["method"], r["backend"], seed=r["seed"], n=r["n"]).metrics
        for key in ("success_rate", "collisions", "deadlocked", "makespan_ratio", "path_length_ratio"):
            assert m[key] == r[key], (r["family"], r["label"], key)
        assert m["min_separation"] == pytest.approx(r["min_separation"], rel=1e-12)
    for r in part["rows"]:  # every family's rows, cell for cell, aggregated over its seeds
        same = [q for q in part["rows"] if (q["family"], q["n"], q["label"]) == (r["family"], r["n"], r["label"])]
        a = part["summary"][r["family"]][str(r["n"])][r["label"]]
        assert a["runs"] == len(same) and a["collisions"] == sum(q["collisions"] for q in same)
        assert a["min_separation"] == min(q["min_separation"] for q in same)
        cells = (f"| {r['n']} | {r['label']} | {len(same)} | {np.mean([q['success_rate'] for q in same]) * 100:.0f} % "
                 f"| {sum(q['deadlocked'] for q in same)} | {a['collisions']} | "
                 f"{max(q['max_penetration'] for q in same) * 100:.0f} % | {a['min_separation']:.3f} |")  # fmt: skip
        assert cells in md, cells
    cca = [r for r in part["rows"] if r["label"] == "fcca/dual" and r["family"] == "robotarium"]
    assert cca[0]["collisions"] == 0 and cca[0]["success_rate"] == 1.0
    for t in part["targets"]:
        assert f"[{'met' if t['met'] else 'NOT MET'}] {t['target']}:" in md


def test_perception_part_tables_what_its_runs_measured(built):
    out, results = built
    part = results["perception"]
    md = (out / "report.md").read_text()
    cfg = results["meta"]["config"]["perception"]
    assert set(part["results"]) == set(cfg["methods"])
    for per_e in part["results"].values():
        assert set(per_e) == {"none", "kalman"} and all(set(v) == set(perception.SAFETY) for v in per_e.values())
        for e, per_s in per_e.items():
            for s, per_sc in per_s.items():
                assert all(v["runs"] == cfg["seeds"] for v in per_sc.values())
                k = sum(v["contacts"] for v in per_sc.values())
                prog = " / ".join(f"{per_sc[sc]['progress']:.3f}" for sc in ("orthogonal", "face_to_face", "aslant"))
                assert f"| {e} | {s} | {k / (3 * cfg['seeds']) * 100:.1f} % |" in md and prog in md
    # two cells rerun here through the public simulators: ORCA's pair loop and the decision's fleet of two
    from cca_opt.sim import simulate
    from cca_opt.sim.simulate_fleet import simulate_fleet

    orca = [simulate("face_to_face", "orca", "pyrvo", seed=s, estimator="kalman", risk=0.01).metrics
            for s in range(cfg["seeds"])]  # fmt: skip
    cell = part["results"]["orca/pyrvo"]["kalman"]["risk 0.01"]["face_to_face"]
    assert cell["contacts"] == sum(m["collided"] for m in orca)
    assert cell["progress"] == pytest.approx(np.mean([m["progress"] for m in orca]), rel=1e-12)
    cca = [simulate_fleet("aslant", "fcca", seed=s, noise=0.05, kappa=1.0, risk=0.0).paper_metrics
           for s in range(cfg["seeds"])]  # fmt: skip
    cell = part["results"]["fcca/dual"]["none"]["margin 1"]["aslant"]
    assert cell["contacts"] == sum(m["collided"] for m in cca)
    assert cell["progress"] == pytest.approx(np.mean([m["progress"] for m in cca]), rel=1e-12)
    assert cell["impulse"] == pytest.approx(np.mean([m["impulse"] for m in cca]), rel=1e-12)
    runs = part["target_runs"]["fcca/dual"]["0.01"]
    assert all(v["runs"] == cfg["targets"]["seeds"] for v in runs.values())
    for t in part["targets"]:
        assert f"[{'met' if t['met'] else 'NOT MET'}] {t['target']}:" in md


def test_the_contact_bound_is_the_exact_one_sided_bound():
    assert perception.upper_bound(0, 3000) == pytest.approx(1 - 0.05 ** (1 / 3000))
    assert perception.upper_bound(0, 3000) < 0.001 < perception.upper_bound(0, 2900)
    assert perception.upper_bound(5, 5) == 1.0


def test_the_frontier_keeps_what_nothing_beats():
    pts = [("none", "a", 0.0, 0.90), ("none", "b", 0.1, 0.95), ("none", "c", 0.1, 0.93), ("kalman", "d", 0.0, 0.92)]
    assert [p[1] for p in perception.frontier(pts)] == ["d", "b"]


def test_every_figure_is_a_non_empty_png(built):
    out, results = built
    figs = results["meta"]["figures"]
    assert set(figs) == {"fig7", "fig8", "fig9", "pareto", "closed_loop", "trajectory", "fleets", "fleet_scaling",
                         "perception"}
    for name in figs.values():
        data = (out / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5_000
        assert f"]({name})" in (out / "report.md").read_text()


def test_same_seeds_same_numbers(built, tmp_path):
    """The report again, in one process: the same numbers, times aside. The crowd part is left out of the second
    build (the crowd runs are compared with the committed benchmark's, exactly, in
    tests/test_pages.py::test_the_committed_crowd_results_are_what_the_code_produces); the perception part is
    run again alone."""
    _, first = built
    again = report.build(tmp_path, config={**report.PRESETS["tiny"], "fleets": None, "perception": None}, workers=1,
                         progress=False, command="test")  # fmt: skip
    with Executor(workers=1, progress=False) as ex:
        again["perception"] = perception.run(report.PRESETS["tiny"]["perception"], ex, False)
    a, b = strip_times(first), strip_times(again)
    assert a["agreement"]["backends"] and a["agreement"]["backends"] == b["agreement"]["backends"]
    parts = [k for k in a if k not in ("meta", "fleets")]
    assert "perception" in parts and a["fleets"]["rows"]
    dump = lambda r: json.dumps({k: r[k] for k in parts}, sort_keys=True, default=str)  # noqa: E731 - NaN == NaN
    assert dump(a) == dump(b)


def test_closed_loop_on_a_dask_local_cluster_equals_the_local_run():
    distributed = pytest.importorskip("distributed")
    cfg = {**report.TINY, "closed_loop_seeds": 3}
    with Executor(workers=2) as ex:
        local = closed_loop.run(cfg, ex)
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        with Executor(scheduler=cluster.scheduler_address) as ex:
            assert ex.kind == "dask"
            remote = closed_loop.run(cfg, ex)
    assert strip_times(remote) == strip_times(local)


def test_executor_preserves_order_in_every_mode():
    tasks = [{"scenario": "aslant", "method": "scca", "backend": "analytic", "seed": s} for s in range(5)]
    with Executor(workers=1) as serial, Executor(workers=2) as procs:
        a = serial.map(sim_task, tasks)
        b = procs.map(sim_task, tasks)
    keys = [k for k in a[0] if not k.startswith("decision_time")]
    assert [[m[k] for k in keys] for m in a] == [[m[k] for k in keys] for m in b]
    assert len({m["min_distance"] for m in a}) > 1


def test_local_executor_without_distributed(monkeypatch):
    """Local processes need no Dask; asking for a scheduler without it names the extra."""
    import builtins

    from cca_opt import BackendNotFound

    real = builtins.__import__

    def no_distributed(name, *args, **kwargs):
        if name == "distributed" or name.startswith("distributed."):
            raise ImportError("no distributed")
        return real(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_distributed)
    with Executor(workers=2) as ex:
        assert ex.kind == "processes" and ex.map(abs, [-1, -2, 3]) == [1, 2, 3]
    with pytest.raises(BackendNotFound, match=r"pip install 'cca_opt\[dist\]'"):
        Executor(scheduler="tcp://127.0.0.1:8786")


def test_executor_rejects_bad_workers():
    from cca_opt import ProblemError

    with pytest.raises(ProblemError, match="workers"):
        Executor(workers=0)


def test_fit_power_recovers_a_known_exponent():
    from cca_opt.studies.paper_figures import fit_power

    x = np.arange(2, 40, 3.0)
    f = fit_power(x, 3e-6 * x**3.6 + 0.02)
    assert f["b"] == pytest.approx(3.6, abs=1e-3) and f["c"] == pytest.approx(0.02, rel=1e-3)


def test_std_ratio_and_its_interval_decide_only_with_enough_runs():
    from cca_opt.studies.paper_figures import std_ratio
    from cca_opt.studies.paper_figures import verdict as _verdict

    rng = np.random.default_rng(0)
    wide, narrow = rng.normal(0, 2.0, 200), [rng.normal(0, 1.0, 200), rng.normal(0, 0.5, 200)]
    r = std_ratio(wide, narrow)
    assert r["ratio"] == pytest.approx(np.std(wide) / np.std(narrow[0]))
    assert 1 < r["ci95"][0] < r["ratio"] < r["ci95"][1] and _verdict(r["ci95"]) == "agrees"
    assert _verdict(std_ratio(narrow[0], [wide])["ci95"]) == "differs"
    few = std_ratio(rng.normal(0, 1.2, 10), [rng.normal(0, 1.0, 10)])  # 20 % wider: 10 runs can't tell
    assert _verdict(few["ci95"]) == "undecided"
    assert std_ratio(wide, narrow) == r  # seeded bootstrap


def test_cli_validate_and_report_entry_points(tmp_path, capsys):
    from cca_opt.cli import build_parser

    args = build_parser().parse_args(["report", "--out", str(tmp_path), "--full", "--workers", "2"])
    assert args.preset == "full" and args.workers == 2
    args = build_parser().parse_args(["validate", "accuracy", "--out", str(tmp_path)])
    assert args.part == "accuracy" and args.preset == "quick"
    help_text = build_parser()._subparsers._group_actions[0].choices["report"].format_help()
    assert f"{report.FULL['closed_loop_seeds']} seeds" in help_text  # the help says what the code runs


def test_noise_free_sentence_comes_from_the_data():
    paper = ("orthogonal", "face_to_face", "aslant")
    part = {"a/x": {sc: {"contact": 2.0, "min_distance": 2.0 + 1e-9} for sc in paper},
            "b/y": {sc: {"contact": 2.0, "min_distance": 2.3} for sc in paper}}
    text = render._noise_free_sentence(part)
    assert "a/x pass within 1e-6 m of contact" in text and "b/y keeps at least 0.300 m" in text
