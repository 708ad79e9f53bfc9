"""The perception study (``cca-opt perception``, the report's part 6): estimators and safety options: pure data.

Every combination of estimator (``none``, ``kalman``) and safety option (none, ``margin``
0.5/1/2, ``risk`` 0.1/0.01/0.001), per method with ORCA among them, on the paper's three
scenarios under the paper's noise and on the fleet circle; then the targets of the
estimator with the risk bound on many seeds. The runs are :func:`cca_opt.sim.simulate`
and :func:`cca_opt.sim.simulate_fleet` (``tasks.sim_task``, ``tasks.fleet_task``) on the
executor; CCA's (``fcca/dual``) is the decentralised decision of ``formulations/decentralised.md``,
a pair as a fleet of two, its safety rows from each robot's estimates.
``formulations/perception.md`` derives what is run.
"""

from __future__ import annotations

import importlib.util

import numpy as np

from ..sim import PAPER_SCENARIOS
from .closed_loop import wilson
from .configs import configs
from .targets import judge
from .tasks import fleet_task, sim_task

ESTIMATORS = ("none", "kalman")
#: The safety options: label -> keyword arguments of the simulators.
SAFETY = {"none": {"risk": 0.0}, "margin 0.5": {"kappa": 0.5, "risk": 0.0}, "margin 1": {"kappa": 1.0, "risk": 0.0},
          "margin 2": {"kappa": 2.0, "risk": 0.0},
          "risk 0.1": {"risk": 0.1}, "risk 0.01": {"risk": 0.01}, "risk 0.001": {"risk": 0.001}}  # fmt: skip
NOISE = 0.05

def _presets() -> dict:
    """The study's presets: ``quick`` and ``full`` as ``cca-opt perception`` runs them, ``tiny`` the report test's."""
    from .configs import FULL, TINY

    quick = {**FULL["perception"], "seeds": 40,
             "fleet": {**FULL["perception"]["fleet"], "seeds": 1,
                       "safety": ["none", "margin 1", "risk 0.1", "risk 0.01"]}}
    return {"quick": quick, "full": FULL["perception"], "tiny": TINY["perception"]}  # fmt: skip


def _methods(labels) -> dict:
    return {k: v for k, v in configs(labels).items() if v[0] != "orca" or importlib.util.find_spec("pyrvo")}


#: The label whose pair runs are the decentralised decision (its safety rows from each robot's estimates).
DECISION = "fcca/dual"


def _pair_task(label, method, backend, opts, scenario, seed, estimator, safety, noise=NOISE) -> dict:
    simulator = {"simulator": "decision"} if label == DECISION else {}
    return {"scenario": scenario, "method": method, "backend": backend, "options": opts, "seed": seed, "noise": noise,
            "estimator": estimator, **SAFETY[safety], **simulator}  # fmt: skip


def _summary(metrics: list[dict]) -> dict:
    k = int(sum(m["collided"] for m in metrics))
    prog = [m["progress"] for m in metrics if np.isfinite(m["progress"])]
    return {"runs": len(metrics), "contacts": k, "contact_rate": k / len(metrics),
            "contact_ci95": wilson(k, len(metrics)),
            "progress": float(np.mean(prog)) if prog else float("nan"),
            "impulse": float(np.mean([m["impulse"] for m in metrics])),
            "inconsistent_steps": float(np.mean([m["inconsistent_steps"] for m in metrics]))}  # fmt: skip


def run(cfg: dict | str = "quick", executor=None, progress: bool = True) -> dict:
    """The study's pair runs, fleet runs, noise-free references and targets."""
    from .executor import Executor

    cfg = _presets()[cfg] if isinstance(cfg, str) else cfg
    own = executor is None
    ex = Executor(workers=None, progress=progress) if own else executor
    try:
        return _run(cfg, ex)
    finally:
        if own:
            ex.close()


