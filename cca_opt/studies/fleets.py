"""The report's fleet part: CCA beside ORCA, the barrier certificates and plain VO on small crowds.

The runs, the tables' rows, the scaling fit and the targets are those of the crowd
benchmark (:mod:`cca_opt.studies.crowd`) on the report's smaller preset (the config's
``"fleets"`` entry); the pictures are one jittered circle per method, drawn side by side.
"""

from __future__ import annotations

import math

import numpy as np

from . import crowd
from .plots import pyplot, save

#: The methods drawn side by side in the report's picture.
PICTURED = ("fcca/dual", "orca/pyrvo", "barrier/clarabel")

_COLUMNS = ("runs", "success", "deadlocked", "contacts", "max penetration", "min separation (share of R_i + R_j)",
            "makespan / ideal", "path / straight", "decision [us]")  # fmt: skip


def run(cfg: dict, ex, progress: bool = True) -> dict:
    """The crowd runs of ``cfg["fleets"]`` on the executor, and the picture's runs."""
    part = crowd.run(cfg["fleets"], ex)
    pic = cfg["fleets"]["picture"]
    todo = [{"scenario": pic["scenario"], "n": pic["n"], "seed": pic["seed"], "method": crowd.METHODS[lab][0],
             "backend": crowd.METHODS[lab][1]} for lab in PICTURED]  # fmt: skip
    done = ex.map(_picture_task, todo, desc="fleets: pictured runs")
    part["pictures"] = {lab: d for lab, d in zip(PICTURED, done)}
    return part


def _picture_task(args: dict) -> dict:
    """One run's positions, goals and metrics, as plain arrays (what the picture needs, and JSON can hold)."""
    from ..sim.simulate_fleet import simulate_fleet

    res = simulate_fleet(args["scenario"], args["method"], args["backend"], seed=args["seed"], n=args["n"])
    f = res.scenario.fleet
    goals = np.full((f.n, 2), np.nan) if f.goals is None else np.where(f.has_goal[:, None], f.goals, np.nan)
    return {"run": args, "positions": res.trajectory.positions[::2].tolist(), "radius": f.radius.tolist(),
            "goals": goals.tolist(), "metrics": res.metrics}  # fmt: skip


def _pct(x) -> str:
    return "-" if x is None or not np.isfinite(x) else f"{x * 100:.0f} %"


def _num(x, digits=2) -> str:
    return "-" if x is None or not np.isfinite(x) else f"{x:.{digits}f}"


def table(summary: dict) -> list[str]:
    """One Markdown table per scenario family: a row per size and method."""
    lines = []
    for fam, sizes in summary.items():
        lines += [f"**{fam}**", "", "| N | method | " + " | ".join(_COLUMNS) + " |",
                  "|---:|---|" + "---:|" * len(_COLUMNS)]  # fmt: skip
        for n, methods in sizes.items():
            for lab, a in methods.items():
                cells = [str(a["runs"]), _pct(a["success_rate"]), str(a["deadlocked"]), str(a["collisions"]),
                         _pct(a["max_penetration"]), _num(a["min_separation"], 3), _num(a["makespan_ratio"]),
                         _num(a["path_length_ratio"]), f"{a['decision_time_median'] * 1e6:.0f}"]  # fmt: skip
                lines.append(f"| {n} | {lab} | " + " | ".join(cells) + " |")
        lines.append("")
    return lines


def _sentences(part: dict) -> list[str]:
    """What the rows say, computed from them: where each method reached every goal without contact."""
    out = []
    for lab in crowd.METHODS:
        rows = [r for r in part["rows"] if r["label"] == lab]
        if not rows:
            continue
        clean = [r for r in rows if r["success_rate"] == 1.0 and r["collisions"] == 0]
        stuck = sorted({f"{r['family']} {r['n']}" for r in rows if r["deadlocked"] > 0})
        touch = sorted({f"{r['family']} {r['n']}" for r in rows if r["collisions"] > 0})
        s = f"- **{lab}**: {len(clean)} of {len(rows)} runs bring every robot home without a contact"
        if stuck:
            s += "; deadlocks in " + ", ".join(stuck)
        if touch:
            s += "; contacts in " + ", ".join(touch)
        out.append(s + ".")
    return out


