"""``solve_fleet``: the joint FCCA of a whole fleet, as a fleet planner would use it.

``min sum_i J_i(V_i)`` over the cooperative robots' velocities, with every pair of
robots in one piece of its CVO, every robot in one piece of every obstacle's velocity
obstacle and of every non-cooperative agent's, and every speed within its limit
(``formulations/fleet_joint.md``). Nonconvex only through the choice of pieces:

- ``search="pieces"`` (default): each pair's piece fixed to the one the pair's own FCCA
  chooses (both robots of a pair would compute the same), then one convex program over
  all velocities (``fleet_fixed_piece.md``), certified for that assignment;
- ``search="exact"``: the global optimum by branch and bound over the assignments, each
  node a convex relaxation with the unassigned pairs dropped (``fleet_search.md``);
- backend ``ipopt``: the joint nonconvex NLP, started from the decentralised decisions
  (``fleet_joint.md``); a local optimum, certified for the assignment it ends in.

Tests: ``tests/test_fleet_solve.py``.
"""

from __future__ import annotations

import heapq
import math
import time
from dataclasses import dataclass, field

import numpy as np

from ..exceptions import BackendNotFound, ProblemError, SolverError
from ..options import Option, check_all, choice, settings_dict
from ..pair import registry
from ..pair.geometry import PIECES, SEPARATION, norm, pair_geometry, unit
from ..pair.registry import COMMON_OPTIONS
from ..status import INACCURATE, INFEASIBLE, OPTIMAL
from ..tolerances import relative_scale
from .joint_program import FleetProgram, fleet_program
from .obstacles import check_obstacles, obstacle_geometry
from .pieces import obstacle_pieces, pair_pieces
from .robots import Fleet, fleet_cost, robot_costs

#: Backends of ``solve_fleet``, in the order ``backend="auto"`` tries them.
FLEET_AUTO_ORDER = ("clarabel", "cvxpy", "ipopt")
#: Branch and bound is for small fleets: at most this many cooperative robots ...
MAX_EXACT_ROBOTS = 6
#: ... and this many constrained pairs and obstacle pairs.
MAX_EXACT_ITEMS = 21

#: Options of ``solve_fleet``.
OPTIONS = {
    **{k: COMMON_OPTIONS[k] for k in ("tie_break", "tie_tol", "tol", "gap_tol", "horizon", "separation")},
    "search": Option("pieces", choice("pieces", "exact"), "fix each pair's piece to its own FCCA's, or branch and "
                     "bound for the global optimum", "'pieces' or 'exact'"),
    "settings": Option(None, settings_dict, "solver settings (Clarabel's, cvxpy.Problem.solve's, or IPOPT's options)",
                       "a dict"),
}  # fmt: skip


@dataclass
class Item:
    """A constrained pair: robots (i, j), a robot and a non-cooperative agent, or a robot and an obstacle."""

    kind: str  # "pair", "agent" or "obstacle"
    i: int
    j: int  # fleet index (pair, agent) or obstacle index
    pieces: list  # [(piece, n, b)] of the valid pieces
    chosen: int  # index into pieces: the pair's own FCCA's piece
    v_other: np.ndarray  # the fixed velocity of a non-cooperative agent (zero for an obstacle)
    scale: float  # the speeds' scale of the item's residual

    @property
    def key(self):
        """The item's identity: the robot pair, or the robot and its obstacle."""
        return (self.i, self.j) if self.kind != "obstacle" else (self.i, ("obstacle", self.j))


@dataclass
class FleetSolution:
    """The fleet's joint decision.

    Attributes
    ----------
    velocities : ndarray, shape (N, 2)
        Every robot's next velocity (a non-cooperative agent's is its own).
    pieces : dict
        ``(i, j) -> piece`` for each pair, ``(i, ("obstacle", k)) -> piece`` for each obstacle.
    cost : float
        ``sum_i J_i(V_i)`` over the cooperative robots.
    status : str
        ``"optimal"``: certified within ``gap_tol`` for the scope in ``extras["certificate"]``
        (``"assignment"``: for the pieces as fixed; ``"global"``: branch and bound); else
        ``"inaccurate"``.
    method, backend, search : str
    solve_time : float
    extras : dict
        ``certificate``, ``solver_calls``, ``nodes`` (branch and bound), ``residuals``.
    """

    velocities: np.ndarray
    pieces: dict
    cost: float
    status: str
    method: str
    backend: str
    search: str
    solve_time: float = 0.0
    extras: dict = field(default_factory=dict)

    def residuals(self, fleet: Fleet, obstacles=(), horizon: float = math.inf, separation: float = SEPARATION) -> dict:
        """Relative residuals: per robot (speed), per pair and per robot-obstacle pair (distance to the pieces)."""
        return fleet_residuals(fleet, self.velocities, check_obstacles(obstacles), horizon, separation)


