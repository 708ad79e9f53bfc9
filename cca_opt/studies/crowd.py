"""Crowds in closed loop: CCA beside ORCA, the barrier certificates and plain VO (``cca-opt crowd-bench``): pure data.

Every run is one :func:`cca_opt.sim.simulate_fleet` (``tasks.fleet_task``), mapped by the
executor; the tables, the targets and the scaling fit are computed from the runs' metrics.
Each run times its own decisions per agent-step, so that the methods compare in one
invocation on one machine (two processes on two cores: each run has a core).
Rendered by :func:`format_tables` (the console) and :mod:`cca_opt.studies.render`.
"""

from __future__ import annotations

import math

import numpy as np

from .targets import judge
from .tasks import fleet_task

#: The methods side by side: label -> (method, backend, options).
METHODS = {"fcca/dual": ("fcca", "dual", {}), "orca/pyrvo": ("orca", "pyrvo", {"roadmap": False}),
           "barrier/clarabel": ("barrier", "clarabel", {}),
           "barrier-robotarium/clarabel": ("barrier", "clarabel", {"form": "robotarium"}),
           "vo/dual": ("vo", "dual", {}),
           "fcca-unicycle/dual": ("fcca", "dual", {"kinematics": "unicycle"}),
           "barrier-unicycle/clarabel": ("barrier", "clarabel", {"kinematics": "unicycle"}),
           "barrier-robotarium-unicycle/clarabel": ("barrier", "clarabel", {"kinematics": "unicycle",
                                                                           "form": "robotarium",
                                                                           "wheel_map": "robotarium"})}  # fmt: skip
#: Labels that run on some families only (the unicycles: the Robotarium swap and the circles; the Robotarium's own
#: unicycle certificates in its units only).
FAMILIES = {"fcca-unicycle/dual": ("robotarium", "circle", "circle_jittered"),
            "barrier-unicycle/clarabel": ("robotarium", "circle", "circle_jittered"),
            "barrier-robotarium-unicycle/clarabel": ("robotarium",)}  # fmt: skip
#: What each method runs with, printed beside its rows (every scenario's own units: RVO2's, or the Robotarium's).
PARAMETERS = {
    "fcca/dual": "the decision of formulations/decentralised.md: time step dt, the paper's cone (the obstacles': "
                 "the scenario's horizon, 10 s, Blocks 5 s), the scenario's neighbour distance and 10 neighbours for "
                 "the intent, right of way below 0.1 Vmax, the roundabout 0.3 rad right of the goal (not behind a "
                 "robot that leads the way)",
    "orca/pyrvo": "RVO2 through pyrvo, as its examples: time horizon 10 s (Blocks 5 s, Robotarium 2 s), the scenario's "
                  "neighbour distance, 10 neighbours, straight to the goal (as RVO2's Blocks; better than the roadmap "
                  "in the doorway: 75 % against 0 % of 16); Blocks: preferred velocities perturbed by up to 1e-4",
    "barrier/clarabel": "the barrier QP in its exact discrete-time form: linear h, gamma = 1/dt (scale-consistent)",
    "barrier-robotarium/clarabel": "the barrier QP as the Robotarium ships it: gamma = 100 on h^3 (tuned for its "
                                   "0.17 m robots)",
    "vo/dual": "plain velocity obstacles (every neighbour taken as keeping its velocity), the paper's cone",
    "fcca-unicycle/dual": "differential-drive robots: the decision on the points ahead (look-ahead 0.05 m and "
                          "3.6 rad/s in the Robotarium, half the radius and 2 Vmax/R elsewhere), the roundabout "
                          "0.2 rad, formulations/unicycle.md",
    "barrier-unicycle/clarabel": "the barrier QP (gamma = 1/dt) on the same points, radii and wheel map (the "
                                 "Robotarium's unicycle certificates work on the projected points too)",
    "barrier-robotarium-unicycle/clarabel": "the Robotarium's unicycle certificates as it ships them: gamma = 100 on "
                                            "h^3 on the points 0.05 m ahead, kept R_i + R_j + 2 l apart, its "
                                            "first-order map v = e.u, omega = e_perp.u / l (create_si_to_uni_mapping)",
}  # fmt: skip
#: CCA: the decentralised decision of ``formulations/decentralised.md``.
CCA = "fcca/dual"