def _run(cfg, ex) -> dict:
    methods = _methods(cfg["methods"])
    combos = [(ml, e, s) for ml in methods for e in ESTIMATORS for s in SAFETY]
    tasks = [_pair_task(ml, *methods[ml], sc, seed, e, s) for ml, e, s in combos for sc in PAPER_SCENARIOS
             for seed in range(cfg["seeds"])]  # fmt: skip
    exact = [_pair_task(ml, *methods[ml], sc, 0, "none", "none", noise=0.0) for ml in methods for sc in PAPER_SCENARIOS]
    t = cfg["targets"]
    tm = _methods([t["method"], "orca/pyrvo"])
    target_combos = [(ml, r) for ml in tm for r in t["risks"]]
    target_tasks = [{**_pair_task(ml, *tm[ml], sc, seed, "kalman", "none"), "risk": r} for ml, r in target_combos
                    for sc in PAPER_SCENARIOS for seed in range(t["seeds"])]  # fmt: skip
    done = ex.map(sim_task, tasks + exact + target_tasks, desc="perception: pair runs")
    pairs, rest = done[: len(tasks)], done[len(tasks) :]
    noise_free, target_runs = rest[: len(exact)], rest[len(exact) :]
    seeds = cfg["seeds"]
    results: dict = {}
    i = 0
    for ml, e, s in combos:
        for sc in PAPER_SCENARIOS:
            results.setdefault(ml, {}).setdefault(e, {}).setdefault(s, {})[sc] = _summary(pairs[i : i + seeds])
            i += seeds
    free = {ml: {sc: noise_free[j * len(PAPER_SCENARIOS) + k] for k, sc in enumerate(PAPER_SCENARIOS)}
            for j, ml in enumerate(methods)}  # fmt: skip
    tgt: dict = {}
    i, n = 0, t["seeds"]
    for ml, r in target_combos:
        for sc in PAPER_SCENARIOS:
            tgt.setdefault(ml, {}).setdefault(str(r), {})[sc] = _summary(target_runs[i : i + n])
            i += n
    fl = cfg["fleet"]
    fmethods = [m for m in fl["methods"] if m != "orca" or importlib.util.find_spec("pyrvo")]
    fcombos = [(m, e, s) for m in fmethods for e in ESTIMATORS for s in fl["safety"]]
    ftasks = [{"scenario": fl["scenario"], "n": fl["n"], "seed": seed, "method": m, "noise": NOISE, "estimator": e,
               **SAFETY[s]} for m, e, s in fcombos for seed in range(fl["seeds"])]  # fmt: skip
    fdone = ex.map(fleet_task, ftasks, desc="perception: fleet runs")
    fleet: dict = {}
    i = 0
    for m, e, s in fcombos:
        runs = [d["metrics"] for d in fdone[i : i + fl["seeds"]]]
        i += fl["seeds"]
        k = sum(r["collisions"] > 0 for r in runs)
        fleet.setdefault(m, {}).setdefault(e, {})[s] = {
            "runs": len(runs), "contact_runs": int(k), "contact_ci95": wilson(int(k), len(runs)),
            "contacts": int(sum(r["collisions"] for r in runs)),
            "max_penetration": float(max(r["max_penetration"] for r in runs)),
            "success_rate": float(np.mean([r["success_rate"] for r in runs])),
            "makespan_ratio": float(np.mean([r["makespan_ratio"] for r in runs])),
            "deadlocked": int(sum(r["deadlocked"] for r in runs)),
        }  # fmt: skip
    return {"preset": cfg, "noise": NOISE, "results": results, "noise_free": free, "fleet": fleet,
            "target_runs": tgt, "targets": targets(tgt, free, t)}  # fmt: skip


def upper_bound(k: int, n: int, confidence: float = 0.95) -> float:
    """The exact one-sided upper confidence bound of a proportion (Clopper-Pearson; ``1 - 0.05^(1/n)`` for k = 0)."""
    from scipy.stats import beta

    return 1.0 if k >= n else float(beta.ppf(confidence, k + 1, n - k))


def _judge(name, measured, limit, op):
    return judge(name, measured, "", limit, op)


