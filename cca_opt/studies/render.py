"""The report's Markdown, rendered from the parts' data (``results.json``); no computation of results.

Every sentence that states a finding is built from the numbers it is about.
"""

from __future__ import annotations

import numpy as np

from ..sim import PAPER_SCENARIOS
from ..sim.simulate import CONTACT_TOL
from .accuracy import pareto_front
from .configs import PAPER

#: Top-level keys of results.json.
RESULT_KEYS = ("meta", "agreement", "fig7", "fig8", "fig9", "accuracy_time", "closed_loop", "fleets", "perception",
               "example")  # fmt: skip


def agreement(part: dict) -> str:
    """Part 1: agreement with the references."""
    lines = [
        f"Encounters: {part['encounters']} (seeded random ones that predict a collision, and the "
        "paper's three geometries at distances 3, 5, 7 m with B offset by -0.5, 0, +0.5 m).",
        "",
        "| method/backend | feasible | failures | median gap | max gap |",
        "| --- | --- | --- | --- | --- |",
    ]
    for lab, t in part["backends"].items():
        lines.append(
            f"| {lab} | {t['feasible_rate'] * 100:.1f} % | {t['failures']} | "
            f"{t['median_gap']:.2e} | {t['max_gap']:.2e} |"
        )
    lines += [
        "",
        "The gap is the FCCA cost `J_A + J_B` of the answer minus the exact FCCA optimum (`fcca/dual`) "
        "(negative gaps are impossible for FCCA backends; DCCA and SCCA answer other programs, "
        "so their gap is what they give up on the FCCA's objective).",
        "",
        "| check | result | detail |",
        "| --- | --- | --- |",
    ]
    for c in part["checks"]:
        lines.append(f"| {c['name']} | {'PASS' if c['passed'] else 'FAIL'} | {c['detail']} |")
    return "\n".join(lines)


def _fig7_discussion(f7) -> str:
    std_claims = [c for c in f7["claims"] if c["kind"] == "std"]
    counts = {v: sum(c["verdict"] == v for c in std_claims) for v in ("agrees", "differs", "undecided")}
    n = f7["runs"]
    return (
        f"The paper's statement that SCCA has the largest standard deviation in every plot: on "
        f"{f7['check_runs']} runs per scenario it agrees in {counts['agrees']}, differs in "
        f"{counts['differs']} and is undecided (the 95 % bootstrap interval of the ratio contains 1) "
        f"in {counts['undecided']} of the {len(std_claims)} plots. With {n} runs, as in the paper, a "
        f"sample standard deviation has a relative standard error of about "
        f"{100 / np.sqrt(2 * (n - 1)):.0f} % (for normal samples), so an ordering of the three "
        f"methods' spreads read off {n} runs is mostly noise."
    )


def _fig8_discussion(f8) -> str:
    out = []
    for m, theory in (("fcca", 4.0), ("dcca", 2.0)):
        fit, paper = f8[m]["fit"], PAPER[f"fig8_b_{m}"]
        closer = "closer to" if abs(fit["b"] - theory) < abs(paper - theory) else "further from"
        out.append(
            f"{m.upper()}: b = {fit['b']:.2f} against the paper's {paper} and the operation count's "
            f"{theory:g} ({closer} the count than the paper's); the fit's constant c = {fit['c']:.3g} s is "
            "the per-simulation time that does not grow with a."
        )
    scca = f8["backends"].get("scca/analytic")
    tail = (
        f" The paper's SCCA took {PAPER['scca_seconds_per_simulation']} s per simulation on a "
        f"{PAPER['machine']}, ours {scca:.4f} s here; absolute times of two machines and "
        "implementations do not compare, the ratios between methods measured in one run do."
        if scca is not None
        else ""
    )
    return (
        " ".join(out) + " A decision evaluates (a^2 + 1)^2 lattice pairs (FCCA) and 2 (a^2 + 1) "
        "points (DCCA): `pairs_evaluated` and `lattice_points` in each grid solution's extras." + tail
    )


