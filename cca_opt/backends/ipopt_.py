"""``ipopt``: the FCCA as one joint nonconvex NLP, solved by IPOPT through CasADi.

Variables ``x = (V_A, V_B)``; objective ``k_A |V_A - c_A|^2 + k_B |V_B - c_B|^2`` (the
FCCA cost up to a constant); constraints ``|V_i|^2 <= Vmax_i^2`` and the CVO's
complement as one smooth inequality on ``v = V_A - V_B``:

    g(v) = v . e(phi) - (sqrt(|v|^2 + eps^2) - eps) cos(alpha) <= 0.

``sqrt(|v|^2 + eps^2) - eps <= |v|``, so every point that satisfies it lies outside the
exact CVO: the smoothed feasible set is an inner approximation (see
``formulations/fcca_nlp.md``). The NLP is built once per process (and per set of
IPOPT options) as a parametric ``nlpsol`` whose parameters are the encounter data.
IPOPT is local: it is run from several starts (by default one per half-plane) and
the best converged answer is returned. Tests: ``tests/test_ipopt.py``.
"""

from __future__ import annotations

import threading
import time

import casadi as ca
import numpy as np

from ..evaluation import cost, own_optima
from ..exceptions import ProblemError, SolverError
from ..geometry import SIDES, choose_side, project_disk
from ..programs import quadratic_pair
from ..solution import INACCURATE, OPTIMAL, residuals
from ..solve import Candidate

#: Smoothing ``eps`` of the norm in the CVO constraint [m/s].
SMOOTHING = 1e-7

#: How far past the half-plane's edge the side starts are placed, as a fraction of
#: ``Vmax_A + Vmax_B``: a start on the edge itself lets IPOPT slide round the apex to
#: the other side more often.
START_MARGIN = 0.05

#: IPOPT's return statuses in the package's vocabulary; any other is a failed start.
STATUS_MAP = {
    "Solve_Succeeded": OPTIMAL,  # converged to tol
    "Solved_To_Acceptable_Level": INACCURATE,  # converged to acceptable_tol only
}

#: IPOPT options the package sets: silent, tight tolerances, exact Hessian.
IPOPT_OPTIONS = {
    "print_level": 0,
    "sb": "yes",
    "tol": 1e-10,
    "constr_viol_tol": 1e-10,
    "acceptable_tol": 1e-7,
    "max_iter": 200,
}


def _build(ipopt_options: dict):
    x = ca.SX.sym("x", 4)
    p = ca.SX.sym("p", 11)  # k_a, k_b, c_a(2), c_b(2), vmax_a, vmax_b, e_phi(2), cos_alpha
    k_a, k_b, c_a, c_b = p[0], p[1], p[2:4], p[4:6]
    vmax_a, vmax_b, e_phi, cos_alpha = p[6], p[7], p[8:10], p[10]
    v_a, v_b = x[0:2], x[2:4]
    f = k_a * ca.sumsqr(v_a - c_a) + k_b * ca.sumsqr(v_b - c_b)
    v = v_a - v_b
    g = ca.vertcat(
        ca.sumsqr(v_a) - vmax_a**2,
        ca.sumsqr(v_b) - vmax_b**2,
        ca.dot(v, e_phi) - (ca.sqrt(ca.sumsqr(v) + SMOOTHING**2) - SMOOTHING) * cos_alpha,
    )
    opts = {"ipopt": {**IPOPT_OPTIONS, **ipopt_options}, "print_time": False, "error_on_fail": False}
    try:
        return ca.nlpsol("cca_fcca", "ipopt", {"x": x, "p": p, "f": f, "g": g}, opts)
    except RuntimeError as exc:
        raise ProblemError(f"IPOPT rejected ipopt_options {ipopt_options!r}: {exc}") from exc


_local = threading.local()


def solver(ipopt_options: dict | None = None):
    """The parametric FCCA ``nlpsol`` for ``ipopt_options``, built once per thread."""
    cache = getattr(_local, "cache", None)
    if cache is None:
        cache = _local.cache = {}
    key = tuple(sorted((ipopt_options or {}).items()))
    if key not in cache:
        cache[key] = _build(dict(key))
    return cache[key]


def side_starts(encounter, geometry) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """One start per half-plane.

    The own optima moved apart along the side's normal until ``V_A - V_B`` is inside
    the half-plane by :data:`START_MARGIN`, then projected onto the speed disks.
    """
    a, b = own_optima(encounter)
    out = []
    for side in SIDES:
        n = geometry.normal(side)
        excess = max(0.0, float(n @ (a - b))) + START_MARGIN * (encounter.v_max_a + encounter.v_max_b)
        out.append(
            (
                f"side:{side}",
                project_disk(a - 0.5 * excess * n, encounter.v_max_a),
                project_disk(b + 0.5 * excess * n, encounter.v_max_b),
            )
        )
    return out


def solve(method, encounter, geometry, options) -> Candidate:
    """Multi-start IPOPT on the joint FCCA NLP; the best converged start wins."""
    nlp = solver(options["ipopt_options"])
    q = quadratic_pair(encounter)
    params = np.concatenate(
        [[q.k_a, q.k_b], q.c_a, q.c_b, [q.v_max_a, q.v_max_b], geometry.axis, [np.cos(geometry.alpha)]]
    )
    starts = []
    if options["warm_start"] is not None:
        starts.append(("warm_start", *options["warm_start"]))
    spec = options["starts"] or "sides"
    if spec == "sides":
        starts += side_starts(encounter, geometry)
    elif spec == "own":
        starts.append(("own", *own_optima(encounter)))
    else:
        starts += [(f"start:{i}", a, b) for i, (a, b) in enumerate(spec)]
    runs, best = [], {s: None for s in SIDES}
    for label, a0, b0 in starts:
        start = time.perf_counter()
        res = nlp(x0=np.concatenate([a0, b0]), p=params, lbg=-np.inf, ubg=0.0)
        call = time.perf_counter() - start
        stats = nlp.stats()
        raw = stats["return_status"]
        x = np.asarray(res["x"], dtype=float).ravel()
        run = {
            "start": label,
            "solver_status": raw,
            "iterations": int(stats.get("iter_count", -1)),
            "solver_time": call,  # the nlpsol call: CasADi and IPOPT
        }
        status = STATUS_MAP.get(raw)
        v_a, v_b = x[:2], x[2:]
        if status is not None:
            res_max = residuals(encounter, v_a, v_b)["max"]
            if not res_max <= options["tol"]:
                status, run["infeasible"] = None, res_max
        run["converged"] = status is not None
        if status is not None:
            c = float(cost(encounter, v_a, v_b))
            side = geometry.side_of(v_a - v_b, prefer=options["tie_break"], tol=1e-9)
            run.update(cost=c, side=side)
            if best[side] is None or c < best[side][0]:
                best[side] = (c, v_a, v_b, status)
        runs.append(run)
    if all(b is None for b in best.values()):
        raise SolverError(
            f"IPOPT converged from none of {len(starts)} starts: "
            + "; ".join(f"{r['start']}: {r['solver_status']}" for r in runs),
            extras={"starts": runs},
        )
    side = choose_side(
        {s: (b[0] if b else np.inf) for s, b in best.items()}, options["tie_break"], options["tie_tol"]
    )
    c, v_a, v_b, status = best[side]
    return Candidate(
        v_a,
        v_b,
        side,
        status,
        extras={
            "starts": runs,
            "converged": sum(r["converged"] for r in runs),
            "side_costs": {s: (b[0] if b else None) for s, b in best.items()},
        },
    )