def fleet_residuals(fleet: Fleet, v, obstacles, horizon: float, separation: float) -> dict:
    """The residuals of a fleet's velocities, each relative to its speed scale.

    Per robot ``max(0, |V_i| - Vmax_i) / Vmax_i``; per pair the distance of ``V_i - V_j`` to its pieces over
    ``Vmax_i + Vmax_j``; per robot and obstacle the distance of ``V_i`` to its pieces over ``Vmax_i``.
    """
    v = np.asarray(v, dtype=float)
    n = len(fleet)
    speed = np.maximum(0.0, norm(v) - fleet.v_max) / fleet.v_max
    speed = np.where(fleet.cooperative, speed, 0.0)
    pairs, obs = {}, {}
    i_idx, j_idx = np.triu_indices(n, 1)
    involve = fleet.cooperative[i_idx] | fleet.cooperative[j_idx]
    i_idx, j_idx = i_idx[involve], j_idx[involve]
    if len(i_idx):
        vm = fleet.v_max[i_idx] + fleet.v_max[j_idx]
        geo = pair_geometry(fleet.positions[j_idx] - fleet.positions[i_idx], fleet.radius[i_idx] + fleet.radius[j_idx],
                            horizon, separation * vm)  # fmt: skip
        pen = geo.penetration(v[i_idx] - v[j_idx]) / vm
        pairs = dict(zip(zip(i_idx.tolist(), j_idx.tolist()), pen.tolist()))
    coop = np.flatnonzero(fleet.cooperative)
    for k, o in enumerate(obstacles):
        if len(coop):
            geo = obstacle_geometry(o, fleet.positions[coop], fleet.radius[coop], horizon,
                                    separation * fleet.v_max[coop])  # fmt: skip
            pen = geo.penetration(v[coop]) / fleet.v_max[coop]
            obs.update({(int(i), ("obstacle", k)): float(r) for i, r in zip(coop, np.atleast_1d(pen))})
    worst = max([float(speed.max(initial=0.0)), *pairs.values(), *obs.values()])
    return {"speed": speed.tolist(), "pairs": pairs, "obstacles": obs, "max": worst}


@dataclass
class Items:
    """Every constrained pair as arrays over K items, in the order of :class:`Item`'s list (pairs, then obstacles).

    ``kind`` 0 a pair of cooperative robots, 1 a robot and a non-cooperative agent, 2 a robot and an obstacle;
    ``n``, ``b`` and ``valid`` (K, 4) every piece in the order of ``PIECES`` (an agent's ``b`` the piece's own offset,
    ``n . v_other`` taken off); ``pick`` the index of the item's own FCCA's piece.
    """

    kind: np.ndarray  # (K,)
    i: np.ndarray  # (K,)
    j: np.ndarray  # (K,) fleet index (pair, agent) or obstacle index
    n: np.ndarray  # (K, 4, 2)
    b: np.ndarray  # (K, 4)
    valid: np.ndarray  # (K, 4)
    pick: np.ndarray  # (K,)
    v_other: np.ndarray  # (K, 2)
    scale: np.ndarray  # (K,)

    def __len__(self) -> int:
        return len(self.kind)

    def keys(self) -> list:
        """Each item's identity (:attr:`Item.key`)."""
        kinds, i, j = self.kind.tolist(), self.i.tolist(), self.j.tolist()
        return [(a, b) if k != 2 else (a, ("obstacle", b)) for k, a, b in zip(kinds, i, j)]

    def listed(self) -> list[Item]:
        """The items one by one, with their valid pieces (branch and bound, IPOPT)."""
        out, names = [], ("pair", "agent", "obstacle")
        valids, offsets = self.valid.tolist(), self.b.tolist()
        for r, (kind, i, j, pick) in enumerate(zip(self.kind.tolist(), self.i.tolist(), self.j.tolist(),
                                                   self.pick.tolist())):  # fmt: skip
            valid = [k for k in range(len(PIECES)) if valids[r][k]]
            pieces = [(PIECES[k], self.n[r, k], offsets[r][k]) for k in valid]
            out.append(Item(names[kind], i, j, pieces, valid.index(pick), self.v_other[r], float(self.scale[r])))
        return out