def figures(f7, f8, f9) -> str:
    """Part 2: the paper's figures."""
    scen = list(PAPER_SCENARIOS)
    lines = [
        "### Fig. 7: progress and impulse",
        "",
        f"{f7['runs']} runs per method and scenario, paper noise (N = 0.05); mean ± standard deviation. "
        "The paper gives Fig. 7 as a plot only (no numbers to set beside ours); its statements "
        "about it are checked below.",
        "",
        "| method | " + " | ".join(f"{s} progress | {s} impulse" for s in scen) + " | collisions |",
        "| --- | " + " | ".join("--- | ---" for _ in scen) + " | --- |",
    ]
    for lab, r in f7["results"].items():
        cells = [
            f"{r[s]['progress']['mean']:.3f} ± {r[s]['progress']['std']:.3f} | "
            f"{r[s]['impulse']['mean']:.2f} ± {r[s]['impulse']['std']:.2f}"
            for s in scen
        ]
        hits = sum(r[s]["collisions"] for s in scen)
        lines.append(f"| {lab} | " + " | ".join(cells) + f" | {hits}/{3 * f7['runs']} |")
    lines += ["", "| the paper says | ours | detail |", "| --- | --- | --- |"]
    lines += [f"| {c['claim']} | {c['verdict']} | {c['detail']} |" for c in f7["claims"]]
    lines += [
        "",
        _fig7_discussion(f7),
        "",
        "![Fig. 7](fig7.png)",
        "",
        "### Fig. 8: simulation time against the resolution",
        "",
        f"One 20-s simulation (orthogonal, seed 0, paper noise), median of {f8['repeats']} timed in one process.",
        "",
        "| quantity | paper | ours |",
        "| --- | --- | --- |",
        f"| exponent b of the FCCA grid fit | {PAPER['fig8_b_fcca']} | {f8['fcca']['fit']['b']:.2f} |",
        f"| exponent b of the DCCA grid fit | {PAPER['fig8_b_dcca']} | {f8['dcca']['fit']['b']:.2f} |",
    ]
    for lab, t in f8["backends"].items():
        paper = f"{PAPER['scca_seconds_per_simulation']} s ({PAPER['machine']})" if lab == "scca/analytic" else "-"
        lines.append(f"| {lab}, one simulation | {paper} | {t:.4f} s |")
    for m in ("fcca", "dcca"):
        d = f8[m]
        a, sec = d["resolutions"][-1], d["seconds"][-1]
        lines.append(f"| {m.upper()} grid at a = {a}, one simulation | - | {sec:.3f} s |")
    lines += [
        "",
        _fig8_discussion(f8),
        "",
        "![Fig. 8](fig8.png)",
        "",
        "### Fig. 9: FCCA grid performance against the resolution",
        "",
        f"{f9['runs']} noisy runs per resolution and scenario; the dashed line is the exact "
        "optimum's (fcca/clarabel) performance, the limit the grid approaches. The paper "
        f"concludes that real-time hardware allowed a < {PAPER['fcca_realtime_resolution_below']}, "
        "too coarse for good performance.",
        "",
        "| resolution | " + " | ".join(f"{s} progress" for s in scen) + " |",
        "| --- | " + " | ".join("---" for _ in scen) + " |",
    ]
    for k, a in enumerate(f9["resolutions"]):
        lines.append(f"| {a} | " + " | ".join(f"{f9['grid'][s][k]['progress']['mean']:.3f}" for s in scen) + " |")
    lines.append("| exact | " + " | ".join(f"{f9['exact'][s]['progress']['mean']:.3f}" for s in scen) + " |")
    lines += ["", "![Fig. 9](fig9.png)"]
    return "\n".join(lines)


