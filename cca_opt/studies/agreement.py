"""Agreement of every method and backend with the exact references (report part 1): pure data.

Rendered by :func:`cca_opt.studies.render.agreement`.
"""

from __future__ import annotations

import numpy as np

from ..pair.geometry import cross, cvo, heading, wrap
from ..pair.solve import solve
from .configs import configs
from .tasks import encounter_set, solve_task

#: Slack of "never below/above" comparisons (solver accuracy, far below any lattice gap).
SLACK = 1e-7


def _best_value(piece_values) -> float:
    """The better side's stage-1 value (a pruned side's is None); NaN without sides."""
    found = [v for v in (piece_values or {}).values() if v is not None]
    return min(found) if found else np.nan


def _configs(labels) -> dict:
    """The part's configurations, grouped by method and ordered by resolution."""
    out = configs(labels)
    return dict(
        sorted(
            out.items(),
            key=lambda kv: (kv[1][0], kv[0].split("/")[0], kv[1][1] == "grid", kv[1][2].get("resolution", 0)),
        )
    )


def _resolutions(labels, head: str) -> list[int]:
    """The grid resolutions among ``labels`` of ``head`` (``"fcca"``, ``"dcca-paper"``, ...), ascending."""
    return sorted(int(lab.rsplit("-", 1)[1]) for lab in labels if lab.startswith(f"{head}/grid-"))


def _series(keys, values) -> str:
    return ", ".join(f"a={k}: {v:.3e}" for k, v in zip(keys, values))


def scca_invariants(enc, sol) -> float:
    """Largest violation of the SCCA's closed form (0 when it holds).

    Full speeds, ``V_A - V_B`` on the chosen edge's ray, equal turning angles.
    """
    if sol.side is None:
        return 0.0
    g = cvo(enc)
    v = sol.relative_velocity
    u = g.edge(sol.side)
    turn = wrap((enc.r_a - heading(sol.v_a)) - (enc.r_b - heading(sol.v_b)))
    errs = [
        abs(np.hypot(*sol.v_a) - enc.v_max_a),
        abs(np.hypot(*sol.v_b) - enc.v_max_b),
        abs(float(cross(u, v))),
        max(0.0, -float(v @ u)),
        abs(float(turn)),
    ]
    return float(max(errs))


