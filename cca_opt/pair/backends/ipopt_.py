"""``ipopt``: the FCCA as one joint nonconvex NLP, solved by IPOPT through CasADi.

Variables ``x = (x_A, x_B)``, each velocity in units of its speed limit
(``formulations/scaling.md``); objective ``w_A |x_A - t_A|^2 + w_B |x_B - t_B|^2`` (the
FCCA cost, scaled, up to a constant); constraints ``|x_i|^2 <= 1`` and the CVO's
complement as one smooth inequality on ``v = s_A x_A - s_B x_B`` (``V_A - V_B`` over
``Vmax_A + Vmax_B``):

    g(v) = v . e(phi) - (sqrt(|v|^2 + eps^2) - eps) cos(alpha) <= 0,

and, with a horizon, the union with the front piece ``h(v) = e(phi) . v - beta <= 0``
through ``-eps log(exp(-g/eps) + exp(-h/eps)) + eps log 2 <= 0``, which is at least
``min(g, h)``. Both smoothings can only shrink the feasible set: every point that
satisfies them lies outside the exact CVO (an inner approximation,
``formulations/fcca_nlp.md``). The NLP is built once per process (and per set of
IPOPT options) as a parametric ``nlpsol``. IPOPT is local: it is run from several
starts (by default one per piece) and the best converged answer is returned; its
certificate (the exact dual bound) labels a local optimum ``inaccurate``.
Tests: ``tests/test_ipopt.py``.
"""

from __future__ import annotations

import math
import time

import numpy as np

from ... import _validate
from ...exceptions import ProblemError, SolverError
from ...options import Option, settings_dict
from ...status import FAILED, INACCURATE, OPTIMAL
from ..candidate import Candidate
from ..certificate import FLAG
from ..evaluation import cost, own_optima
from ..geometry import choose_piece, project_disk
from ..programs import quadratic_pair, scaled_pair
from ..solution import residuals
from ._pieces import per_thread


def _cause(exc) -> str:
    """CasADi's message without the places in its own source: its last line, the cause (``No such IPOPT option``)."""
    lines = [ln.split(": ", 1)[-1] if ln.startswith(".../") else ln for ln in str(exc).strip().splitlines()]
    return lines[-1] if lines else str(exc)


def _pair_or_none(name, value):
    if value is None:
        return None
    try:
        v_a, v_b = value
    except (TypeError, ValueError) as exc:
        raise ProblemError(f"{name} must be a pair (v_a, v_b) of 2-vectors or None, got {value!r}") from exc
    return (_validate.vector2(f"{name}[0]", v_a), _validate.vector2(f"{name}[1]", v_b))


def _starts(name, value):
    if value is None:
        return None
    if isinstance(value, str):
        return _validate.choice(name, value, ("pieces", "own"))
    try:
        pairs = [_pair_or_none(f"{name}[{i}]", p) for i, p in enumerate(value)]
    except TypeError as exc:
        raise ProblemError(f"{name} must be 'pieces', 'own' or a list of (v_a, v_b) pairs, got {value!r}") from exc
    if not pairs:
        raise ProblemError(f"{name} must hold at least one start, got {value!r}")
    return pairs


#: Options of this backend, per method.
OPTIONS = {
    "fcca": {
        "starts": Option(None, _starts, "where IPOPT starts (default: one start per piece)",
                         "'pieces', 'own' or a list of (v_a, v_b)"),
        "warm_start": Option(None, _pair_or_none, "an extra start (v_a, v_b) tried first", "None or (v_a, v_b)"),
        "ipopt_options": Option(None, settings_dict, "IPOPT options (e.g. {'print_level': 5})",
                                "a dict of IPOPT options"),
    }
}  # fmt: skip
#: A local method: an answer above the certified bound is its own local optimum, labelled inaccurate.
CERTIFY = {"fcca": FLAG}

#: Smoothing ``eps`` of the norm and of the union with the front piece (scaled units).
SMOOTHING = 1e-9

#: How far past the piece's edge the piece starts are placed, as a fraction of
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


