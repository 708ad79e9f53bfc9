"""The benchmark: its tables and its targets (no timing asserted: the numbers are reported, not judged)."""

import json

import numpy as np
import pytest

from cca_opt.studies import bench, bench_fleet


def test_bench_tables_and_targets(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(bench, "MEMORY", {"fcca/grid-16": ("fcca", 16), "dcca/grid-64": ("dcca", 64)})
    monkeypatch.setattr(bench, "SLOW", {"fcca/grid-24": ("fcca", "grid", {"resolution": 24})})
    monkeypatch.setattr(bench, "SCALING_SIZES", (16, 64, 128))
    monkeypatch.setattr(bench_fleet, "ESTIMATOR_RUN", {"n": 8, "seeds": 1, "duration": 3.0})
    res = bench.run(n_encounters=4, repeats=1, cold=False)  # the first calls with the installed cache only
    d = res["decisions"]
    assert set(d) >= set(bench.CONFIGS) | {"fcca/grid-24", "orca/pyrvo query"}
    ref = d[bench.REFERENCE]["median"]
    for r in d.values():  # every ratio is the two medians' quotient, measured in this run
        assert r["ratio_to_reference"] == pytest.approx(r["median"] / ref)
        assert r["ratio_to_orca"] == pytest.approx(r["median"] / d["orca/pyrvo query"]["median"])
    assert d["fcca/clarabel both pieces"]["pruned"] == 0.0 and 0.0 <= d["fcca/clarabel"]["pruned"] <= 1.0
    assert d["fcca/grid-32"]["pruned"] is None and d["scca/analytic"]["pruned"] is None
    assert abs(d["fcca/clarabel"]["median_gap"]) < 1e-8 and d["fcca/grid-16"]["median_gap"] > 1e-4  # to fcca/dual
    assert set(res["simulations"]) == set(bench.SIMS)
    assert res["memory"]["fcca/grid-16"]["peak_bytes"] > 0
    assert res["memory"]["process_peak_rss_bytes"]["fcca/grid-64"] > 0
    for label, r in res["profile"].items():  # every stage of solve() timed; no solver package in dual or analytic
        assert set(r["stages"]) == set(bench.STAGES) and all(t >= 0 for t in r["stages"].values())
        assert (r["stages"]["solver package"] == 0) == (label in ("fcca/dual", "scca/analytic"))
    sc = res["scaling"]
    assert [r["robots"] for r in sc["rows"]] == [16, 64, 128] and set(sc["exponents"]) == {"decide_many",
                                                                                         "pyrvo_do_step"}
    assert all(r["ratio"] == pytest.approx(r["decide_many"] / r["pyrvo_do_step"]) for r in sc["rows"])
    assert bench_fleet.plot_scaling(sc, tmp_path / "scaling.png") == "scaling.png"
    first = res["first_calls"]["installed"]  # a fresh process's first calls, apart from the steady state
    assert set(first) == set(bench.FIRST_CALLS) and all(t > 0 for t in first.values())
    assert first["its second call"] < first["first decide_many, 8 robots"]
    e = res["fleets"]["estimator"]  # the trackers' cost: two medians of the same runs' steps, and their quotient
    assert e["kalman"] > 0 and e["none"] > 0 and e["ratio"] == pytest.approx(e["kalman"] / e["none"])
    text = bench.format_tables(res)
    for fragment in ("/grid-32", "/ORCA", "Targets", "solve_many", "Where a decision's time goes", "stage by stage",
                     "Scaling: one crowd step against N", "First calls in a fresh process", "Kalman trackers / none"):
        assert fragment in text
    json.dumps(res)  # every number is serialisable


@pytest.mark.parametrize(
    "measured,limit,op,met,ratio",
    [(0.3, 0.4, "<=", True, None), (0.5, 0.4, "<=", False, 1.25), (150.0, 300.0, ">=", False, 0.5),
     (300.0, 300.0, ">=", True, None), (2.0, 2.0, "<", False, 1.0), (1e-2, 0.0, ">", True, None)],
)  # fmt: skip
def test_judge_meets_and_misses(measured, limit, op, met, ratio):
    t = bench.judge("a target", measured, "ms", limit, op)
    assert t["met"] is met and t["ratio_to_limit"] == ratio


def _made_up(t_pair, t_orca, gap_grid, fleet_ratio):
    """A bench result with every decision taking ``t_pair`` and one ORCA query ``t_orca``."""
    decisions = {k: {"median": t_pair, "median_gap": 0.0, "ratio_to_orca": t_pair / t_orca} for k in bench.CONFIGS}
    decisions["fcca/grid-32"] = {"median": 100 * t_pair, "median_gap": gap_grid, "ratio_to_orca": 100 * t_pair / t_orca}
    decisions["orca/pyrvo query"] = {"median": t_orca, "median_gap": None, "ratio_to_orca": 1.0}
    return {
        "decisions": decisions,
        "simulations": {"fcca/clarabel": {"median": 100 * t_pair, "ratio_to_orca": t_pair / t_orca}},
        "memory": {"process_peak_rss_bytes": {"fcca/grid-64": 1e8}},
        "batches": {"fcca/clarabel": {"speed_up": 1.5, "batch_per_second": 0.5 / t_pair},
                    "scca/analytic": {"speed_up": 10.0, "batch_per_second": 10.0 / t_pair}},
        "fleets": {"one_robot": {"ratio_to_orca": 5 * fleet_ratio}, "fleet_step": {"ratio_to_orca": fleet_ratio},
                   "joint_20": {"ratio": fleet_ratio / 3}},
    }  # fmt: skip


def test_targets_are_ratios_to_references_of_the_same_run():
    """Every speed target is a ratio to a reference measured in the same run: scaling every time by 3 (a slower
    machine) changes none of them; fast made-up numbers meet every target, slow ones miss each by its ratio."""
    fast = bench.targets(_made_up(5e-6, 4e-6, 1e-2, 1.0))
    assert all(t["met"] for t in fast), [t for t in fast if not t["met"]]
    slower = bench.targets(_made_up(15e-6, 12e-6, 1e-2, 1.0))  # the machine's speed cancels
    assert [(t["target"], t["met"]) for t in slower] == [(t["target"], t["met"]) for t in fast]
    assert np.allclose([t["measured"] for t in slower], [t["measured"] for t in fast])
    slow = {t["target"]: t for t in bench.targets(_made_up(1e-3, 4e-6, 0.0, 6.0))}
    miss = slow["fcca/clarabel / ORCA query <= 10"]
    assert not miss["met"] and miss["ratio_to_limit"] == pytest.approx(25.0)
    assert not slow["250-robot step / pyrvo do_step <= 3"]["met"]
    assert not slow["fcca/grid-32 median cost gap larger than fcca/clarabel's (both to fcca/dual)"]["met"]


def test_compare_flags_only_the_ratios_that_worsened():
    before = _made_up(5e-6, 4e-6, 1e-2, 1.0)
    after = _made_up(5e-6, 4e-6, 1e-2, 1.0)
    after["fleets"]["fleet_step"]["ratio_to_orca"] = 1.3  # 30 % worse
    after["fleets"]["joint_20"]["ratio"] = 1.1 / 3  # 10 % worse: within the allowance
    rows = {r["figure"]: r for r in bench.compare(after, before)}
    assert rows["250-robot step / pyrvo do_step"]["worse"] and not rows["solve_fleet N=20 / barrier QP"]["worse"]
    assert [r["figure"] for r in rows.values() if r["worse"]] == ["250-robot step / pyrvo do_step"]
    after["batches"]["fcca/clarabel"]["batch_per_second"] *= 0.5  # a batch twice as slow beside the same ORCA query
    assert {r["figure"] for r in bench.compare(after, before) if r["worse"]} == {
        "250-robot step / pyrvo do_step", "solve_many fcca/clarabel, per decision / ORCA query"}
    after["decisions"]["fcca/grid-32"]["median"] *= 0.5  # the grid's advantage halved: worse the other way
    assert {r["figure"] for r in bench.compare(after, before) if r["worse"]} >= {"fcca/grid-32 / fcca/clarabel"}
    assert "WORSE" in bench.format_compare(bench.compare(after, before))


def test_bench_cli_parser():
    from cca_opt.cli import build_parser

    args = build_parser().parse_args(["bench", "--encounters", "10", "--json", "b.json"])
    assert args.encounters == 10 and args.json == "b.json"