def _items(fleet: Fleet, obstacles, costs, own, opts) -> Items:
    """Every constrained pair, with its valid pieces and its own FCCA's piece."""
    n = len(fleet)
    i_idx, j_idx = np.triu_indices(n, 1)
    coop = fleet.cooperative
    # orient every mixed pair with the cooperative robot first
    swap = ~coop[i_idx] & coop[j_idx]
    i_idx, j_idx = np.where(swap, j_idx, i_idx), np.where(swap, i_idx, j_idx)
    keep = coop[i_idx]
    i_idx, j_idx = i_idx[keep], j_idx[keep]
    parts = []
    if len(i_idx):
        pp = pair_pieces(fleet, costs, own, i_idx, j_idx, fleet.positions[j_idx], opts)
        agent = ~coop[j_idx]
        v_other = np.where(agent[:, None], fleet.velocities[j_idx], 0.0)
        b = np.array(pp.b)
        for r in np.flatnonzero(agent).tolist():  # an agent's b holds n . v_j (pair_pieces): the piece's own offset
            for k in range(len(PIECES)):
                if pp.valid[r, k]:
                    b[r, k] = float(pp.b[r, k]) - float(pp.n[r, k] @ v_other[r])
        scale = fleet.v_max[i_idx] + np.where(agent, 0.0, fleet.v_max[j_idx])
        parts.append((agent.astype(int), i_idx, j_idx, pp.n, b, pp.valid, pp.pick, v_other, scale))
    robots = np.flatnonzero(coop)
    for k, obs in enumerate(obstacles):
        if not len(robots):
            break
        op = obstacle_pieces(fleet, costs, own, robots, obs, opts)
        m = len(robots)
        parts.append((np.full(m, 2), robots, np.full(m, k), op.n, op.b, op.valid, op.pick, np.zeros((m, 2)),
                      fleet.v_max[robots]))  # fmt: skip
    if not parts:
        return Items(np.zeros(0, int), np.zeros(0, int), np.zeros(0, int), np.zeros((0, len(PIECES), 2)),
                     np.zeros((0, len(PIECES))), np.zeros((0, len(PIECES)), bool), np.zeros(0, int), np.zeros((0, 2)),
                     np.zeros(0))  # fmt: skip
    cols = [np.concatenate(c) for c in zip(*parts)]
    return Items(cols[0], cols[1].astype(int), cols[2].astype(int), cols[3], cols[4].astype(float), cols[5],
                 cols[6].astype(int), cols[7], cols[8].astype(float))  # fmt: skip


def _chosen_program(costs, coop, items: Items) -> FleetProgram:
    """The scaled fixed-piece program with every item on its own FCCA's piece (``search="pieces"``)."""
    var = np.full(len(costs.k), -1)
    var[coop] = np.arange(len(coop))
    r = np.arange(len(items))
    j = np.where(items.kind == 0, var[items.j], -1)
    return fleet_program(costs.k[coop], costs.c[coop], costs.const[coop], costs.v_max[coop], var[items.i], j,
                         items.n[r, items.pick], items.b[r, items.pick], items.v_other)  # fmt: skip


def _program(costs, coop_index, items, assignment: dict) -> FleetProgram:
    """The scaled fixed-piece program of the assigned items (``assignment``: item index -> piece index)."""
    rows = []
    for it_index, p_index in assignment.items():
        it = items[it_index]
        _, n, b = it.pieces[p_index]
        j = coop_index[it.j] if it.kind == "pair" else -1
        rows.append((coop_index[it.i], j, n, b, it.v_other))
    coop = sorted(coop_index, key=coop_index.get)
    i, j, n, b, v_other = zip(*rows) if rows else ((), (), (), (), ())
    return fleet_program(costs.k[coop], costs.c[coop], costs.const[coop], costs.v_max[coop], np.array(i, dtype=int),
                         np.array(j, dtype=int), np.array(n, dtype=float).reshape(-1, 2), np.array(b, dtype=float),
                         np.array(v_other, dtype=float).reshape(-1, 2))  # fmt: skip


