"""The decentralised decision: each robot alone, no communication (``formulations/decentralised.md``).

Robot i, with itself as A:

1. takes its neighbours: the nearest ``max_neighbours`` within the reaction radius (its intent,
   :mod:`cca_opt.fleet.neighbours`), and every robot that could reach it within the step ``time_step``
   (its safety, :func:`within_reach`), whatever their count;
2. solves each neighbour pair's FCCA exactly (:func:`cca_opt.fleet.pieces.pair_pieces`), in the
   pair's own orientation, so that both robots of a pair compute the same;
3. stacks its half-planes (:mod:`cca_opt.fleet.constraints`), one function per kind: the pairs'
   separating lines over the step (``SAFETY``: the room split so that ``V = 0`` keeps both robots),
   the non-cooperative agents' (``WALKER``), the obstacles' pieces (``OBSTACLE``) and the pairs'
   CCA pieces pinned at the pairs' optima (``INTENT``);
4. solves its program once, tier by tier (:func:`cca_opt.fleet.robot_program.solve_tiers`).

Whatever the density, the other neighbours, the obstacles or the relaxations, every cooperative
pair stays apart over the step (the safety theorem, under identical perception). For two robots
this is exactly the pair's FCCA whenever that optimum keeps them apart over the step. Everything
is vectorised over the deciding robots and their neighbours (:func:`decide_many`); :func:`decide`
is one robot. Tests: ``tests/test_decision.py``.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from .. import _validate
from ..exceptions import ProblemError, SolverError
from ..options import Option, boolean, check_all, choice, fraction, horizon, nonnegative, positive
from ..pair.encounter import TIME_STEP
from ..pair.geometry import PIECES, nan_to_zero, norm
from ..pair.registry import COMMON_OPTIONS, keep_side
from ..status import EXPOSED, OPTIMAL, OVERLAP, PASSIVE, RELAXED
from ..tolerances import OVERLAP_TOL
from .constraints import (
    CLOCKS,
    OBSTACLE,
    ROOM,
    SAFETY,
    SPLITS,
    TIERS,
    UNSYNCHRONISED_SHARE,
    WALKER,
    HalfPlanes,
    chosen_pieces,
    intent_rows,
    obstacle_rows,  # fmt: skip
    safety_rows,
    walker_rows,
)
from .deadlock import ROUNDS, give_way, open_gaps
from .neighbours import close_pairs, neighbours, pair_reach, points_within
from .obstacles import check_obstacles
from .passages import narrow_passages, take_turns
from .pieces import PairPieces, obstacle_pieces, pair_pieces
from .robot_program import solve_tiers
from .robots import OBJECTIVES, Fleet, observed_costs, robot_costs

#: The intent's default room beyond the combined radius, as a fraction of it.
CLEARANCE = 0.05
#: The least weight of an intent row (a neighbour at contact); a neighbour a combined radius away or more has 1.
WEIGHT_FLOOR = 0.01


def _count(name, value):
    return _validate.integer(name, value, low=0)


#: The roundabout's angle [rad] under ``roundabout="auto"``: holonomic robots, unicycles (the sweep of
#: formulations/decentralised.md, "The roundabout").
ROUNDABOUT = {"holonomic": 0.3, "unicycle": 0.2}
#: A robot turns when another is within this many combined radii ahead of it (within 90 degrees of its goal's
#: direction), and its goal farther than ``ROUNDABOUT_FAR`` of its radii.
ROUNDABOUT_NEAR, ROUNDABOUT_FAR = 4.0, 8.0
#: A robot ahead that leads the way does not make a robot turn: its observed velocity along the robot's goal
#: direction at least this share of its speed limit (a stream's robots follow each other without turning aside).
#: None: every robot ahead counts (unicycles: measured, formulations/decentralised.md).
ROUNDABOUT_LEAD = {"holonomic": 0.5, "unicycle": None}


def _angle_or_auto(name, value):
    """``"auto"`` or a number >= 0."""
    if isinstance(value, str) and value == "auto":
        return value
    return nonnegative(name, value)


def _bool_or_auto(name, value):
    """``"auto"``, True or False."""
    if isinstance(value, str) and value == "auto":
        return value
    return boolean(name, value)


#: Options of the decentralised decision.
OPTIONS = {
    "horizon": COMMON_OPTIONS["horizon"],
    "separation": COMMON_OPTIONS["separation"],
    "obstacle_horizon": Option(math.inf, horizon, "the time horizon of the obstacles' velocity obstacles in the "
                               "intent [s] (RVO2's timeHorizonObst): a wall farther than this at the velocity does "
                               "not bind (the obstacles' safety rows hold whatever it is)", "a number > 0 or inf"),
    "tie_break": COMMON_OPTIONS["tie_break"],
    "tie_tol": COMMON_OPTIONS["tie_tol"],
    "tol": COMMON_OPTIONS["tol"],
    "reaction_radius": Option(math.inf, horizon, "neighbours farther than this are left out of the intent [m]",
                              "a number > 0 or inf"),
    "max_neighbours": Option(10, _count, "at most this many neighbours in the intent, nearest first "
                             "(every robot that could reach it within the step is kept safe from anyway)",
                             "an integer >= 0"),
    "margin": Option(0.0, nonnegative, "added to every combined radius [m]", "a number >= 0"),
    "clearance": Option(CLEARANCE, nonnegative, "the room the intent keeps, as a fraction of the combined radius: the "
                        "pairs plan to pass this much farther apart, so that their safety rows seldom bind (the "
                        "safety rows keep the plain radius)", "a number >= 0"),
    "keep_clearance": Option(False, boolean, "keep the clearance in rows of its own too, a tier above the intent: "
                             "the safety rows again at the combined radius grown by the clearance, kept whenever "
                             "they can be (measured: every pair passes that far apart, and most flows are slower; "
                             "formulations/decentralised.md)", "True or False"),
    "hysteresis": Option(0.0, fraction, "keep a neighbour's last piece unless another is better by more than this "
                         "(relative)", "a number in [0, 1)"),
    "right_of_way": Option(0.1, fraction, "a pair in conflict within a step's reach is stalled when its robot with the "
                           "right of way (its first by position, unless home) is slower than this fraction of its "
                           "speed limit; the other then yields", "a number in [0, 1); 0: never"),
    "streams": Option(True, boolean, "a stream's right of way through the narrow passages between obstacles (a "
                      "door): one direction at a time, the robots that would cross the other way waiting clear of it",
                      "True or False"),
    "gaps": Option("auto", _bool_or_auto, "the gap rule: robots parked at their goals (within their arrival "
                   "distance) on both sides of a stalled robot's way, too close together for it to pass between "
                   "them, step off its way (where no passage between obstacles is narrow, the stream's rule "
                   "governing there); 'auto': holonomic robots (measured, formulations/decentralised.md)",
                   "'auto', True or False"),
    "roundabout": Option("auto", _angle_or_auto, "a goal robot with a robot close ahead (within four combined radii, "
                         "within 90 degrees of its goal's direction; a holonomic one that leads the way does not "
                         "count) and its goal farther than eight radii heads this "
                         "many radians to the right of its goal (the intent only: a keep-right convention that turns "
                         "a crowd into a roundabout before it jams); 'auto': 0.3 for holonomic robots, 0.2 for "
                         "unicycles (measured, formulations/decentralised.md); 0: off", "'auto' or a number >= 0"),
    "time_step": Option(TIME_STEP, positive, "the control period [s]: every pair is kept apart over it",
                        "a number > 0"),
    "delta_p": Option(0.0, nonnegative, "a bound on every robot's error in every neighbour's position [m]: the safety "
                      "rows hold for any truth within it (the bounded-disagreement theorem)", "a number >= 0"),
    "delta_v": Option(0.0, nonnegative, "a bound on every robot's error in every neighbour's velocity [m/s] (the "
                      "motion split's)", "a number >= 0"),
    "latency": Option(0.0, nonnegative, "the age of the observations of the neighbours [s]: each neighbour may have "
                      "moved anywhere within its speed limit since (a cooperative one, within the row it kept, given "
                      "past_positions)", "a number >= 0"),
    "split": Option("auto", choice(*SPLITS), "how a pair's room is shared: 'motion' by the two robots' observed "
                    "motions (the room shrunk by how far their computations can differ), 'speed' by their speed "
                    "limits, 'auto' motion where the two robots compute the same numbers (no error, fresh "
                    "observations), speed otherwise", "one of " + ", ".join(SPLITS)),
    "clocks": Option("synchronous", choice(*CLOCKS), "'unsynchronised': the robots decide each at its own phase of "
                     "the period, and each keeps a 1/e of its share of every pair's room (measured, not proven: "
                     "formulations/decentralised.md)", "one of " + ", ".join(CLOCKS)),
    "objectives": Option("given", choice(*OBJECTIVES), "the neighbours' objectives in the pairs' programs (the "
                         "intent): 'given' a neighbour's own where it is given (inferred from its motion where not), "
                         "'observed' every neighbour's inferred from its observed motion, as a real robot must (its "
                         "own objective is its own)", "one of " + ", ".join(OBJECTIVES)),
}  # fmt: skip


_CHECKED: dict = {}


def check_decide_options(options: dict) -> dict:
    """The options completed with defaults, or :class:`ProblemError` naming a bad one.

    A set of options checked before is answered from a small cache (a Controller passes the same ones every step),
    keyed by each value's type too (``True`` and ``1`` are equal, and only one of them is a boolean).
    """
    try:
        key = tuple((k, type(v), v) for k, v in sorted(options.items()))
        hash(key)
    except TypeError:  # an unhashable value: checked every time
        return check_all(options, OPTIONS, "decide")
    out = _CHECKED.get(key)
    if out is None:
        out = check_all(options, OPTIONS, "decide")
        if len(_CHECKED) >= 64:
            _CHECKED.clear()
        _CHECKED[key] = out
    return dict(out)


def within_reach(fleet, robots, perceived, pair_margin, opts):
    """Every (decider slot, robot) pair that could meet within the step, as two index arrays.

    Robot j can reach robot i within ``time_step`` when their gap ``|p_j - p_i| - (R_i + R_j)``
    (with the option ``margin``, the clearance where ``keep_clearance``, and the perception margin
    ``pair_margin`` up to the size of the step's reach) is below ``(Vmax_i + s_j) dt``, ``s_j`` its speed
    limit (a cooperative robot) or its speed (a non-cooperative agent keeps its velocity). As robot i
    perceives it.
    """
    n, dt = len(fleet), opts["time_step"]
    speed = np.where(fleet.cooperative, fleet.v_max, norm(fleet.velocities))
    p_i = fleet.positions[robots]
    late = opts["latency"] * speed  # how far each robot may have moved since it was observed
    grow = 1.0 + (opts["clearance"] if opts["keep_clearance"] else 0.0)  # the room rows' radius, if kept
    if perceived is None:  # the candidates (one k-d tree query, or every pair of a few robots), then the exact test
        reach = pair_reach(grow * float(fleet.radius.max()), float(max(speed.max(), fleet.v_max.max())), dt,
                           opts["margin"] + opts["delta_p"] + float(late.max()))  # fmt: skip
        r_idx, j_idx = points_within(fleet.positions, p_i, reach * (1 + 1e-9) + 1e-12)
        p_j = fleet.positions[j_idx]
    else:
        r_idx, j_idx = np.divmod(np.arange(len(robots) * n), n)
        p_j = perceived.reshape(-1, 2)
    i_idx = robots[r_idx]
    reach = (fleet.v_max[i_idx] + speed[j_idx]) * dt
    extra = opts["margin"] + opts["delta_p"] + late[j_idx] + (0.0 if pair_margin is None else pair_margin[r_idx, j_idx])
    gap = norm(p_j - p_i[r_idx]) - grow * (fleet.radius[i_idx] + fleet.radius[j_idx]) - extra
    keep = (j_idx != i_idx) & (gap < reach)
    return r_idx[keep], j_idx[keep]


@dataclass
class Decision:
    """One robot's decision.

    Attributes
    ----------
    velocity : ndarray, shape (2,)
        The velocity it executes [m/s].
    status : str
        One of :data:`cca_opt.STATUSES` (``cca_opt.status``): ``"optimal"`` (the exact optimum of its
        program, every half-plane kept), ``"relaxed"`` (its pairs' CCA pieces, or its obstacles',
        had no common point within the safety rows: the least largest weighted violation of them,
        ``extras["levels"]``), ``"exposed"`` (a non-cooperative agent alone closes the gap within
        the step: the least violation of its rows), ``"overlap"`` (the robot already overlaps a
        robot or an obstacle and separates from it as fast as it can), or ``"passive"`` (a
        non-cooperative robot keeps its velocity).
    neighbours : ndarray of int
        The robots of its intent, nearest first.
    pieces : dict
        ``j -> piece`` for each neighbour of its intent, ``("obstacle", k) -> piece`` for each obstacle.
    extras : dict
        For a unicycle (``velocity`` is then its point's), the wheel commands ``wheels = (v, omega)``.
        The half-planes ``a . V <= beta`` it kept (``constraints``: ``a``, ``beta``, ``tier``,
        ``source``), each tier's level (``levels``), the neighbours whose pair's own optima
        predicted a collision (``predicted``), the robots within reach (``within_reach``), the
        largest gap of the pair programs to their dual bounds (``pair_gap``), the relative
        ``residual`` of its check, timings.
    """

    velocity: np.ndarray
    status: str
    neighbours: np.ndarray
    pieces: dict = field(default_factory=dict)
    extras: dict = field(default_factory=dict)


class _Decided(Decision):
    """A :class:`Decision` of a batch whose ``pieces`` and ``extras`` are made when first read.

    A simulator reads the velocities and statuses of every step's decisions, and their rows seldom:
    each decision's dictionaries are cut from the batch's arrays (:class:`_Batch`) on demand.
    """

    def __init__(self, velocity, status, neighbours, batch, slot):
        self.velocity, self.status, self.neighbours = velocity, status, neighbours
        self._batch, self._slot = batch, slot

    def _unpack(self):
        pieces, extras = self._batch.unpack(self._slot)
        self.__dict__.update(pieces=pieces, extras=extras)

    def __getattr__(self, name):  # pieces and extras, on the first read
        if name in ("pieces", "extras") and "_batch" in self.__dict__:
            self._unpack()
            return self.__dict__[name]
        raise AttributeError(name)

    def __repr__(self):
        return (f"Decision(velocity={self.velocity!r}, status={self.status!r}, neighbours={self.neighbours!r}, "
                f"pieces={self.pieces!r}, extras={self.extras!r})")

    def __eq__(self, other):
        if not isinstance(other, Decision):
            return NotImplemented
        return all(_same(getattr(self, k), getattr(other, k)) for k in ("velocity", "status", "neighbours", "pieces",
                                                                         "extras"))  # fmt: skip

    __hash__ = None


def _same(a, b) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return isinstance(a, np.ndarray) and isinstance(b, np.ndarray) and np.array_equal(a, b)
    return a == b


def _indices(name, value, n, ranged: bool = True) -> np.ndarray:
    """``value`` as a 1-D array of robot indices in ``0..n-1``, or :class:`ProblemError` naming ``name``.

    ``ranged`` False: the caller checks the range (of many lists at once).
    """
    if isinstance(value, np.ndarray) and value.ndim == 1 and value.dtype.kind in "iu":
        arr = value.astype(int, copy=False)
    else:
        arr = np.asarray(value)
        if isinstance(value, (str, bytes)) or arr.ndim > 1 or not (arr.dtype.kind in "iu" or arr.size == 0):
            raise ProblemError(f"{name} must be a sequence of robot indices (integers in 0..{n - 1}), got {value!r}")
        arr = arr.astype(int).reshape(-1)
    if ranged and arr.size and (arr.min() < 0 or arr.max() >= n):
        raise ProblemError(f"{name} must be indices in 0..{n - 1}, got {arr.tolist()}")
    return arr


def _floats(name, value) -> np.ndarray:
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ProblemError(f"{name} must be an array of numbers, got {value!r}") from None


def _check_neighbour_lists(lists, robots, n) -> list:
    """Each decider's intent neighbours: robots of the fleet, not itself, each once.

    Checked at once (a crowd simulator passes them every step), and entry by entry only to name a bad one.
    """
    if isinstance(lists, (str, bytes)) or not hasattr(lists, "__len__") or len(lists) != len(robots):
        raise ProblemError(f"neighbour_lists must hold one sequence of robot indices per deciding robot "
                           f"({len(robots)}), got {lists!r}")  # fmt: skip
    try:
        counts = np.array([len(js) for js in lists], dtype=int)
        flat = np.concatenate([js for js, c in zip(lists, counts) if c]) if counts.sum() else np.zeros(0, int)
    except (TypeError, ValueError):
        flat = None
    if flat is None or flat.ndim != 1 or flat.dtype.kind not in "iu":
        for r, js in enumerate(lists):  # the first bad entry, named
            _indices(f"neighbour_lists[{r}]", js, n)
        raise ProblemError("neighbour_lists must hold sequences of robot indices")  # unreachable: one is named above
    owner = np.repeat(np.arange(len(lists)), counts)
    outside = (flat < 0) | (flat >= n)
    if outside.any():
        r = int(owner[np.flatnonzero(outside)[0]])
        raise ProblemError(f"neighbour_lists[{r}] must be robot indices in 0..{n - 1}, got {list(lists[r])}")
    own = flat == robots[owner]
    if own.any():
        r = int(owner[np.flatnonzero(own)[0]])
        raise ProblemError(f"neighbour_lists[{r}] holds robot {int(robots[r])} itself; a robot is not its own "
                           "neighbour")  # fmt: skip
    key = owner * n + flat
    if key.size and np.bincount(key, minlength=len(lists) * n).max() > 1:
        key = np.sort(key)
        r, j = divmod(int(key[np.flatnonzero(key[1:] == key[:-1])[0]]), n)
        raise ProblemError(f"neighbour_lists[{r}] holds robot {j} twice; each neighbour once")
    return lists


def _check_prefer(prefer, count, n, entries: bool = True) -> None:
    """``prefer``: per decider, None or ``{neighbour index: piece}`` with pieces of :data:`PIECES`.

    ``entries`` False: the dicts' entries are not read (no ``hysteresis``), and not checked (a simulator passes
    them every step).
    """
    if isinstance(prefer, (str, bytes, dict)) or not hasattr(prefer, "__len__") or len(prefer) != count:
        raise ProblemError(f"prefer must hold one dict (neighbour index -> piece) or None per deciding robot "
                           f"({count}), got {prefer!r}")  # fmt: skip
    for r, last in enumerate(prefer):
        if last is None:
            continue
        if not isinstance(last, Mapping):
            raise ProblemError(f"prefer[{r}] must be a dict (neighbour index -> piece) or None, got {last!r}")
        if not entries:
            continue
        for j, piece in last.items():
            if isinstance(j, bool) or not isinstance(j, (int, np.integer)) or not 0 <= j < n:
                raise ProblemError(f"prefer[{r}] keys must be robot indices in 0..{n - 1}, got {j!r}")
            if piece not in PIECES:
                raise ProblemError(f"prefer[{r}][{j}] must be one of {', '.join(PIECES)}, got {piece!r}")


def _rows_of(nbrs, reach_r, reach_j, n):
    """The (decider slot, robot) pairs of the intent and of the reach, once each: ``r, j, is_intent, is_reach``."""
    counts = [len(js) for js in nbrs]
    r_int = np.repeat(np.arange(len(nbrs)), counts)
    j_int = np.concatenate(nbrs).astype(int) if sum(counts) else np.zeros(0, int)
    key_int, key_reach = r_int * n + j_int, reach_r * n + reach_j
    table = len(nbrs) * n <= 10**7  # keys below R n: lookup tables of that size, if not too big
    if table:
        intent_table, reach_table = np.zeros(len(nbrs) * n, dtype=bool), np.zeros(len(nbrs) * n, dtype=bool)
        intent_table[key_int], reach_table[key_reach] = True, True
    extra = ~intent_table[key_reach] if table else ~np.isin(key_reach, key_int)
    r = np.concatenate([r_int, reach_r[extra]])
    j = np.concatenate([j_int, reach_j[extra]])
    is_intent = np.arange(len(r)) < len(r_int)
    is_reach = reach_table[r * n + j] if table else np.isin(r * n + j, key_reach)
    return r, j, is_intent, is_reach


def _with_preferences(fleet, costs, own, pp, i_idx, j_idx, p_j, margin, opts, prefer, r_idx, rows, reciprocal,
                      seen=None):  # fmt: skip
    """Hysteresis: the intent rows whose last piece is within ``hysteresis`` of the chosen one keep it."""
    want = np.array([(prefer[r] or {}).get(int(j)) for r, j in zip(r_idx[rows], j_idx[rows])], dtype=object)
    names = chosen_pieces(pp)[rows]
    kept = {}
    for side in ("left", "right"):
        sel = rows[(want == side) & (names != side)]
        if not sel.size:
            continue
        alt = pair_pieces(fleet, costs, own, i_idx[sel], j_idx[sel], p_j[sel], {**opts, **keep_side(side, opts[
                          "hysteresis"])}, margin[sel] if np.ndim(margin) else margin, reciprocal, seen)  # fmt: skip
        for key in ("n", "b", "pick", "vi_star", "vj_star"):
            kept[key] = kept.get(key, getattr(pp, key)).copy()
            kept[key][sel] = getattr(alt, key)
    return dataclasses.replace(pp, **kept) if kept else pp


def decide_many(fleet: Fleet, robots=None, obstacles=(), *, perceived=None, neighbour_lists=None, prefer=None,
                pair_margin=None, reciprocal: bool = True, observed_velocities=None, past_positions=None,
                **options) -> list[Decision]:  # fmt: skip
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
        Each decider's intent neighbours; default :func:`neighbours` on the (true) positions.
    prefer : list of dict, optional
        Each decider's last piece per neighbour, kept under ``hysteresis``.
    pair_margin : array_like, shape (len(robots), N), optional
        Added to each decider's combined radius with each robot in its safety rows: a perception
        margin (the risk-bounded radius of ``formulations/perception.md``), which matters close up,
        where the noise is small; the CCA pieces of its intent keep the plain radius.
    reciprocal : bool
        False: every neighbour is taken as non-cooperative, keeping its velocity, and no pair is
        kept apart over the step (plain velocity obstacles, the baseline that shows the
        reciprocal dance).
    observed_velocities : array_like, shape (N, 2), optional
        The robots' velocities as every decider observes them (under latency: as they were when
        observed), each decider's own taken from ``fleet`` (a robot knows its own velocity); default
        the fleet's. A speed above a robot's limit is taken as its projection onto its speed disk, as
        :class:`Fleet` does. What the decision reads of a neighbour's velocity comes from here: its
        motion in the intent and the liveness rules, an agent's kept velocity, the motion split.
    past_positions : array_like, shape (len(robots), 2), optional
        Under one period of latency (``latency`` equal to ``time_step``, synchronous clocks, the speed split):
        each decider's own position one period before, where its observations were taken. A cooperative
        neighbour then moved toward it since it was observed no farther than the safety row it kept allowed
        (``formulations/decentralised.md``, latency), which bounds the pair's room tighter than its reach.
        Default: no history, the reach alone.
    **options
        See :data:`OPTIONS`.
    """
    start = time.perf_counter()
    if not isinstance(fleet, Fleet):
        raise ProblemError(f"fleet must be a cca_opt.Fleet, got {type(fleet).__name__}")
    opts = check_decide_options(options)
    obstacles = check_obstacles(obstacles)
    n = len(fleet)
    robots = np.arange(n) if robots is None else _indices("robots", robots, n)
    if robots.size and np.bincount(robots, minlength=n).max() > 1:
        raise ProblemError(f"robots must be distinct robot indices, got {robots.tolist()}")
    if not isinstance(reciprocal, (bool, np.bool_)):
        raise ProblemError(f"reciprocal must be True or False, got {reciprocal!r}")
    if neighbour_lists is not None:
        neighbour_lists = _check_neighbour_lists(neighbour_lists, robots, n)
    if prefer is not None:
        _check_prefer(prefer, len(robots), n, entries=opts["hysteresis"] > 0)
    if perceived is not None:
        perceived = np.asarray(perceived, dtype=float)
        if perceived.shape != (len(robots), n, 2) or not np.isfinite(perceived).all():
            raise ProblemError(f"perceived must be a finite array of shape ({len(robots)}, {n}, 2)")
    if pair_margin is not None:
        pair_margin = _floats("pair_margin", pair_margin)
        if pair_margin.shape != (len(robots), n) or not (np.isfinite(pair_margin) & (pair_margin >= 0)).all():
            raise ProblemError(f"pair_margin must be a finite array >= 0 of shape ({len(robots)}, {n})")
    if observed_velocities is not None:
        observed_velocities = fleet.replace(velocities=observed_velocities).velocities  # checked and projected
    unicycle = fleet.kinematics == "unicycle"
    if opts["roundabout"] == "auto":
        opts = {**opts, "roundabout": ROUNDABOUT[fleet.kinematics]}
    opts = {**opts, "roundabout_lead": ROUNDABOUT_LEAD[fleet.kinematics]}  # the kinematics', before the points
    if opts["gaps"] == "auto":
        opts = {**opts, "gaps": not unicycle}
    if unicycle:  # the decision runs on the points ahead of the robots (formulations/unicycle.md)
        from .unicycle import as_points

        headings, ahead = fleet.headings, fleet.look_ahead
        fleet = as_points(fleet, opts["time_step"], home_points=True)
    if neighbour_lists is None:
        neighbour_lists = neighbours(fleet.positions, robots, opts["reaction_radius"], opts["max_neighbours"])
    if past_positions is not None:
        past_positions = np.asarray(past_positions, dtype=float)
        if past_positions.shape != (len(robots), 2) or not np.isfinite(past_positions).all():
            raise ProblemError(f"past_positions must be a finite array of shape ({len(robots)}, 2)")
        if unicycle:  # the points' positions then, as the decision runs on the points
            raise ProblemError("past_positions is for holonomic robots (a unicycle's point moves with its heading)")
    built = robot_rows(fleet, robots, obstacles, opts, perceived, neighbour_lists, prefer, pair_margin, reciprocal,
                       observed_velocities, past_positions)  # fmt: skip
    st = built.rows.stack(len(robots))
    v_max = fleet.v_max[robots]
    v, beta_kept, level = solve_tiers(built.costs.c[robots], v_max, st.a, st.beta, st.active, st.tier, st.weight,
                                      len(TIERS))  # fmt: skip
    overlapping = np.any(st.active & (st.tier == SAFETY) & (st.beta < -OVERLAP_TOL * v_max[:, None]), axis=1)
    status = np.where(overlapping | (level[:, SAFETY] > 0), OVERLAP,
                      np.where(level[:, WALKER] > 0, EXPOSED,
                               np.where(level[:, OBSTACLE:].max(axis=1) > 0, RELAXED, OPTIMAL))).astype(object)
    coop = fleet.cooperative[robots]
    residual = _verify(v, v_max, st, beta_kept, level, overlapping, coop, opts["tol"], robots)
    wheels = None
    if unicycle:  # each robot's wheel commands for its point's velocity (a passive robot's: the one it keeps)
        from .unicycle import wheel_commands

        executed = np.where(coop[:, None], v, fleet.velocities[robots]).reshape(-1, 2)
        wheels = wheel_commands(executed, headings[robots], ahead[robots], opts["time_step"])
    return _decisions(fleet, robots, v, status, st, built, beta_kept, level, residual, start, wheels)


@dataclass
class Rows:
    """Every deciding robot's half-planes, and what the decisions report of them."""

    rows: HalfPlanes
    costs: object  # RobotCosts
    nbrs: list  # each decider's intent neighbours
    pp: PairPieces  # the intent rows' pair pieces
    intent: np.ndarray  # the rows of pp that are intent rows
    r_idx: np.ndarray
    j_idx: np.ndarray
    reach_r: np.ndarray
    reach_j: np.ndarray
    obstacle_pieces: list  # per obstacle: decider slot -> piece


def robot_rows(fleet, robots, obstacles, opts, perceived=None, neighbour_lists=None, prefer=None, pair_margin=None,
               reciprocal=True, observed_velocities=None, past_positions=None) -> Rows:  # fmt: skip
    """Every deciding robot's half-planes, one function per kind (:mod:`cca_opt.fleet.constraints`), stacked once.

    Arguments as :func:`decide_many`, checked; ``opts`` complete (:func:`check_decide_options`). A neighbour's
    velocity is read from ``observed`` (the fleet with ``observed_velocities``), a decider's own from ``fleet``.
    """
    R, n, dt = len(robots), len(fleet), opts["time_step"]
    fleet = _ways(fleet, robots, obstacles, opts, perceived, pair_margin, observed_velocities)
    observed = fleet if observed_velocities is None else fleet.moved(velocities=observed_velocities)
    costs = robot_costs(fleet)  # each robot's own; a neighbour's objective not given is inferred from its motion
    # the pairs' programs: each robot its own objective, and its neighbour's as given, or as inferred from its motion
    # (a neighbour's cost holds its velocity as observed: the smoothness term ``w_e |V - v|^2``)
    seen = observed_costs(observed) if opts["objectives"] == "observed" else (
        robot_costs(observed) if observed is not fleet else None)  # fmt: skip
    own = costs.own_optima()
    coop = fleet.cooperative[robots]
    nbrs = [np.asarray(neighbour_lists[r], dtype=int) if coop[r] else np.zeros(0, int) for r in range(R)]
    reach_r, reach_j = within_reach(observed, robots, perceived, pair_margin, opts) if reciprocal else (
        np.zeros(0, int), np.zeros(0, int))  # fmt: skip
    keep = coop[reach_r]
    reach_r, reach_j = reach_r[keep], reach_j[keep]
    r_idx, j_idx, is_intent, is_reach = _rows_of(nbrs, reach_r, reach_j, n)
    i_idx = robots[r_idx]
    p_j = fleet.positions[j_idx] if perceived is None else perceived[r_idx, j_idx]
    p_j = _apart(fleet.positions[i_idx], p_j, fleet.velocities[i_idx], observed.velocities[j_idx], i_idx, j_idx,
                 fleet.radius[i_idx] + fleet.radius[j_idx])  # fmt: skip
    extra = 0.0 if pair_margin is None else pair_margin[r_idx, j_idx]
    # the intent plans to pass a clearance beyond the radius, and beyond the robot's error bound on the neighbour
    # (and the neighbour's reach since it was observed), so that the safety rows seldom bind
    speed_j = np.where(fleet.cooperative, fleet.v_max, norm(observed.velocities))[j_idx]  # how fast j may go
    late_intent = opts["latency"] * speed_j
    margin = opts["margin"] + opts["clearance"] * (fleet.radius[i_idx] + fleet.radius[j_idx]) + opts["delta_p"] + \
        late_intent + extra  # fmt: skip
    rr = (fleet.radius[i_idx] + fleet.radius[j_idx]) + opts["margin"]
    pp = pair_pieces(observed, costs, own, i_idx, j_idx, p_j, opts, margin, bool(reciprocal), seen)
    rel = p_j - fleet.positions[i_idx]
    intent = np.flatnonzero(is_intent)
    pp_intent = pp
    if prefer is not None and opts["hysteresis"] > 0 and intent.size:
        pp_intent = _with_preferences(observed, costs, own, pp, i_idx, j_idx, p_j, margin, opts, prefer, r_idx,
                                      intent, bool(reciprocal), seen)  # fmt: skip
    gap_rows = norm(rel) - pp.rr
    weight = lambda k: np.clip(gap_rows[k] / pp.rr[k], WEIGHT_FLOOR, 1.0)  # noqa: E731 - the nearer, the harder
    # what robot i allows for its errors in robot j: the bound delta_p, its own perception margin, and how far j may
    # have moved since it was observed (latency)
    delta = opts["delta_p"] + late_intent + extra
    lam = _split_weight(opts, pair_margin)
    safe = np.flatnonzero(is_reach & pp.coop)
    scale = 1.0 if opts["clocks"] == "synchronous" else UNSYNCHRONISED_SHARE
    row_args = (r_idx, j_idx, rel, dt)
    motion = (fleet.velocities[i_idx], observed.velocities[j_idx], fleet.v_max[i_idx], fleet.v_max[j_idx], delta,
              opts["delta_v"], lam)  # fmt: skip
    kept = _kept(fleet, opts, past_positions, lam, r_idx, i_idx, j_idx, p_j, rr, late_intent,
                 opts["delta_p"] + extra) if past_positions is not None and safe.size else None  # fmt: skip
    parts = [intent_rows(pp_intent, intent, r_idx, j_idx, weight),
             safety_rows(safe, *row_args, rr, *motion, scale=scale, kept=kept),
             walker_rows(pp, np.flatnonzero(is_reach & ~pp.coop), r_idx, j_idx, rel, observed.velocities[j_idx], dt,
                         rr, delta + opts["delta_v"] * dt)]
    slots = np.flatnonzero(coop)
    obstacle_names = []
    for k, obs in enumerate(obstacles):
        if not slots.size:
            break
        op = obstacle_pieces(fleet, costs, own, robots[slots], obs, opts, opts["margin"])
        parts.append(obstacle_rows(op, k, slots, fleet.v_max[robots[slots]], dt,
                                   min(opts["horizon"], opts["obstacle_horizon"])))
        obstacle_names.append(dict(zip(slots.tolist(), chosen_pieces(op).tolist())))
    if opts["keep_clearance"] and opts["clearance"] > 0 and safe.size:  # the same rows with room: kept if they can be
        grown = rr + opts["clearance"] * (fleet.radius[i_idx] + fleet.radius[j_idx])
        parts.append(safety_rows(safe, *row_args, grown, *motion, scale=scale, tier=ROOM, kept=kept))
    return Rows(HalfPlanes.concat(parts), costs, nbrs, pp_intent, intent, r_idx, j_idx, reach_r, reach_j,
                obstacle_names)


#: Two robots whose centres coincide are taken this far apart (of their combined radius), along x (:func:`_apart`).
COINCIDENT_SHIFT = 1e-9


def _apart(p_i, p_j, v_i, v_j, i_idx, j_idx, rr) -> np.ndarray:
    """``p_j``, with a neighbour seen exactly at the robot's own centre moved :data:`COINCIDENT_SHIFT` ``rr`` along x.

    No direction separates two coincident robots alike: each would take its own (the same one, so both would move
    the same way and never separate). The pair's two robots order themselves by their velocities (x, then y),
    which both observe, then by their fleet indices, and the first takes the other as lying to its +x, the other
    the first to its -x: opposite axes, along which the safety rows separate them. (Robots that decide from their
    own fleets, as each Controller does, agree only where their velocities differ.)
    """
    same = np.flatnonzero((p_j[:, 0] == p_i[:, 0]) & (p_j[:, 1] == p_i[:, 1]))
    if not same.size:
        return p_j
    a, b = v_i[same], v_j[same]
    first = np.where(a[:, 0] != b[:, 0], a[:, 0] < b[:, 0],
                     np.where(a[:, 1] != b[:, 1], a[:, 1] < b[:, 1], i_idx[same] < j_idx[same]))  # fmt: skip
    scale = np.maximum(COINCIDENT_SHIFT * rr[same], 1e-12 * np.abs(p_i[same]).max(axis=1))
    out = np.array(p_j)
    out[same, 0] += np.where(first, scale, -scale)
    return out


def _kept(fleet, opts, past, lam, r_idx, i_idx, j_idx, p_j, rr, reach, err):
    """The neighbours' kept motions (:func:`~cca_opt.fleet.constraints.kept_motion`) for :func:`safety_rows`, or None.

    Only where the premise holds: one period of latency, synchronous clocks, and the speed split (the share a
    neighbour kept is its speed limit's part of the room it bounded).
    """
    dt = opts["time_step"]
    if lam != 0.0 or opts["clocks"] != "synchronous" or not math.isclose(opts["latency"], dt, rel_tol=1e-9):
        return None
    from .constraints import kept_motion

    vm_i, vm_j = fleet.v_max[i_idx], fleet.v_max[j_idx]
    err = np.broadcast_to(np.asarray(err, dtype=float), (len(r_idx),))
    n0, a = kept_motion(past[r_idx], p_j, rr, vm_j / (vm_i + vm_j), err, reach)
    a = np.where(fleet.cooperative[j_idx], a, np.nan)  # a walker keeps no rows
    return n0, a, reach, err


def _split_weight(opts, pair_margin) -> float:
    """The motion split's weight in the safety rows' shares: 1 (motion), 0 (speed limits), or by ``split="auto"``.

    ``auto``: the motion split where both robots compute the same numbers, the speed limits' otherwise (as the
    option says): under latency (a late observation says nothing of a neighbour's velocity now), and under any
    error in the views (``delta_p``, or a perception margin ``pair_margin``), which the motion split pays in full,
    ``delta / dt`` off each robot's share, against ``w_i delta / dt`` by the speed limits (under the paper's noise the
    former leaves no share within reach, and the pair crawls). The speed limits are known exactly to both robots.
    """
    if opts["split"] != "auto":
        return 1.0 if opts["split"] == "motion" else 0.0
    erring = opts["latency"] > 0 or opts["delta_p"] > 0 or (pair_margin is not None and bool(np.any(pair_margin)))
    return 0.0 if erring else 1.0


def _ways(fleet, robots, obstacles, opts, perceived=None, pair_margin=None, observed_velocities=None):
    """The fleet with each deciding robot's waypoint as the liveness rules set it, from the robot's own view.

    The stream's right of way through narrow passages (:func:`~cca_opt.fleet.passages.take_turns`), then the
    pairs' right of way (:func:`~cca_opt.fleet.deadlock.give_way`), with the intent's room (the clearance, and a
    robot's error bounds) counted in who is within reach, then, where no passage is narrow and ``opts["gaps"]`` is
    True (``decide_many`` resolves ``"auto"``), the gap rule (:func:`~cca_opt.fleet.deadlock.open_gaps`) on the
    same robots. Without a view of its own (identical perception) one
    pass for all; with one, each robot's own waypoint from its own view (itself exact): a rule a robot applies
    reads only what it perceives.
    """
    room = opts["margin"] + opts["clearance"] * 2.0 * float(fleet.radius.max())
    if observed_velocities is not None and np.array_equal(observed_velocities, fleet.velocities):
        observed_velocities = None
    same = perceived is None and observed_velocities is None
    if perceived is None:
        perceived = np.broadcast_to(fleet.positions, (len(robots), *fleet.positions.shape))
    # every view the fleet as it is (but its own)?
    if not same and observed_velocities is None and (pair_margin is None or not np.any(pair_margin)):
        others = np.ones(perceived.shape[:2], dtype=bool)
        others[np.arange(len(robots)), robots] = False
        same = bool(np.array_equal(perceived[others], np.broadcast_to(fleet.positions, perceived.shape)[others]))
    # the roundabout turns roadmap robots too where no passage is narrow (the stream's rule governs the others)
    narrow = bool(obstacles) and bool(narrow_passages(fleet, obstacles, opts))
    open_map = bool(fleet.waypoints is not None and obstacles and not narrow)
    gaps = opts["gaps"] is True and not narrow  # the gap rule where no passage is narrow
    if same:  # every robot sees the fleet as it is: one pass serves all
        road = fleet.waypoints if open_map else None
        turned = _roundabout(take_turns(fleet, obstacles, opts), opts, road)
        out = give_way(turned, opts, room, persist=open_map)
        return open_gaps(out, turned, opts, room) if gaps else out
    way = np.full((len(fleet), 2), np.nan) if fleet.waypoints is None else np.array(fleet.waypoints)
    changed = False
    step = pair_reach(float(fleet.radius.max()), float(fleet.v_max.max()), opts["time_step"])
    for r, i in enumerate(robots.tolist()):
        if not (fleet.cooperative[i] and fleet.has_goal[i]):
            continue
        seen = perceived[r].copy()
        seen[i] = fleet.positions[i]
        extra = 0.0 if pair_margin is None else float(np.max(pair_margin[r], initial=0.0))
        # only the robots a few reaches away can make it yield, in the rules' rounds (and the passages near it)
        dist = norm(seen - seen[i])
        near = np.flatnonzero(dist <= (step + room + extra) * (ROUNDS + 1))
        if len(near) < 2 and not obstacles:
            continue
        if observed_velocities is None:
            sub = fleet.moved(near, positions=seen[near])
        else:  # the others' velocities as observed, its own exact
            seen_v = observed_velocities.copy()
            seen_v[i] = fleet.velocities[i]
            sub = fleet.moved(near, positions=seen[near], velocities=seen_v[near])
        k = int(np.flatnonzero(near == i)[0])
        road = sub.waypoints if open_map else None
        turned = _roundabout(take_turns(sub, obstacles, opts), opts, road)
        mine = give_way(turned, opts, room + extra, only=k, persist=open_map)
        if gaps:
            mine = open_gaps(mine, turned, opts, room + extra, only=k)
        if mine.waypoints is not None and not np.array_equal(mine.waypoints[k], way[i], equal_nan=True):
            way[i], changed = mine.waypoints[k], True
    return fleet.moved(waypoints=way) if changed else fleet


def _roundabout(fleet, opts, road=None):
    """The fleet with every goal robot that has a robot close ahead heading ``roundabout`` radians right of its goal.

    A robot ahead that leads the way (``opts["roundabout_lead"]``, :data:`ROUNDABOUT_LEAD`: its observed velocity
    along the robot's goal direction) does not count. ``road``: the roadmap's waypoints (where the map has no narrow
    passage, :func:`_ways`); a robot whose waypoint is still the roadmap's turns about it as about its goal (the
    lanes of a corridor), where otherwise a robot with a waypoint keeps it.
    """
    alpha = opts["roundabout"]
    if alpha == "auto":  # decide_many resolves it by the robots' kinematics before their points stand in for them
        alpha = ROUNDABOUT[fleet.kinematics]
    if not alpha or not fleet.has_goal.any() or len(fleet) < 2:
        return fleet
    p = fleet.positions
    to_goal = nan_to_zero(fleet.goals - p)
    far = norm(to_goal)  # the goal's distance (not the waypoint's) decides whether a robot turns
    free = None  # the robots that may turn: without a waypoint, or (road) with the roadmap's
    if fleet.waypoints is not None:
        free = np.isnan(fleet.waypoints).any(axis=1)
        if road is not None:
            via = ~free & np.all(fleet.waypoints == road, axis=1)
            to_goal = np.where(via[:, None], nan_to_zero(fleet.waypoints - p), to_goal)
            free |= via
    pairs = close_pairs(p, ROUNDABOUT_NEAR * 2.0 * float(fleet.radius.max()))
    i, j = np.concatenate([pairs[:, 0], pairs[:, 1]]), np.concatenate([pairs[:, 1], pairs[:, 0]])  # both ways
    rel = p[j] - p[i]
    ahead = (norm(rel) < ROUNDABOUT_NEAR * (fleet.radius[i] + fleet.radius[j])) & (np.sum(rel * to_goal[i], axis=1) > 0)
    lead = opts.get("roundabout_lead", ROUNDABOUT_LEAD[fleet.kinematics])
    if lead is not None:  # a robot ahead that goes the robot's way leads it: no reason to turn
        along = np.sum(fleet.velocities[j] * to_goal[i], axis=1) / np.maximum(norm(to_goal[i]), 1e-300)
        ahead &= along < lead * fleet.v_max[j]
    blocked = np.zeros(len(fleet), dtype=bool)
    blocked[i[ahead]] = True
    turn = fleet.cooperative & fleet.has_goal & blocked & (far > ROUNDABOUT_FAR * fleet.radius)
    if free is not None:
        turn &= free
    if not turn.any():
        return fleet
    c, s_ = math.cos(-alpha), math.sin(-alpha)
    g = to_goal[turn]
    rot = np.stack([c * g[:, 0] - s_ * g[:, 1], s_ * g[:, 0] + c * g[:, 1]], axis=1)
    way = np.full((len(fleet), 2), np.nan) if fleet.waypoints is None else np.array(fleet.waypoints)
    way[turn] = p[turn] + rot
    return fleet.moved(waypoints=way)


def _verify(v, v_max, st, beta_kept, level, overlapping, coop, tol, robots) -> np.ndarray:
    """Check every cooperative decision against its rows (relaxed ones at their level) and its speed limit.

    The safety rows must hold unmoved unless the robot already overlaps. Returns the relative
    residuals; raises :class:`SolverError` naming the first robot beyond ``tol``.
    """
    finite = np.isfinite(v).all(axis=1)
    over = np.maximum(0.0, norm(v) - v_max) / v_max
    vv = nan_to_zero(v)
    excess = vv[:, None, 0] * st.a[..., 0] + vv[:, None, 1] * st.a[..., 1] - beta_kept
    worst = np.max(np.where(st.active, excess, 0.0), axis=1, initial=0.0) / v_max
    residual = np.where(finite, np.maximum(over, worst), np.inf)
    moved = (level[:, SAFETY] > 0) & ~overlapping  # the theorem's rows relaxed without an overlap: a bug
    bad = np.flatnonzero(coop & (~(residual <= tol) | moved))
    if bad.size:
        r = int(bad[0])
        why = "its safety rows were relaxed" if moved[r] else f"relative residual {residual[r]:.3g}, tolerance {tol:g}"
        raise SolverError(f"robot {int(robots[r])}: the decision violates its constraints ({why})", status="infeasible")
    return residual


class KeptRows(Mapping):
    """One robot's half-planes ``a . V <= beta`` in tier order: ``a``, ``beta``, ``tier``, ``source``.

    A read-only mapping over the batch's padded rows; each entry is cut from them when it is read.
    """

    __slots__ = ("_st", "_r", "_w", "_source")

    def __init__(self, st, r: int, w: int, source):
        self._st, self._r, self._w, self._source = st, r, w, source

    def __getitem__(self, key):
        if key == "source":
            return self._source[self._st.row[self._r, : self._w]]
        if key in ("a", "beta", "tier"):
            return getattr(self._st, key)[self._r, : self._w]
        raise KeyError(key)

    def __iter__(self):
        return iter(("a", "beta", "tier", "source"))

    def __len__(self) -> int:
        return 4


def _decisions(fleet, robots, v, status, st, built, beta_kept, level, residual, start, wheels=None) -> list[Decision]:
    """The decisions as objects; each one's rows (in tier order) and pieces are cut from the batch when read."""
    batch = _Batch(fleet, robots, status, st, built, beta_kept, level, residual, wheels)
    coop = fleet.cooperative[robots].tolist()
    status_list = status.tolist()
    v_out, nbrs = v.copy(), built.nbrs
    none = np.zeros(0, int)
    out = [_Decided(v_out[r], status_list[r], nbrs[r], batch, r) if coop[r] else
           _Decided(fleet.velocities[i].copy(), PASSIVE, none, batch, r) for r, i in enumerate(robots.tolist())]
    batch.time = (time.perf_counter() - start) / max(len(out), 1)
    return out


class _Batch:
    """What a batch's decisions report beyond their velocities and statuses, per decider slot, on demand."""

    def __init__(self, fleet, robots, status, st, built, beta_kept, level, residual, wheels):
        self.fleet, self.robots, self.status, self.st, self.built = fleet, robots, status, st, built
        self.beta_kept, self.level, self.residual, self.wheels = beta_kept, level, residual, wheels
        self.time, self._grouped = 0.0, None

    def _group(self):
        built, R = self.built, len(self.robots)
        pp, intent, r_idx, j_idx = built.pp, built.intent, built.r_idx, built.j_idx

        def by_robot(r_of, *columns):  # each column's entries per decider slot, in their order (a stable sort)
            order = np.argsort(r_of, kind="stable")
            bounds = np.searchsorted(r_of[order], np.arange(R + 1)).tolist()
            cols = [np.asarray(c)[order].tolist() for c in columns]
            return [[c[a:b] for c in cols] for a, b in zip(bounds[:-1], bounds[1:])]

        self._grouped = (by_robot(r_idx[intent], j_idx[intent], chosen_pieces(pp)[intent], ~pp.safe[intent]),
                         by_robot(built.reach_r, built.reach_j), float(np.max(pp.gap, initial=0.0)))  # fmt: skip
        return self._grouped

    def unpack(self, r: int):
        """Robot slot ``r``'s ``pieces`` and ``extras``."""
        intent_of, reach, pair_gap = self._grouped or self._group()
        st, built = self.st, self.built
        w = int(st.counts[r])
        js, names, hits = intent_of[r]
        extras = {"constraints": KeptRows(st, r, w, built.rows.source),
                  "levels": dict(zip(TIERS, self.level[r].tolist())), "pair_gap": pair_gap,
                  "predicted": [j for j, hit in zip(js, hits) if hit], "within_reach": reach[r][0],
                  "residual": float(self.residual[r])}  # fmt: skip
        if not self.fleet.cooperative[self.robots[r]]:
            extras["time"] = self.time
            return {}, self._wheels(r, extras)
        pcs = dict(zip(js, names))
        for k, names_k in enumerate(built.obstacle_pieces):
            pcs[("obstacle", k)] = names_k[r]
        if self.status[r] != OPTIMAL:
            extras["violation"] = float(self.level[r].max(initial=0.0))
            extras["kept_beta"] = self.beta_kept[r, :w]
        extras["time"] = self.time
        return pcs, self._wheels(r, extras)

    def _wheels(self, r, extras):
        if self.wheels is not None:
            extras["wheels"] = (float(self.wheels[0][r]), float(self.wheels[1][r]))
        return extras


def decide(fleet: Fleet, i: int, obstacles=(), **options) -> Decision:
    """Robot ``i``'s velocity from the fleet as it perceives it (here: as given), alone.

    Options: :data:`OPTIONS` (``time_step``, ``horizon``, ``reaction_radius``, ``max_neighbours``,
    ``margin``, ``tie_break``, ...). See :func:`decide_many` for noisy views and many robots at once.
    """
    if isinstance(i, bool) or not isinstance(i, (int, np.integer)):
        raise ProblemError(f"i must be a robot index, got {i!r}")
    return decide_many(fleet, [int(i)], obstacles, **options)[0]


__all__ = ["Decision", "KeptRows", "OPTIONS", "Rows", "decide", "decide_many", "neighbours", "robot_rows",
           "within_reach"]
