"""The docs pages and the README's summaries, rendered from the committed results (``cca-opt pages``).

Every number in ``docs/crowds.md``, ``docs/performance.md`` and the README's rendered blocks
comes from a JSON file that a command of the project wrote (``cca-opt crowd-bench --json``,
``cca-opt bench --json``); ``cca-opt pages`` writes them again from those files, and
``cca-opt pages --check`` (and ``tests/test_pages.py``) fails where a page and its JSON differ.
A README block stands between ``<!-- name -->`` and ``<!-- /name -->``.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

#: The crowd benchmark's results, its page, and what each method is called on the page.
CROWD_JSON, CROWD_PAGE = "docs/crowd_bench.json", "docs/crowds.md"
#: The full preset's results and page (``cca-opt crowd-bench --full --json docs/crowd_bench_full.json``).
CROWD_FULL_JSON, CROWD_FULL_PAGE = "docs/crowd_bench_full.json", "docs/crowds_full.md"
BENCH_JSON, BENCH_PAGE = "docs/bench.json", "docs/performance.md"
#: The noisy benchmark's results and page (``cca-opt crowd-bench --noise --json docs/crowd_noise.json``).
NOISE_JSON, NOISE_PAGE = "docs/crowd_noise.json", "docs/crowds_noise.md"


def _load(root: Path, name: str):
    path = root / name
    return json.loads(path.read_text()) if path.exists() else None


def _pct(x) -> str:
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x * 100:.0f} %"


def _num(x, digits=2) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "-"
    return "never" if isinstance(x, float) and math.isinf(x) else f"{x:.{digits}f}"


def _us(x) -> str:
    return "-" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{x * 1e6:.0f} us"


def _parameter_lines(res: dict) -> list[str]:
    """A benchmark page's table of its methods and the parameters each runs with."""
    return ["", "## Methods and their parameters", "", "| method | parameters |", "| --- | --- |",
            *(f"| `{k}` | {v} |" for k, v in res.get("parameters", {}).items())]


def provenance_line(res: dict) -> list[str]:
    """Where the JSON came from (its ``meta`` block: the command, the CPU, the versions), as page lines."""
    meta = res.get("meta")
    if not meta:
        return []
    vers = ", ".join(f"{k} {v}" for k, v in meta["versions"].items() if v)
    return [f"Made by `{meta['command']}` on {meta['date']}: {meta['cpu']}, {meta['machine']['cpus']} CPUs, "
            f"{meta['machine']['platform']}; {vers}.", ""]


def _target_lines(targets) -> list[str]:
    out = ["| target | measured | limit | met |", "| --- | ---: | ---: | --- |"]
    for t in targets:
        unit = {"s": "", "": ""}.get(t["unit"], " " + t["unit"])
        out.append(f"| {t['target']} | {_num(t['measured'])}{unit} | {t['op']} {_num(t['limit'])}{unit} | "
                   f"{'yes' if t['met'] else '**no**'} |")  # fmt: skip
    return out


