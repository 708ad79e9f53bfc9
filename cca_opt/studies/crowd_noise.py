"""Crowds under noise, delay and unsynchronised clocks (``cca-opt crowd-bench --noise``): pure data.

Every run is one :func:`cca_opt.sim.simulate_fleet` (``tasks.fleet_task``) judged from the true
positions in continuous time. Each scenario runs under every condition (the paper's noise, a
fixed sensor, one period of latency, unsynchronised phases) and noise-free, so that the targets
compare each condition with the same scenario's noise-free run. CCA beside ORCA with the same
estimates and the barrier certificates decentralised (each robot its own QP from its own
estimates); the centralised barrier QP sees the truth and runs noise-free only, as the
reference of what full coordination reaches. Rendered by :func:`format_tables` and
:mod:`cca_opt.studies.pages`.
"""

from __future__ import annotations

import math

import numpy as np

from .crowd import aggregate, header_text, row_text, run_all, targets_text
from .targets import judge
from .tasks import fleet_task

#: The conditions: name -> the simulator's arguments (the Robotarium's own sensor is 0.01 m).
CONDITIONS = {
    "noise-free": {},
    "paper noise": {"noise": 0.05, "estimator": "kalman"},
    "sensor": {"sigma": 0.05, "estimator": "kalman"},
    "latency": {"latency": 1},
    "unsynchronised": {"clocks": "unsynchronised"},
}
#: A scenario's own sensor, where it is not 0.05 m.
SENSOR = {"robotarium": 0.01}
#: The methods side by side: label -> (method, backend, options, the conditions it runs under).
METHODS = {
    "fcca/dual": ("fcca", "dual", {}, tuple(CONDITIONS)),
    "orca/pyrvo": ("orca", "pyrvo", {"roadmap": False}, tuple(CONDITIONS)),
    "barrier-decentralised": ("barrier", "auto", {"scope": "decentralised"}, tuple(CONDITIONS)),
    "barrier/clarabel (centralised, the truth)": ("barrier", "clarabel", {}, ("noise-free",)),
}
#: What each method runs with, printed beside its rows.
PARAMETERS = {
    "fcca/dual": "the decision of formulations/decentralised.md with its default risk (0.01 per pair and step under "
                 "noise: each robot's estimate of each neighbour taken within k = sqrt(2 ln(2/eps)) standard "
                 "deviations of the error should the neighbour be within reach), told the latency (one period "
                 "late, also its own last position: the rows its neighbours kept bound how far they came) and "
                 "the clocks; "
                 "time step dt, the paper's cone, 10 neighbours",
    "orca/pyrvo": "RVO2 through pyrvo as its examples (time horizon 10 s, the scenario's neighbour distance, 10 "
                  "neighbours), each robot's query from its own estimates with its radius grown by the largest "
                  "risk-bounded inflation over its neighbours (the same risk)",
    "barrier-decentralised": "the barrier certificates of Wang, Ames and Egerstedt 2017 decentralised: each robot its "
                             "own QP with its share (by speed limits) of every pair's discrete barrier (linear h, "
                             "gamma = 1/dt), from its own estimates, the safety distance grown by its error bound",
    "barrier/clarabel (centralised, the truth)": "the centralised barrier QP (linear h, gamma = 1/dt): one program "
                                                 "for the fleet, seeing every robot as it is; the reference of full "
                                                 "coordination, noise-free only",
}
#: The presets: scenarios (family -> sizes), seeds per scenario and condition.
PRESETS = {
    "quick": {"circle": [16, 32], "circle_jittered": [16, 32], "random_swap": [16], "crossing": [16],
              "doorway": [16], "robotarium": [24], "seeds": 3, "scenes": 300},
    "full": {"circle": [16, 32, 64], "circle_jittered": [16, 32, 64], "random_swap": [16], "crossing": [16],
             "doorway": [16], "robotarium": [24], "seeds": 10, "scenes": 1000},
    "tiny": {"circle": [4], "circle_jittered": [], "random_swap": [], "crossing": [], "doorway": [],
             "robotarium": [4], "seeds": 1, "scenes": 10},
}  # fmt: skip
CCA = "fcca/dual"
#: The noisy decision's time per agent-step over pyrvo's may be at most this factor of the noise-free one's.
TIME_FACTOR = 1.2
#: A condition's makespan may be at most this factor of the same scenario's noise-free run's.
MAKESPAN_FACTOR = 1.25


def runs(preset: dict) -> list[dict]:
    """Every run of a preset: scenario, size, seed, condition and method."""
    out = []
    for label, (method, backend, options, conditions) in METHODS.items():
        for fam in ("circle", "circle_jittered", "random_swap", "crossing", "doorway", "robotarium"):
            for n in preset.get(fam, []):
                for cond in conditions:
                    args = dict(CONDITIONS[cond])
                    if "sigma" in args and fam in SENSOR:
                        args["sigma"] = SENSOR[fam]
                    opts = dict(options)
                    for key in ("latency", "clocks"):  # the simulator's own arguments, passed with the options
                        if key in args:
                            opts[key] = args.pop(key)
                    for seed in range(preset["seeds"]):
                        out.append({"label": label, "family": fam, "scenario": fam, "n": n, "seed": seed,
                                    "condition": cond, "method": method, "backend": backend, "options": opts,
                                    **args})  # fmt: skip
    return out


