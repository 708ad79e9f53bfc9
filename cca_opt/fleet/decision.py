"""The decentralised decision: each robot alone, no communication (``formulations/decentralised.md``).

Robot i, with itself as A:

1. takes the neighbours within the reaction radius, at most ``max_neighbours``, nearest
   first (:func:`neighbours`, a k-d tree);
2. for each cooperative neighbour j solves the pair's FCCA exactly (:mod:`cca_opt.pair.duality`,
   every piece, best by the tie-break rule): the optimum ``(V_i*, V_j*)`` on piece
   ``n . (V_i - V_j) <= b``; if the pair's own optima already lie in a piece, that piece
   and the own optima. Robot i keeps ``n . V_i <= n . V_i* + s / 2`` with the slack
   ``s = b - n . (V_i* - V_j*) >= 0``; robot j, solving the same pair, keeps
   ``-n . V_j <= -n . V_j* + s / 2``, so the pair stays in its piece when both keep theirs;
3. against a non-cooperative agent or an obstacle takes the whole correction: the piece
   whose program (its velocity against the other's fixed one) is cheapest, kept whole;
4. with the option ``guard=g``, also keeps each pair's guard: ORCA's reciprocal half-plane of
   the pair's velocity obstacle truncated at ``g`` seconds, anchored at the current
   velocities (:func:`_guard_rows`), relaxed last like an obstacle;
5. minimises ``J_i`` over its speed disk and all these half-planes, exactly
   (:mod:`cca_opt.fleet.robot_program`); if they have no common point, anchors the same pieces at
   the current velocities (status ``anchored``), and if those have none either, minimises
   their largest weighted violation, obstacles and guards kept where possible (status
   ``relaxed``).

For two robots this is exactly the pair's FCCA. Everything is vectorised over the
deciding robots and their neighbours (:func:`decide_many`), so that a whole fleet's step is
a few array operations; :func:`decide` is one robot, :class:`Controller` a robot in a
user's own loop. Tests: ``tests/test_decision.py``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from .. import _validate
from ..exceptions import ProblemError, SolverError
from ..options import Option, boolean, check_all, fraction, horizon, positive
from ..pair.duality import solve_pieces
from ..pair.geometry import PIECES, choose_pieces, dot, norm, pair_geometry, tie_order
from ..pair.registry import COMMON_OPTIONS
from ..status import ANCHORED, OPTIMAL, RELAXED
from .estimation import Tracker, check_risk, safety_extra
from .obstacles import check_obstacles, obstacle_geometry
from .robot_program import project, relaxed
from .robots import Fleet, robot_costs

#: The share of a safe pair's slack that each robot may use.
SHARE = 0.5


def _reaction(name, value):
    return horizon(name, value)  # a number > 0 or inf


def _count(name, value):
    return _validate.integer(name, value, low=0)


def _nonneg(name, value):
    return _validate.real(name, value, low=0.0, strict=False)


#: Options of the decentralised decision.
OPTIONS = {
    "horizon": COMMON_OPTIONS["horizon"],
    "separation": COMMON_OPTIONS["separation"],
    "tie_break": COMMON_OPTIONS["tie_break"],
    "tie_tol": COMMON_OPTIONS["tie_tol"],
    "tol": COMMON_OPTIONS["tol"],
    "reaction_radius": Option(math.inf, _reaction, "neighbours farther than this are ignored [m]",
                              "a number > 0 or inf"),
    "max_neighbours": Option(10, _count, "at most this many neighbours, nearest first", "an integer >= 0"),
    "margin": Option(0.0, _nonneg, "added to the deciding robot's radius [m]", "a number >= 0"),
    "hysteresis": Option(0.0, fraction, "keep a neighbour's last piece unless another is better by more than this "
                         "(relative)", "a number in [0, 1)"),
    "fallback": Option(True, boolean,
                       "anchor the pieces at the current velocities when the pinned half-planes exclude each other",
                       "True or False"),
    "guard": Option(None, lambda name, v: None if v is None else positive(name, v),
                    "also keep ORCA's reciprocal half-plane of each pair's velocity obstacle truncated at this many "
                    "seconds, anchored at the current velocities, relaxed last [s]", "None or a number > 0"),
    "time_step": Option(None, lambda name, v: None if v is None else positive(name, v),
                        "the control period [s]: robots that overlap separate fast enough to clear it in one step",
                        "None or a number > 0"),
}  # fmt: skip


def check_decide_options(options: dict) -> dict:
    """The options completed with defaults, or :class:`ProblemError` naming a bad one."""
    return check_all(options, OPTIONS, "decide")


def neighbours(positions, robots, reaction_radius: float, max_neighbours: int) -> list[np.ndarray]:
    """Per deciding robot, its neighbours within the reaction radius, nearest first, at most ``max_neighbours``.

    A k-d tree (``scipy.spatial.cKDTree``) over the positions; one query for all robots.
    """
    positions = np.asarray(positions, dtype=float)
    robots = np.asarray(robots, dtype=int)
    n = len(positions)
    k = min(max_neighbours + 1, n)
    if max_neighbours == 0 or n == 1:
        return [np.zeros(0, dtype=int) for _ in robots]
    from scipy.spatial import cKDTree

    tree = cKDTree(positions)
    bound = reaction_radius if math.isfinite(reaction_radius) else np.inf
    dist, idx = tree.query(positions[robots], k=k, distance_upper_bound=bound * (1 + 1e-12))
    dist, idx = np.atleast_2d(dist), np.atleast_2d(idx)
    out = []
    for r, i in enumerate(robots):
        keep = (idx[r] < n) & (idx[r] != i)
        out.append(idx[r][keep][:max_neighbours])
    return out


@dataclass
class Decision:
    """One robot's decision.

    Attributes
    ----------
    velocity : ndarray, shape (2,)
        The velocity it executes [m/s].
    status : str
        ``"optimal"`` (the exact optimum of its program, the half-planes pinned at its pairs'
        optima), ``"anchored"`` (those had no common point; the same pieces anchored at the
        current velocities had), ``"relaxed"`` (neither had: the least largest weighted
        violation, ``extras["violation"]``), or ``"passive"`` (a non-cooperative robot keeps
        its velocity).
    neighbours : ndarray of int
        The robots it took into account, nearest first.
    pieces : dict
        ``j -> piece`` for each neighbour, ``("obstacle", k) -> piece`` for each obstacle.
    extras : dict
        The half-planes ``a . V <= beta`` it kept (``constraints``), the neighbours whose pair's
        own optima predicted a collision (``predicted``), the largest gap of the pair programs
        to their dual bounds (``pair_gap``), timings.
    """

    velocity: np.ndarray
    status: str
    neighbours: np.ndarray
    pieces: dict = field(default_factory=dict)
    extras: dict = field(default_factory=dict)


def pair_pieces(fleet, costs, own, i_idx, j_idx, p_j, opts, margin=0.0, reciprocal: bool = True) -> dict:
    """Each pair's piece by the pair's own FCCA, exactly (arrays over the pairs ``(i_idx, j_idx)``).

    ``p_j`` are the positions of the j's as i perceives them. A cooperative j: the pair's
    FCCA on every piece (:func:`cca_opt.pair.duality.solve_pieces`), best by the tie-break rule; if
    the pair's own optima already lie in a piece, the first such piece and the own optima.
    A non-cooperative j keeps its velocity: i's program alone against it (``n . V_i <= b + n . v_j``).
    Returns the pieces' normals ``n`` and offsets ``b`` (M, 4), the chosen index ``pick``,
    the pair's optimum ``(vi_star, vj_star)``, whether the own optima were ``safe``, and
    each chosen program's gap to its dual bound. ``margin`` (a scalar or one per pair) is
    added to the combined radius; ``reciprocal=False`` treats every neighbour as
    non-cooperative (plain velocity obstacles).
    """
    p_i = fleet.positions[i_idx]
    vm_i, vm_j = fleet.v_max[i_idx], fleet.v_max[j_idx]
    rr = fleet.radius[i_idx] + margin + fleet.radius[j_idx]
    geo = pair_geometry(p_j - p_i, rr, opts["horizon"], separating_speed(p_j - p_i, rr, vm_i + vm_j, opts))
    coop = fleet.cooperative[j_idx] & reciprocal
    v_j = fleet.velocities[j_idx]
    # B's part of each program: the neighbour's own if cooperative, else at rest with b shifted by n . v_j
    k_b = np.where(coop, costs.k[j_idx], 1.0)
    c_b = np.where(coop[:, None], costs.c[j_idx], 0.0)
    r_b = np.where(coop, vm_j, 0.0)
    n, valid, b = _stacked(geo)
    b = b + np.where(coop, 0.0, 1.0)[:, None] * dot(n, v_j[:, None, :])
    rel_own = own[i_idx] - np.where(coop[:, None], own[j_idx], v_j)
    out = _choose(n, b, valid, rel_own, vm_i + vm_j, opts,
                  lambda rows, cols: solve_pieces(costs.k[i_idx][rows], k_b[rows], costs.c[i_idx][rows], c_b[rows],
                                                  vm_i[rows], r_b[rows], n[rows, cols], b[rows, cols]))  # fmt: skip
    out["vi_star"] = np.where(out["safe"][:, None], own[i_idx], out["v_a"])
    out["vj_star"] = np.where(out["safe"][:, None], own[j_idx], out["v_b"])
    out["coop"] = coop
    return out


def _stacked(geo):
    """The pieces of a geometry side by side: normals (M, 4, 2), valid (M, 4) and offsets (M, 4; 0 where invalid)."""
    n = np.stack([geo.normals[p] for p in PIECES], axis=1)
    valid = np.stack([geo.valid[p] for p in PIECES], axis=1)
    b = np.stack([np.where(geo.valid[p], geo.offsets[p], 0.0) for p in PIECES], axis=1)
    return n, valid, b


def separating_speed(p, rr, speeds, opts):
    """The ``"apart"`` piece's separating speed.

    It is ``separation`` of the speeds' sum, and with a ``time_step`` at least enough to clear the
    overlap within it (at most 0.9 of the speeds' sum).
    """
    base = opts["separation"] * speeds
    if opts.get("time_step") is None:
        return base
    depth = np.maximum(0.0, rr - norm(p))
    return np.minimum(np.maximum(base, depth / opts["time_step"]), 0.9 * speeds)


def _choose(n, b, valid, rel_own, scale, opts, solve) -> dict:
    """The piece of each row: the first holding the own optima, else the best program by the tie-break rule.

    ``solve(rows, cols)`` solves the programs of the rows whose own optima hold no piece, on
    their valid pieces only (flattened: ``rows`` and ``cols`` index the (row, piece) pairs).
    """
    m = len(b)
    holds = valid & (dot(n, rel_own[:, None, :]) <= b + 1e-12 * np.asarray(scale)[:, None])
    order = [PIECES.index(p) for p in tie_order(opts["tie_break"])]
    safe = holds.any(axis=1)
    pick = np.array(order)[np.argmax(holds[:, order], axis=1)]
    values = np.full((m, len(PIECES)), np.inf)
    v_a, v_b, gap = np.zeros((m, 2)), np.zeros((m, 2)), np.zeros(m)
    rows, cols = np.nonzero(valid & ~safe[:, None])
    if rows.size:
        solve_rows = solve(rows, cols)
        values[rows, cols] = np.where(solve_rows.feasible, solve_rows.value, np.inf)
        unsafe = np.flatnonzero(~safe)
        chosen = choose_pieces({p: values[unsafe, k] for k, p in enumerate(PIECES)}, opts["tie_break"],
                               opts["tie_tol"])  # fmt: skip
        pick[unsafe] = [PIECES.index(p) for p in chosen]
        none = unsafe[~np.isfinite(values[unsafe]).any(axis=1)]  # no piece has a feasible point: its first
        pick[none] = np.argmax(valid[none], axis=1)
        hit = pick[rows] == cols  # the solved program of each unsafe row's chosen piece
        r_hit = rows[hit]
        v_a[r_hit], v_b[r_hit] = solve_rows.v_a[hit], solve_rows.v_b[hit]
        feas = solve_rows.feasible[hit]
        lower = np.where(feas, solve_rows.lower[hit], 0.0)
        gap[r_hit] = np.where(feas, solve_rows.value[hit] - lower, 0.0)  # infeasible: no gap
    return {"n": n, "b": b, "valid": valid, "values": values, "pick": pick, "safe": safe, "gap": gap,
            "v_a": v_a, "v_b": v_b}  # fmt: skip


def obstacle_pieces(fleet, costs, own, robots, obstacle, opts, margin: float = 0.0) -> dict:
    """Each robot's piece of an obstacle's velocity obstacle: its own program against the static obstacle."""
    robots = np.asarray(robots)
    p = fleet.positions[robots]
    vm = fleet.v_max[robots]
    geo = obstacle_geometry(obstacle, p, fleet.radius[robots] + margin, opts["horizon"], opts["separation"] * vm)
    if opts.get("time_step") is not None and np.any(geo.overlap):
        depth = np.maximum(0.0, -(geo.distance - (fleet.radius[robots] + margin)))
        geo = obstacle_geometry(obstacle, p, fleet.radius[robots] + margin, opts["horizon"],
                                np.minimum(np.maximum(opts["separation"] * vm, depth / opts["time_step"]), 0.9 * vm))
    n, valid, b = _stacked(geo)
    k, c = costs.k[robots], costs.c[robots]
    return _choose(n, b, valid, own[robots], vm, opts,
                   lambda rows, cols: solve_pieces(k[rows], 1.0, c[rows], np.zeros(2), vm[rows], 0.0, n[rows, cols],
                                                   b[rows, cols]))  # fmt: skip


def _pair_rows(fleet, costs, own, robots, nbrs, perceived, opts, pair_margin=None, reciprocal=True):
    """The constraint each deciding robot keeps against each neighbour (arrays over the rows)."""
    r_idx = np.concatenate([np.full(len(js), r, dtype=int) for r, js in enumerate(nbrs)]) if nbrs else np.zeros(0, int)
    j_idx = np.concatenate(nbrs).astype(int) if nbrs else np.zeros(0, int)
    if not len(j_idx):
        return (r_idx, j_idx, np.zeros((0, 2)), np.zeros(0), np.array([], dtype=object), 0.0, np.zeros(0, bool),
                np.zeros(0), np.zeros(0))  # fmt: skip
    i_idx = np.asarray(robots)[r_idx]
    p_j = fleet.positions[j_idx] if perceived is None else perceived[r_idx, j_idx]
    margin = opts["margin"] + (0.0 if pair_margin is None else pair_margin[r_idx, j_idx])
    pp = pair_pieces(fleet, costs, own, i_idx, j_idx, p_j, opts, margin, reciprocal)
    rows = np.arange(len(j_idx))
    n_pick, b_pick = pp["n"][rows, pp["pick"]], pp["b"][rows, pp["pick"]]
    vi, vj = pp["vi_star"], pp["vj_star"]
    slack = b_pick - dot(n_pick, vi - vj)
    beta = np.where(pp["coop"], dot(n_pick, vi) + SHARE * np.maximum(slack, 0.0), b_pick)
    pieces = np.array(PIECES, dtype=object)[pp["pick"]]
    rr = fleet.radius[i_idx] + margin + fleet.radius[j_idx]
    weight = np.clip((norm(p_j - fleet.positions[i_idx]) - rr) / rr, 0.01, 1.0)  # the nearer, the harder
    # the fallback of a robot whose pinned half-planes exclude each other: the same pieces, anchored at the
    # current velocities, the current slack shared half each (formulations/decentralised.md)
    w_now = fleet.velocities[i_idx] - np.where(pp["coop"][:, None], fleet.velocities[j_idx], fleet.velocities[j_idx])
    anchored = dot(n_pick, fleet.velocities[i_idx]) + SHARE * (b_pick - dot(n_pick, w_now))
    anchored = np.where(pp["coop"], anchored, b_pick)
    return (r_idx, j_idx, n_pick, beta, pieces, float(np.max(pp["gap"], initial=0.0)), ~pp["safe"], weight,
            anchored)  # fmt: skip


def _guard_rows(fleet, robots, r_idx, j_idx, perceived, opts, pair_margin=None, reciprocal=True):
    """Each pair's guard (``formulations/decentralised.md``): ORCA's reciprocal half-plane, truncated at ``guard``.

    The piece of the pair's velocity obstacle truncated at ``guard`` seconds that holds the
    current relative velocity with the most room (or, if none holds it, the one it violates
    least), anchored at the current velocities with its slack shared half each: both robots
    of a pair compute the same, and their current velocities satisfy it whenever the pair
    does not meet within ``guard`` at them. A non-cooperative neighbour's is kept whole.
    """
    i_idx = np.asarray(robots)[r_idx]
    p_i = fleet.positions[i_idx]
    p_j = fleet.positions[j_idx] if perceived is None else perceived[r_idx, j_idx]
    margin = opts["margin"] + (0.0 if pair_margin is None else pair_margin[r_idx, j_idx])
    rr = fleet.radius[i_idx] + margin + fleet.radius[j_idx]
    speeds = fleet.v_max[i_idx] + fleet.v_max[j_idx]
    geo = pair_geometry(p_j - p_i, rr, opts["guard"], separating_speed(p_j - p_i, rr, speeds, opts))
    n, valid, b = _stacked(geo)
    v_i, v_j = fleet.velocities[i_idx], fleet.velocities[j_idx]
    room = np.where(valid, b - dot(n, (v_i - v_j)[:, None, :]), -np.inf)
    k = np.argmax(room, axis=1)
    rows = np.arange(len(k))
    n_k, b_k, room_k = n[rows, k], b[rows, k], room[rows, k]
    coop = fleet.cooperative[j_idx] & reciprocal
    return n_k, np.where(coop, dot(n_k, v_i) + SHARE * room_k, b_k + dot(n_k, v_j))


def _obstacle_rows(fleet, costs, own, robots, obstacles, opts):
    """The constraint each deciding robot keeps against each obstacle (whole correction, hard)."""
    out = []
    if not obstacles or not len(robots):
        return out
    rows = np.arange(len(robots))
    for k, obs in enumerate(obstacles):
        op = obstacle_pieces(fleet, costs, own, robots, obs, opts, opts["margin"])
        pick = op["pick"]
        out.append((k, op["n"][rows, pick], op["b"][rows, pick], np.array(PIECES, dtype=object)[pick]))
    return out


def decide_many(fleet: Fleet, robots=None, obstacles=(), *, perceived=None, neighbour_lists=None, prefer=None,
                pair_margin=None, reciprocal: bool = True, **options) -> list[Decision]:  # fmt: skip
    """The decentralised decisions of ``robots`` (default: all), each from its own view.

    Parameters
    ----------
    fleet : Fleet
        The robots as the deciders know them (velocities and objectives of the others are known).
    robots : array_like of int, optional
        The deciding robots.
    obstacles : sequence of Obstacle
    perceived : array_like, shape (len(robots), N, 2), optional
        Each decider's perceived positions of all robots (its own row unused); default the
        fleet's positions (identical perception).
    neighbour_lists : list of arrays, optional
        Each decider's neighbours; default :func:`neighbours` on the (true) positions.
    prefer : list of dict, optional
        Each decider's last piece per neighbour, kept under ``hysteresis``.
    pair_margin : array_like, shape (len(robots), N), optional
        Added to each decider's combined radius with each robot (a noise margin, say).
    reciprocal : bool
        False: every neighbour is taken as non-cooperative, keeping its velocity (plain
        velocity obstacles, the baseline that shows the reciprocal dance).
    **options
        See :data:`OPTIONS`.
    """
    start = time.perf_counter()
    if not isinstance(fleet, Fleet):
        raise ProblemError(f"fleet must be a cca_opt.Fleet, got {type(fleet).__name__}")
    opts = check_decide_options(options)
    obstacles = check_obstacles(obstacles)
    n = len(fleet)
    robots = np.arange(n) if robots is None else np.asarray(robots, dtype=int).reshape(-1)
    if robots.size and (robots.min() < 0 or robots.max() >= n):
        raise ProblemError(f"robots must be indices in 0..{n - 1}, got {robots.tolist()}")
    if perceived is not None:
        perceived = np.asarray(perceived, dtype=float)
        if perceived.shape != (len(robots), n, 2) or not np.isfinite(perceived).all():
            raise ProblemError(f"perceived must be a finite array of shape ({len(robots)}, {n}, 2)")
    if neighbour_lists is None:
        neighbour_lists = neighbours(fleet.positions, robots, opts["reaction_radius"], opts["max_neighbours"])
    costs = robot_costs(fleet)
    own = costs.own_optima()
    nbrs = [np.asarray(neighbour_lists[r], dtype=int) if fleet.cooperative[robots[r]] else np.zeros(0, int)
            for r in range(len(robots))]  # fmt: skip
    if pair_margin is not None:
        pair_margin = np.asarray(pair_margin, dtype=float)
        if pair_margin.shape != (len(robots), n) or not (np.isfinite(pair_margin) & (pair_margin >= 0)).all():
            raise ProblemError(f"pair_margin must be a finite array >= 0 of shape ({len(robots)}, {n})")
    r_idx, j_idx, a_pair, b_pair, pieces, pair_gap, predicted, w_pair, b_anchored = _pair_rows(
        fleet, costs, own, robots, nbrs, perceived, opts, pair_margin, bool(reciprocal))
    if prefer is not None and opts["hysteresis"] > 0 and len(j_idx):
        a_pair, b_pair, pieces = _keep_preferred(fleet, costs, own, robots, r_idx, j_idx, perceived, opts, prefer,
                                                 a_pair, b_pair, pieces)  # fmt: skip
    obs_rows = _obstacle_rows(fleet, costs, own, robots, obstacles, opts)
    R = len(robots)
    counts = np.bincount(r_idx, minlength=R) if len(r_idx) else np.zeros(R, int)
    guarded = opts["guard"] is not None and len(r_idx) > 0
    m = max(int(counts.max(initial=0)) * (2 if guarded else 1) + len(obs_rows), 1)
    a = np.zeros((R, m, 2))
    beta = np.ones((R, m))
    active = np.zeros((R, m), dtype=bool)
    hard = np.zeros((R, m), dtype=bool)
    weight = np.full((R, m), 0.01)  # obstacles, if they must be relaxed at all: the least
    beta2 = np.ones((R, m))
    if len(r_idx):  # each row into its robot's next slot (rows are grouped by robot, in order)
        first = np.concatenate([[0], np.cumsum(counts)[:-1]])
        slot = np.arange(len(r_idx)) - first[r_idx]
        a[r_idx, slot], beta[r_idx, slot], active[r_idx, slot], weight[r_idx, slot] = a_pair, b_pair, True, w_pair
        beta2[r_idx, slot] = b_anchored
    for k, (_, n_o, b_o, _) in enumerate(obs_rows):
        col = counts + k
        rr = np.arange(R)
        a[rr, col], beta[rr, col], active[rr, col], hard[rr, col] = n_o, b_o, True, True
        beta2[rr, col] = b_o
    if guarded:  # after the obstacles: relaxed only where they alone have no common point with the disk
        n_g, b_g = _guard_rows(fleet, robots, r_idx, j_idx, perceived, opts, pair_margin, bool(reciprocal))
        col = counts[r_idx] + len(obs_rows) + slot
        a[r_idx, col], beta[r_idx, col], active[r_idx, col], hard[r_idx, col] = n_g, b_g, True, True
        beta2[r_idx, col], weight[r_idx, col] = b_g, w_pair
    v, ok = project(costs.c[robots], fleet.v_max[robots], a, beta, active)
    status = np.where(ok, OPTIMAL, RELAXED).astype(object)
    retry = np.flatnonzero(~ok & fleet.cooperative[robots])
    if retry.size and opts["fallback"]:
        v2, ok2 = project(costs.c[robots[retry]], fleet.v_max[robots[retry]], a[retry], beta2[retry], active[retry])
        back = retry[ok2]
        v[back], ok[back], status[back] = v2[ok2], True, ANCHORED
        beta[retry] = beta2[retry]  # and the robots that must relax, relax these
    violation = np.zeros(R)
    kept = np.ones(R, dtype=bool)
    need = np.flatnonzero(~ok & fleet.cooperative[robots])
    if need.size:  # the constraints have no common point: least largest violation, obstacles kept where possible
        rv, t, k = relaxed(costs.c[robots[need]], fleet.v_max[robots[need]], a[need], beta[need], active[need],
                           hard[need], weight[need])  # fmt: skip
        v[need], violation[need], kept[need] = rv, t, k
    coop = fleet.cooperative[robots]
    residual = _verify(v, fleet.v_max[robots], a, beta, active, np.where(status == RELAXED, violation, 0.0), coop,
                       opts["tol"], robots)  # fmt: skip
    bounds = np.concatenate([[0], np.cumsum(counts)]).tolist()  # rows are grouped by robot, in order
    j_list, piece_list, hit = j_idx.tolist(), pieces.tolist(), predicted.tolist()
    width = (counts * (2 if guarded else 1) + len(obs_rows)).tolist()  # each robot's active slots come first
    obs_pieces = [[str(p) for p in po] for _, _, _, po in obs_rows]
    res_list, status_list = residual.tolist(), status.tolist()
    decisions = []
    for r, i in enumerate(robots.tolist()):
        lo, hi = bounds[r], bounds[r + 1]
        pcs = dict(zip(j_list[lo:hi], piece_list[lo:hi]))
        for k, po in enumerate(obs_pieces):
            pcs[("obstacle", k)] = po[r]
        w = width[r]
        extras = {"constraints": {"a": a[r, :w], "beta": beta[r, :w], "hard": hard[r, :w]}, "pair_gap": pair_gap,
                  "predicted": [j for j, h in zip(j_list[lo:hi], hit[lo:hi]) if h],
                  "residual": res_list[r]}  # fmt: skip
        if not coop[r]:
            decisions.append(Decision(fleet.velocities[i].copy(), "passive", np.zeros(0, int), {}, extras))
            continue
        if status_list[r] == RELAXED:
            extras.update(violation=float(violation[r]), obstacles_kept=bool(kept[r]))
        decisions.append(Decision(v[r].copy(), str(status_list[r]), nbrs[r], pcs, extras))
    elapsed = time.perf_counter() - start
    for d in decisions:
        d.extras["time"] = elapsed / max(len(decisions), 1)
    return decisions


def _keep_preferred(fleet, costs, own, robots, r_idx, j_idx, perceived, opts, prefer, a_pair, b_pair, pieces):
    """Hysteresis: recompute the rows whose preferred piece is within ``hysteresis`` of the chosen one."""
    out_a, out_b, out_p = a_pair.copy(), b_pair.copy(), pieces.copy()
    for row, (r, j) in enumerate(zip(r_idx, j_idx)):
        want = prefer[r].get(int(j)) if prefer[r] else None
        if want is None or want == pieces[row]:
            continue
        one = {**opts, "tie_break": want if want in ("left", "right") else opts["tie_break"],
               "tie_tol": opts["hysteresis"]}  # fmt: skip
        sub_perceived = None if perceived is None else perceived[[r]]
        _, _, a1, b1, p1, _, _, _, _ = _pair_rows(fleet, costs, own, robots[[r]], [np.array([j])], sub_perceived, one)
        out_a[row], out_b[row], out_p[row] = a1[0], b1[0], p1[0]
    return out_a, out_b, out_p


def _verify(v, v_max, a, beta, active, allow, coop, tol, robots) -> np.ndarray:
    """Check every cooperative decision against its own half-planes (the relaxed ones by their violation) and speed.

    Returns the relative residuals; raises :class:`SolverError` naming the first robot beyond ``tol``.
    """
    finite = np.isfinite(v).all(axis=1)
    over = np.maximum(0.0, norm(v) - v_max) / v_max
    excess = np.einsum("rk,rmk->rm", np.nan_to_num(v), a) - beta - allow[:, None]  # weights are at most 1
    worst = np.max(np.where(active, excess, 0.0), axis=1, initial=0.0) / v_max
    residual = np.where(finite, np.maximum(over, worst), np.inf)
    bad = np.flatnonzero(coop & ~(residual <= tol))
    if bad.size:
        r = int(bad[0])
        raise SolverError(f"robot {int(robots[r])}: the decision violates its constraints (relative residual "
                          f"{residual[r]:.3g}, tolerance {tol:g})", status="infeasible")  # fmt: skip
    return residual


def decide(fleet: Fleet, i: int, obstacles=(), **options) -> Decision:
    """Robot ``i``'s velocity from the fleet as it perceives it (here: as given), alone.

    Options: :data:`OPTIONS` (``horizon``, ``reaction_radius``, ``max_neighbours``, ``margin``,
    ``tie_break``, ...). See :func:`decide_many` for noisy views and many robots at once.
    """
    if isinstance(i, bool) or not isinstance(i, (int, np.integer)):
        raise ProblemError(f"i must be a robot index, got {i!r}")
    return decide_many(fleet, [int(i)], obstacles, **options)[0]


def _state(name: str, data, defaults: dict) -> dict:
    if not isinstance(data, dict):
        raise ProblemError(f"{name} must be a dict with position, velocity and a goal or a direction, got {data!r}")
    allowed = {"position", "velocity", "goal", "direction", "radius", "v_max", "w_v", "w_e", "pref_speed", "arrival",
               "cooperative", "id"}  # fmt: skip
    unknown = sorted(set(data) - allowed)
    if unknown:
        raise ProblemError(f"{name}: unknown field(s) {', '.join(unknown)}; allowed: {', '.join(sorted(allowed))}")
    for key in ("position", "velocity"):
        if key not in data:
            raise ProblemError(f"{name} needs {key!r}")
    out = {**defaults, **data}
    if ("goal" in out) == ("direction" in out):
        raise ProblemError(f"{name} needs exactly one of 'goal' and 'direction'")
    return out


class Controller:
    """One robot's CCA controller for a user's own loop.

    It holds the robot's parameters, the decision's options, and its memory: the piece
    it kept against each neighbour (by the neighbour's ``id``), for ``hysteresis``.

    ``ctrl.step(own, neighbours, obstacles) -> (velocity, info)``: ``own`` is a dict with
    ``position``, ``velocity`` and ``goal`` (a position) or ``direction`` (radians);
    each neighbour a dict with ``position``, ``velocity``, ``goal`` or ``direction``, and
    optionally ``radius``, ``v_max``, ``cooperative`` (default True: it runs CCA too) and ``id``.

    Parameters
    ----------
    radius, v_max, w_v, w_e, pref_speed, arrival : float
        This robot's parameters (and the defaults of its neighbours' radius and ``v_max``).
    estimator : {"none", "kalman"}
        ``kalman``: each neighbour's ``position`` is taken as an observation, fused by a
        Kalman filter per ``id`` (:class:`cca_opt.fleet.estimation.Tracker`; its ``velocity`` as
        the observed velocity over the last ``dt``); ``none``: positions are used as given.
    risk : float
        ``eps`` in ``[0, 1)``: the combined radius with each neighbour grows by
        ``z_(1-eps)`` standard deviations of its estimate (``formulations/perception.md``).
    noise, sigma : float
        The observation noise model: a fixed ``sigma`` [m], or ``noise * l^2`` at distance ``l``.
    dt : float
        The time between calls of :meth:`step` [s] (``kalman``).
    estimator_options : dict, optional
        The tracker's ``process_noise`` and ``velocity_noise``.
    **options
        Options of :func:`decide` (``horizon``, ``reaction_radius``, ``max_neighbours``,
        ``margin``, ``hysteresis``, ``tie_break``, ...).
    """

    def __init__(self, radius: float = 1.0, v_max: float = 1.0, w_v: float = 1.0, w_e: float = 1.0,
                 pref_speed: float | None = None, arrival: float = 1.0, estimator: str = "none", risk: float = 0.0,
                 noise: float = 0.0, sigma: float = 0.0, dt: float = 0.5, estimator_options: dict | None = None,
                 **options):  # fmt: skip
        self.params = {
            "radius": _validate.real("radius", radius, low=0.0),
            "v_max": _validate.real("v_max", v_max, low=0.0),
            "w_v": _validate.real("w_v", w_v, low=0.0, strict=False),
            "w_e": _validate.real("w_e", w_e, low=0.0),
            "arrival": _validate.real("arrival", arrival, low=0.0),
        }
        if pref_speed is not None:
            self.params["pref_speed"] = _validate.real("pref_speed", pref_speed, low=0.0)
        self.options = check_decide_options(options)
        self.memory: dict = {}
        self.risk = check_risk(risk)
        self.tracker = Tracker(estimator, dt=dt, noise=noise, sigma=sigma,
                               reaction_radius=self.options["reaction_radius"],
                               v_scale=self.params["v_max"], options=estimator_options)  # fmt: skip

    def step(self, own: dict, neighbours=(), obstacles=()) -> tuple[np.ndarray, dict]:
        """This robot's next velocity, and what the decision used."""
        me = _state("own", own, self.params)
        others = [_state(f"neighbours[{k}]", nb, {"radius": self.params["radius"], "v_max": self.params["v_max"]})
                  for k, nb in enumerate(neighbours)]  # fmt: skip
        states = [me, *others]
        fleet = Fleet(
            positions=[s["position"] for s in states],
            velocities=[s["velocity"] for s in states],
            directions=[s.get("direction", np.nan) for s in states],
            goals=[s.get("goal", (np.nan, np.nan)) for s in states],
            radius=[s["radius"] for s in states],
            v_max=[s["v_max"] for s in states],
            w_v=[s.get("w_v", self.params["w_v"]) for s in states],
            w_e=[s.get("w_e", self.params["w_e"]) for s in states],
            pref_speed=[s.get("pref_speed", s["v_max"]) for s in states],
            arrival=[s.get("arrival", self.params["arrival"]) for s in states],
            cooperative=[True] + [bool(s.get("cooperative", True)) for s in others],
        )
        ids = [s.get("id", k) for k, s in enumerate(others)]
        prefer = [{k + 1: self.memory[i] for k, i in enumerate(ids) if i in self.memory}]
        perceived, pair_margin, stds = self._estimates(fleet, ids, [s.get("velocity") for s in others])
        d = decide_many(fleet, [0], obstacles, prefer=prefer, perceived=perceived, pair_margin=pair_margin,
                        **self.options)[0]  # fmt: skip
        for j, piece in d.pieces.items():
            if isinstance(j, int) and piece in ("left", "right"):
                self.memory[ids[j - 1]] = piece
        info = {"status": d.status, "neighbours": [ids[j - 1] for j in d.neighbours],
                "pieces": {ids[j - 1] if isinstance(j, int) else j: p for j, p in d.pieces.items()}, **d.extras}
        if stds is not None:
            info["estimates"] = {i: {"position": perceived[0, k + 1].copy(), "std": stds[k]} for k, i in enumerate(ids)
                                 if stds[k] is not None}  # fmt: skip
        return d.velocity, info

    def _estimates(self, fleet, ids, velocities):
        """The neighbours' estimated positions, the radius added for each, their std (None: used as given)."""
        plain = self.tracker.estimator == "none" and not self.risk and not (self.tracker.noise or self.tracker.sigma)
        if plain or not ids:
            return None, None, None
        own = fleet.positions[0]
        perceived = fleet.positions[None].copy()
        margin = np.zeros((1, len(fleet)))
        stds: list = []
        for k, i in enumerate(ids):
            est = self.tracker.observe(i, own, fleet.positions[k + 1], velocities[k])
            if est is None:  # beyond the reaction radius: as given (decide ignores it)
                stds.append(None)
                continue
            perceived[0, k + 1] = est.position
            margin[0, k + 1] = safety_extra(est, 0.0, self.risk)
            stds.append(est.std)
        self.tracker.forget([i for i, s in zip(ids, stds) if s is not None])
        return perceived, margin, stds

    def reset(self) -> None:
        """Forget the pieces kept against the neighbours, and the estimator's tracks."""
        self.memory.clear()
        self.tracker.forget()


__all__ = ["Controller", "Decision", "OPTIONS", "decide", "decide_many", "neighbours"]