def targets(tgt: dict, free: dict, t: dict) -> list[dict]:
    """The issue's targets for every risk level: contacts, progress, impulse against noise-free, ORCA's progress."""
    out = []
    ml = t["method"]
    if ml not in tgt:
        return out
    for r, per in tgt[ml].items():
        runs = sum(v["runs"] for v in per.values())
        k = sum(v["contacts"] for v in per.values())
        up = upper_bound(k, runs)
        head = f"{ml}, kalman, risk {r}"
        out.append(_judge(f"{head}: contacts in {runs} runs", k, 0, "=="))
        out.append(_judge(f"{head}: one-sided 95 % upper bound of the contact rate", up, 0.001, "<="))
        for sc, v in per.items():
            out.append(_judge(f"{head}, {sc}: progress", v["progress"], 0.955, ">="))
            out.append(_judge(f"{head}, {sc}: impulse over the noise-free run's",
                              v["impulse"] / free[ml][sc]["impulse"], 2.0, "<="))  # fmt: skip
            orca = tgt.get("orca/pyrvo", {}).get(r, {}).get(sc)
            if orca:
                out.append(_judge(f"{head}, {sc}: progress ahead of ORCA's (kalman, same risk)",
                                  v["progress"] - orca["progress"], 0.0, ">="))  # fmt: skip
    return out


def format_targets(part: dict) -> str:
    """The targets as plain text lines."""
    return "\n".join(f"  [{'met' if t['met'] else 'NOT MET'}] {t['target']}: {t['measured']:.4g} "
                     f"(limit {t['op']} {t['limit']:.4g})" for t in part["targets"])  # fmt: skip


def _pct(x) -> str:
    return f"{x * 100:.1f} %"


def render(part: dict) -> str:
    """The study's Markdown: pair tables per method, the fleet table, the targets, the frontier plot."""
    p = part["preset"]
    lines = [
        f"The paper's noise (sigma = {part['noise']} l^2), {p['seeds']} seeds per scenario and configuration; "
        "every combination of estimator (`none`: the latest sample, the paper; `kalman`: the re-weighted "
        "constant-velocity filter) and safety option (`margin k`: the simulators' `kappa = k`, k standard "
        "deviations of the estimate added to the combined radius; `risk` eps: the chance-constrained inflation "
        "`z_(1-eps) sqrt(lambda_max)`, `formulations/perception.md`; the decision's pairs (`fcca/dual`) take the "
        "disc that holds the truth, `formulations/decentralised.md`). Contact: runs with contact, with the 95 % "
        "Wilson interval; progress and impulse: means over the runs and the three scenarios; inconsistent: "
        "steps per run where the robots chose different sides. `cca-opt perception` runs the study.",
        "",
    ]
    for ml, per_e in part["results"].items():
        free = part["noise_free"][ml]
        lines += [f"**{ml}** (noise-free: progress "
                  + " / ".join(f"{free[sc]['progress']:.3f}" for sc in PAPER_SCENARIOS) + ", impulse "
                  + " / ".join(f"{free[sc]['impulse']:.2f}" for sc in PAPER_SCENARIOS) + ")", "",
                  "| estimator | safety | contact | 95 % interval | progress (90 / 180 / 135 deg) | impulse | "
                  "inconsistent |", "|---|---|---:|---|---|---:|---:|"]  # fmt: skip
        for e, per_s in per_e.items():
            for s, per_sc in per_s.items():
                runs = sum(v["runs"] for v in per_sc.values())
                k = sum(v["contacts"] for v in per_sc.values())
                lo, hi = wilson(k, runs)
                prog = " / ".join(f"{per_sc[sc]['progress']:.3f}" for sc in PAPER_SCENARIOS)
                imp = np.mean([v["impulse"] for v in per_sc.values()])
                inc = np.mean([v["inconsistent_steps"] for v in per_sc.values()])
                ci = f"{_pct(lo)}-{_pct(hi)}"
                lines.append(f"| {e} | {s} | {_pct(k / runs)} | {ci} | {prog} | {imp:.2f} | {inc:.2f} |")
        lines.append("")
    fl = p["fleet"]
    lines += [f"**Fleet: {fl['scenario']} N = {fl['n']}**, {fl['seeds']} seed(s), the paper's noise per observation",
              "", "| method | estimator | safety | runs with contact | contacts | max penetration | success | "
              "makespan / ideal | deadlocked |", "|---|---|---|---:|---:|---:|---:|---:|---:|"]  # fmt: skip
    for m, per_e in part["fleet"].items():
        for e, per_s in per_e.items():
            for s, v in per_s.items():
                lines.append(f"| {m} | {e} | {s} | {v['contact_runs']}/{v['runs']} | {v['contacts']} | "
                             f"{_pct(v['max_penetration'])} | {_pct(v['success_rate'])} | {v['makespan_ratio']:.2f} | "
                             f"{v['deadlocked']} |")  # fmt: skip
    t = p["targets"]
    lines += ["", f"Targets ({t['method']} with the estimator and the risk bound, {t['seeds']} seeds per scenario; the "
              "issue asks for 1,000):", ""]  # fmt: skip
    lines += [f"- [{'met' if x['met'] else 'NOT MET'}] {x['target']}: {x['measured']:.4g} (limit {x['op']} "
              f"{x['limit']:.4g})" for x in part["targets"]]  # fmt: skip
    lines += ["", "![Contact rate against progress](perception.png)"]
    return "\n".join(lines)


