"""The docs pages and the README's results are rendered from the committed JSON (cca_opt.studies.pages)."""

import json
import math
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


#: A run that touches is chaotic: it makes contact step after step, and a last-bit difference between CPUs (a
#: fused multiply-add, a vectorised libm) moves which steps touch. Its counts are compared within these bounds.
CHAOTIC_CONTACTS = (3, 0.25)  # |collisions - committed| <= max(3, 25 % of the committed count)
CHAOTIC_REL = 0.25  # penetration and separation within 25 %; the makespan only as arrived or not (its steps move)
#: A contact-free run is stable: its outcome (contacts, arrivals, steps) is compared exactly, and its continuous
#: metrics to this relative tolerance (a last-bit difference moves them by rounding, far less than this).
STABLE_REL = 1e-6


def test_the_committed_crowd_results_are_what_the_code_produces():
    """A few committed runs of docs/crowd_bench.json, rerun (a change that moves the trajectories must regenerate the
    results, cca-opt crowd-bench --json docs/crowd_bench.json, then cca-opt pages).

    Exactly what is stable on any CPU (every CCA row, the outcome of every contact-free run), within
    a stated tolerance what a last-bit difference can move (the counts of runs that touch)."""
    from cca_opt.studies.crowd import _task

    res = json.loads((ROOT / CROWD_JSON).read_text())
    wanted = [("circle", 8, "fcca/dual"), ("robotarium", 4, "fcca/dual"), ("circle_jittered", 4, "orca/pyrvo"),
              ("random_swap", 16, "barrier/clarabel"), ("circle", 8, "barrier-robotarium/clarabel"),
              ("circle", 8, "vo/dual")]  # fmt: skip
    rows = [r for r in res["rows"] if (r["family"], r["n"], r["label"]) in wanted and r["seed"] == 0]
    assert len(rows) == len(wanted)
    assert any(r["collisions"] for r in rows) and any(not r["collisions"] for r in rows)  # both kinds are checked
    for row in rows:
        m = _task(row)["metrics"]
        where = (row["family"], row["n"], row["label"])
        stable = row["label"].startswith("fcca") or row["collisions"] == 0
        if stable:
            for key in ("success_rate", "collisions", "steps"):
                assert m[key] == row[key], (where, key)
            for key in ("max_penetration", "min_separation", "makespan_ratio"):
                assert m[key] == pytest.approx(row[key], rel=STABLE_REL, abs=1e-12), (where, key)
            continue
        assert m["collisions"] > 0, where  # it still touches
        assert abs(m["collisions"] - row["collisions"]) <= max(CHAOTIC_CONTACTS[0], CHAOTIC_CONTACTS[1] *
                                                               row["collisions"]), where  # fmt: skip
        assert m["success_rate"] == pytest.approx(row["success_rate"], abs=1.0 / row["n"] + 1e-12), where
        for key in ("max_penetration", "min_separation"):
            assert m[key] == pytest.approx(row[key], rel=CHAOTIC_REL), (where, key)
        assert math.isfinite(m["makespan_ratio"]) == math.isfinite(row["makespan_ratio"]), where


def test_the_scenario_page_runs_its_example_and_names_every_field():
    """docs/scenarios.md: its JSON example runs as cca-opt crowd --scenario runs a file, and its tables name exactly the
    fields a scenario file and its fleet accept."""
    import re

    from cca_opt.fleet.robots import _FIELDS
    from cca_opt.sim.simulate_fleet import simulate_fleet

    text = (ROOT / "docs" / "scenarios.md").read_text()
    example = json.loads(re.search(r"```json\n(.*?)```", text, re.S).group(1))
    run = simulate_fleet(example, "fcca")
    assert run.metrics["collisions"] == 0 and run.metrics["arrived"] == 2
    fleet_table, scenario_table = re.findall(r"\| field \| meaning \| default \|\n\| --- .*?\n((?:\|.*\n)+)", text)
    named = lambda table: set(re.findall(r"^\| ((?:`\w+`(?:, )?)+) \|", table, re.M))  # noqa: E731
    fields = lambda table: {f for cell in named(table) for f in re.findall(r"`(\w+)`", cell)}  # noqa: E731
    assert fields(fleet_table) | {"headings", "look_ahead", "omega_max"} == set(_FIELDS)
    with pytest.raises(Exception, match="allowed: (.*)") as err:
        simulate_fleet({**example, "colour": "red"}, "fcca")
    allowed = set(re.search(r"allowed: (.*)", str(err.value)).group(1).split(", "))
    assert fields(scenario_table) | {"fleet"} == allowed