def _solve_program(backend: str, prog: FleetProgram, settings: dict):
    from ..pair.solvers import solve_fleet_program

    x, status, info = solve_fleet_program(backend, prog, settings)
    lower = prog.dual_bound(info.pop("duals"))
    return x, status, info, lower


def _velocities(fleet, coop_index, x) -> np.ndarray:
    v = fleet.velocities.astype(float).copy()
    coop = np.array(sorted(coop_index, key=coop_index.get), dtype=int)
    if len(coop):
        v[coop] = np.asarray(x)[[coop_index[i] for i in coop.tolist()]] * fleet.v_max[coop][:, None]
    return v


def _violation(items, v, it_index) -> float:
    """How far item ``it_index`` is from all its pieces at velocities ``v`` (scaled by its speeds)."""
    it = items[it_index]
    rel = v[it.i] - (v[it.j] if it.kind == "pair" else it.v_other)
    return max(0.0, min(float(n @ rel) - b for _, n, b in it.pieces)) / it.scale


def _branch_and_bound(backend, fleet, costs, coop_index, items, opts, calls):
    """The global optimum over the assignments of pieces (best-first; the unassigned items dropped)."""
    tol = opts["gap_tol"]
    incumbent, best = math.inf, None
    heap = [(-math.inf, 0, {})]
    counter, nodes, lower_global = 1, 0, math.inf
    while heap:
        bound, _, assign = heapq.heappop(heap)
        if bound >= incumbent - tol * relative_scale(incumbent):
            lower_global = min(lower_global, bound)
            continue
        prog = _program(costs, coop_index, items, assign)
        try:
            x, status, info, lower = _solve_program(backend, prog, opts["settings"])
        except SolverError as exc:
            if exc.status == "infeasible":
                continue  # an assignment with no feasible point
            raise
        nodes += 1
        calls.append(info)
        value = prog.scale * prog.value(x) + prog.const
        lower = prog.scale * lower + prog.const
        if lower >= incumbent - tol * relative_scale(incumbent):
            lower_global = min(lower_global, lower)
            continue
        v = _velocities(fleet, coop_index, x)
        free = [k for k in range(len(items)) if k not in assign]
        viol = [(_violation(items, v, k), k) for k in free]
        worst, k_worst = max(viol, default=(0.0, None))
        if worst <= opts["tol"]:
            if value < incumbent:
                incumbent, best = value, (x, dict(assign), lower, status)
            continue
        for p_index in range(len(items[k_worst].pieces)):
            heapq.heappush(heap, (lower, counter, {**assign, k_worst: p_index}))
            counter += 1
    if best is None:
        raise SolverError("branch and bound found no assignment of pieces with a feasible point", status=INFEASIBLE)
    x, assign, lower, status = best
    return x, assign, min(lower_global, lower), nodes


def resolve_fleet_backend(method: str, backend: str) -> registry.Backend:
    """The backend of ``solve_fleet`` (``auto``: the first installed of :data:`FLEET_AUTO_ORDER`)."""
    if method != "fcca":
        raise BackendNotFound(f"solve_fleet solves the FCCA only (method 'fcca'), got {method!r}; for a pair's "
                              "DCCA or SCCA use cca_opt.pair.solve")  # fmt: skip
    installed = [b for b in FLEET_AUTO_ORDER if registry.BACKENDS[b].installed()]
    if backend == "auto":
        if not installed:
            raise BackendNotFound("solve_fleet needs a solver: pip install 'cca_opt[clarabel]' (or cvxpy, ipopt)")
        return registry.BACKENDS[installed[0]]
    if not isinstance(backend, str) or backend not in FLEET_AUTO_ORDER:
        raise BackendNotFound(f"unknown fleet backend {backend!r}; fleet backends: {', '.join(FLEET_AUTO_ORDER)} "
                              f"(installed: {', '.join(installed)}), or 'auto'")  # fmt: skip
    spec = registry.BACKENDS[backend]
    if not spec.installed():
        raise BackendNotFound(f"fleet backend {backend!r} is not installed: {spec.install_hint()}")
    return spec


def check_fleet_options(options: dict) -> dict:
    """The options completed with defaults, or :class:`ProblemError`."""
    return check_all(options, OPTIONS, "solve_fleet")