def crowds_page(res: dict, full: bool = False) -> str:
    """``docs/crowds.md`` (or, ``full``, ``docs/crowds_full.md``) from the crowd benchmark's results."""
    src, how = (CROWD_FULL_JSON, "--full") if full else (CROWD_JSON, "--quick")
    which = ("the full preset: the circles up to 250 robots, 10 jittered seeds, and Blocks" if full else
             "the quick preset; `--full` adds larger crowds, more seeds and Blocks: "
             "[docs/crowds_full.md](crowds_full.md)")  # fmt: skip
    lines = ["# Crowds: CCA beside ORCA, the barrier certificates and plain velocity obstacles", "",
             f"Rendered by `cca-opt pages` from `{src}`, which `cca-opt crowd-bench {how} --json "
             f"{src}` wrote ({which}). Noise-free runs; "
             "contacts are judged in continuous time for every pair and every obstacle; success is the share "
             "of robots home before the timeout (4x the ideal makespan); the makespan is over the ideal "
             "straight-line time at the preferred speed (`never`: not every robot arrived); decision: the "
             "median time per agent-step. Several runs (jittered seeds): success averaged, contacts summed, "
             "the worst penetration, separation and makespan.", ""]  # fmt: skip
    lines += provenance_line(res) + ["## Targets", ""]
    lines += _target_lines(res["targets"])
    lines += _parameter_lines(res)
    for fam, sizes in res["summary"].items():
        lines += ["", f"## {fam}", "", "| N | method | runs | success | deadlocked | contacts | max penetration "
                  "| min separation (share of R_i + R_j) | makespan / ideal | decision |",
                  "| ---: | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]  # fmt: skip
        for n, methods in sizes.items():
            for label, a in methods.items():
                lines.append(f"| {n} | `{label}` | {a['runs']} | {_pct(a['success_rate'])} | {a['deadlocked']} | "
                             f"{a['collisions']} | {_pct(a['max_penetration'])} | {_num(a['min_separation'])} | "
                             f"{_num(a['makespan_ratio'])} | {_us(a['decision_time_median'])} |")  # fmt: skip
    lines += ["", "## A whole step's time against N (the circles)", "", "| method | exponent b of t ~ N^b | "
              "time per step at each N |", "| --- | ---: | --- |"]  # fmt: skip
    for label, s in res["scaling"].items():
        pts = ", ".join(f"{int(n)}: {t * 1e3:.2f} ms" for n, t in zip(s["n"], s["seconds_per_step"]))
        se = f" +- {s['exponent_se']:.2f}" if s.get("exponent_se") is not None else ""  # results from before: none
        lines.append(f"| `{label}` | {s['exponent']:.2f}{se} | {pts} |")
    return "\n".join(lines) + "\n"


def performance_page(res: dict) -> str:
    """``docs/performance.md`` from the benchmark's results."""
    from .bench import format_tables

    lines = ["# Performance", "", "Rendered by `cca-opt pages` from `docs/bench.json`, which `cca-opt bench --json "
             "docs/bench.json` wrote on this project's 2-core machine; rerun it for yours. Every figure is "
             "measured in one process beside its reference.", ""]  # fmt: skip
    lines += provenance_line(res) + ["## Targets", ""]
    lines += _target_lines(res["targets"])
    lines += ["", "## Tables", "", "```text", format_tables(res).split("\nTargets")[0].rstrip(), "```"]
    if "scaling" in res:
        sc = res["scaling"]
        lines += ["", "## Scaling", "", "A crowd step's time against N, CCA's `decide_many` beside pyrvo's `do_step` "
                  f"on the same states (fit from N = 64: CCA b = {sc['exponents']['decide_many']:.2f}, pyrvo b = "
                  f"{sc['exponents']['pyrvo_do_step']:.2f}); drawn by `cca-opt bench --json docs/bench.json --plot "
                  "docs/scaling.png`.", "", "![A crowd step's time against N](scaling.png)"]  # fmt: skip
    return "\n".join(lines) + "\n"


def noise_page(res: dict) -> str:
    """``docs/crowds_noise.md`` from the noisy benchmark's results."""
    lines = ["# Crowds under noise, delay and unsynchronised clocks", "",
             f"Rendered by `cca-opt pages` from `{NOISE_JSON}`, which `cca-opt crowd-bench --noise --json "
             f"{NOISE_JSON}` wrote. Every scenario runs under each condition and noise-free; contacts are judged in "
             "continuous time from the TRUE positions, for every pair; success is the share of robots home before "
             "the timeout (4x the ideal makespan); the makespan is over the ideal straight-line time (`never`: not "
             "every robot arrived); decision: the median time per agent-step. Several runs (seeds): success "
             "averaged, contacts summed, the worst penetration, separation and makespan. What is guaranteed and "
             "what is only measured: [formulations/decentralised.md](../formulations/decentralised.md).", ""]
    lines += provenance_line(res) + ["## Targets", ""]
    lines += _target_lines(res["targets"])
    if res.get("disagreement"):
        d = res["disagreement"]
        lines += ["", f"One decision step under bounded disagreement (`cca_opt.studies.disagreement`): {d['scenes']} "
                  f"dense random fleets, {d['pairs']} cooperative pairs, every robot's errors of its bound's size "
                  f"({', '.join(d['kinds'])}), each robot told its bound: {d['overlaps']} overlaps."]  # fmt: skip
    lines += ["", "## Conditions", "", "| condition | simulator's arguments |", "| --- | --- |"]
    lines += [f"| {c} | {', '.join(f'`{k}={v}`' for k, v in args.items()) or 'none'} |"
              for c, args in res["conditions"].items()]  # fmt: skip
    lines += _parameter_lines(res)
    for fam, sizes in res["summary"].items():
        lines += ["", f"## {fam}", "", "| N | condition | method | runs | success | contacts | max penetration "
                  "| min separation (share of R_i + R_j) | makespan / ideal | decision |",
                  "| ---: | --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]  # fmt: skip
        for n, conds in sizes.items():
            for cond, methods in conds.items():
                for label, a in methods.items():
                    lines.append(f"| {n} | {cond} | `{label}` | {a['runs']} | {_pct(a['success_rate'])} | "
                                 f"{a['collisions']} | {_pct(a['max_penetration'])} | {_num(a['min_separation'])} | "
                                 f"{_num(a['makespan_ratio'])} | {_us(a['decision_time_median'])} |")  # fmt: skip
    return "\n".join(lines) + "\n"


def noise_summary(res: dict) -> str:
    """The README's noisy summary: per condition, CCA beside ORCA (worst success, contacts summed, worst makespan)."""
    labels = [k for k in ("fcca/dual", "orca/pyrvo", "barrier-decentralised")
              if any(k in m for s in res["summary"].values() for c in s.values() for m in c.values())]  # fmt: skip
    lines = ["| condition | " + " | ".join(f"`{k}`" for k in labels) + " |", "| --- |" + " --- |" * len(labels)]
    conds = list(res["conditions"])
    for cond in conds:
        cells = []
        for k in labels:
            aggs = [c[cond][k] for s in res["summary"].values() for c in s.values() if cond in c and k in c[cond]]
            if not aggs:
                cells.append("-")
                continue
            cells.append(f"{_pct(min(a['success_rate'] for a in aggs))}, {sum(a['collisions'] for a in aggs)}, "
                         f"{_num(max(a['makespan_ratio'] for a in aggs))}")  # fmt: skip
        lines.append(f"| {cond} | " + " | ".join(cells) + " |")
    met = sum(t["met"] for t in res["targets"])
    lines += ["", f"Targets met: {met} of {len(res['targets'])}: [docs/crowds_noise.md](docs/crowds_noise.md)."]
    return "\n".join(lines)


def crowd_summary(res: dict) -> str:
    """The README's crowd summary: per family, CCA beside the baselines (worst success, contacts, worst makespan)."""
    labels = [k for k in ("fcca/dual", "orca/pyrvo", "barrier/clarabel") if any(k in m for s in res["summary"].values()
                                                                                 for m in s.values())]  # fmt: skip
    head = "| scenario | N | " + " | ".join(f"`{k}`" for k in labels) + " |"
    lines = [head, "| --- | --- |" + " --- |" * len(labels)]
    for fam, sizes in res["summary"].items():
        ns = [int(n) for n in sizes]
        cells = []
        for k in labels:
            aggs = [m[k] for m in sizes.values() if k in m]
            if not aggs:
                cells.append("-")
                continue
            succ = min(a["success_rate"] for a in aggs)
            cells.append(f"{_pct(succ)}, {sum(a['collisions'] for a in aggs)}, "
                         f"{_num(max(a['makespan_ratio'] for a in aggs))}")  # fmt: skip
        span = f"{min(ns)}-{max(ns)}" if len(ns) > 1 else str(ns[0])
        lines.append(f"| {fam} | {span} | " + " | ".join(cells) + " |")
    met = sum(t["met"] for t in res["targets"])
    lines += ["", f"Targets met: {met} of {len(res['targets'])}; each, met or not: [docs/crowds.md](docs/crowds.md)."]
    return "\n".join(lines)


#: README blocks: marker -> (the JSON they come from, the renderer).
README_BLOCKS = {"crowd-summary": (CROWD_JSON, crowd_summary), "noise-summary": (NOISE_JSON, noise_summary)}
#: Pages: path -> (the JSON they come from, the renderer).
PAGES = {CROWD_PAGE: (CROWD_JSON, crowds_page), CROWD_FULL_PAGE: (CROWD_FULL_JSON, lambda r: crowds_page(r, True)),
         BENCH_PAGE: (BENCH_JSON, performance_page), NOISE_PAGE: (NOISE_JSON, noise_page)}


def render(root) -> dict:
    """Every page and the README, as rendered from the committed JSON: ``path -> text``."""
    root = Path(root)
    out = {}
    for path, (src, fn) in PAGES.items():
        data = _load(root, src)
        if data is not None:
            out[path] = fn(data)
    readme = (root / "README.md").read_text()
    for name, (src, fn) in README_BLOCKS.items():
        data = _load(root, src)
        pattern = re.compile(rf"(<!-- {name} -->\n)(.*?)(<!-- /{name} -->)", re.S)
        if data is not None and pattern.search(readme):
            readme = pattern.sub(lambda m, d=data, f=fn: m.group(1) + f(d) + "\n" + m.group(3), readme)
    out["README.md"] = readme
    return out


def stale(root) -> list[str]:
    """The pages (and the README) that differ from what their JSON renders."""
    root = Path(root)
    return [p for p, text in render(root).items() if not (root / p).exists() or (root / p).read_text() != text]


def write(root) -> list[str]:
    """Write every page that differs; return their paths."""
    root = Path(root)
    changed = stale(root)
    for p, text in render(root).items():
        if p in changed:
            (root / p).write_text(text)
    return changed
