"""Accuracy against time for every backend (report part 3).

Every configuration solves the same seeded encounters one after another in this
process (timing in parallel workers would measure the neighbours too); the gap is
the FCCA cost of the answer minus the exact optimum (``fcca/clarabel``).
"""

from __future__ import annotations

import time

import numpy as np

from ..sampling import random_encounter
from ..exceptions import CCAError
from ..solve import solve
from ._plot import pyplot, save


def configs(cfg: dict) -> dict:
    """Label -> (method, backend, options or a function of the encounter giving them)."""
    out = {f"fcca/grid-{a}": ("fcca", "grid", {"resolution": a}) for a in cfg["accuracy_fcca_resolutions"]}
    out.update(
        {
            "fcca/ipopt (1 start)": ("fcca", "ipopt", {"starts": "own"}),
            "fcca/ipopt (2 starts)": ("fcca", "ipopt", {}),
            "fcca/ipopt (warm, 1 start)": ("fcca", "ipopt", "warm"),
            "fcca/clarabel": ("fcca", "clarabel", {}),
            "fcca/cvxpy": ("fcca", "cvxpy", {}),
            "dcca-paper/clarabel": ("dcca", "clarabel", {"relative": "paper"}),
            "dcca-nearest/clarabel": ("dcca", "clarabel", {"relative": "nearest"}),
            "dcca-paper/cvxpy": ("dcca", "cvxpy", {"relative": "paper"}),
            "dcca-nearest/cvxpy": ("dcca", "cvxpy", {"relative": "nearest"}),
        }
    )
    for a in cfg["accuracy_dcca_resolutions"]:
        for rel in ("paper", "nearest"):
            out[f"dcca-{rel}/grid-{a}"] = ("dcca", "grid", {"resolution": a, "relative": rel})
    out["scca/analytic"] = ("scca", "analytic", {})
    return out


def _warm(enc, rng):
    """The exact answer of a nearby encounter (B perceived 5 cm elsewhere): the previous decision."""
    prev = solve(enc.replace(p_b=enc.p_b + 0.05 * rng.standard_normal(2)), "fcca", "clarabel")
    return {"starts": [(prev.v_a, prev.v_b)]}


def run(cfg: dict) -> dict:
    """Time and score every configuration on ``cfg["accuracy_encounters"]`` encounters."""
    rng = np.random.default_rng(cfg.get("seed", 2004) + 1)
    encs = [random_encounter(rng, collision=True) for _ in range(cfg["accuracy_encounters"])]
    exact = np.array([solve(e, "fcca", "clarabel").cost for e in encs])
    warm_rng = np.random.default_rng(7)
    warm = [_warm(e, warm_rng) for e in encs]
    out = {}
    for label, (method, backend, opts) in configs(cfg).items():
        n = len(encs)
        if backend == "grid" and opts["resolution"] > 32 and method == "fcca":
            n = min(n, cfg["accuracy_large_grid_encounters"])
        solve(encs[0], method, backend, **(warm[0] if opts == "warm" else opts))  # warm-up
        times, gaps, feasible = [], [], []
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
            # an FCCA-feasible point cannot beat the optimum: a negative gap is solver noise (>= -1e-9)
            gaps.append(max(0.0, sol.cost - exact[k]))
        gaps = np.array(gaps)
        out[label] = {
            "n": n,
            "median_time": float(np.median(times)),
            "p90_time": float(np.percentile(times, 90)),
            "median_gap": float(np.median(gaps)),
            "max_gap": float(gaps.max()),
            "feasible_rate": float(np.mean(feasible)),
        }
    return {"encounters": len(encs), "results": out}


def plot(part, outdir) -> str:
    """Draw this part's figure into ``outdir``; returns the file name."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7.5, 5.2))
    for k, (label, r) in enumerate(part["results"].items()):
        g = max(r["median_gap"], 1e-12)
        ax.scatter(r["median_time"] * 1e3, g, color=f"C{k % 10}", marker="osD^v"[k // 10 % 5], s=28)
        ax.annotate(label, (r["median_time"] * 1e3, g), fontsize=6, xytext=(3, 2), textcoords="offset points")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("median decision time [ms]")
    ax.set_ylabel("median gap to the exact FCCA optimum (floored at 1e-12)")
    ax.set_title(f"Accuracy against time, {part['encounters']} encounters", fontsize=9)
    ax.grid(alpha=0.3, which="both")
    return save(fig, outdir / "pareto.png")


def pareto_front(results: dict) -> list[str]:
    """Configurations not beaten in both median time and median gap (FCCA-cost gap, feasible only)."""
    items = [(k, r["median_time"], r["median_gap"]) for k, r in results.items() if r["feasible_rate"] == 1.0]
    return [
        k for k, t, g in items if not any(t2 <= t and g2 <= g and (t2, g2) != (t, g) for _, t2, g2 in items)
    ]


def markdown(part) -> str:
    """Part 3 of the report as markdown."""
    front = set(pareto_front(part["results"]))
    lines = [
        f"{part['encounters']} seeded random encounters that predict a collision (fewer for the "
        "largest FCCA grids: column n); decision time is the wall time of `cca_opt.solve`, measured "
        "one decision after another in one process. Gap: FCCA cost of the answer minus the exact "
        "optimum (clipped at 0: an admissible pair cannot beat the optimum, and the differences "
        "below 0 are solver noise of order 1e-10). **Bold**: on the Pareto front of median time "
        "and median gap.",
        "",
        "| method/backend | n | median time | p90 time | median gap | max gap | feasible |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for label, r in sorted(part["results"].items(), key=lambda kv: kv[1]["median_time"]):
        name = f"**{label}**" if label in front else label
        lines.append(
            f"| {name} | {r['n']} | {r['median_time'] * 1e3:.3f} ms | {r['p90_time'] * 1e3:.3f} ms | "
            f"{r['median_gap']:.2e} | {r['max_gap']:.2e} | {r['feasible_rate'] * 100:.0f} % |"
        )
    lines += ["", "![Accuracy against time](pareto.png)"]
    return "\n".join(lines)
