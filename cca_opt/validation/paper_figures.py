"""The paper's Figs. 7-9 reproduced (report part 2).

- Fig. 7: progress and impulse, mean and standard deviation of 10 noisy runs per
  method and scenario.
- Fig. 8: time of one 20-s simulation against the search resolution for the FCCA
  and DCCA grids, with the least-squares fit ``f(x) = a x^b + c``; the optimisation
  backends' times as horizontal lines.
- Fig. 9: FCCA grid performance against the resolution, the exact optimum's as its limit.
"""

from __future__ import annotations

import time

import numpy as np

from ..sim import PAPER_SCENARIOS, simulate
from ._plot import pyplot, save
from .tasks import sim_task

#: The paper's numbers (Abe & Matsuo 2004, §5.5).
PAPER = {
    "fig8_b_fcca": 3.59,
    "fig8_b_dcca": 1.99,
    "scca_seconds_per_simulation": 0.007,
    "fcca_realtime_resolution_below": 5,
    "machine": "Pentium 4, 2.4 GHz",
}

#: Methods of Fig. 7: the paper's three (grids at resolution 16, the analytic SCCA) and the
#: optimisation backends.
FIG7_CONFIGS = {
    "FCCA grid-16": ("fcca", "grid", {"resolution": 16}),
    "DCCA grid-16": ("dcca", "grid", {"resolution": 16}),
    "SCCA analytic": ("scca", "analytic", {}),
    "FCCA clarabel (exact)": ("fcca", "clarabel", {}),
    "FCCA ipopt": ("fcca", "ipopt", {}),
    "DCCA clarabel (paper)": ("dcca", "clarabel", {}),
    "DCCA clarabel (nearest)": ("dcca", "clarabel", {"relative": "nearest"}),
}

#: Lines drawn on Fig. 8: the time of one simulation with each optimisation backend.
FIG8_LINES = {
    "FCCA clarabel": ("fcca", "clarabel", {}),
    "FCCA cvxpy": ("fcca", "cvxpy", {}),
    "FCCA ipopt": ("fcca", "ipopt", {}),
    "DCCA clarabel": ("dcca", "clarabel", {}),
    "SCCA analytic": ("scca", "analytic", {}),
}


def _stats(values) -> dict:
    v = np.asarray(values, dtype=float)
    return {"mean": float(np.nanmean(v)), "std": float(np.nanstd(v)), "n": int(np.isfinite(v).sum())}


#: The paper's three methods as Fig. 7 runs them; its claim about their spread is also
#: checked on ``fig7_check_runs`` seeds, since 10 runs cannot order standard deviations.
FIG7_PAPER = {"FCCA": "FCCA grid-16", "DCCA": "DCCA grid-16", "SCCA": "SCCA analytic"}
_BOOTSTRAP = 2000


def fig7(cfg: dict, executor) -> dict:
    """10 runs per (method, scenario): mean and std of progress and impulse.

    The paper's three methods also run on ``cfg["fig7_check_runs"]`` seeds (the first
    ``fig7_runs`` of them are the table's), for the check of the paper's statement that
    SCCA's standard deviation is the largest.
    """
    runs = cfg["fig7_runs"]
    check = max(runs, cfg.get("fig7_check_runs", runs))
    n_of = {lab: (check if lab in FIG7_PAPER.values() else runs) for lab in FIG7_CONFIGS}
    tasks = [
        {"scenario": sc, "method": m, "backend": b, "options": o, "seed": s, "noise": 0.05}
        for label, (m, b, o) in FIG7_CONFIGS.items()
        for sc in PAPER_SCENARIOS
        for s in range(n_of[label])
    ]
    flat = executor.map(sim_task, tasks, desc="fig7")
    out, samples, i = {}, {}, 0
    for label in FIG7_CONFIGS:
        out[label] = {}
        for sc in PAPER_SCENARIOS:
            ms = flat[i : i + n_of[label]]
            i += n_of[label]
            samples[label, sc] = {k: [m[k] for m in ms] for k in ("progress", "impulse")}
            out[label][sc] = {k: _stats(samples[label, sc][k][:runs]) for k in ("progress", "impulse")}
            out[label][sc]["collisions"] = int(sum(m["collided"] for m in ms[:runs]))
    return {
        "runs": runs,
        "check_runs": check,
        "noise": 0.05,
        "results": out,
        "claims": _fig7_claims(out, samples, runs, check),
    }


