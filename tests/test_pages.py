"""The docs pages and the README's results are rendered from the committed JSON (cca_opt.studies.pages)."""

import json
import shutil
from pathlib import Path

import pytest

from cca_opt.studies.pages import CROWD_JSON, render, stale

ROOT = Path(__file__).resolve().parents[1]


def test_every_page_and_the_readme_are_what_their_json_renders():
    assert stale(ROOT) == [], "run: cca-opt pages"
    rendered = render(ROOT)
    assert {"README.md", "docs/crowds.md", "docs/performance.md"} <= set(rendered)


def test_a_changed_result_makes_its_page_stale(tmp_path):
    for name in ("README.md", "docs/crowd_bench.json", "docs/crowds.md", "docs/bench.json", "docs/performance.md"):
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(ROOT / name, tmp_path / name)
    assert stale(tmp_path) == []
    res = json.loads((tmp_path / CROWD_JSON).read_text())
    fam = next(iter(res["summary"]))
    n = next(iter(res["summary"][fam]))
    res["summary"][fam][n]["fcca/dual"]["collisions"] += 1
    (tmp_path / CROWD_JSON).write_text(json.dumps(res))
    assert set(stale(tmp_path)) == {"README.md", "docs/crowds.md"}


def test_the_readme_is_short():
    assert len((ROOT / "README.md").read_bytes()) < 10_000


def test_the_committed_crowd_results_are_what_the_code_produces():
    """A few committed runs of docs/crowd_bench.json, rerun: the same metrics (a change that moves the trajectories
    must regenerate the results, cca-opt crowd-bench --json docs/crowd_bench.json, then cca-opt pages)."""
    from cca_opt.studies.crowd import _task

    res = json.loads((ROOT / CROWD_JSON).read_text())
    wanted = [("circle", 8, "fcca/dual"), ("robotarium", 4, "fcca/dual"), ("circle_jittered", 4, "orca/pyrvo"),
              ("random_swap", 16, "barrier/clarabel"), ("circle", 8, "barrier-robotarium/clarabel"),
              ("circle", 8, "vo/dual")]  # fmt: skip
    rows = [r for r in res["rows"] if (r["family"], r["n"], r["label"]) in wanted and r["seed"] == 0]
    assert len(rows) == len(wanted)
    for row in rows:
        m = _task(row)["metrics"]
        for key in ("success_rate", "collisions", "max_penetration", "min_separation", "makespan_ratio", "steps"):
            assert m[key] == pytest.approx(row[key], rel=1e-9, abs=1e-12), (row["family"], row["label"], key)