def render(part: dict) -> str:
    """The part's Markdown: what was run, the tables, the scaling fit, the targets and the picture."""
    p = part["preset"]
    lines = [
        "Closed-loop crowds with `cca-opt crowd` scenarios, noise-free, every robot deciding for itself at "
        "every step (`cca_opt.sim.simulate_fleet`). CCA is `fcca/dual`: each robot keeps every pair's share of the "
        "line that separates the pair over the step (the safety theorem of `formulations/decentralised.md`), "
        "and within those the pairwise FCCA pieces (the paper's cone), relaxed when they have no common point. "
        "Beside them: ORCA (pyrvo, the RVO2 library), the barrier-certificate "
        "QP of the Robotarium (Clarabel) and plain velocity obstacles (`vo/dual`, no reciprocity). "
        f"Sizes: circles N = {', '.join(map(str, p['circle']))} (symmetric and {p['jitter_seeds']} jittered "
        f"seeds), the Robotarium arena N = {', '.join(map(str, p['robotarium']))}, and "
        + ", ".join(f"{k} N = {v if isinstance(v, int) else ', '.join(map(str, v))}" for k, v in p["others"].items())
        + ". The metric definitions are in `formulations/fleet_metrics.md`; `cca-opt crowd-bench` runs the "
        "larger benchmark.",
        "",
        *_sentences(part),
        "",
        *table(part["summary"]),
        "Time of a whole step (every robot's decision) against N on the circles, fit t ~ N^b (each N the median "
        "of its runs, each run's the median of its steps after the first):",
        "",
    ]
    for lab, s in part["scaling"].items():
        pts = ", ".join(f"{int(n)}: {t * 1e3:.2f} ms" for n, t in zip(s["n"], s["seconds_per_step"]))
        lines.append(f"- {lab}: {crowd.fit_text(s)}; {pts}")
    lines += ["", "Targets (measured in this run):", ""]
    for t in part["targets"]:
        scale = 1e6 if t["unit"] == "s" else 1.0
        unit = " us" if t["unit"] == "s" else (" " + t["unit"] if t["unit"] else "")
        lines.append(f"- [{'met' if t['met'] else 'NOT MET'}] {t['target']}: {t['measured'] * scale:.3g}{unit} "
                     f"(limit {t['op']} {t['limit'] * scale:.3g}{unit})")  # fmt: skip
    pic = part["preset"]["picture"]
    lines += ["", f"![{pic['scenario']} N={pic['n']}: CCA, ORCA and barrier certificates](fleets.png)", "",
              *(["![Time of a step against N](fleet_scaling.png)"] if part["scaling"] else [])]  # fmt: skip
    return "\n".join(lines)


def plot(part: dict, outdir) -> dict:
    """The side-by-side picture and the scaling plot; ``{name: file}``."""
    from pathlib import Path

    from matplotlib.patches import Circle

    plt = pyplot()
    outdir = Path(outdir)
    pics = part["pictures"]
    fig, axes = plt.subplots(1, len(pics), figsize=(4.2 * len(pics), 4.6))
    for ax, (lab, d) in zip(np.atleast_1d(axes), pics.items()):
        pos = np.asarray(d["positions"])
        goals = np.asarray(d["goals"])
        n = pos.shape[1]
        colours = plt.get_cmap("hsv")(np.linspace(0, 1, n, endpoint=False))
        for i in range(n):
            ax.plot(pos[:, i, 0], pos[:, i, 1], "-", color=colours[i], lw=0.8)
            ax.add_patch(Circle(pos[-1, i], d["radius"][i], fill=False, color=colours[i], lw=0.8))
            if np.all(np.isfinite(goals[i])):
                ax.plot(*goals[i], "x", color=colours[i], ms=4)
        m = d["metrics"]
        span = "-" if not math.isfinite(m["makespan_ratio"]) else f"{m['makespan_ratio']:.2f}x"
        ax.set_title(f"{lab}\narrived {m['arrived']}/{m['robots']}, makespan {span}, contacts {m['collisions']}",
                     fontsize=9)  # fmt: skip
        ax.set_aspect("equal")
        ax.grid(alpha=0.3)
        ax.set_xlabel("x [m]")
    np.atleast_1d(axes)[0].set_ylabel("y [m]")
    pic = part["preset"]["picture"]
    fig.suptitle(f"{pic['scenario']}, N = {pic['n']}, seed {pic['seed']}: the same start, three controllers",
                 fontsize=10)  # fmt: skip
    out = {"fleets": save(fig, outdir / "fleets.png")}
    if not part["scaling"]:
        return out
    fig, ax = plt.subplots(figsize=(6, 4))
    for lab, s in part["scaling"].items():
        ax.loglog(s["n"], np.asarray(s["seconds_per_step"]) * 1e3, "o-", label=f"{lab} (b = {s['exponent']:.2f})")
    sizes = sorted({int(n) for s in part["scaling"].values() for n in s["n"]})
    ax.set_xticks(sizes, [str(n) for n in sizes])
    ax.minorticks_off()
    ax.set_xlabel("robots N")
    ax.set_ylabel("time of a whole step [ms]")
    ax.set_title("Every robot's decision in one step, on the circles")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    out["fleet_scaling"] = save(fig, outdir / "fleet_scaling.png")
    return out