def run(cfg: dict, executor) -> dict:
    """Run the agreement checks on ``cfg["n_random"]`` random encounters and the paper's geometries."""
    named = encounter_set(cfg["n_random"], seed=cfg.get("seed", 2004))
    encs = [e for _, e in named]
    configs = _configs(cfg["agreement"])
    labels = list(configs)
    fcca_grids = _resolutions(labels, "fcca")
    dcca_grids = {rel: _resolutions(labels, f"dcca-{rel}") for rel in ("paper", "nearest")}
    tasks = [(e, *configs[lab]) for lab in labels for e in encs]
    flat = executor.map(solve_task, tasks, desc="agreement: solves")
    res = {lab: flat[i * len(encs) : (i + 1) * len(encs)] for i, lab in enumerate(labels)}
    exact = [solve(e, "fcca", "dual") for e in encs]
    ref_dcca = {rel: [solve(e, "dcca", "dual", relative=rel) for e in encs] for rel in ("paper", "nearest")}
    exact_cost = np.array([r.cost for r in exact])

    table = {}
    for lab in labels:
        rows = res[lab]
        ok = np.array([r["ok"] and r["residual"] <= 1e-6 for r in rows])
        cost = np.array([r["cost"] if r["ok"] else np.nan for r in rows])
        gap = cost - exact_cost
        table[lab] = {
            "feasible_rate": float(ok.mean()),
            "failures": int(sum(not r["ok"] for r in rows)),
            "median_gap": float(np.nanmedian(gap)),
            "max_gap": float(np.nanmax(gap)),
            "min_gap": float(np.nanmin(gap)),
            "errors": sorted({r["error"] for r in rows if not r["ok"]})[:5],
        }

    checks = []

    def check(name, passed, detail):
        checks.append({"name": name, "passed": bool(passed), "detail": detail})

    check(
        "every answer of every backend is feasible (1e-6 m/s)",
        all(t["feasible_rate"] == 1.0 for t in table.values()),
        {lab: t["feasible_rate"] for lab, t in table.items() if t["feasible_rate"] < 1.0} or "all 1.0",
    )
    clar = np.array([r["cost"] for r in res["fcca/clarabel"]])
    d = float(np.max(np.abs(clar - exact_cost)))
    check(
        "fcca/clarabel equals the solver-free exact optimum (fcca/dual; cost within 1e-8)",
        d <= 1e-8,
        f"max abs difference {d:.2e}",
    )
    certified = [r["ok"] and r["status"] == "optimal" and r["certified"] for lab in labels
                 if configs[lab][1] in ("clarabel", "cvxpy") for r in res[lab]]  # fmt: skip
    check(
        "every clarabel and cvxpy answer is certified optimal (gap to a dual bound within tolerance)",
        all(certified),
        f"{sum(certified)} of {len(certified)}",
    )
    cv = np.array([r["cost"] for r in res["fcca/cvxpy"]])
    d = float(np.max(np.abs(cv - clar)))
    check("fcca/cvxpy agrees with fcca/clarabel (cost within 1e-6)", d <= 1e-6, f"max abs difference {d:.2e}")
    ip = np.array([r["cost"] if r["ok"] else np.inf for r in res["fcca/ipopt"]])
    below = float(np.min(ip - clar))
    eq = float(np.mean(ip - clar <= 1e-5))
    check("fcca/ipopt never below the exact optimum", below >= -SLACK, f"min gap {below:.2e}")
    check(
        "fcca/ipopt equals the exact optimum within 1e-5 in at least 99 % of encounters",
        eq >= 0.99,
        f"{eq * 100:.1f} %",
    )
    med = []
    for a in fcca_grids:
        g = np.array([r["cost"] for r in res[f"fcca/grid-{a}"]]) - clar
        med.append(float(np.median(g)))
        check(f"fcca/grid-{a} never below the exact optimum", g.min() >= -SLACK, f"min gap {g.min():.2e}")
    check(
        "fcca/grid median gap shrinks as the resolution doubles",
        all(b < a for a, b in zip(med, med[1:])),
        _series(fcca_grids, med),
    )
    for rel in ("paper", "nearest"):
        c = res[f"dcca-{rel}/clarabel"]
        best = np.array([_best_value(r["piece_values"]) for r in c])
        dist = []
        for a in dcca_grids[rel]:
            g = res[f"dcca-{rel}/grid-{a}"]
            s1 = np.array([r["stage1_value"] if r["stage1_value"] is not None else np.nan for r in g])
            worse = np.nanmin(s1 - best)
            check(
                f"dcca-{rel}/clarabel never worse than dcca-{rel}/grid-{a} in its stage-1 evaluation",
                worse >= -SLACK * 10,
                f"min (grid - clarabel) {worse:.2e}",
            )
            dist.append(
                float(
                    np.median(
                        [
                            np.hypot(*(np.subtract(x["relative_velocity"], y["relative_velocity"])))
                            for x, y in zip(g, c)
                        ]
                    )
                )
            )
        check(
            f"dcca-{rel}/grid converges to dcca-{rel}/clarabel (median distance of v*)",
            all(b < a for a, b in zip(dist, dist[1:])),
            _series(dcca_grids[rel], dist),
        )
        tol = 1e-4 if rel == "paper" else 1e-6
        for backend in ("clarabel", "cvxpy"):
            got = np.array([r["cost"] for r in res[f"dcca-{rel}/{backend}"]])
            want = np.array([r.cost for r in ref_dcca[rel]])
            d = float(np.max(np.abs(got - want)))
            check(
                f"dcca-{rel}/{backend} equals the solver-free exact DCCA (cost within {tol:g})",
                d <= tol,
                f"max abs difference {d:.2e}",
            )
    inv = max(scca_invariants(e, solve(e, "scca", "analytic")) for e in encs)
    check(
        "scca/analytic matches its closed form (full speeds, on a CVO edge, equal turns)",
        inv <= 1e-9,
        f"max violation {inv:.2e}",
    )
    return {
        "encounters": len(encs),
        "encounter_names": [n for n, _ in named],
        "backends": table,
        "checks": checks,
        "exact_cost": exact_cost.tolist(),
    }