def std_ratio(x, others, n_boot: int = _BOOTSTRAP, seed: int = 7) -> dict:
    """``std(x) / max(std(o) for o in others)`` with a seeded percentile-bootstrap 95 % interval."""
    x = np.asarray(x, float)
    others = [np.asarray(o, float) for o in others]
    ratio = float(np.std(x) / max(np.std(o) for o in others))
    rng = np.random.default_rng(seed)

    def boot(v):
        return np.std(v[rng.integers(0, len(v), size=(n_boot, len(v)))], axis=1)

    with np.errstate(divide="ignore", invalid="ignore"):
        r = boot(x) / np.max([boot(o) for o in others], axis=0)
    r = r[np.isfinite(r)]
    lo, hi = np.percentile(r, [2.5, 97.5]) if r.size else (np.nan, np.nan)
    return {"ratio": ratio, "ci95": [float(lo), float(hi)]}


def _verdict(ci) -> str:
    """``agrees`` if the interval of the ratio lies above 1, ``differs`` below, else ``undecided``."""
    return "agrees" if ci[0] > 1 else "differs" if ci[1] < 1 else "undecided"


def _fig7_claims(out, samples, runs: int, check: int) -> list[dict]:
    """The paper's statements about Fig. 7, checked on our runs.

    "In each graph plot, the standard deviation of the SCCA method is larger than that of
    the FCCA method and the DCCA method": for each scenario and evaluation, the ratio of
    SCCA's standard deviation to the larger of FCCA's and DCCA's, on the table's ``runs``
    and on ``check`` runs with a bootstrap interval; ``holds`` is the verdict on ``check``.
    """
    f, d, s = FIG7_PAPER["FCCA"], FIG7_PAPER["DCCA"], FIG7_PAPER["SCCA"]
    claims = []
    for key in ("progress", "impulse"):
        for sc in PAPER_SCENARIOS:
            x, others = samples[s, sc][key], [samples[f, sc][key], samples[d, sc][key]]
            few = std_ratio(x[:runs], [o[:runs] for o in others])
            many = std_ratio(x, others)
            std = {m: float(np.std(samples[lab, sc][key])) for m, lab in FIG7_PAPER.items()}
            claims.append(
                {
                    "claim": f"{sc}: SCCA's standard deviation of {key} is larger than FCCA's and DCCA's",
                    "kind": "std",
                    "evaluation": key,
                    "scenario": sc,
                    "ratio_runs": few["ratio"],
                    "ratio_check": many["ratio"],
                    "ci95_check": many["ci95"],
                    "std_check": std,
                    "verdict": _verdict(many["ci95"]),
                    "holds": _verdict(many["ci95"]) == "agrees",
                    "detail": (
                        f"std ratio SCCA / max(FCCA, DCCA): {few['ratio']:.2f} on {runs} runs, "
                        f"{many['ratio']:.2f} [{many['ci95'][0]:.2f}, {many['ci95'][1]:.2f}] on {check} "
                        f"(SCCA {std['SCCA']:.3f}, FCCA {std['FCCA']:.3f}, DCCA {std['DCCA']:.3f})"
                    ),
                }
            )
    fm, dm = (out[f]["orthogonal"]["progress"]["mean"], out[d]["orthogonal"]["progress"]["mean"])
    claims.append(
        {
            "claim": "orthogonal (case 1): DCCA's progress is poor, below FCCA's",
            "kind": "mean",
            "verdict": "agrees" if dm < fm else "differs",
            "holds": bool(dm < fm),
            "detail": f"DCCA grid {dm:.3f}, FCCA grid {fm:.3f} ({runs} runs)",
        }
    )
    return claims


def _fig7_discussion(f7) -> str:
    """Why our spread of SCCA differs from the paper's, from the numbers of this run."""
    std_claims = [c for c in f7["claims"] if c["kind"] == "std"]
    counts = {v: sum(c["verdict"] == v for c in std_claims) for v in ("agrees", "differs", "undecided")}
    n = f7["runs"]
    why = (
        " Where ours differs, the "
        "reason we see is the SCCA rule itself as the model page reads it: both robots always "
        "run at Vmax and turn by the same angle onto a CVO edge, so perception noise moves only "
        "that angle, while the grid searches also choose each robot's speed and snap it to the "
        "lattice, which noise moves too. The paper does not give the lattice resolution or the "
        "number of decisions behind Fig. 7 (we use a = 16), nor how its SCCA picks between the "
        "two edges step by step; an SCCA that flips between edges would spread more than ours "
        "(its inconsistent steps are in part 4)."
    )
    return (
        f"The paper's statement that SCCA has the largest standard deviation in every plot: on "
        f"{f7['check_runs']} runs per scenario it agrees in {counts['agrees']}, differs in "
        f"{counts['differs']} and is undecided (the 95 % bootstrap interval of the ratio contains 1) "
        f"in {counts['undecided']} of the {len(std_claims)} plots. With {n} runs, as in the paper, a "
        f"sample standard deviation has a relative standard error of about "
        f"{100 / np.sqrt(2 * (n - 1)):.0f} %, so an ordering of the three methods' spreads "
        f"read off {n} runs is mostly noise, ours and the paper's alike." + (why if counts["differs"] else "")
    )


