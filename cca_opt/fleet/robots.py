"""N robots as arrays, and static obstacles (``formulations/model.md`` §7).

A :class:`Fleet` generalises :class:`~cca_opt.Encounter`: an encounter is a fleet of two
(:meth:`Fleet.from_encounter`, :meth:`Fleet.to_encounter`), and both reduce each robot's
cost to one convex quadratic, ``J_i(V) = k_i |V - c_i|^2 + J_i(c_i)``
(:func:`robot_costs`), so that one program builder serves pairs and fleets.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .. import _validate
from ..exceptions import ProblemError
from ..pair.encounter import PREVIOUS_SPEED_TOL, TABLE1, Encounter
from ..pair.evaluation import curvature_of, direction_centre
from ..pair.geometry import dot, nan_to_zero, norm, project_disk, unit

#: The preferred speed falls linearly to 0 within this distance of the goal [m] (RVO2's
#: examples: a unit vector toward the goal, shorter within 1 m).
ARRIVAL = 1.0


def _fill(value, blank):
    """A list of per-robot entries with ``None`` (no such objective) as ``blank``."""
    if isinstance(value, (list, tuple)) and any(v is None for v in value):
        return [blank if v is None else v for v in value]
    return value


@dataclass(frozen=True, eq=False)
class Fleet:
    """N robots; index i is robot i.

    Parameters
    ----------
    positions, velocities : array_like, shape (N, 2)
        Positions [m] and previous velocities [m/s] (each within its speed limit).
    directions : array_like, shape (N,), optional
        The paper's desired directions ``r_i`` [rad]; NaN or None for a robot with a goal.
    goals : array_like, shape (N, 2), optional
        Goal positions [m]; a row of NaN, or None, for a robot with a desired direction. Each
        cooperative robot needs exactly one of the two; a non-cooperative one may have neither
        (it keeps its velocity; its heading stands for its direction).
    radius, v_max, w_v, w_e : float or array_like, shape (N,)
        Radii ``R_i`` > 0, speed limits ``Vmax_i`` > 0, and the weights (``w_v >= 0``,
        ``w_e > 0``); a scalar applies to every robot (paper Table 1: 1 m, 1 m/s, 1, 1).
    pref_speed : float or array_like, optional
        A goal robot's preferred speed [m/s], > 0; default its ``v_max``.
    arrival : float or array_like
        Within this distance of its goal a robot's preferred speed falls linearly to 0 [m].
    cooperative : bool or array_like of bool
        False for an agent that keeps its velocity (a person, a robot running something
        else): the others take the whole avoidance against it.
    waypoints : array_like, shape (N, 2), optional
        A goal robot's next point on its path round the obstacles (a row of NaN: straight
        to its goal); see :class:`cca_opt.fleet.roadmap.Roadmap`.
    kinematics : {"holonomic", "unicycle"}
        ``"unicycle"``: differential-drive robots, each deciding for the point ``look_ahead``
        ahead of it (``formulations/unicycle.md``); then ``velocities`` are those points' last
        velocities, and the decision returns wheel commands ``(v, omega)`` too.
    headings : array_like, shape (N,), optional
        A unicycle's heading [rad].
    look_ahead, omega_max : float or array_like, optional
        A unicycle's look-ahead distance [m] (default half its radius) and turn-rate limit
        [rad/s] (default ``2 Vmax / R``: spinning in place with its wheels a radius apart).

    Raises
    ------
    ProblemError
        A field of the wrong shape, not finite or out of range; the message names the
        robot index and the field.
    """

    positions: np.ndarray
    velocities: np.ndarray
    directions: np.ndarray | None = None
    goals: np.ndarray | None = None
    radius: object = TABLE1["radius"]
    v_max: object = TABLE1["v_max"]
    w_v: object = 1.0
    w_e: object = 1.0
    pref_speed: object = None
    arrival: object = ARRIVAL
    cooperative: object = True
    waypoints: np.ndarray | None = None
    kinematics: str = "holonomic"
    headings: object = None
    look_ahead: object = None
    omega_max: object = None

    def __post_init__(self):
        setv = object.__setattr__
        pos = _validate.points("positions", self.positions)
        n = len(pos)
        if n < 1:
            raise ProblemError("positions must hold at least one robot, got shape (0, 2)")
        setv(self, "positions", pos)
        setv(self, "velocities", _validate.points("velocities", self.velocities, n))
        for name, low, strict in (("radius", 0.0, True), ("v_max", 0.0, True), ("w_v", 0.0, False),
                                  ("w_e", 0.0, True), ("arrival", 0.0, True)):  # fmt: skip
            setv(self, name, _validate.per_robot(name, getattr(self, name), n, low=low, strict=strict))
        pref = self.v_max if self.pref_speed is None else self.pref_speed
        setv(self, "pref_speed", _validate.per_robot("pref_speed", pref, n, low=0.0))
        coop = np.broadcast_to(np.asarray(self.cooperative), (n,))
        if coop.dtype != bool:
            raise ProblemError(f"cooperative must be True/False or one per robot, got {self.cooperative!r}")
        coop = np.array(coop)
        coop.setflags(write=False)
        setv(self, "cooperative", coop)
        dirs = None if self.directions is None else _validate.per_robot("directions", _fill(self.directions, np.nan), n,
                                                               allow_nan=True)  # fmt: skip
        goals = None if self.goals is None else _validate.points("goals", _fill(self.goals, [np.nan, np.nan]), n,
                                                                 allow_nan_rows=True)  # fmt: skip
        setv(self, "directions", dirs)
        setv(self, "goals", goals)
        if self.waypoints is not None:
            setv(self, "waypoints", _validate.points("waypoints", self.waypoints, n, allow_nan_rows=True))
        has_goal = np.zeros(n, bool) if goals is None else ~np.isnan(goals).any(axis=1)
        has_dir = np.zeros(n, bool) if dirs is None else ~np.isnan(dirs)
        keeps = ~coop & ~has_goal & ~has_dir  # a non-cooperative agent needs no objective: its heading stands for one
        if keeps.any():
            dirs = np.full(n, np.nan) if dirs is None else np.array(dirs)
            dirs[keeps] = np.arctan2(self.velocities[keeps, 1], self.velocities[keeps, 0])
            dirs.setflags(write=False)
            setv(self, "directions", dirs)
            has_dir = ~np.isnan(dirs)
        wrong = np.flatnonzero(has_goal & has_dir)
        if wrong.size:
            i = int(wrong[0])
            raise ProblemError(
                f"robot {i} has two objectives: give at most one of directions[{i}] and goals[{i}] (the other NaN or "
                "not given; neither: its objective is inferred from its observed motion)"
            )
        setv(self, "kinematics", _validate.choice("kinematics", self.kinematics, KINEMATICS))
        if self.kinematics == "unicycle":
            if self.headings is None:
                raise ProblemError("a unicycle fleet needs headings: one angle per robot [rad]")
            from .unicycle import check_unicycle

            ahead = 0.5 * self.radius if self.look_ahead is None else self.look_ahead
            omega = 2.0 * self.v_max / self.radius if self.omega_max is None else self.omega_max
            checked = check_unicycle(self.headings, ahead, omega, n)
            for name, arr in zip(("headings", "look_ahead", "omega_max"), checked):
                setv(self, name, arr)
        elif any(x is not None for x in (self.headings, self.look_ahead, self.omega_max)):
            raise ProblemError("headings, look_ahead and omega_max are for kinematics='unicycle'")
        speed = norm(self.velocities)
        fast = speed > self.v_max * (1.0 + PREVIOUS_SPEED_TOL)
        if fast.any():  # an observed speed above the limit: the robot cannot move so, so the estimate is taken as the
            # nearest velocity it can have (its projection onto the speed disk; never farther from the truth)
            v = np.array(self.velocities)
            v[fast] = project_disk(v[fast], self.v_max[fast], speed[fast])
            v.setflags(write=False)
            setv(self, "velocities", v)

    def __len__(self) -> int:
        return len(self.positions)

    @cached_property
    def has_objective(self) -> np.ndarray:
        """Per robot: whether its objective (a goal or a desired direction) is given; else it is inferred."""
        out = self.has_goal.copy()
        if self.directions is not None:
            out |= ~np.isnan(self.directions)
        out.setflags(write=False)
        return out

    @cached_property
    def has_goal(self) -> np.ndarray:
        """Per robot: whether its objective is a goal (else the paper's desired direction)."""
        out = np.zeros(len(self), dtype=bool) if self.goals is None else ~np.isnan(self.goals).any(axis=1)
        out.setflags(write=False)
        return out

    def preferred_velocities(self) -> np.ndarray:
        """Each goal robot's preferred velocity: ``pref_speed (g - p) / max(|g - p|, arrival)``.

        A unit vector toward the goal at the preferred speed, shorter within ``arrival``
        of it, so that the robot stops there (RVO2's examples, with ``pref_speed = 1``,
        ``arrival = 1``). A robot with a waypoint (its next point on a path round the
        obstacles, :class:`cca_opt.fleet.roadmap.Roadmap`) heads for it at the preferred speed
        instead. NaN for a robot with a desired direction; a robot whose objective is not given prefers its
        observed velocity (:func:`observed_costs`). A new array each call (the fleet's own is computed once).
        """
        return self._preferred.copy()

    @cached_property
    def _preferred(self) -> np.ndarray:
        """:meth:`preferred_velocities`, once per fleet (a fleet does not change); read-only."""
        out = self._preferred_now()
        out.setflags(write=False)
        return out

    def _preferred_now(self) -> np.ndarray:
        g = self.has_goal
        if self.waypoints is None and g.all():  # goals alone, no waypoint: the general form below, at once
            to_goal = self.goals - self.positions
            return (self.pref_speed / np.maximum(norm(to_goal), self.arrival))[:, None] * to_goal
        out = np.full((len(self), 2), np.nan)
        unknown = ~self.has_objective
        out[unknown] = self.velocities[unknown]
        if g.any():
            to_goal = self.goals[g] - self.positions[g]
            dist = norm(to_goal)
            out[g] = (self.pref_speed[g] / np.maximum(dist, self.arrival[g]))[:, None] * to_goal
            if self.waypoints is not None:
                via = g & ~np.isnan(self.waypoints).any(axis=1) & np.any(self.waypoints != self.goals, axis=1)
                if via.any():
                    to_w = self.waypoints[via] - self.positions[via]
                    out[via] = (self.pref_speed[via] / np.maximum(norm(to_w), 1e-12))[:, None] * to_w
        return out

    def replace(self, **changes) -> Fleet:
        """A copy with some fields changed (validated like the constructor)."""
        fields = {k: getattr(self, k) for k in _FIELDS}
        fields.update(changes)
        return Fleet(**fields)

    def subset(self, index) -> Fleet:
        """The robots at ``index``, in that order."""
        index = np.asarray(index)
        return Fleet(**{k: (v[index] if isinstance(v, np.ndarray) else v) for k, v in
                        ((k, getattr(self, k)) for k in _FIELDS)})  # fmt: skip

    def moved(self, index=None, **arrays) -> Fleet:
        """The robots at ``index`` (default all), with new ``positions``, ``velocities`` or ``waypoints``, unchecked.

        For the decision's own copies within a step (each robot's view, the liveness rules' waypoints): every
        field was checked when this fleet was made, and the new arrays must be the caller's own, of the right
        shape and finite (a waypoint's row NaN where there is none), the velocities within the limits. A
        user's changed fleet is :meth:`replace`'s, which checks it.

        Parameters
        ----------
        index : array_like of int, optional
            The robots kept, in that order (as :meth:`subset`); every per-robot array is taken at it.
        positions, velocities, waypoints : array_like, optional
            The new arrays (of the robots kept); ``waypoints=None`` drops them.
        """
        if not set(arrays) <= {"positions", "velocities", "waypoints"}:
            raise ValueError(f"moved changes positions, velocities and waypoints only, got {sorted(arrays)}")
        out = object.__new__(Fleet)
        state = out.__dict__
        state.update(self.__dict__)
        if index is not None:
            index = np.asarray(index)
            for k, v in self.__dict__.items():
                if isinstance(v, np.ndarray):
                    state[k] = v[index]
                    state[k].setflags(write=False)
        for k, v in arrays.items():
            arr = None if v is None else np.array(v, dtype=float)
            if arr is not None:
                arr.setflags(write=False)
            state[k] = arr
        state.pop("_preferred", None)  # of the positions, velocities and waypoints: made again when read
        return out

    @classmethod
    def _of_arrays(cls, positions, velocities, directions, goals, radius, v_max, w_v, w_e, pref_speed, arrival,
                   cooperative) -> Fleet:  # fmt: skip
        """A holonomic fleet of arrays its caller made and checked, without the constructor's checks.

        For :class:`~cca_opt.Controller`'s view of its robot and neighbours, every field of which it checked as it
        read it: float arrays of the final shapes (``directions`` NaN and ``goals`` rows NaN where not given, at
        most one of the two per robot), ``cooperative`` of bools. What the constructor derives it derives too (a
        non-cooperative agent's heading as its direction, a velocity above its limit projected onto it).
        """
        out = object.__new__(cls)
        state = out.__dict__
        fields = {"positions": positions, "velocities": velocities, "directions": directions, "goals": goals,
                  "radius": radius, "v_max": v_max, "w_v": w_v, "w_e": w_e, "pref_speed": pref_speed,
                  "arrival": arrival, "cooperative": cooperative}  # fmt: skip
        for k, v in fields.items():
            v.setflags(write=False)
            state[k] = v
        state.update(waypoints=None, kinematics="holonomic", headings=None, look_ahead=None, omega_max=None)
        keeps = ~cooperative & np.isnan(goals).any(axis=1) & np.isnan(directions)
        if keeps.any():  # as the constructor: a non-cooperative agent with no objective keeps its heading
            dirs = np.array(directions)
            dirs[keeps] = np.arctan2(velocities[keeps, 1], velocities[keeps, 0])
            dirs.setflags(write=False)
            state["directions"] = dirs
        speed = norm(velocities)
        fast = speed > v_max * (1.0 + PREVIOUS_SPEED_TOL)
        if fast.any():  # as the constructor: onto the speed disk
            v = np.array(velocities)
            v[fast] = project_disk(v[fast], v_max[fast], speed[fast])
            v.setflags(write=False)
            state["velocities"] = v
        return out

    @classmethod
    def from_encounter(cls, encounter: Encounter) -> Fleet:
        """The encounter as a fleet of two: robot 0 is A, robot 1 is B."""
        e = encounter
        return cls(np.array([e.p_a, e.p_b]), np.array([e.v_a, e.v_b]), directions=[e.r_a, e.r_b],
                   radius=[e.radius_a, e.radius_b], v_max=[e.v_max_a, e.v_max_b], w_v=e.w_v, w_e=e.w_e)  # fmt: skip

    def to_encounter(self, i: int = 0, j: int = 1) -> Encounter:
        """Robots ``i`` (as A) and ``j`` (as B) as an encounter: both need desired directions and equal weights."""
        for k in (i, j):
            if self.has_goal[k]:
                raise ProblemError(f"robot {k} has a goal; an Encounter holds desired directions only")
        if self.w_v[i] != self.w_v[j] or self.w_e[i] != self.w_e[j]:
            raise ProblemError(f"robots {i} and {j} have different weights; an Encounter holds one w_v and one w_e")
        return Encounter(self.positions[i], self.positions[j], self.velocities[i], self.velocities[j],
                         float(self.directions[i]), float(self.directions[j]), radius_a=float(self.radius[i]),
                         radius_b=float(self.radius[j]), v_max_a=float(self.v_max[i]), v_max_b=float(self.v_max[j]),
                         w_v=float(self.w_v[i]), w_e=float(self.w_e[i]))  # fmt: skip

    def to_dict(self) -> dict:
        """Plain-Python view (JSON-serialisable; NaN as None)."""
        out = {}
        for k in _FIELDS:
            v = getattr(self, k)
            if isinstance(v, np.ndarray):
                v = np.where(np.isnan(v), None, v).tolist() if v.dtype.kind == "f" else v.tolist()
            out[k] = v
        return out


_FIELDS = ("positions", "velocities", "directions", "goals", "radius", "v_max", "w_v", "w_e", "pref_speed",
           "arrival", "cooperative", "waypoints", "kinematics", "headings", "look_ahead", "omega_max")  # fmt: skip
#: The robots' kinematics: discs that move in any direction, or differential drive (``formulations/unicycle.md``).
KINEMATICS = ("holonomic", "unicycle")


@dataclass(frozen=True)
class RobotCosts:
    """Each robot's cost as ``J_i(V) = k_i |V - c_i|^2 + const_i``, arrays over robots."""

    k: np.ndarray  # (N,)
    c: np.ndarray  # (N, 2)
    const: np.ndarray  # (N,)
    v_max: np.ndarray  # (N,)

    def own_optima(self) -> np.ndarray:
        """Each robot's own optimum ``c*_i``: its centre projected onto its speed disk."""
        return project_disk(self.c, self.v_max)

    def value(self, v) -> np.ndarray:
        """``J_i(V_i)`` of every robot."""
        d = np.asarray(v) - self.c
        return self.k * dot(d, d) + self.const


def robot_costs(fleet: Fleet) -> RobotCosts:
    """The completed-square form of every robot's cost (``formulations/goals.md``).

    Desired direction (the paper's): ``J_i = w_v J_v,i + w_e J_e,i``, ``k_i = w_e / Vmax_i^2``,
    ``c_i = v_i + (w_v Vmax_i / (2 w_e)) e(r_i)`` (as for an encounter). Goal:
    ``J_i(V) = (w_v |V - u_i|^2 + w_e |V - v_i|^2) / Vmax_i^2`` around the preferred
    velocity ``u_i``: ``k_i = (w_v + w_e) / Vmax_i^2``, ``c_i = (w_v u_i + w_e v_i) / (w_v + w_e)``.
    A robot whose objective is not given gets the cost :func:`observed_costs` infers for it.
    """
    g = fleet.has_goal
    vm, w_v, w_e, v = fleet.v_max, fleet.w_v, fleet.w_e, fleet.velocities
    if g.all():  # goals alone (the crowds' usual case): the goal's form below sets every entry
        k, c, const = (w_v + w_e) / (vm * vm), np.empty((len(fleet), 2)), np.empty(len(fleet))
    else:
        k = np.where(g, (w_v + w_e) / (vm * vm), curvature_of(vm, w_e))
        r = np.where(g, 0.0, nan_to_zero(fleet.directions if fleet.directions is not None else np.zeros(len(fleet))))
        c = direction_centre(v, r, vm, w_v, w_e)
        const = w_v * (-dot(c, unit(r)) / vm) + w_e * dot(c - v, c - v) / (vm * vm)
    if g.any():
        u = fleet.preferred_velocities()[g]
        cg = (w_v[g, None] * u + w_e[g, None] * v[g]) / (w_v[g] + w_e[g])[:, None]
        c[g] = cg
        const[g] = (w_v[g] * dot(cg - u, cg - u) + w_e[g] * dot(cg - v[g], cg - v[g])) / (vm[g] ** 2)
    unknown = ~fleet.has_objective
    if unknown.any():
        inferred = observed_costs(fleet)
        k, c, const = np.where(unknown, inferred.k, k), np.where(unknown[:, None], inferred.c, c), \
            np.where(unknown, inferred.const, const)  # fmt: skip
    return RobotCosts(k, c, const, vm)


#: Where the pairs' programs take their objectives from (the decision's option ``objectives``).
OBJECTIVES = ("given", "observed")


#: A robot slower than this fraction of its speed limit counts as at rest (:func:`assumed_objectives`).
AT_REST = 1e-3


def assumed_objectives(velocities, v_max, positions, headings=None):
    """The objectives assumed for robots whose objectives cannot be seen, from their observed motion alone.

    A robot's goal and weights cannot be seen; its motion can. A moving robot is taken to go on the way it
    goes (the paper's desired direction, its velocity's); one at rest (slower than :data:`AT_REST` of its
    limit), along its heading if it has one (a differential-drive robot faces where it will go), or else
    to stay where it is. The one home of this rule: the fleet's inference (:func:`observed_costs`) and the
    :class:`~cca_opt.Controller`'s both call it. Returns ``(directions, goals)``, NaN where the other holds.
    """
    v = np.asarray(velocities, dtype=float).reshape(-1, 2)
    n = len(v)
    vm = np.broadcast_to(np.asarray(v_max, dtype=float), (n,))
    pos = np.asarray(positions, dtype=float).reshape(n, 2)
    moving = np.hypot(v[:, 0], v[:, 1]) > AT_REST * vm
    heads = np.full(n, np.nan) if headings is None else np.asarray(headings, dtype=float).reshape(n)
    dirs = np.where(moving, np.arctan2(v[:, 1], v[:, 0]), heads)
    goals = np.where(np.isnan(dirs)[:, None], pos, np.nan)
    return dirs, goals


def observed_costs(fleet: Fleet) -> RobotCosts:
    """Every robot's cost as inferred from its observed motion alone (:func:`assumed_objectives`), alike by all.

    The costs of the objectives assumed, with the robots' weights; both robots of a pair, observing the
    same motions, infer the same.
    """
    dirs, goals = assumed_objectives(fleet.velocities, fleet.v_max, fleet.positions,
                                     fleet.headings if fleet.kinematics == "unicycle" else None)  # fmt: skip
    return robot_costs(fleet.replace(directions=dirs, goals=goals, waypoints=None))


def fleet_cost(fleet: Fleet, velocities) -> float:
    """``sum_i J_i(V_i)`` over the cooperative robots (lower is better)."""
    return float(robot_costs(fleet).value(velocities)[fleet.cooperative].sum())
