"""Accuracy against time for every backend (report part 3): pure data.

Every configuration solves the same seeded encounters one after another in this
process (timing in parallel workers would measure the neighbours too); the gap is
the FCCA cost of the answer minus the exact optimum (``fcca/dual``), signed: an
FCCA backend's negative gap can only be rounding. Rendered by
:func:`cca_opt.studies.render.accuracy` and :func:`cca_opt.studies.plots.pareto`.
"""

from __future__ import annotations

import time

import numpy as np

from ..exceptions import CCAError
from ..pair.sampling import random_encounter
from ..pair.solve import solve
from .configs import configs
from .executor import progress_bar


def _warm(enc, rng):
    """The exact answer of a nearby encounter (B perceived 5 cm elsewhere): the previous decision."""
    prev = solve(enc.replace(p_b=enc.p_b + 0.05 * rng.standard_normal(2)), "fcca", "dual")
    return {"starts": [(prev.v_a, prev.v_b)]}


def _count(label, method, backend, opts, cfg) -> int:
    if backend == "grid" and method == "fcca" and opts["resolution"] > 32:
        return min(cfg["accuracy_encounters"], cfg["accuracy_large_grid_encounters"])
    return cfg["accuracy_encounters"]


def run(cfg: dict, progress: bool = False) -> dict:
    """Time and score every configuration on ``cfg["accuracy_encounters"]`` encounters.

    The progress bar counts decisions weighted by a rough cost of each (lattice pairs
    for the FCCA grids), so that its estimate of the time left holds.
    """
    rng = np.random.default_rng(cfg.get("seed", 2004) + 1)
    encs = [random_encounter(rng, collision=True) for _ in range(cfg["accuracy_encounters"])]
    exact = np.array([solve(e, "fcca", "dual").cost for e in encs])
    warm_rng = np.random.default_rng(7)
    warm = [_warm(e, warm_rng) for e in encs]
    table = configs(cfg["accuracy"])

    def weight(method, backend, opts):
        if backend == "grid" and method == "fcca":
            return max(1, (opts["resolution"] ** 4) // 4000)
        return {"ipopt": 20, "cvxpy": 10, "grid": 4}.get(backend, 1)

    total = sum(_count(lab, *c, cfg) * weight(*c) for lab, c in table.items())
    out = {}
    with progress_bar(total, "accuracy: timed decisions", progress, unit="work") as bar:
        for label, (method, backend, opts) in table.items():
            n = _count(label, method, backend, opts, cfg)
            solve(encs[0], method, backend, **(warm[0] if opts == "warm" else opts))  # warm-up
            times, gaps, feasible, optimal = [], [], [], []
            for k in range(n):
                o = warm[k] if opts == "warm" else opts
                start = time.perf_counter()
                try:
                    sol = solve(encs[k], method, backend, **o)
                except CCAError:
                    times.append(time.perf_counter() - start)
                    feasible.append(False)
                    continue
                times.append(time.perf_counter() - start)
                feasible.append(True)
                optimal.append(sol.status == "optimal")
                gaps.append(sol.cost - exact[k])
            bar.update(n * weight(method, backend, opts))
            gaps = np.array(gaps)
            out[label] = {
                "n": n,
                "median_time": float(np.median(times)),
                "p90_time": float(np.percentile(times, 90)),
                "median_gap": float(np.median(gaps)),
                "max_gap": float(gaps.max()),
                "min_gap": float(gaps.min()),  # signed: below 0 only by rounding, for an FCCA backend
                "feasible_rate": float(np.mean(feasible)),
                "optimal_rate": float(np.mean(optimal)) if optimal else 0.0,
            }
    return {"encounters": len(encs), "results": out}


def pareto_front(results: dict) -> list[str]:
    """Configurations not beaten in both median time and median gap (FCCA-cost gap, feasible only)."""
    items = [(k, r["median_time"], max(0.0, r["median_gap"])) for k, r in results.items()
             if r["feasible_rate"] == 1.0]  # fmt: skip
    return [k for k, t, g in items if not any(t2 <= t and g2 <= g and (t2, g2) != (t, g) for _, t2, g2 in items)]