def _time_sim(method, backend, options, repeats: int) -> float:
    """Median wall time of one 20-s paper simulation (orthogonal, seed 0, paper noise), in this process."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        simulate("orthogonal", method, backend, seed=0, noise=0.05, **options)
        times.append(time.perf_counter() - start)
    return float(np.median(times))


def fit_power(x, y) -> dict:
    """Least-squares fit of ``f(x) = a x^b + c`` (``a, c >= 0``)."""
    from scipy.optimize import curve_fit

    x, y = np.asarray(x, float), np.asarray(y, float)

    def f(x, a, b, c):
        return a * np.power(x, b) + c

    p0 = (max(y[-1], 1e-9) / x[-1] ** 2, 2.0, max(y.min(), 0.0))
    (a, b, c), _ = curve_fit(f, x, y, p0=p0, bounds=([0, 0, 0], [np.inf, 8, np.inf]), maxfev=20000)
    return {"a": float(a), "b": float(b), "c": float(c)}


def fig8(cfg: dict) -> dict:
    """Simulation time against resolution, timed serially in this process."""
    rep = cfg["fig8_repeats"]
    simulate("orthogonal", "fcca", "grid", seed=0, resolution=2)  # warm-up: imports, caches
    out = {"repeats": rep, "scenario": "orthogonal", "seed": 0, "noise": 0.05}
    for method, key in (("fcca", "fig8_fcca_resolutions"), ("dcca", "fig8_dcca_resolutions")):
        res = list(cfg[key])
        t = [_time_sim(method, "grid", {"resolution": a}, rep) for a in res]
        out[method] = {"resolutions": res, "seconds": t, "fit": fit_power(res, t)}
    lines = {}
    for label, (m, b, o) in FIG8_LINES.items():
        simulate("orthogonal", m, b, seed=0, **o)  # warm-up: build the solver once
        lines[label] = _time_sim(m, b, o, max(rep, 3))
    out["backends"] = lines
    out["paper"] = PAPER
    return out


def fig9(cfg: dict, executor) -> dict:
    """FCCA grid progress and impulse against the resolution; the exact optimum's as the limit."""
    runs, res = cfg["fig9_runs"], list(cfg["fig9_resolutions"])
    configs = [("grid", {"resolution": a}) for a in res] + [("clarabel", {})]
    tasks = [
        {"scenario": sc, "method": "fcca", "backend": b, "options": o, "seed": s, "noise": 0.05}
        for b, o in configs
        for sc in PAPER_SCENARIOS
        for s in range(runs)
    ]
    flat = executor.map(sim_task, tasks, desc="fig9")
    out, i = {"runs": runs, "resolutions": res, "grid": {}, "exact": {}}, 0
    for b, _ in configs:
        for sc in PAPER_SCENARIOS:
            ms = flat[i : i + runs]
            i += runs
            entry = {k: _stats([m[k] for m in ms]) for k in ("progress", "impulse")}
            if b == "grid":
                out["grid"].setdefault(sc, []).append(entry)
            else:
                out["exact"][sc] = entry
    return out


def plot_fig7(part, outdir) -> str:
    """Draw this part's figure into ``outdir``; returns the file name."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    labels = list(part["results"])
    scen = list(PAPER_SCENARIOS)
    width = 0.8 / len(labels)
    for ax, key in zip(axes, ("progress", "impulse")):
        for j, lab in enumerate(labels):
            mean = [part["results"][lab][s][key]["mean"] for s in scen]
            std = [part["results"][lab][s][key]["std"] for s in scen]
            ax.bar(
                np.arange(3) + (j - len(labels) / 2 + 0.5) * width,
                mean,
                width,
                yerr=std,
                capsize=2,
                label=lab,
            )
        ax.set_xticks(np.arange(3), scen)
        ax.set_title(f"{key} (mean and std of {part['runs']} runs, noise 0.05)", fontsize=9)
        ax.grid(axis="y", alpha=0.3)
    axes[0].set_ylim(0.5, 1.05)
    axes[1].legend(fontsize=7)
    return save(fig, outdir / "fig7.png")


def plot_fig8(part, outdir) -> str:
    """Draw this part's figure into ``outdir``; returns the file name."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    for method, colour in (("fcca", "tab:blue"), ("dcca", "tab:orange")):
        d = part[method]
        x = np.array(d["resolutions"], float)
        ax.plot(x, d["seconds"], "o", color=colour, label=f"{method.upper()} grid")
        xs = np.linspace(x.min(), x.max(), 200)
        f = d["fit"]
        ax.plot(
            xs,
            f["a"] * xs ** f["b"] + f["c"],
            "--",
            color=colour,
            label=f"fit a x^b + c, b = {f['b']:.2f} (paper {PAPER['fig8_b_' + method]})",
        )
    for k, (label, t) in enumerate(part["backends"].items()):
        ax.axhline(t, color=f"C{k + 2}", lw=1, label=f"{label}: {t * 1e3:.1f} ms")
    ax.set_yscale("log")
    ax.set_xlabel("search resolution a")
    ax.set_ylabel("time of one 20-s simulation [s]")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    return save(fig, outdir / "fig8.png")


