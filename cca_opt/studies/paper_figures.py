"""The paper's Figs. 7-9 reproduced (report part 2): pure data.

- Fig. 7: progress and impulse, mean and standard deviation of 10 noisy runs per
  method and scenario, and the paper's statement about their spread checked;
- Fig. 8: time of one 20-s simulation against the search resolution for the FCCA
  and DCCA grids, with the least-squares fit ``f(x) = a x^b + c``; the optimisation
  backends' times as horizontal lines;
- Fig. 9: FCCA grid performance against the resolution, the exact optimum's as its limit.

Rendered by :mod:`cca_opt.studies.render` and :mod:`cca_opt.studies.plots`.
"""

from __future__ import annotations

import time

import numpy as np

from ..sim import PAPER_SCENARIOS, simulate
from .configs import PAPER, configs
from .executor import progress_bar
from .tasks import sim_task

_BOOTSTRAP = 2000


def _stats(values) -> dict:
    v = np.asarray(values, dtype=float)
    return {"mean": float(np.nanmean(v)), "std": float(np.nanstd(v)), "n": int(np.isfinite(v).sum())}


def fig7(cfg: dict, executor) -> dict:
    """10 runs per (method, scenario): mean and std of progress and impulse.

    The paper's three methods also run on ``cfg["fig7_check_runs"]`` seeds (the first
    ``fig7_runs`` of them are the table's), for the check of the paper's statement that
    SCCA's standard deviation is the largest.
    """
    runs = cfg["fig7_runs"]
    check = max(runs, cfg.get("fig7_check_runs", runs))
    labels = configs(cfg["fig7"])
    paper = cfg["fig7_paper"]
    n_of = {lab: (check if lab in paper.values() else runs) for lab in labels}
    tasks = [
        {"scenario": sc, "method": m, "backend": b, "options": o, "seed": s, "noise": 0.05}
        for label, (m, b, o) in labels.items()
        for sc in PAPER_SCENARIOS
        for s in range(n_of[label])
    ]
    flat = executor.map(sim_task, tasks, desc="fig7: simulations")
    out, samples, i = {}, {}, 0
    for label in labels:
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
        "paper_methods": paper,
        "claims": _fig7_claims(out, samples, runs, check, paper),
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


def verdict(ci) -> str:
    """``agrees`` if the interval of the ratio lies above 1, ``differs`` below, else ``undecided``."""
    return "agrees" if ci[0] > 1 else "differs" if ci[1] < 1 else "undecided"


def _fig7_claims(out, samples, runs: int, check: int, paper: dict) -> list[dict]:
    """The paper's statements about Fig. 7, checked on our runs.

    "In each graph plot, the standard deviation of the SCCA method is larger than that of
    the FCCA method and the DCCA method": for each scenario and evaluation, the ratio of
    SCCA's standard deviation to the larger of FCCA's and DCCA's, on the table's ``runs``
    and on ``check`` runs with a bootstrap interval; ``holds`` is the verdict on ``check``.
    """
    f, d, s = paper["FCCA"], paper["DCCA"], paper["SCCA"]
    claims = []
    for key in ("progress", "impulse"):
        for sc in PAPER_SCENARIOS:
            x, others = samples[s, sc][key], [samples[f, sc][key], samples[d, sc][key]]
            few = std_ratio(x[:runs], [o[:runs] for o in others])
            many = std_ratio(x, others)
            std = {m: float(np.std(samples[lab, sc][key])) for m, lab in paper.items()}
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
                    "verdict": verdict(many["ci95"]),
                    "holds": verdict(many["ci95"]) == "agrees",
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


def fig8(cfg: dict, progress: bool = False) -> dict:
    """Simulation time against resolution, timed serially in this process.

    The progress bar counts lattice pairs (FCCA, ``(a^2 + 1)^2`` a decision) and points
    (DCCA, ``2 (a^2 + 1)``) evaluated, so that its estimate of the time left holds.
    """
    rep = cfg["fig8_repeats"]
    simulate("orthogonal", "fcca", "grid", seed=0, resolution=2)  # warm-up: imports, caches
    out = {"repeats": rep, "scenario": "orthogonal", "seed": 0, "noise": 0.05}
    work = {"fcca": lambda a: (a * a + 1) ** 2, "dcca": lambda a: 2 * (a * a + 1) * 50}
    total = sum(rep * work[m](a) for m in work for a in cfg[f"fig8_{m}_resolutions"])
    with progress_bar(total, "fig8: timed simulations", progress, unit="pairs") as bar:
        for method in ("fcca", "dcca"):
            res = list(cfg[f"fig8_{method}_resolutions"])
            t = []
            for a in res:
                t.append(_time_sim(method, "grid", {"resolution": a}, rep))
                bar.update(rep * work[method](a))
            out[method] = {"resolutions": res, "seconds": t, "fit": fit_power(res, t)}
    lines = {}
    for label, (m, b, o) in configs(cfg["fig8_lines"]).items():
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
    flat = executor.map(sim_task, tasks, desc="fig9: simulations")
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