#: The benchmark's presets: circle sizes, jittered seeds, Robotarium sizes, and the largest circle each baseline runs.
PRESETS = {
    "quick": {"circle": [2, 4, 8, 16, 32, 64], "jitter_seeds": 3, "robotarium": [4, 8, 16, 24],
              "others": {"crossing": 16, "crossing4": 16, "random_swap": 16, "doorway": [16, 32]},
              "largest": {"barrier/clarabel": 32, "barrier-robotarium/clarabel": 32, "vo/dual": 64,
                          "barrier-unicycle/clarabel": 32}},
    "full": {"circle": [2, 4, 8, 16, 32, 64, 128, 250], "jitter_seeds": 10, "robotarium": [4, 8, 16, 24],
             "others": {"crossing": 32, "crossing4": 32, "random_swap": 32, "doorway": [16, 32], "blocks": 100},
             "largest": {"barrier/clarabel": 64, "barrier-robotarium/clarabel": 64, "vo/dual": 128,
                         "barrier-unicycle/clarabel": 64}},
    "tiny": {"circle": [2, 4], "jitter_seeds": 1, "robotarium": [4], "others": {"crossing": 4},
             "largest": {"barrier/clarabel": 4, "barrier-robotarium/clarabel": 4, "vo/dual": 4,
                         "barrier-unicycle/clarabel": 4}},
}  # fmt: skip


def runs(preset: dict) -> list[dict]:
    """Every run of a preset: scenario, size, seed and method."""
    out = [r for r in _all_runs(preset) if r["family"] in FAMILIES.get(r["label"], (r["family"],))]
    return out


def _all_runs(preset: dict) -> list[dict]:
    out = []
    for label, (method, backend, options) in METHODS.items():
        largest = preset["largest"].get(label, math.inf)
        extra = {"options": options} if options else {}
        for n in preset["circle"]:
            if n > largest:
                continue
            out.append({"label": label, "family": "circle", "scenario": "circle", "n": n, "seed": 0,
                        "method": method, "backend": backend, **extra})  # fmt: skip
            for s in range(preset["jitter_seeds"]):
                out.append({"label": label, "family": "circle_jittered", "scenario": "circle_jittered", "n": n,
                            "seed": s, "method": method, "backend": backend, **extra})  # fmt: skip
        for n in preset["robotarium"]:
            out.append({"label": label, "family": "robotarium", "scenario": "robotarium", "n": n, "seed": 0,
                        "method": method, "backend": backend, **extra})  # fmt: skip
        for name, sizes in preset["others"].items():
            for n in [sizes] if isinstance(sizes, int) else sizes:
                if n <= largest:
                    out.append({"label": label, "family": name, "scenario": name, "n": n, "seed": 0,
                                "method": method, "backend": backend, **extra})  # fmt: skip
    return out


def _task(run: dict) -> dict:
    return fleet_task({k: run[k] for k in ("scenario", "n", "seed", "method", "backend", "options") if k in run})


def run_all(todo: list[dict], task, executor=None, desc: str = "crowd-bench: fleet runs") -> list[dict]:
    """Every run of ``todo`` through ``task`` (on ``executor``, or two local processes): its rows, metrics merged in."""
    from .executor import Executor

    own = executor is None
    ex = Executor(workers=None, progress=True) if own else executor
    try:
        done = ex.map(task, todo, desc=desc)
    finally:
        if own:
            ex.close()
    return [{**r, **d["metrics"], "step_time_mean": d["step_time_mean"], "step_time_median": d["step_time_median"]}
            for r, d in zip(todo, done)]  # fmt: skip


def run(preset: str | dict = "quick", executor=None) -> dict:
    """Every run of the preset, then the tables' rows, the targets and the scaling fits."""
    cfg = PRESETS[preset] if isinstance(preset, str) else preset
    todo = runs(cfg)
    rows = run_all(todo, _task, executor)
    return {"preset": cfg, "parameters": dict(PARAMETERS), "rows": rows, "summary": summary(rows),
            "scaling": scaling(rows), "targets": targets(rows)}