def accuracy(part) -> str:
    """Part 3: accuracy against time."""
    res = part["results"]
    front = set(pareto_front(res))
    fcca_exact = [r["min_gap"] for lab, r in res.items() if lab.startswith("fcca/") and "grid" not in lab]
    lines = [
        f"{part['encounters']} seeded random encounters that predict a collision (fewer for the "
        "largest FCCA grids: column n); decision time is the wall time of `cca_opt.pair.solve`, measured "
        "one decision after another in one process. Gap: FCCA cost of the answer minus the exact "
        "optimum (`fcca/dual`), signed; optimal: the share of answers labelled optimal (certified). "
        f"The least gap of any continuous FCCA backend is {min(fcca_exact):.1e} (an admissible "
        "answer cannot beat the optimum: that is rounding). **Bold**: on the Pareto front of median "
        "time and median gap.",
        "",
        "| method/backend | n | median time | p90 time | median gap | min gap | max gap | feasible | optimal |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for label, r in sorted(res.items(), key=lambda kv: kv[1]["median_time"]):
        name = f"**{label}**" if label in front else label
        lines.append(
            f"| {name} | {r['n']} | {r['median_time'] * 1e3:.3f} ms | {r['p90_time'] * 1e3:.3f} ms | "
            f"{r['median_gap']:.2e} | {r['min_gap']:.1e} | {r['max_gap']:.2e} | {r['feasible_rate'] * 100:.0f} % | "
            f"{r['optimal_rate'] * 100:.0f} % |"
        )
    lines += ["", "![Accuracy against time](pareto.png)"]
    return "\n".join(lines)


def _noise_free_sentence(noise_free: dict) -> str:
    """Which methods pass at the contact distance in the noise-free runs, read off the data."""
    at_contact, margin = [], {}
    for ml, rows in noise_free.items():
        gaps = [rows[sc]["min_distance"] - rows[sc]["contact"] for sc in PAPER_SCENARIOS]
        if max(gaps) <= 1e-6:
            at_contact.append(ml)
        else:
            margin[ml] = min(gaps)
    text = "Noise-free runs first (exact perception, deterministic)."
    if at_contact:
        text += f" {', '.join(at_contact)} pass within 1e-6 m of contact in every scenario"
        text += " (their answers lie on the CVO's edge)" if at_contact else ""
        text += "."
    if margin:
        text += " " + ", ".join(f"{ml} keeps at least {g:.3f} m" for ml, g in margin.items()) + "."
    return text


def closed_loop(part) -> str:
    """Part 4: closed loop under noise."""
    lines = [
        f"{part['seeds']} seeds per scenario, method and option set; paper noise "
        "(sigma = 0.05 l^2, each robot drawing independently). Collision: closest approach "
        f"(continuous in time) below R_A + R_B by more than {CONTACT_TOL:g} m. Inconsistent steps: both robots "
        "chose a side and the sides differ; unilateral: only one robot predicted a collision. "
        "Margin: each robot inflates its radius by kappa sigma(lhat) of the perceived distance; "
        "hysteresis: a robot keeps its last side unless the other is better by more than the "
        "threshold (ORCA has no sides to keep, so no hysteresis row).",
        "",
        _noise_free_sentence(part["noise_free"]),
        "",
        "| method | " + " | ".join(f"{sc} min distance" for sc in PAPER_SCENARIOS) + " |",
        "| --- | " + " | ".join("---" for _ in PAPER_SCENARIOS) + " |",
    ]
    for ml, rows in part["noise_free"].items():
        lines.append(
            f"| {ml} | "
            + " | ".join(
                f"{rows[sc]['min_distance']:.4f} m{' (contact)' if rows[sc]['collided'] else ''}"
                for sc in PAPER_SCENARIOS
            )
            + " |"
        )
    lines.append("")
    for sc in PAPER_SCENARIOS:
        lines += [
            f"#### {sc}",
            "",
            "| method | options | collisions (95 % CI) | inconsistent | unilateral | progress | impulse "
            "| min distance |",
            "| --- | --- | --- | --- | --- | --- | --- | --- |",
        ]
        for ml, variants in part["results"].items():
            for vl, rows in variants.items():
                r = rows[sc]
                lo, hi = r["collision_ci95"]
                lines.append(
                    f"| {ml} | {vl} | {r['collision_rate'] * 100:.0f} % ({lo * 100:.0f}-{hi * 100:.0f}) | "
                    f"{r['inconsistent_steps']:.2f} | {r['unilateral_steps']:.2f} | "
                    f"{r['progress']:.3f} ± {r['progress_std']:.3f} | {r['impulse']:.2f} ± "
                    f"{r['impulse_std']:.2f} | {r['min_distance']:.2f} m |"
                )
        lines.append("")
    lines.append("![Collision rates](closed_loop.png)")
    return "\n".join(lines)


def contact_rates(part: dict, variant: str, orca: bool) -> list[float]:
    """Every scenario's contact rate of the CCA methods (or of ORCA) under ``variant``."""
    return [
        row["collision_rate"]
        for ml, variants in part["results"].items()
        if ml.startswith("orca") == orca and variant in variants
        for row in variants[variant].values()
    ]


def closed_loop_summary(part: dict) -> str:
    """One line: how often the methods make contact under the paper's noise, with and without the margin."""
    cca, cca_m = contact_rates(part, "as in the paper", False), contact_rates(part, "margin 1 sigma", False)
    orca = contact_rates(part, "as in the paper", True)
    text = (
        f"- Closed loop under the paper's noise ({part['seeds']} seeds per scenario): the CCA methods "
        f"make contact in {min(cca) * 100:.0f}-{max(cca) * 100:.0f} % of runs as the paper has them, "
        f"and in at most {max(cca_m) * 100:.0f} % with the radius margin of 1 sigma"
    )
    if orca:
        text += f"; ORCA in {min(orca) * 100:.0f}-{max(orca) * 100:.0f} %"
    return text + "."


def report(results: dict) -> str:
    """The whole report."""
    meta = results["meta"]
    vers = ", ".join(f"{k} {v}" for k, v in meta["versions"].items() if v)
    checks = results["agreement"]["checks"]
    passed = sum(c["passed"] for c in checks)
    acc = results["accuracy_time"]["results"]
    front = pareto_front(acc)
    ex = results["example"]["metrics"]
    default = ", the default" if meta["preset"] == "quick" else ""
    lines = [
        "# cca_opt validation report",
        "",
        f"Produced by `{meta['command']}` ({meta['preset']} preset{default}) on {meta['date']}, "
        f"{meta['executor']}, {meta['machine']['platform']} with {meta['machine']['cpus']} CPUs"
        f"{' (' + meta['cpu'] + ')' if meta.get('cpu') else ''}, "
        f"in {sum(meta['elapsed_seconds'].values()):.0f} s.",
        "",
        f"Versions: {vers}.",
        "",
        "Every number below is in `results.json` next to this file; rerunning the command reproduces "
        "them (decision and simulation times aside).",
        "",
        "## Summary",
        "",
        f"- Agreement checks: {passed} of {len(checks)} pass.",
        f"- Pareto front of decision time against gap to the exact FCCA optimum: {', '.join(front)}.",
        "- The exact FCCA (`fcca/clarabel`) takes "
        f"{acc['fcca/clarabel']['median_time'] * 1e3:.2f} ms per decision (median); "
        + (
            f"the paper's FCCA grid at resolution 32 takes {acc['fcca/grid-32']['median_time'] * 1e3:.1f} ms "
            f"and misses the optimum by {acc['fcca/grid-32']['median_gap']:.2e} (median). "
            if "fcca/grid-32" in acc
            else ""
        )
        + f"SCCA takes {acc['scca/analytic']['median_time'] * 1e6:.0f} us.",
        closed_loop_summary(results["closed_loop"]),
        "",
        "## 1. Agreement with the references",
        "",
        agreement(results["agreement"]),
        "",
        "## 2. The paper's figures",
        "",
        figures(results["fig7"], results["fig8"], results["fig9"]),
        "",
        "## 3. Accuracy against time",
        "",
        accuracy(results["accuracy_time"]),
        "",
        "## 4. Closed loop under noise",
        "",
        closed_loop(results["closed_loop"]),
        "",
    ]
    if results.get("fleets"):
        from .fleets import render as render_fleets

        lines += ["## 5. Fleets", "", render_fleets(results["fleets"]), ""]
    if results.get("perception"):
        from .perception import render as render_perception

        lines += ["## 6. Perception: estimates and risk-bounded margins", "", render_perception(results["perception"]),
                  ""]  # fmt: skip
    lines += [
        "## Example run",
        "",
        "`cca-opt simulate --scenario face_to_face --method fcca --backend clarabel --seed 1 "
        "--plot trajectory.png`: "
        f"min distance {ex['min_distance']:.3f} m, progress {ex['progress']:.3f}, "
        f"impulse {ex['impulse']:.3f}.",
        "",
        "![Example trajectory](trajectory.png)",
        "",
        "## results.json",
        "",
        "Top-level keys: " + ", ".join(f"`{k}`" for k in RESULT_KEYS if k in results) + ". `meta`: command, "
        "preset, config, versions, machine, executor, date, elapsed seconds per part, figure files. "
        "`agreement`: per backend feasibility and FCCA-cost gaps, and the checks. `fig7`/`fig9`: mean and "
        "std of progress and impulse; `fig7.claims`: the paper's statements with our verdicts, "
        "standard-deviation ratios and their bootstrap intervals. `fig8`: seconds per simulation per "
        "resolution, the fits, the backends' lines and the paper's numbers. `accuracy_time`: per "
        "configuration median/p90 time, median/min/max gap, feasibility, certified share. `closed_loop`: "
        "per method, option set and scenario the collision rate and its 95 % interval, inconsistent and "
        "unilateral steps, progress, impulse, separation. `fleets`: every crowd run's metrics (`rows`), their "
        "aggregates per family, size and method (`summary`), the scaling fits and the targets. `perception`: per "
        "method, estimator, safety option and scenario the contact count, rate and interval, progress, impulse "
        "and inconsistent steps (`results`), the noise-free runs, the fleet runs and the targets.",
        "",
    ]
    return "\n".join(lines)
