"""The benchmark: its tables and its targets (no timing asserted: the numbers are reported, not judged)."""

import json

import pytest

from cca_opt.studies import bench


def test_bench_tables_and_targets(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(bench, "MEMORY", {"fcca/grid-16": ("fcca", 16), "dcca/grid-64": ("dcca", 64)})
    monkeypatch.setattr(bench, "SLOW", {"fcca/grid-24": ("fcca", "grid", {"resolution": 24})})
    res = bench.run(n_encounters=4, repeats=1)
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
    text = bench.format_tables(res)
    for fragment in ("/grid-32", "/ORCA", "Targets", "solve_many", "Where a decision's time goes"):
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


def test_targets_on_made_up_measurements():
    """Fast made-up numbers meet every target; slow ones miss them, each by the ratio it is off."""

    def made_up(t_clarabel, t_grid, gap_grid):
        decisions = {k: {"median": t_clarabel, "median_gap": 0.0} for k in bench.CONFIGS}
        decisions["fcca/grid-32"] = {"median": t_grid, "median_gap": gap_grid}
        return {
            "decisions": decisions,
            "simulations": {"fcca/clarabel": {"median": 100 * t_clarabel}},
            "memory": {"process_peak_rss_bytes": {"fcca/grid-64": 1e8}},
            "batches": {"fcca/clarabel": {"batch_per_second": 1 / t_clarabel},
                        "scca/analytic": {"batch_per_second": 1 / t_clarabel}},
        }  # fmt: skip

    fast = bench.targets(made_up(5e-6, 0.01, 1e-2))
    assert all(t["met"] for t in fast), [t for t in fast if not t["met"]]
    slow = {t["target"]: t for t in bench.targets(made_up(1e-3, 0.01, 0.0))}
    miss = slow["fcca/clarabel median per decision <= 0.4 ms"]
    assert not miss["met"] and miss["ratio_to_limit"] == pytest.approx(2.5)
    assert not slow["fcca/grid-32 median cost gap larger than fcca/clarabel's (both to fcca/dual)"]["met"]


def test_bench_cli_parser():
    from cca_opt.cli import build_parser

    args = build_parser().parse_args(["bench", "--encounters", "10", "--json", "b.json"])
    assert args.encounters == 10 and args.json == "b.json"