def aggregate(rows) -> dict:
    """Runs of one family, size and method as one summary row (:func:`summary`; the noisy benchmark's too).

    Success and step time averaged, deadlocks and contacts summed, the worst penetration, separation, makespan and
    p99 decision time, the median of the runs' median decision times, the other ratios averaged where finite.
    """

    def mean(key):
        vals = [r[key] for r in rows if r[key] is not None and np.isfinite(r[key])]
        return float(np.mean(vals)) if vals else math.nan

    return {
        "runs": len(rows),
        "success_rate": float(np.mean([r["success_rate"] for r in rows])),
        "deadlocked": int(sum(r["deadlocked"] for r in rows)),
        "collisions": int(sum(r["collisions"] for r in rows)),
        "max_penetration": float(max(r["max_penetration"] for r in rows)),
        "min_separation": float(min(r["min_separation"] for r in rows)),
        "makespan_ratio": float(max(r["makespan_ratio"] for r in rows)),
        "mean_time_to_goal_ratio": mean("mean_time_to_goal_ratio"),
        "path_length_ratio": mean("path_length_ratio"),
        "smoothness": mean("smoothness"),
        "decision_time_median": float(np.median([r["decision_time_median"] for r in rows])),
        "decision_time_p99": float(max(r["decision_time_p99"] for r in rows)),
        "step_time_mean": float(np.mean([r["step_time_mean"] for r in rows])),
    }


def summary(rows) -> dict:
    """Per family, size and method: the runs aggregated (rates averaged, worst cases kept)."""
    out: dict = {}
    keys = sorted({(r["family"], r["n"]) for r in rows}, key=lambda k: (k[0], k[1]))
    for fam, n in keys:
        for label in METHODS:
            sel = [r for r in rows if r["family"] == fam and r["n"] == n and r["label"] == label]
            if sel:
                out.setdefault(fam, {}).setdefault(str(n), {})[label] = aggregate(sel)
    return out


def power_fit(n, t) -> dict:
    """``t ~ a N^b`` by least squares on the logs: ``b``, ``a``, the residual and ``b``'s standard error.

    ``residual``: the root mean square of the logs' residuals over the degrees of freedom (``sqrt(SSR / (m - 2))``,
    a factor ``exp(residual)`` on a time); ``exponent_se`` its standard error of ``b``. Both None from two sizes,
    which a line passes through whatever their noise.
    """
    x, y = np.log(np.asarray(n, dtype=float)), np.log(np.asarray(t, dtype=float))
    b, a = np.polyfit(x, y, 1)
    m = len(x)
    if m < 3:
        return {"exponent": float(b), "a": float(math.exp(a)), "residual": None, "exponent_se": None}
    res = math.sqrt(float(np.sum((y - (a + b * x)) ** 2)) / (m - 2))
    return {"exponent": float(b), "a": float(math.exp(a)), "residual": res,
            "exponent_se": res / math.sqrt(float(np.sum((x - x.mean()) ** 2)))}  # fmt: skip


def scaling(rows) -> dict:
    """Per method: the time of a whole step against N on the circles, and the fitted exponent of ``t ~ N^b``.

    Robust to a slow sample: each run's time is the median of its steps after the first (``tasks.step_time``), each
    N's the median of its runs (the symmetric circle and the jittered seeds), and the fit (:func:`power_fit`, with
    its residual) is from N = 8 where three sizes reach it, else from every size.
    """
    out = {}
    for label in METHODS:
        pts = {}
        for r in rows:
            if r["label"] == label and r["family"] in ("circle", "circle_jittered") and r["n"] >= 2:
                pts.setdefault(r["n"], []).append(r.get("step_time_median", r["step_time_mean"]))
        if len(pts) < 2:
            continue
        n = np.array(sorted(pts), dtype=float)
        t = np.array([np.median(pts[k]) for k in sorted(pts)])
        big = n >= 8 if (n >= 8).sum() >= 3 else np.ones_like(n, bool)
        fit = power_fit(n[big], t[big])
        out[label] = {"n": n.tolist(), "seconds_per_step": t.tolist(), "runs": [len(pts[k]) for k in sorted(pts)],
                      "exponent": fit["exponent"], "exponent_se": fit["exponent_se"], "residual": fit["residual"],
                      "fitted_from": int(n[big][0]), "fitted_sizes": int(big.sum())}  # fmt: skip
    return out