def solve_fleet(fleet: Fleet, method: str = "fcca", backend: str = "auto", obstacles=(), **options) -> FleetSolution:
    """The joint FCCA decision of every cooperative robot of ``fleet``.

    Parameters
    ----------
    fleet : Fleet
    method : {"fcca"}
    backend : {"auto", "clarabel", "cvxpy", "ipopt"}
    obstacles : sequence of Obstacle
    **options
        ``search`` (``"pieces"`` or ``"exact"``), ``horizon``, ``separation``, ``settings``,
        ``tie_break``, ``tie_tol``, ``tol``, ``gap_tol`` (:data:`OPTIONS`).

    Returns
    -------
    FleetSolution
        Verified against every pair, obstacle and speed limit within ``tol`` (relative).

    Raises
    ------
    ProblemError
        Bad input or options, or ``search="exact"`` beyond :data:`MAX_EXACT_ROBOTS` robots
        or :data:`MAX_EXACT_ITEMS` constrained pairs.
    BackendNotFound
        An unknown or missing backend.
    SolverError
        The solver failed, the program had no feasible point, or the answer failed the check.
    """
    if not isinstance(fleet, Fleet):
        raise ProblemError(f"fleet must be a cca_opt.Fleet, got {type(fleet).__name__}")
    obstacles = check_obstacles(obstacles)
    spec = resolve_fleet_backend(method, backend)
    opts = check_fleet_options(options)
    coop = np.flatnonzero(fleet.cooperative)
    if opts["search"] == "exact":
        if spec.name == "ipopt":
            raise ProblemError("search='exact' is branch and bound over convex programs: use backend 'clarabel' or "
                               "'cvxpy'")  # fmt: skip
        if len(coop) > MAX_EXACT_ROBOTS:
            raise ProblemError(f"search='exact' is for fleets of at most {MAX_EXACT_ROBOTS} cooperative robots, "
                               f"got {len(coop)}; use search='pieces'")  # fmt: skip
    start = time.perf_counter()
    costs = robot_costs(fleet)
    own = costs.own_optima()
    table = _items(fleet, obstacles, costs, own, opts)
    if opts["search"] == "exact" and len(table) > MAX_EXACT_ITEMS:
        raise ProblemError(f"search='exact' is for at most {MAX_EXACT_ITEMS} constrained pairs and obstacle pairs, "
                           f"got {len(table)}; use search='pieces'")  # fmt: skip
    coop_index = {int(i): k for k, i in enumerate(coop)}
    calls: list = []
    extras: dict = {"solver_calls": calls, "items": len(table)}
    if spec.name == "ipopt" or opts["search"] == "exact":
        items = table.listed()
        if spec.name == "ipopt":
            x, assign, lower, scope = _ipopt(fleet, costs, own, coop_index, items, obstacles, opts, calls)
        else:
            x, assign, lower, nodes = _branch_and_bound(spec.name, fleet, costs, coop_index, items, opts, calls)
            extras["nodes"] = nodes
            scope = "global"
        pieces = {items[k].key: items[k].pieces[p][0] for k, p in assign.items()}
    else:
        prog = _chosen_program(costs, coop, table)
        x, status, info, lower = _solve_program(spec.name, prog, opts["settings"])
        calls.append(info)
        lower = prog.scale * lower + prog.const
        scope = "assignment"
    v = _velocities(fleet, coop_index, x)
    j = fleet_cost(fleet, v)
    elapsed = time.perf_counter() - start
    res = fleet_residuals(fleet, v, obstacles, opts["horizon"], opts["separation"])
    extras["residuals"] = res
    if not res["max"] <= opts["tol"]:
        raise SolverError(f"fcca/{spec.name} returned a fleet decision that fails the check (largest relative residual "
                          f"{res['max']:.3g}, tolerance {opts['tol']:g})", status=INFEASIBLE,
                          extras=extras)  # fmt: skip
    tolerance = opts["gap_tol"] * relative_scale(j, lower) if lower is not None else None
    extras["certificate"] = {"lower_bound": lower, "gap": None if lower is None else j - lower, "tolerance": tolerance,
                             "scope": scope}  # fmt: skip
    status = OPTIMAL if lower is not None and j - lower <= tolerance else INACCURATE
    if opts["search"] == "pieces" and spec.name != "ipopt":
        pieces = dict(zip(table.keys(), (PIECES[p] for p in table.pick.tolist())))
    return FleetSolution(v, pieces, j, status, method, spec.name, opts["search"], elapsed, extras)