def _build(ipopt_options: dict, front: bool):
    import casadi as ca

    x = ca.SX.sym("x", 4)
    p = ca.SX.sym("p", 14)  # w_a, w_b, t_a(2), t_b(2), s_a, s_b, e_phi(2), cos_alpha, beta, pad(2)
    w_a, w_b, t_a, t_b = p[0], p[1], p[2:4], p[4:6]
    s_a, s_b, e_phi, cos_alpha, beta = p[6], p[7], p[8:10], p[10], p[11]
    x_a, x_b = x[0:2], x[2:4]
    f = w_a * ca.sumsqr(x_a - t_a) + w_b * ca.sumsqr(x_b - t_b)
    v = s_a * x_a - s_b * x_b
    cone = ca.dot(v, e_phi) - (ca.sqrt(ca.sumsqr(v) + SMOOTHING**2) - SMOOTHING) * cos_alpha
    if front:
        h = ca.dot(v, e_phi) - beta
        lo = ca.fmin(cone, h)
        avoid = lo - SMOOTHING * ca.log(1 + ca.exp(-ca.fabs(cone - h) / SMOOTHING)) + SMOOTHING * math.log(2.0)
    else:
        avoid = cone
    g = ca.vertcat(ca.sumsqr(x_a) - 1.0, ca.sumsqr(x_b) - 1.0, avoid)
    opts = {"ipopt": {**IPOPT_OPTIONS, **ipopt_options}, "print_time": False, "error_on_fail": False}
    try:
        return ca.nlpsol("cca_fcca", "ipopt", {"x": x, "p": p, "f": f, "g": g}, opts)
    except RuntimeError as exc:
        raise ProblemError(f"IPOPT rejected ipopt_options {ipopt_options!r}: {_cause(exc)}") from exc


def solver(ipopt_options: dict | None = None, front: bool = False):
    """The parametric FCCA ``nlpsol`` for ``ipopt_options`` (with or without the front piece), built once per thread."""
    cache = per_thread("ipopt", dict)
    key = (tuple(sorted((ipopt_options or {}).items())), front)
    if key not in cache:
        cache[key] = _build(dict(key[0]), front)
    return cache[key]


def piece_starts(encounter, geometry) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """One start per piece.

    The own optima moved apart along the piece's normal until ``V_A - V_B`` is inside
    the piece by :data:`START_MARGIN`, then projected onto the speed disks.
    """
    a, b = own_optima(encounter)
    out = []
    for piece in geometry.pieces:
        n, off = geometry.normal(piece), geometry.offset(piece)
        excess = max(0.0, float(n @ (a - b)) - off) + START_MARGIN * (encounter.v_max_a + encounter.v_max_b)
        out.append((f"piece:{piece}", project_disk(a - 0.5 * excess * n, encounter.v_max_a),
                    project_disk(b + 0.5 * excess * n, encounter.v_max_b)))  # fmt: skip
    return out


def _start_list(encounter, geometry, options):
    starts = []
    if options["warm_start"] is not None:
        starts.append(("warm_start", *options["warm_start"]))
    spec = options["starts"] or "pieces"
    if spec == "pieces":
        starts += piece_starts(encounter, geometry)
    elif spec == "own":
        starts.append(("own", *own_optima(encounter)))
    else:
        starts += [(f"start:{i}", a, b) for i, (a, b) in enumerate(spec)]
    return starts


def solve(method, encounter, geometry, options) -> Candidate:
    """Multi-start IPOPT on the joint FCCA NLP; the best converged start wins."""
    front = "front" in geometry.pieces
    nlp = solver(options["ipopt_options"], front)
    q = quadratic_pair(encounter)
    sp = scaled_pair(q, geometry.axis, geometry.offset("front") if front else 0.0)
    params = np.concatenate([[sp.w_a, sp.w_b], sp.t_a, sp.t_b, [sp.s_a, sp.s_b], geometry.axis,
                             [math.cos(geometry.alpha), sp.beta, 0.0, 0.0]])  # fmt: skip
    starts = _start_list(encounter, geometry, options)
    runs, best = [], {}
    for label, a0, b0 in starts:
        x0 = np.concatenate([a0 / q.v_max_a, b0 / q.v_max_b])
        start = time.perf_counter()
        res = nlp(x0=x0, p=params, lbg=-np.inf, ubg=0.0)
        call = time.perf_counter() - start
        stats = nlp.stats()
        raw = stats["return_status"]
        v_a, v_b = sp.velocities(np.asarray(res["x"], dtype=float).ravel())
        run = {"start": label, "solver_status": raw, "iterations": int(stats.get("iter_count", -1)), "time": call}
        status = STATUS_MAP.get(raw)
        if status is not None:
            res_max = residuals(encounter, v_a, v_b, geometry)["max"]
            if not res_max <= options["tol"]:
                status, run["infeasible"] = None, res_max
        run["converged"] = status is not None
        if status is not None:
            c = float(cost(encounter, v_a, v_b))
            piece = geometry.piece_of(v_a - v_b, prefer=options["tie_break"], tol=1e-9 * (q.v_max_a + q.v_max_b))
            run.update(cost=c, piece=piece)
            if piece is not None and (piece not in best or c < best[piece][0]):
                best[piece] = (c, v_a, v_b, status)
        runs.append(run)
    calls = {"solver_time": sum(r["time"] for r in runs), "solver_calls": runs, "starts": runs}
    if not best:
        raise SolverError(
            f"IPOPT converged from none of {len(starts)} starts: "
            + "; ".join(f"{r['start']}: {r['solver_status']}" for r in runs),
            status=FAILED,
            extras=calls,
        )
    piece = choose_piece({p: b[0] for p, b in best.items()}, options["tie_break"], options["tie_tol"])
    c, v_a, v_b, status = best[piece]
    costs = {p: (best[p][0] if p in best else None) for p in geometry.pieces}
    converged = sum(r["converged"] for r in runs)
    return Candidate(v_a, v_b, piece, status, extras={"piece_costs": costs, "converged": converged, **calls})