def fit_text(s: dict) -> str:
    """A scaling fit in words: ``b = 1.02 +- 0.04 (residual 0.03, from N = 8, 4 sizes)``."""
    if s.get("residual") is None:
        return f"b = {s['exponent']:.2f} (from N = {s['fitted_from']}; {s.get('fitted_sizes', 2)} sizes: no residual)"
    return (f"b = {s['exponent']:.2f} +- {s['exponent_se']:.2f} (residual {s['residual']:.3f} in log t, from "
            f"N = {s['fitted_from']}, {s['fitted_sizes']} sizes)")


def _judge(name, measured, limit, op, unit=""):
    return judge(name, measured, unit, limit, op)


#: The decision time per agent-step over pyrvo's that the quick benchmark measured at the start of the flows' work
#: (docs/crowd_bench.json of commit c44e8d3: 13.9x); the target allows 1.2x of it.
TIME_BEFORE = 13.9
#: The closest pair of every CCA run, at least this share of its combined radius (unless the run starts closer).
CLEARANCE_TARGET = 1.05
#: Every circle's makespan, at most this many times the ideal.
CIRCLE_MAKESPAN = 1.5


def start_separation(row) -> float:
    """The closest pair at a run's start, over its combined radius (the scenario as the run built it)."""
    from ..sim.fleet_scenarios import get_fleet_scenario

    f = get_fleet_scenario(row["scenario"], n=row["n"], seed=row["seed"]).fleet
    p, r = f.positions, f.radius
    d = np.hypot(*(p[:, None, :] - p[None, :, :]).transpose(2, 0, 1)) / (r[:, None] + r[None, :])
    np.fill_diagonal(d, np.inf)
    return float(d.min()) if len(f) > 1 else math.inf


def targets(rows) -> list[dict]:
    """The targets of the crowd benchmark (the issue "Flows"): contacts, success, clearance, makespan, time."""
    out = []
    cca = [r for r in rows if r["label"] == CCA]
    if not cca:
        return out
    out.append(_judge("every CCA run: contacts (pairs and obstacles, continuous time)",
                      sum(r["collisions"] + r["obstacle_collisions"] for r in cca), 0, "=="))  # fmt: skip
    worst = min(cca, key=lambda r: r["success_rate"])
    out.append(_judge(f"every CCA run: success rate (worst: {worst['family']} N={worst['n']} seed {worst['seed']})",
                      worst["success_rate"], 1.0, ">="))  # fmt: skip
    judged = [r for r in cca if start_separation(r) >= CLEARANCE_TARGET]  # a run that starts closer is not judged
    if judged:
        w = min(judged, key=lambda r: r["min_separation"])
        out.append(_judge(f"every CCA run that starts farther apart: the closest pair over its combined radius "
                          f"(worst: {w['family']} N={w['n']} seed {w['seed']})", w["min_separation"],
                          CLEARANCE_TARGET, ">="))  # fmt: skip
    circ = [r for r in cca if r["family"] in ("circle", "circle_jittered")]
    if circ:
        w = max(circ, key=lambda r: r["makespan_ratio"])
        out.append(_judge(f"circles: makespan over ideal (worst: {w['family']} N={w['n']} seed {w['seed']})",
                          w["makespan_ratio"], CIRCLE_MAKESPAN, "<=", "x"))  # fmt: skip
    for fam in ("blocks", "doorway"):
        for n in sorted({r["n"] for r in cca if r["family"] == fam}):
            mine = [r for r in cca if r["family"] == fam and r["n"] == n]
            ref = [r for r in rows if r["family"] == fam and r["n"] == n and r["label"] == "barrier/clarabel"]
            if mine and ref:  # a run that does not finish is within nobody's
                t = _judge(f"{fam} N={n}: makespan within the centralised barrier QP's", mine[0]["makespan_ratio"],
                           ref[0]["makespan_ratio"], "<=", "x")
                out.append({**t, "met": bool(t["met"] and np.isfinite(mine[0]["makespan_ratio"]))})
    uni = [r for r in rows if r["label"] == "fcca-unicycle/dual"]
    if uni:
        out.append(_judge("every unicycle CCA run (Robotarium swap, circles): contacts on the arcs",
                          sum(r["collisions"] for r in uni), 0, "=="))  # fmt: skip
        w = min(uni, key=lambda r: r["success_rate"])
        out.append(_judge(f"every unicycle CCA run: success rate (worst: {w['family']} N={w['n']} seed {w['seed']})",
                          w["success_rate"], 1.0, ">="))  # fmt: skip
    d_cca = [r["decision_time_median"] for r in cca]
    d_orca = [r["decision_time_median"] for r in rows if r["label"] == "orca/pyrvo"]
    if d_orca:
        ratio = float(np.median(d_cca) / np.median(d_orca))
        out.append(_judge(f"decision time per agent-step over pyrvo's (medians of the runs), at most 1.2x the "
                          f"{TIME_BEFORE}x before", ratio, 1.2 * TIME_BEFORE, "<=", "x"))  # fmt: skip
    return out