def _points(part, ml):
    out = []
    for e, per_s in part["results"][ml].items():
        for s, per_sc in per_s.items():
            runs = sum(v["runs"] for v in per_sc.values())
            k = sum(v["contacts"] for v in per_sc.values())
            out.append((e, s, k / runs, float(np.mean([v["progress"] for v in per_sc.values()]))))
    return out


def frontier(points) -> list:
    """The points no other point beats on both contact rate (lower) and progress (higher), by contact rate."""
    keep = [p for p in points if not any(q[2] <= p[2] and q[3] >= p[3] and (q[2], q[3]) != (p[2], p[3])
                                         for q in points)]  # fmt: skip
    return sorted(keep, key=lambda p: (p[2], -p[3]))


def plot(part: dict, outdir) -> dict:
    """Contact rate against progress, a point per estimator and safety option, each method's frontier.

    The progress axis starts a little below the least progress on any frontier; points
    further left (the largest margins, that stop the robots) are counted in the title.
    """
    from pathlib import Path

    from .plots import pyplot, save

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7.5, 5))
    markers = {"none": "o", "kalman": "s"}
    fronts = {ml: frontier(_points(part, ml)) for ml in part["results"]}
    # a configuration whose robots never came within the reaction radius has no progress (NaN): counted as hidden
    finite = [p[3] for fr in fronts.values() for p in fr if np.isfinite(p[3])]
    left = (min(finite) if finite else 0.0) - 0.01
    hidden = 0
    for c, ml in enumerate(part["results"]):
        colour = f"C{c}"
        for e, _s, rate, prog in _points(part, ml):
            if not prog >= left:
                hidden += 1
                continue
            ax.plot(prog, rate * 100, markers[e], color=colour, ms=5, alpha=0.7, mfc="none" if e == "none" else colour)
        fr = fronts[ml]
        ax.plot([p[3] for p in fr], [p[2] * 100 for p in fr], "-", color=colour, label=f"{ml} (frontier)")
    ax.plot([], [], "ko", mfc="none", label="estimator none")
    ax.plot([], [], "ks", label="estimator kalman")
    ax.set_xlim(left=left)
    ax.set_xlabel("progress (mean over the three scenarios)")
    ax.set_ylabel("runs with contact [%]")
    title = "Safety against progress under the paper's noise: each method's frontier"
    ax.set_title(title + (f"\n({hidden} configurations with progress below {left:.2f} not shown)" if hidden else ""),
                 fontsize=10)  # fmt: skip
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper left")
    return {"perception": save(fig, Path(outdir) / "perception.png")}