def _task(run: dict) -> dict:
    keys = ("scenario", "n", "seed", "method", "backend", "options", "noise", "sigma", "estimator")
    return fleet_task({k: run[k] for k in keys if k in run})


def run(preset: str | dict = "quick", executor=None) -> dict:
    """Every run of the preset, then the tables' rows and the targets."""
    from . import disagreement

    cfg = PRESETS[preset] if isinstance(preset, str) else preset
    rows = run_all(runs(cfg), _task, executor, "crowd-bench --noise: fleet runs")
    one_step = disagreement.run(cfg.get("scenes", 300))
    return {"preset": cfg, "conditions": CONDITIONS, "parameters": dict(PARAMETERS), "rows": rows,
            "summary": summary(rows), "disagreement": one_step, "targets": targets(rows, one_step)}  # fmt: skip


def summary(rows) -> dict:
    """Per family, size, condition and method: the runs aggregated (rates averaged, worst cases kept)."""
    out: dict = {}
    keys = sorted({(r["family"], r["n"]) for r in rows}, key=lambda k: (k[0], k[1]))
    for fam, n in keys:
        for cond in CONDITIONS:
            for label in METHODS:
                sel = [r for r in rows if r["family"] == fam and r["n"] == n and r["label"] == label
                       and r["condition"] == cond]  # fmt: skip
                if sel:
                    out.setdefault(fam, {}).setdefault(str(n), {}).setdefault(cond, {})[label] = aggregate(sel)
    return out


def _worst(rows, key, pick=max):
    return pick(rows, key=lambda r: r[key]) if rows else None


def targets(rows, one_step: dict | None = None) -> list[dict]:
    """The noisy benchmark's targets (the issue "Safe on real robots", §3); ``one_step``: the disagreement study's."""
    out = []
    if one_step is not None:
        out.append(judge(f"one step of {one_step['scenes']} dense random fleets, every robot's errors of its bound's "
                         "size in the worst directions: overlaps (true positions, continuous time)",
                         one_step["overlaps"], "", 0, "=="))  # fmt: skip
    cca = [r for r in rows if r["label"] == CCA and r["condition"] != "noise-free"]
    if not cca:
        return out
    out.append(judge("every CCA run under noise, delay or unsynchronised clocks: contacts (true positions, "
                     "continuous time)", sum(r["collisions"] + r["obstacle_collisions"] for r in cca), "", 0,
                     "=="))  # fmt: skip
    w = _worst(cca, "success_rate", min)
    out.append(judge(f"every such CCA run: success rate (worst: {w['family']} N={w['n']} {w['condition']} seed "
                     f"{w['seed']})", w["success_rate"], "", 1.0, ">="))  # fmt: skip
    free = {(r["family"], r["n"], r["seed"]): r["makespan_ratio"] for r in rows
            if r["label"] == CCA and r["condition"] == "noise-free"}  # fmt: skip
    ratios = []
    for r in cca:
        base = free.get((r["family"], r["n"], r["seed"]))
        if base is not None and math.isfinite(base):
            ratios.append((r["makespan_ratio"] / base if math.isfinite(r["makespan_ratio"]) else math.inf, r))
    if ratios:
        worst, r = max(ratios, key=lambda x: x[0])
        out.append(judge(f"every such CCA run: makespan over the same scenario's noise-free run (worst: "
                         f"{r['family']} N={r['n']} {r['condition']} seed {r['seed']})", worst, "x",
                         MAKESPAN_FACTOR, "<="))  # fmt: skip
    def times(label, noisy):
        return [r["decision_time_median"] for r in rows if r["label"] == label and (r["condition"] != "noise-free")
                == noisy]  # fmt: skip

    mine_free, orca_free, mine_noisy, orca_noisy = times(CCA, False), times("orca/pyrvo", False), times(CCA, True), \
        times("orca/pyrvo", True)  # fmt: skip
    if mine_free and orca_free and orca_noisy:
        before = float(np.median(mine_free) / np.median(orca_free))
        now = float(np.median(mine_noisy) / np.median(orca_noisy))
        out.append(judge(f"decision time per agent-step over pyrvo's under the conditions, at most {TIME_FACTOR}x the "
                         f"noise-free run's ({before:.1f}x)", now, "x", TIME_FACTOR * before, "<="))  # fmt: skip
    return out


#: The crowd tables' columns that the noisy benchmark leaves out.
SKIP = ("deadlock", "path")


def format_tables(res: dict) -> str:
    """The benchmark's tables and targets as plain text."""
    lines = []
    w = max([28] + [len(lab) + 1 for lab in METHODS])
    for fam, sizes in res["summary"].items():
        lines += ["", f"{fam}: per condition and method (success mean; contacts summed; penetration, separation and "
                      "makespan the worst)",
                  f"{'N':>4} {'condition':<15}{'method':<{w}}{header_text(SKIP)}"]  # fmt: skip
        for n, conds in sizes.items():
            for cond, methods in conds.items():
                lines += [f"{n:>4} {cond:<15}{label:<{w}}{row_text(a, SKIP)}" for label, a in methods.items()]
    lines += ["", "Conditions"] + [f"  {c:<15} {args or 'none'}" for c, args in res["conditions"].items()]
    lines += ["", "Parameters"] + [f"  {label:<{w}} {text}" for label, text in res.get("parameters", {}).items()]
    return "\n".join(lines + ["", "Targets"] + targets_text(res["targets"]))
