"""Closed loop under the paper's noise, with and without the noise-robust options (report part 4)."""

from __future__ import annotations

import importlib.util

import numpy as np

from ..sim import PAPER_SCENARIOS
from ._plot import pyplot, save
from .tasks import sim_task

#: Methods compared in closed loop (label -> method, backend, options).
METHODS = {
    "FCCA clarabel": ("fcca", "clarabel", {}),
    "FCCA grid-16": ("fcca", "grid", {"resolution": 16}),
    "DCCA-paper clarabel": ("dcca", "clarabel", {"relative": "paper"}),
    "DCCA-paper grid-16": ("dcca", "grid", {"resolution": 16, "relative": "paper"}),
    "DCCA-nearest clarabel": ("dcca", "clarabel", {"relative": "nearest"}),
    "SCCA analytic": ("scca", "analytic", {}),
    "ORCA (pyrvo)": ("orca", "auto", {}),
}

#: Noise-robust option sets: label -> simulate() keywords.
VARIANTS = {
    "as in the paper": {},
    "margin 1 sigma": {"margin": 1.0},
    "hysteresis 0.05": {"hysteresis": 0.05},
    "margin 1 sigma + hysteresis 0.05": {"margin": 1.0, "hysteresis": 0.05},
}


def _wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """95 % Wilson interval of a proportion."""
    if n == 0:
        return (float("nan"), float("nan"))
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return (float(max(0.0, c - h)), float(min(1.0, c + h)))


def run(cfg: dict, executor) -> dict:
    """``cfg["closed_loop_seeds"]`` seeds per scenario, method and option set."""
    seeds = cfg["closed_loop_seeds"]
    methods = {
        k: v for k, v in METHODS.items() if v[0] != "orca" or importlib.util.find_spec("pyrvo") is not None
    }
    combos = [
        (ml, vl)
        for ml, (m, _, _) in methods.items()
        for vl, kw in VARIANTS.items()
        if not (m == "orca" and "hysteresis" in kw)
    ]
    tasks = [
        {
            "scenario": sc,
            "method": methods[ml][0],
            "backend": methods[ml][1],
            "options": methods[ml][2],
            "seed": s,
            "noise": 0.05,
            **VARIANTS[vl],
        }
        for ml, vl in combos
        for sc in PAPER_SCENARIOS
        for s in range(seeds)
    ]
    exact = [
        {"scenario": sc, "method": m, "backend": b, "options": o, "seed": 0, "noise": 0.0}
        for m, b, o in methods.values()
        for sc in PAPER_SCENARIOS
    ]
    flat = executor.map(sim_task, tasks + exact, desc="closed loop")
    noise_free = {}
    for task, m in zip(exact, flat[len(tasks) :]):
        label = next(k for k, v in methods.items() if v == (task["method"], task["backend"], task["options"]))
        noise_free.setdefault(label, {})[task["scenario"]] = {
            "min_separation": m["min_separation"],
            "collided": m["collided"],
            "progress": m["progress"],
            "impulse": m["impulse"],
        }
    flat = flat[: len(tasks)]
    out, i = {}, 0
    for ml, vl in combos:
        rows = {}
        for sc in PAPER_SCENARIOS:
            ms = flat[i : i + seeds]
            i += seeds
            k = sum(m["collided"] for m in ms)
            rows[sc] = {
                "collision_rate": k / seeds,
                "collision_ci95": _wilson(k, seeds),
                "inconsistent_steps": float(np.mean([m["inconsistent_steps"] for m in ms])),
                "unilateral_steps": float(np.mean([m["unilateral_steps"] for m in ms])),
                "progress": float(np.nanmean([m["progress"] for m in ms])),
                "progress_std": float(np.nanstd([m["progress"] for m in ms])),
                "impulse": float(np.mean([m["impulse"] for m in ms])),
                "impulse_std": float(np.std([m["impulse"] for m in ms])),
                "min_separation": float(np.mean([m["min_separation"] for m in ms])),
                "penetration": float(np.mean([m["penetration"] for m in ms])),
                "solver_failures": int(sum(m["solver_failures"] for m in ms)),
            }
        out.setdefault(ml, {})[vl] = rows
    return {"seeds": seeds, "noise": 0.05, "variants": VARIANTS, "results": out, "noise_free": noise_free}


def plot(part, outdir) -> str:
    """Draw this part's figure into ``outdir``; returns the file name."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(13, 4.2), sharey=True)
    methods = list(part["results"])
    variants = list(VARIANTS)
    width = 0.8 / len(variants)
    for ax, sc in zip(axes, PAPER_SCENARIOS):
        for j, vl in enumerate(variants):
            rates = [
                part["results"][m].get(vl, {}).get(sc, {}).get("collision_rate", np.nan) for m in methods
            ]
            ax.bar(np.arange(len(methods)) + (j - len(variants) / 2 + 0.5) * width, rates, width, label=vl)
        ax.set_xticks(np.arange(len(methods)), methods, rotation=40, ha="right", fontsize=7)
        ax.set_title(f"{sc}: collision rate ({part['seeds']} seeds, noise 0.05)", fontsize=9)
        ax.grid(axis="y", alpha=0.3)
    axes[0].set_ylabel("fraction of runs with contact")
    axes[0].legend(fontsize=7)
    return save(fig, outdir / "closed_loop.png")


def markdown(part) -> str:
    """Part 4 of the report as markdown."""
    lines = [
        f"{part['seeds']} seeds per scenario, method and option set; paper noise "
        "(sigma = 0.05 l^2, each robot drawing independently). Collision: closest approach "
        "(continuous in time) below R_A + R_B by more than 1e-6 m. Inconsistent steps: both robots "
        "chose a side and the sides differ; unilateral: only one robot predicted a collision. "
        "Margin: each robot inflates its radius by kappa sigma(lhat) of the perceived distance; "
        "hysteresis: a robot keeps its last side unless the other is better by more than the "
        "threshold (ORCA has no sides to keep, so no hysteresis row).",
        "",
        "Noise-free runs first (exact perception, deterministic): the continuous CCA backends and "
        "SCCA pass at exactly the contact distance, since their answers lie on the CVO's edge, and "
        "the grids keep whatever margin their lattice leaves; so any perception error can turn "
        "into contact, as the noisy runs below show.",
        "",
        "| method | " + " | ".join(f"{sc} min separation" for sc in PAPER_SCENARIOS) + " |",
        "| --- | " + " | ".join("---" for _ in PAPER_SCENARIOS) + " |",
    ]
    for ml, rows in part["noise_free"].items():
        lines.append(
            f"| {ml} | "
            + " | ".join(
                f"{rows[sc]['min_separation']:.4f} m{' (contact)' if rows[sc]['collided'] else ''}"
                for sc in PAPER_SCENARIOS
            )
            + " |"
        )
    lines.append("")
    for sc in PAPER_SCENARIOS:
        lines += [
            f"#### {sc}",
            "",
            "| method | options | collisions (95 % CI) | inconsistent | unilateral | progress | "
            "impulse | min separation |",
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
                    f"{r['impulse_std']:.2f} | {r['min_separation']:.2f} m |"
                )
        lines.append("")
    lines.append("![Collision rates](closed_loop.png)")
    return "\n".join(lines)