def _fmt(x, kind="f"):
    if x is None or (isinstance(x, float) and not np.isfinite(x)):
        return "-" if x is None or np.isnan(x) else "inf"
    return f"{x * 100:.0f} %" if kind == "%" else f"{x:.2f}" if kind == "f" else f"{x * 1e6:.0f} us"


#: The text tables' columns after the method (:func:`row_text`): heading, width, the aggregate's key, format.
COLUMNS = (("runs", 5, "runs", None), ("success", 9, "success_rate", "%"), ("deadlock", 9, "deadlocked", None),
           ("contacts", 9, "collisions", None), ("max pen", 9, "max_penetration", "%"),
           ("min sep", 9, "min_separation", "f"), ("makespan", 9, "makespan_ratio", "f"),
           ("path", 7, "path_length_ratio", "f"), ("decision", 10, "decision_time_median", "us"))  # fmt: skip


def header_text(skip=()) -> str:
    """The headings of :data:`COLUMNS` but ``skip``, each right-aligned in its width."""
    return "".join(f"{h:>{w}}" for h, w, _, _ in COLUMNS if h not in skip)


def row_text(a: dict, skip=()) -> str:
    """One aggregate's cells of :data:`COLUMNS` but ``skip``."""
    return "".join(f"{a[k] if kind is None else _fmt(a[k], kind):>{w}}" for h, w, k, kind in COLUMNS if h not in skip)


def targets_text(targets) -> list[str]:
    """The targets' lines, met or not."""
    lines = []
    for t in targets:
        kind = "us" if t["unit"] == "s" else "f"
        unit = "" if t["unit"] in ("", "s") else " " + t["unit"]
        lines.append(f"  [{'met' if t['met'] else 'NOT MET'}] {t['target']}: {_fmt(t['measured'], kind)}{unit} "
                     f"(limit {t['op']} {_fmt(t['limit'], kind)}{unit})")  # fmt: skip
    return lines


def format_tables(res: dict) -> str:
    """The benchmark's tables, the scaling fits and the targets as plain text."""
    lines = []
    w = max([28] + [len(lab) + 1 for sizes in res["summary"].values() for m in sizes.values() for lab in m])
    for fam, sizes in res["summary"].items():
        lines += ["", f"{fam}: per method, aggregated over the runs (success mean; contacts summed; penetration, "
                      "separation and makespan the worst)", f"{'N':>4} {'method':<{w}}{header_text()}"]  # fmt: skip
        for n, methods in sizes.items():
            lines += [f"{n:>4} {label:<{w}}{row_text(a)}" for label, a in methods.items()]
    lines += ["", "Parameters"] + [f"  {label:<{w}} {text}" for label, text in res.get("parameters", {}).items()]
    lines += ["", "Time of a whole step against N on the circles (every robot's decision; each N the median of its "
              "runs, each run's the median of its steps), fit t ~ N^b from N >= 8 (from the smallest below three "
              "sizes)"]  # fmt: skip
    for label, s in res["scaling"].items():
        pts = ", ".join(f"{int(n)}: {t * 1e3:.2f} ms" for n, t in zip(s["n"], s["seconds_per_step"]))
        lines.append(f"  {label:<{w}} {fit_text(s)}   ({pts})")
    return "\n".join(lines + ["", "Targets"] + targets_text(res["targets"]))
