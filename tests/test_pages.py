"""The docs pages and the README's results are rendered from the committed JSON (cca_opt.studies.pages)."""

import json
import shutil
from pathlib import Path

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