#: The offset that makes a piece inactive in the fleet NLP's union of pieces (scaled units).
QUIET = 1e6


def _build_fleet(ipopt_options: dict, nc: int, items: tuple):
    """The fleet's joint NLP for ``nc`` cooperative robots and ``items`` = ((i, j), ...) (j = -1: fixed other)."""
    import casadi as ca

    x = ca.SX.sym("x", 2 * nc)
    m = len(items)
    p = ca.SX.sym("p", 3 * nc + 12 * m)  # w (nc), t (2 nc), then per item 12 numbers
    w, t = p[:nc], p[nc : 3 * nc]
    f = 0
    for k in range(nc):
        f += w[k] * ca.sumsqr(x[2 * k : 2 * k + 2] - t[2 * k : 2 * k + 2])
    g = [ca.sumsqr(x[2 * k : 2 * k + 2]) - 1.0 for k in range(nc)]
    base = 3 * nc
    for r, (i, j) in enumerate(items):
        q = p[base + 12 * r : base + 12 * (r + 1)]  # s_i, s_j, off(2), e(2), cos_alpha, kappa, u(2), beta, pad
        v = q[0] * x[2 * i : 2 * i + 2] - q[2:4]
        if j >= 0:
            v = v - q[1] * x[2 * j : 2 * j + 2]
        cone = ca.dot(v, q[4:6]) - (ca.sqrt(ca.sumsqr(v) + SMOOTHING**2) - SMOOTHING) * q[6] + q[7]
        front = ca.dot(v, q[8:10]) - q[10]
        lo = ca.fmin(cone, front)
        g.append(lo - SMOOTHING * ca.log(1 + ca.exp(-ca.fabs(cone - front) / SMOOTHING)) + SMOOTHING * math.log(2.0))
    opts = {"ipopt": {**IPOPT_OPTIONS, "max_iter": 500, **ipopt_options}, "print_time": False, "error_on_fail": False}
    try:
        return ca.nlpsol("cca_fleet", "ipopt", {"x": x, "p": p, "f": f, "g": ca.vertcat(*g)}, opts)
    except RuntimeError as exc:
        raise ProblemError(f"IPOPT rejected ipopt_options {ipopt_options!r}: {_cause(exc)}") from exc


def fleet_solver(ipopt_options: dict, nc: int, items: tuple):
    """The fleet NLP for this structure (robots and constrained items), built once per thread."""
    cache = per_thread("ipopt-fleet", dict)
    key = (tuple(sorted(ipopt_options.items())), nc, items)
    if key not in cache:
        cache[key] = _build_fleet(dict(key[0]), nc, items)
    return cache[key]


def fleet_nlp(prog, items, item_params, x0, ipopt_options: dict):
    """Solve the fleet's joint NLP from ``x0`` (Nc, 2). ``item_params`` (M, 12) per item, as in :func:`_build_fleet`.

    Returns ``(x, status, info)``; a start IPOPT does not converge from raises :class:`SolverError`.
    """
    nlp = fleet_solver(ipopt_options, prog.size, tuple(items))
    params = np.concatenate([prog.w, prog.t.ravel(), np.asarray(item_params, dtype=float).ravel()])
    start = time.perf_counter()
    res = nlp(x0=np.asarray(x0, dtype=float).ravel(), p=params, lbg=-np.inf, ubg=0.0)
    call = time.perf_counter() - start
    stats = nlp.stats()
    raw = stats["return_status"]
    info = {"solver_status": raw, "iterations": int(stats.get("iter_count", -1)), "time": call}
    status = STATUS_MAP.get(raw)
    if status is None:
        raise SolverError(f"IPOPT did not converge on the fleet NLP: {raw}", status=FAILED, extras=info)
    return np.asarray(res["x"], dtype=float).reshape(-1, 2), status, info
