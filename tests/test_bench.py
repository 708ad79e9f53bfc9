"""The benchmark runs end to end and reports every figure with its ratio (no timing asserted)."""

import json

from cca_opt.validation import bench


def test_bench_tables_and_targets(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(bench, "MEMORY", {"fcca/grid-16": ("fcca", 16), "dcca/grid-64": ("dcca", 64)})
    monkeypatch.setattr(bench, "SLOW", {"fcca/grid-24": ("fcca", "grid", {"resolution": 24})})
    res = bench.run(n_encounters=4, repeats=1)
    assert set(res["decisions"]) >= set(bench.CONFIGS) | {"fcca/grid-24", "orca/pyrvo query"}
    assert res["decisions"][bench.REFERENCE]["ratio_to_reference"] == 1.0
    d = res["decisions"]
    assert d["fcca/clarabel both sides"]["pruned"] == 0.0 and 0.0 <= d["fcca/clarabel"]["pruned"] <= 1.0
    assert d["fcca/grid-32"]["pruned"] is None and d["scca/analytic"]["pruned"] is None
    assert all(r["median"] > 0 and "ratio_to_orca" in r for r in res["decisions"].values())
    assert set(res["simulations"]) == set(bench.SIMS)
    assert res["memory"]["fcca/grid-16"]["peak_bytes"] > 0
    assert res["memory"]["process_peak_rss_bytes"]["fcca/grid-64"] > 0
    assert {t["target"] for t in res["targets"]} and all(isinstance(t["met"], bool) for t in res["targets"])
    text = bench.format_tables(res)
    for fragment in ("/grid-32", "/ORCA", "Targets", "solve_many", "Where a decision's time goes"):
        assert fragment in text
    json.dumps(res)  # every number is serialisable


def test_bench_cli_parser():
    from cca_opt.cli import build_parser

    args = build_parser().parse_args(["bench", "--encounters", "10", "--json", "b.json"])
    assert args.encounters == 10 and args.json == "b.json"