def _convex_backend():
    return next((b for b in ("clarabel", "cvxpy") if registry.BACKENDS[b].installed()), None)


def _ipopt(fleet, costs, own, coop_index, items, obstacles, opts, calls):
    """The joint NLP, certified for the assignment it ends in.

    It starts from the pairwise pieces' answer (the fixed-piece program's, or without a convex solver the
    decentralised decisions) and keeps the better of it and its start; certified for the assignment it ends in.
    """
    from ..pair.solvers import QUIET, fleet_nlp
    from .decision import decide_many

    assign = {k: it.chosen for k, it in enumerate(items)}
    prog = _program(costs, coop_index, items, assign)
    convex = _convex_backend()
    if convex is not None:
        x0, _, info0, _ = _solve_program(convex, prog, {})
        calls.append({**info0, "program": "start"})
    else:
        start = [d.velocity for d in decide_many(fleet, np.array(sorted(coop_index)), obstacles,
                                                 horizon=opts["horizon"], separation=opts["separation"],
                                                 tie_break=opts["tie_break"])]  # fmt: skip
        x0 = np.array([s / fleet.v_max[i] for s, i in zip(start, sorted(coop_index))])
    struct, params = [], []
    for it in items:
        i = coop_index[it.i]
        j = coop_index[it.j] if it.kind == "pair" else -1
        s = float(fleet.v_max[it.i] + (fleet.v_max[it.j] if it.kind == "pair" else 0.0))
        names = [p for p, _, _ in it.pieces]
        legs = "left" in names
        q = np.zeros(12)
        q[0], q[1] = fleet.v_max[it.i] / s, (fleet.v_max[it.j] / s if j >= 0 else 0.0)
        q[2:4] = it.v_other / s
        geo = _item_cone(fleet, it, obstacles, opts)
        q[4:6], q[6] = unit(geo[0]), math.cos(geo[1])
        q[7] = 0.0 if legs else QUIET
        other = [(p, n, b) for p, n, b in it.pieces if p in ("front", "apart")]
        if other:
            _, n, b = other[0]
            q[8:10], q[10] = n, b / s
        else:
            q[8:10], q[10] = 0.0, -QUIET
        struct.append((i, j))
        params.append(q)
    # a local method: keep its start where that is feasible and better, or where IPOPT did not converge from it
    start_ok = fleet_residuals(fleet, _velocities(fleet, coop_index, x0), obstacles, opts["horizon"],
                               opts["separation"])["max"] <= opts["tol"]  # fmt: skip
    try:
        x, status, info = fleet_nlp(prog, struct, np.array(params), x0, opts["settings"])
    except SolverError as exc:
        if not start_ok:
            raise
        x, info = x0, {**exc.extras, "not_converged": True}
    calls.append(info)
    if start_ok and prog.value(x0) < prog.value(x):
        x = x0
        info["kept_start"] = True
    v = _velocities(fleet, coop_index, x)
    # the assignment it ended in, and that assignment's certified bound if a convex solver is installed
    final = {}
    for k, it in enumerate(items):
        rel = v[it.i] - (v[it.j] if it.kind == "pair" else it.v_other)
        final[k] = int(np.argmin([float(n @ rel) - b for _, n, b in it.pieces]))
    lower = None
    if convex is not None:
        fixed = _program(costs, coop_index, items, final)
        _, _, info2, low = _solve_program(convex, fixed, {})
        calls.append({**info2, "program": "certificate"})
        lower = fixed.scale * low + fixed.const
    return x, final, lower, "assignment"


def _item_cone(fleet, it: Item, obstacles, opts):
    """``(phi, alpha)`` of an item's cone."""
    if it.kind == "obstacle":
        g = obstacle_geometry(obstacles[it.j], fleet.positions[[it.i]], fleet.radius[[it.i]], opts["horizon"])
        return float(g.phi[0]), float(g.alpha[0])
    g = pair_geometry(fleet.positions[it.j] - fleet.positions[it.i], fleet.radius[it.i] + fleet.radius[it.j])
    return float(g.phi), float(g.alpha)
