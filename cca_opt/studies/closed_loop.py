"""Closed loop under the paper's noise, with and without the noise-robust options (report part 4): pure data.

Rendered by :func:`cca_opt.studies.render.closed_loop` and :func:`cca_opt.studies.plots.closed_loop`.
"""

from __future__ import annotations

import importlib.util

import numpy as np

from ..sim import PAPER_SCENARIOS, get_scenario
from .configs import configs
from .tasks import sim_task


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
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
    variants = cfg["closed_loop_variants"]
    methods = {
        k: v for k, v in configs(cfg["closed_loop"]).items()
        if v[0] != "orca" or importlib.util.find_spec("pyrvo") is not None
    }  # fmt: skip
    combos = [
        (ml, vl)
        for ml, (m, _, _) in methods.items()
        for vl, kw in variants.items()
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
            **variants[vl],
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
    flat = executor.map(sim_task, tasks + exact, desc="closed loop: simulations")
    noise_free = {}
    for task, m in zip(exact, flat[len(tasks) :]):
        label = next(k for k, v in methods.items() if v == (task["method"], task["backend"], task["options"]))
        noise_free.setdefault(label, {})[task["scenario"]] = {
            "contact": float(get_scenario(task["scenario"]).radius.sum()),
            "min_distance": m["min_distance"],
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
                "collision_ci95": wilson(k, seeds),
                "inconsistent_steps": float(np.mean([m["inconsistent_steps"] for m in ms])),
                "unilateral_steps": float(np.mean([m["unilateral_steps"] for m in ms])),
                "progress": float(np.nanmean([m["progress"] for m in ms])),
                "progress_std": float(np.nanstd([m["progress"] for m in ms])),
                "impulse": float(np.mean([m["impulse"] for m in ms])),
                "impulse_std": float(np.std([m["impulse"] for m in ms])),
                "min_distance": float(np.mean([m["min_distance"] for m in ms])),
                "penetration": float(np.mean([m["penetration"] for m in ms])),
                "solver_failures": int(sum(m["solver_failures"] for m in ms)),
            }
        out.setdefault(ml, {})[vl] = rows
    return {"seeds": seeds, "noise": 0.05, "variants": variants, "results": out, "noise_free": noise_free}