def plot_fig9(part, outdir) -> str:
    """Draw this part's figure into ``outdir``; returns the file name."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    res = part["resolutions"]
    for ax, key in zip(axes, ("progress", "impulse")):
        for k, sc in enumerate(PAPER_SCENARIOS):
            mean = [e[key]["mean"] for e in part["grid"][sc]]
            std = [e[key]["std"] for e in part["grid"][sc]]
            ax.errorbar(res, mean, yerr=std, fmt="o-", capsize=2, color=f"C{k}", label=f"{sc}, FCCA grid")
            ax.axhline(
                part["exact"][sc][key]["mean"], color=f"C{k}", ls="--", lw=1, label=f"{sc}, exact (clarabel)"
            )
        ax.set_xscale("log", base=2)
        ax.set_xlabel("search resolution a")
        ax.set_title(f"FCCA {key} against the resolution ({part['runs']} runs each)", fontsize=9)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    return save(fig, outdir / "fig9.png")


def _fig8_discussion(f8) -> str:
    """Why our exponents sit where they do, from the numbers themselves."""
    out = []
    for m, theory in (("fcca", 4.0), ("dcca", 2.0)):
        b, paper = f8[m]["fit"]["b"], PAPER[f"fig8_b_{m}"]
        closer = "closer to" if abs(b - theory) < abs(paper - theory) else "further from"
        out.append(
            f"{m.upper()}: b = {b:.2f} against the paper's {paper} and the count's {theory:g}; ours is "
            f"{closer} the operation count."
        )
    return (
        " ".join(out) + " The search evaluates (a^2 + 1)^2 pairs (FCCA) and 2 (a^2 + 1) points (DCCA) "
        "per decision (`pairs_evaluated`, `lattice_points` in each grid solution's extras); a fit on "
        "a finite range also absorbs the per-decision overhead that does not grow with a (the "
        "constant c and the decisions' count, which changes with the trajectory), which is why "
        "neither fit need hit the count's exponent exactly. The paper does not give its range "
        "of resolutions; ours is in the table of `results.json` (`fig8`). "
        f"Absolute times do not compare across the two machines and implementations (the paper's "
        f"{PAPER['scca_seconds_per_simulation']} s per SCCA simulation on a {PAPER['machine']} against our "
        f"{f8['backends']['SCCA analytic']:.4f} s in Python); the ratios between methods measured "
        "in one run here do."
    )


def markdown(f7, f8, f9) -> str:
    """Part 2 of the report as markdown."""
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
        lines.append(
            f"| {lab} | " + " | ".join(cells) + f" | {sum(r[s]['collisions'] for s in scen)}"
            f"/{3 * f7['runs']} |"
        )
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
        f"One 20-s simulation (orthogonal, seed 0, paper noise), median of {f8['repeats']} timed "
        "in one process.",
        "",
        "| quantity | paper | ours |",
        "| --- | --- | --- |",
        f"| exponent b of the FCCA grid fit | {PAPER['fig8_b_fcca']} | {f8['fcca']['fit']['b']:.2f} |",
        f"| exponent b of the DCCA grid fit | {PAPER['fig8_b_dcca']} | {f8['dcca']['fit']['b']:.2f} |",
        f"| SCCA, one simulation | {PAPER['scca_seconds_per_simulation']} s ({PAPER['machine']}) | "
        f"{f8['backends']['SCCA analytic']:.4f} s |",
    ]
    for lab, t in f8["backends"].items():
        if lab != "SCCA analytic":
            lines.append(f"| {lab}, one simulation | - | {t:.4f} s |")
    for m in ("fcca", "dcca"):
        d = f8[m]
        lines.append(
            f"| {m.upper()} grid at a = {d['resolutions'][-1]}, one simulation | - | "
            f"{d['seconds'][-1]:.3f} s |"
        )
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
        lines.append(
            f"| {a} | " + " | ".join(f"{f9['grid'][s][k]['progress']['mean']:.3f}" for s in scen) + " |"
        )
    lines.append("| exact | " + " | ".join(f"{f9['exact'][s]['progress']['mean']:.3f}" for s in scen) + " |")
    lines += ["", "![Fig. 9](fig9.png)"]
    return "\n".join(lines)
