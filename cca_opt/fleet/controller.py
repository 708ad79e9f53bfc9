"""One robot's CCA controller for a user's own loop (``formulations/decentralised.md``, ``formulations/unicycle.md``).

:class:`Controller` holds a robot's parameters, the decision's options and its memory (the piece
it kept against each neighbour, for ``hysteresis``, and its estimator's tracks). Each call of
:meth:`Controller.step` takes the robot as it is (its centre, heading and velocity, and the goal
of its centre) and its neighbours as they are observed (their centres and velocities), makes the
decision's view of them (for a differential-drive robot, the point ahead of each, grown), calls
:func:`~cca_opt.decide_many` once, and returns a :class:`Command`.
Tests: ``tests/test_controller.py``, ``tests/test_decision.py``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .. import _validate
from ..exceptions import ProblemError
from ..pair.encounter import TIME_STEP
from ..pair.geometry import project_disk, unit
from ..status import OVERLAP
from .constraints import TIERS
from .decision import check_decide_options, decide_many
from .estimation import DEFAULT_RISK, Tracker, check_risk, touch_distance
from .obstacles import Obstacle, check_obstacles
from .robots import AT_REST, KINEMATICS, Fleet, assumed_objectives
from .unicycle import (
    INTEGRATIONS,
    default_look_ahead,
    euler_point_limits,
    euler_wheel_commands,
    integrate,
    integrate_euler,
    point_limits,
    sagitta,
    wheel_commands,
)

#: Fields of ``own``: its state and its objective (its parameters are the Controller's).
OWN_FIELDS = ("position", "heading", "velocity", "wheels", "goal", "direction", "pref_speed")
#: Fields of a neighbour: what is observed of it, and what the fleet knows of it.
NEIGHBOUR_FIELDS = ("position", "heading", "velocity", "wheels", "goal", "direction", "radius", "v_max", "omega_max",
                    "look_ahead", "kinematics", "cooperative", "id", "w_v", "w_e", "pref_speed", "arrival")  # fmt: skip
#: Within this fraction of its look-ahead of the goal, a unicycle's point aims along its heading, not the bearing.
GOAL_BLEND = 0.1
#: The robot's own key in the Controller's memory of headings (no neighbour's id is this object).
_OWN = object()
#: A neighbour as a sensor observes it: the fields :meth:`Controller._observed` checks at once.
_SENSED = frozenset({"position", "velocity", "radius", "v_max", "id"})
_SENSED_UNICYCLE = _SENSED | {"heading"}
#: The number types :meth:`Controller._observed` reads at once (no bool, which :meth:`Controller._robot` refuses).
_NUMBERS = frozenset({float, int, np.float64, np.float32, np.int64, np.int32})
#: How each neighbour is presented to the decision (``Command.info["views"]``).
VIEWS = ("points", "centres", "contact", "overlap")


@dataclass(frozen=True)
class Command:
    """What one robot should do over the next step, and why.

    Attributes
    ----------
    velocity : ndarray, shape (2,)
        The velocity of the robot's centre [m/s]. Holonomic: the velocity to execute. Unicycle:
        ``v e(theta)``, the centre's velocity at the start of the step (execute ``wheels``).
    wheels : tuple of float or None
        A unicycle's wheel commands ``(v, omega)`` [m/s, rad/s], within ``v_max`` and ``omega_max``,
        to hold over the step; None for a holonomic robot.
    status : str
        One of :data:`cca_opt.STATUSES` (``optimal``, ``relaxed``, ``exposed``, ``overlap``, ``passive``;
        ``formulations/decentralised.md``).
    pieces : dict
        Neighbour id -> the piece kept against it (``"left"``, ``"right"``, ``"front"``, ...), and
        ``("obstacle", k)`` -> the piece kept against obstacle ``k``.
    neighbours : list
        The ids of the neighbours of its intent, nearest first.
    info : dict
        Plain data (lists, floats, strings): ``views`` (neighbour id -> how the decision saw it, one of
        :data:`VIEWS`), ``assumed`` (neighbour id -> the objective assumed for a neighbour given none),
        ``constraints`` (``a``, ``beta``, ``tier`` names, ``source`` ids), ``levels``, ``predicted``,
        ``within_reach``, ``pair_gap``, ``residual``, ``time``; ``estimates`` (id -> ``position`` of
        its centre, ``std``) with an estimator; for a unicycle ``point`` and ``point_velocity`` (the
        point steered and its velocity over the step), ``look_ahead``, ``point_goal``, and ``backs_off``
        (True when its body overlaps something and the commands were replaced by a back-off).
    """

    velocity: np.ndarray
    wheels: tuple[float, float] | None
    status: str
    pieces: dict = field(default_factory=dict)
    neighbours: list = field(default_factory=list)
    info: dict = field(default_factory=dict)

    def __post_init__(self):
        v = np.array(self.velocity, dtype=float)
        v.setflags(write=False)
        object.__setattr__(self, "velocity", v)


def _unit(x, fallback):
    n = math.hypot(x[0], x[1])
    return x / n if n > 0 else np.asarray(fallback, dtype=float)


def point_goal(goal, position, heading: float, look_ahead: float) -> np.ndarray:
    """The goal of a unicycle's point such that its centre arrives at ``goal``.

    ``g + l u``, with ``u`` the unit direction of ``g - p + GOAL_BLEND l e(theta)``: beyond the goal,
    along the line from the centre to it, so that the point reaches it as the robot, headed along
    that line, puts its centre on the goal (the point then heads along ``g - p`` shifted by ``l``
    sideways as the robot turns, which aligns the robot with the bearing). Within about
    ``GOAL_BLEND l`` of the goal it is taken along the heading (``g + l e(theta)``, whose offset from
    the point is ``g - p``): the robot then creeps in without turning on the spot.
    """
    g, p = np.asarray(goal, dtype=float), np.asarray(position, dtype=float)
    e = unit(heading)
    return g + look_ahead * _unit(g - p + GOAL_BLEND * look_ahead * e, e)


def assumed_objective(velocity, v_max: float, position, heading: float | None = None) -> dict:
    """The objective assumed for one cooperative neighbour given neither ``goal`` nor ``direction``.

    :func:`cca_opt.fleet.robots.assumed_objectives` for one robot, as a neighbour's fields: its observed
    velocity's direction; at rest, its heading if it has one, or else that it stays where it is. The
    objective shapes the intent only; the safety rows never use it (``formulations/decentralised.md``).
    """
    dirs, goals = assumed_objectives([velocity], v_max, [position], None if heading is None else [heading])
    return {"direction": float(dirs[0])} if not np.isnan(dirs[0]) else {"goal": goals[0].copy()}


def _pair(name, value) -> tuple[float, float]:
    try:
        a, b = value
    except (TypeError, ValueError) as exc:
        raise ProblemError(f"{name} must be (v, omega): two numbers [m/s, rad/s], got {value!r}") from exc
    return _validate.real(f"{name}[0]", a), _validate.real(f"{name}[1]", b)


class Controller:
    """One robot's CCA controller for a user's own loop.

    ``ctrl.step(own, neighbours, obstacles) -> Command``. Each robot is given as it is: the position of
    its centre, its velocity and (differential drive) its heading; the Controller makes the
    decision's view of it inside.

    ``own`` is a dict with ``position`` [m], ``goal`` (a position for its centre) or ``direction``
    [rad], and its velocity as ``velocity`` (its centre's velocity vector [m/s]) or, for a unicycle,
    ``wheels`` (``(v, omega)``, its wheel speeds); a unicycle needs its ``heading`` [rad]. Each
    neighbour is a dict with ``position`` (its centre) and ``velocity`` (or ``wheels`` with a
    ``heading``), and optionally ``heading``, ``radius``, ``v_max``, ``kinematics`` (default the
    robot's own), ``omega_max`` and ``look_ahead`` (a unicycle's; default the robot's ``omega_max``
    and the rule below), ``goal`` or ``direction`` (default :func:`assumed_objective`: real robots
    cannot see each other's goals), ``cooperative`` (default True: it runs CCA too), ``id``, ``w_v``,
    ``w_e``, ``pref_speed`` and ``arrival``. A speed above a robot's limit (an observation's noise) is
    scaled to it. The safety theorem needs every robot to see the same numbers: give each robot's
    velocity to every Controller the same way (e.g. as observed, the centre's velocity vector). With the
    option ``latency`` equal to ``dt`` (each call's observations one call old), a holonomic Controller called
    once per period gives the decision its own position at the last call (``past_positions``: the rows its
    neighbours kept bound how far they came since observed, ``formulations/decentralised.md``), where its
    neighbours are holonomic and seen as observed (no disc overlapping).

    A differential-drive robot (``kinematics="unicycle"``, ``formulations/unicycle.md``) decides for
    the point ``q = p + l e(theta)`` a distance ``l = look_ahead`` ahead of its centre, which can move in
    any direction: its disc in the decision is grown to ``R + l + delta`` (``delta`` the sagitta of a
    held command's arc), its speed limit cut to what the wheel limits allow at that distance, and its
    point's goal is :func:`point_goal`, so that its centre ends on the goal. A unicycle's point
    velocity is ``v e(theta) + l omega e_perp(theta)`` from ``wheels``, or its centre's ``velocity`` plus
    the point's turn since the last call, ``l (e(theta) - e(theta_before)) / dt`` (exact when the
    velocity is the centre's over the last step). Each neighbour is seen from the point while the two
    points' grown discs are apart (``points``: the theorem's view). When they overlap but the bodies
    do not, it is seen along the line between the centres, as far as the centres are but no nearer
    than the grown radii (``centres``, or ``contact``: room 0, no approach). When the bodies overlap,
    along that line as deep as the bodies overlap (``overlap``), so that the robot backs its centre
    away. Obstacles likewise; ``Command.info["views"]`` tells which view each neighbour had.

    Parameters
    ----------
    radius, v_max, w_v, w_e, pref_speed, arrival : float
        This robot's parameters (and the defaults of its neighbours' radius and ``v_max``).
    estimator : {"none", "kalman"}
        ``kalman``: each neighbour's ``position`` is taken as an observation, fused by a Kalman
        filter per ``id`` (:class:`cca_opt.fleet.estimation.Tracker`; its ``velocity`` as the
        observed velocity over the last ``dt``; every neighbour then needs its ``id``); ``none``: positions are used
        as given.
    risk : float, optional
        ``eps`` in ``[0, 0.5)``: each neighbour's estimate is taken to be within the radius that holds the truth with
        probability ``1 - eps/2`` (should the neighbour be near enough to touch within the step), so that
        each pair's contact probability over a step is at most ``eps`` (the chance constraint of
        ``formulations/decentralised.md``). Default :data:`~cca_opt.fleet.estimation.DEFAULT_RISK` under
        noise (``noise`` or ``sigma`` given), 0 without.
    noise, sigma : float
        The observation noise model: a fixed ``sigma`` [m], or ``noise * l^2`` at distance ``l``.
    dt : float
        The time between calls of :meth:`step` [s]: the decision's ``time_step`` (every pair is kept
        apart over it) and the estimator's period.
    kinematics : {"holonomic", "unicycle"}
        ``"unicycle"``: a differential-drive robot, commanded by ``Command.wheels``.
    omega_max : float
        A unicycle's turn-rate limit [rad/s]; required (no default fits every robot).
    look_ahead : float, optional
        A unicycle's look-ahead [m]; default ``v_max / omega_max``
        (:func:`~cca_opt.fleet.unicycle.default_look_ahead`: the least at which the point can move at
        nearly the robot's full speed in every direction).
    integration : {"arc", "euler"}
        How unicycles (this robot, and those among its neighbours) execute ``(v, omega)`` held over a
        step: along an exact arc (a real robot), or by one Euler step (``p += v dt e(theta)``, then
        ``theta += omega dt``: IR-SIM's differential drive). The commands take the point exactly where
        the decision put it either way; with ``euler`` the bodies are kept apart at the steps' ends
        (what such a simulator checks), so the disc is not grown by the sagitta. Every robot of a
        fleet must use the same.
    estimator_options : dict, optional
        The tracker's ``process_noise`` and ``velocity_noise``.
    **options
        Options of :func:`~cca_opt.decide` (``horizon``, ``reaction_radius``, ``max_neighbours``,
        ``margin``, ``hysteresis``, ``tie_break``, ...).

    Examples
    --------
    >>> ctrl = Controller(radius=0.2, v_max=1.0, omega_max=2.0, kinematics="unicycle", dt=0.1)
    >>> cmd = ctrl.step({"position": [0, 0], "heading": 0.0, "velocity": [0, 0], "goal": [4, 0]},
    ...                 [{"position": [3, 0.1], "velocity": [-1, 0], "radius": 0.2, "id": "b"}])
    >>> v, omega = cmd.wheels
    """

    def __init__(self, radius: float = 1.0, v_max: float = 1.0, w_v: float = 1.0, w_e: float = 1.0,
                 pref_speed: float | None = None, arrival: float = 1.0, estimator: str = "none",
                 risk: float | None = None,
                 noise: float = 0.0, sigma: float = 0.0, dt: float = TIME_STEP, estimator_options: dict | None = None,
                 kinematics: str = "holonomic", look_ahead: float | None = None, omega_max: float | None = None,
                 integration: str = "arc", **options):  # fmt: skip
        self.params = {
            "radius": _validate.real("radius", radius, low=0.0),
            "v_max": _validate.real("v_max", v_max, low=0.0),
            "w_v": _validate.real("w_v", w_v, low=0.0, strict=False),
            "w_e": _validate.real("w_e", w_e, low=0.0),
            "arrival": _validate.real("arrival", arrival, low=0.0),
        }
        self.params["pref_speed"] = (self.params["v_max"] if pref_speed is None else
                                     _validate.real("pref_speed", pref_speed, low=0.0))  # fmt: skip
        self.dt = _validate.real("dt", dt, low=0.0)
        self.options = check_decide_options({"time_step": self.dt, **options})
        self.kinematics = _validate.choice("kinematics", kinematics, KINEMATICS)
        if self.options["gaps"] == "auto":  # by the robot's own kinematics (the decision sees its points, holonomic)
            self.options["gaps"] = self.kinematics == "holonomic"
        self.integration = _validate.choice("integration", integration, INTEGRATIONS)
        if self.kinematics == "unicycle":
            if omega_max is None:
                raise ProblemError("omega_max is required for kinematics='unicycle': the robot's turn-rate limit "
                                   "[rad/s], a number > 0")  # fmt: skip
            self.params["omega_max"] = _validate.real("omega_max", omega_max, low=0.0)
            self.params["look_ahead"] = (float(default_look_ahead(self.params["v_max"], self.params["omega_max"]))
                                         if look_ahead is None else _validate.real("look_ahead", look_ahead, low=0.0))
        elif look_ahead is not None or omega_max is not None:
            raise ProblemError("look_ahead and omega_max are for kinematics='unicycle' (this robot is 'holonomic')")
        self.memory: dict = {}
        self._headings: dict = {}  # each unicycle's heading at the last call (by id; the robot itself as _OWN)
        self._limits: dict = {}  # (v_max, look_ahead, omega_max) -> a unicycle's point speed limit and sagitta
        self._past: list = []  # this robot's position at the last call (one period of latency)
        self.tracker = Tracker(estimator, dt=self.dt, noise=noise, sigma=sigma,
                               reaction_radius=self.options["reaction_radius"],
                               v_scale=self.params["v_max"], options=estimator_options)  # fmt: skip
        noise, sigma = self.tracker.noise, self.tracker.sigma  # checked by the tracker
        if noise and sigma:
            raise ProblemError(f"give noise or sigma, not both: noise={noise:g} (sigma = noise l^2) and "
                               f"sigma={sigma:g} (fixed) are two noise models")  # fmt: skip
        # the chance constraint's default under noise, as the simulators': each pair's contact risk per step
        self.risk = check_risk(DEFAULT_RISK if risk is None and (noise or sigma) else (risk or 0.0))

    @property
    def look_ahead(self) -> float | None:
        """A unicycle's look-ahead [m] (None for a holonomic robot)."""
        return self.params.get("look_ahead")

    # ---- parsing ------------------------------------------------------------------------------------------------

    def _robot(self, name: str, data, fields: tuple, own: bool) -> dict:
        """One robot as the decision needs it: centre, heading, velocity of the centre and of the point, limits."""
        if not isinstance(data, dict):
            raise ProblemError(f"{name} must be a dict with position, velocity (or wheels) and, for the robot itself, "
                               f"a goal or a direction; got {data!r}")  # fmt: skip
        unknown = sorted(set(data) - set(fields))
        if unknown:
            raise ProblemError(f"{name}: unknown field(s) {', '.join(unknown)}; allowed: {', '.join(fields)}")
        if "position" not in data:
            raise ProblemError(f"{name} needs 'position' (its centre [m])")
        if ("velocity" in data) == ("wheels" in data):
            raise ProblemError(f"{name} needs exactly one of 'velocity' (its centre's velocity vector [m/s]) and "
                               "'wheels' ((v, omega) of a unicycle)")  # fmt: skip
        if "goal" in data and "direction" in data:
            raise ProblemError(f"{name} needs at most one of 'goal' and 'direction'")
        if own and "goal" not in data and "direction" not in data:
            raise ProblemError(f"{name} needs exactly one of 'goal' (a position for its centre) and 'direction' [rad]")
        par = self.params
        r: dict = {"position": _validate.vector2(f"{name}['position']", data["position"])}
        kin = self.kinematics if own else data.get("kinematics", self.kinematics)
        r["kinematics"] = _validate.choice(f"{name}['kinematics']", kin, KINEMATICS)
        r["radius"] = par["radius"] if own else _validate.real(f"{name}['radius']", data.get("radius", par["radius"]),
                                                               low=0.0)  # fmt: skip
        r["v_max"] = par["v_max"] if own else _validate.real(f"{name}['v_max']", data.get("v_max", par["v_max"]),
                                                             low=0.0)  # fmt: skip
        for key, low, strict in (("w_v", 0.0, False), ("w_e", 0.0, True), ("pref_speed", 0.0, True),
                                 ("arrival", 0.0, True)):  # fmt: skip
            default = r["v_max"] if key == "pref_speed" and not own else par[key]
            r[key] = _validate.real(f"{name}[{key!r}]", data[key], low=low, strict=strict) if key in data else default
        r["cooperative"] = True if own else data.get("cooperative", True)
        if not isinstance(r["cooperative"], (bool, np.bool_)):
            raise ProblemError(f"{name}['cooperative'] must be True or False, got {r['cooperative']!r}")
        if "heading" in data:
            r["heading"] = _validate.real(f"{name}['heading']", data["heading"])
        if "wheels" in data:
            if r["kinematics"] != "unicycle" or "heading" not in r:
                raise ProblemError(f"{name}: 'wheels' are (v, omega) of a unicycle with a 'heading'; give 'velocity' "
                                   "(the centre's velocity vector) otherwise")  # fmt: skip
            r["wheels"] = _pair(f"{name}['wheels']", data["wheels"])
            r["velocity"] = r["wheels"][0] * unit(r["heading"])
        else:
            r["velocity"] = _validate.vector2(f"{name}['velocity']", data["velocity"])
        if r["kinematics"] == "unicycle":
            if "heading" not in r:
                if own:
                    raise ProblemError(f"{name} needs 'heading' [rad] for a unicycle Controller")
                if math.hypot(*r["velocity"]) <= AT_REST * r["v_max"]:
                    raise ProblemError(f"{name} is a unicycle at rest: give its 'heading' [rad] (it cannot be "
                                       "taken from a velocity of zero)")  # fmt: skip
                r["heading"] = math.atan2(r["velocity"][1], r["velocity"][0])
            omega = par.get("omega_max") if own else data.get("omega_max", par.get("omega_max"))
            if omega is None:
                raise ProblemError(f"{name} is a unicycle: give its 'omega_max' [rad/s]")
            r["omega_max"] = _validate.real(f"{name}['omega_max']", omega, low=0.0)
            ahead = par["look_ahead"] if own else data.get("look_ahead")
            r["look_ahead"] = (float(default_look_ahead(r["v_max"], r["omega_max"])) if ahead is None else
                               _validate.real(f"{name}['look_ahead']", ahead, low=0.0))  # fmt: skip
        elif not own and any(k in data for k in ("omega_max", "look_ahead")):
            raise ProblemError(f"{name}: omega_max and look_ahead are for kinematics='unicycle'")
        if "goal" in data:
            r["goal"] = _validate.vector2(f"{name}['goal']", data["goal"])
        elif "direction" in data:
            r["direction"] = _validate.real(f"{name}['direction']", data["direction"])
        r["id"] = data.get("id")
        return r

    def _observed(self, neighbours) -> list | None:
        """The neighbours as :meth:`_robot` reads them, checked at once where each is what a sensor gives, else None.

        The common case, robots of the Controller's own kinematics observed as ``position``, ``velocity`` and
        optionally ``radius``, ``v_max`` and ``id``, and a unicycle's ``heading`` (plain numbers): every value is
        the one :meth:`_robot` would give. Anything else, or anything :meth:`_robot` would refuse, is left to it
        (None), which names the field.
        """
        uni = self.kinematics == "unicycle"
        par = self.params
        if not neighbours or (uni and par.get("omega_max") is None):
            return None
        try:
            if not all(type(nb) is dict and (nb.keys() <= _SENSED_UNICYCLE and "heading" in nb if uni else
                                             nb.keys() <= _SENSED) for nb in neighbours):  # fmt: skip
                return None
            radius = [nb.get("radius", par["radius"]) for nb in neighbours]
            v_max = [nb.get("v_max", par["v_max"]) for nb in neighbours]
            heads = [nb["heading"] for nb in neighbours] if uni else []
            if not all(type(x) in _NUMBERS for x in radius + v_max + heads):
                return None
            with np.errstate(all="ignore"):
                pos = np.array([nb["position"] for nb in neighbours], dtype=float)
                vel = np.array([nb["velocity"] for nb in neighbours], dtype=float)
                lim = np.array([radius, v_max], dtype=float)
        except (KeyError, TypeError, ValueError, OverflowError):
            return None
        k = len(neighbours)
        if pos.shape != (k, 2) or vel.shape != (k, 2) or not (np.isfinite(pos).all() and np.isfinite(vel).all()
                                                              and np.isfinite(lim).all() and (lim > 0).all()
                                                              and all(math.isfinite(h) for h in heads)):  # fmt: skip
            return None
        pos.setflags(write=False)
        vel.setflags(write=False)
        w_v, w_e, arrival = par["w_v"], par["w_e"], par["arrival"]
        out = [{"position": pos[m], "kinematics": self.kinematics, "radius": float(radius[m]),
                "v_max": float(v_max[m]), "w_v": w_v, "w_e": w_e, "pref_speed": float(v_max[m]), "arrival": arrival,
                "cooperative": True, "velocity": vel[m], "id": nb.get("id")}
               for m, nb in enumerate(neighbours)]  # fmt: skip
        if uni:  # its turn-rate limit the Controller's, its look-ahead the default for its limits (as _robot)
            omega = float(par["omega_max"])
            for r, h in zip(out, heads):
                r.update(heading=float(h), omega_max=omega, look_ahead=r["v_max"] / omega)
        return out

    def _point_limits(self, v_max: float, ahead: float, omega: float) -> tuple[float, float]:
        """A unicycle's point speed limit and the sagitta its disc is grown by (0 for ``euler``), cached."""
        key = (v_max, ahead, omega)
        if key not in self._limits:
            if self.integration == "arc":
                vp = float(point_limits(v_max, ahead, omega, self.dt)[0])
                self._limits[key] = vp, float(sagitta(vp, ahead, self.dt))
            else:
                self._limits[key] = float(euler_point_limits(v_max, ahead, omega, self.dt)[0]), 0.0
        return self._limits[key]

    def _decision_view(self, r: dict, centre) -> None:
        """Fill in the robot's view in the decision: point, grown radius, point speed limit and velocity, objective.

        In plain floats, the same operations in the same order as on NumPy's 2-vectors (``unit``'s, of :mod:`math`).
        """
        dt = self.dt
        r["centre"] = c = np.asarray(centre, dtype=float)
        if r["kinematics"] == "unicycle":
            ahead, omega = r["look_ahead"], r["omega_max"]
            h = r["heading"]
            ch, sh = math.cos(h), math.sin(h)
            cx, cy = float(c[0]), float(c[1])
            r["point"] = np.array((cx + ahead * ch, cy + ahead * sh))
            vp, delta = self._point_limits(r["v_max"], ahead, omega)
            r["point_v_max"], r["grown"] = vp, r["radius"] + ahead + delta
            if "wheels" in r:
                v, w = r["wheels"]
                lw = ahead * w
                vel = (v * ch + lw * -sh, v * sh + lw * ch)
            else:  # the centre's velocity, and the point's turn since the last call
                before = self._headings.get(r["key"])
                vx, vy = float(r["velocity"][0]), float(r["velocity"][1])
                if before is None:
                    vel = (vx, vy)
                else:
                    k = ahead / dt
                    vel = (vx + k * (ch - math.cos(before)), vy + k * (sh - math.sin(before)))
            if "goal" in r:
                r["point_goal"] = point_goal(r["goal"], c, h, ahead)
        else:
            r["point"], r["point_v_max"], r["grown"] = c, r["v_max"], r["radius"]
            vel = (float(r["velocity"][0]), float(r["velocity"][1]))
            if "goal" in r:
                r["point_goal"] = r["goal"]
        speed = math.hypot(vel[0], vel[1])
        cap = r["point_v_max"] if r["cooperative"] else max(r["point_v_max"], speed)
        r["point_velocity"] = project_disk(np.array(vel), float(cap), speed)
        r["point_v_max"] = cap

    # ---- the views ----------------------------------------------------------------------------------------------

    def _views(self, me: dict, others: list) -> tuple[np.ndarray, list]:
        """Where each neighbour is presented to the decision, and which view that is (:data:`VIEWS`).

        Points apart by their grown radii: as they are (``points``, the theorem's view). Bodies apart
        but grown discs overlapping: along the line between the centres, as far from the robot's point
        as the centres are apart but no nearer than the grown radii (``centres``, or ``contact``: room
        0, no approach along that line). Bodies overlapping: along the same line, as deep as the bodies
        overlap (``overlap``: the robot separates its centre from the neighbour's). Both robots of a pair
        compute the same relative position, so they keep the same line.
        """
        m = self.options["margin"]
        q0, p0 = me["point"], me["centre"]
        out, views = [], []
        for r in others:
            rq = me["grown"] + r["grown"] + m
            rb = me["radius"] + r["radius"] + m
            y, dq = r["centre"] - p0, math.hypot(*(r["point"] - q0))
            dp = math.hypot(*y)
            if dq >= rq and dp >= rb:
                out.append(r["point"])
                views.append("points")
                continue
            axis = y / dp if dp > 0 else (r["point"] - q0) / dq if dq > 0 else None
            if axis is None:  # the same centre and the same point: the decision's own rule for identical positions
                out.append(r["point"])
            elif dp >= rb:
                out.append(q0 + axis * max(dp, rq))
            else:
                out.append(q0 + axis * (rq - (rb - dp)))
            views.append(("centres" if dp > rq else "contact") if dp >= rb else "overlap")
        return np.array(out).reshape(-1, 2), views

    def _obstacles(self, me: dict, obstacles) -> list:
        """The obstacles as the decision sees them from a unicycle's point.

        An obstacle is static, so each step's row need only be safe for that step, and of two safe
        views the robot takes the roomier: from its point (the obstacle as it is: clear of the point's
        grown disc), or from its centre (moved so that, seen from the point, it lies as it lies from
        the centre: clear of the grown disc round the centre, which holds the body over the step when
        ``2 l sin(omega_max dt / 2) <= l``, as the centre keeps within ``2 l sin(omega_max dt / 2)`` plus
        the sagitta of the centre moved at the point's velocity). This lets a robot reach a goal near a
        wall head on (from its point alone it would stop ``l`` farther off). When neither view is clear,
        it is moved to the grown radius (room 0); when the body overlaps it, as deep as the body does.
        """
        q0, p0 = me["point"], me["centre"]
        if np.array_equal(q0, p0):
            return list(obstacles)
        m, grown, body = self.options["margin"], me["grown"], me["radius"] + self.options["margin"]
        centres_ok = 2.0 * math.sin(0.5 * min(me["omega_max"] * self.dt, math.pi)) <= 1.0
        out = []
        for obs in obstacles:
            from_point = -math.inf if obs.contains(q0) else math.hypot(*(obs.nearest_point(q0) - q0)) - grown - m
            near = obs.nearest_point(p0)
            dist = 0.0 if obs.contains(p0) else math.hypot(*(near - p0))
            if dist >= body:
                from_centre = dist - grown - m if centres_ok else -math.inf
                if from_point >= max(from_centre, 0.0):
                    out.append(obs)
                    continue
                push = grown + m + max(from_centre, 0.0) - dist
            else:
                push = grown - me["radius"]  # as deep as the body
            shift = q0 - p0  # the obstacle as seen from the centre
            if dist > 0:
                shift = shift + (near - p0) / dist * push
            out.append(_moved(obs, shift))
        return out

    # ---- the step -----------------------------------------------------------------------------------------------

    def step(self, own: dict, neighbours=(), obstacles=()) -> Command:
        """This robot's command for the next step (:class:`Command`), from its own state and what it observes.

        Parameters
        ----------
        own : dict
            ``position``, ``velocity`` or ``wheels``, ``goal`` or ``direction``; ``heading`` for a unicycle.
        neighbours : sequence of dict
            Each observed neighbour (see :class:`Controller`).
        obstacles : sequence of Obstacle

        Raises
        ------
        ProblemError
            A field missing, unknown or out of range (the message names it), or two neighbours with one id.
        """
        me = self._robot("own", own, OWN_FIELDS, own=True)
        if isinstance(neighbours, (str, bytes, dict)) or not hasattr(neighbours, "__iter__"):
            raise ProblemError(f"neighbours must be a sequence of dicts, one per observed neighbour (empty: none), got "
                               f"{neighbours!r}")  # fmt: skip
        neighbours = list(neighbours)
        others = self._observed(neighbours)
        if others is None:  # one at a time, each field checked and named
            others = [self._robot(f"neighbours[{k}]", nb, NEIGHBOUR_FIELDS, own=False)
                      for k, nb in enumerate(neighbours)]  # fmt: skip
        if self.tracker.estimator != "none":  # a track is kept per id: an index would follow the list's order
            blank = next((k for k, r in enumerate(others) if r["id"] is None), None)
            if blank is not None:
                raise ProblemError(f"neighbours[{blank}] needs an 'id' with estimator={self.tracker.estimator!r}: "
                                   "each neighbour's track is kept by its id, and a list's order may "
                                   "change")  # fmt: skip
        ids = [r["id"] if r["id"] is not None else k for k, r in enumerate(others)]
        seen: dict = {}
        for k, i in enumerate(ids):
            try:
                hash(i)
            except TypeError:
                raise ProblemError(f"neighbours[{k}]['id'] must be a hashable label (a number or a string), got "
                                   f"{i!r}") from None  # fmt: skip
            if i in seen:
                raise ProblemError(f"neighbours[{seen[i]}] and neighbours[{k}] have the same id {i!r}; each "
                                   "neighbour needs its own (the controller remembers each by its id)")  # fmt: skip
            seen[i] = k
        assumed = {}
        blind = [k for k, r in enumerate(others) if r["cooperative"] and "goal" not in r and "direction" not in r]
        if blind:  # one call for every neighbour whose objective is not given (the rule is per robot)
            heads = [others[k].get("heading", np.nan) for k in blind]
            dirs, goals = assumed_objectives([others[k]["velocity"] for k in blind],
                                             [others[k]["v_max"] for k in blind],
                                             [others[k]["position"] for k in blind], heads)  # fmt: skip
            for k, d, g in zip(blind, dirs.tolist(), goals):
                guess = {"direction": d} if not math.isnan(d) else {"goal": g.copy()}
                others[k].update(guess)
                assumed[ids[k]] = {key: (v.tolist() if isinstance(v, np.ndarray) else v) for key, v in guess.items()}
        obstacles = check_obstacles(obstacles)
        centres, stds, margin = self._estimates(me, others, ids)
        me["key"] = _OWN
        self._decision_view(me, me["position"])
        for i, r, c in zip(ids, others, centres):
            r["key"] = i
            self._decision_view(r, c)
        self._headings = {r["key"]: r["heading"] for r in (me, *others) if r["kinematics"] == "unicycle"}
        at, views = self._views(me, others)
        states = [me, *others]
        fleet = Fleet._of_arrays(
            positions=np.array([s["point"] for s in states], dtype=float),
            velocities=np.array([s["point_velocity"] for s in states], dtype=float),
            directions=np.array([s.get("direction", np.nan) for s in states], dtype=float),
            goals=np.array([s.get("point_goal", (np.nan, np.nan)) for s in states], dtype=float),
            radius=np.array([s["grown"] for s in states], dtype=float),
            v_max=np.array([s["point_v_max"] for s in states], dtype=float),
            w_v=np.array([s["w_v"] for s in states], dtype=float),
            w_e=np.array([s["w_e"] for s in states], dtype=float),
            pref_speed=np.array([min(s["pref_speed"], s["point_v_max"]) for s in states], dtype=float),
            arrival=np.array([s["arrival"] for s in states], dtype=float),
            cooperative=np.array([True] + [bool(s["cooperative"]) for s in others]),
        )
        moved = [v != "points" for v in views]
        perceived = None
        if stds is not None or any(moved):
            perceived = fleet.positions.copy()[None]
            perceived[0, 1:] = at
        prefer = [{k + 1: self.memory[i] for k, i in enumerate(ids) if i in self.memory}]
        # the kept rows' bound needs every neighbour where it was observed, as the decision's points (holonomic,
        # the "points" view): a unicycle's point or a view moved off the observation bounds nothing of its motion
        plain = not any(moved) and all(r["kinematics"] == "holonomic" for r in others)
        d = decide_many(fleet, [0], self._obstacles(me, obstacles), prefer=prefer, perceived=perceived,
                        pair_margin=margin, past_positions=self._past_positions() if plain else None,
                        **self.options)[0]  # fmt: skip
        if self.kinematics == "holonomic":
            self._past = [me["position"].copy()]
        name = {k + 1: i for k, i in enumerate(ids)}
        for j, piece in d.pieces.items():
            if isinstance(j, int) and piece in ("left", "right"):
                self.memory[name[j]] = piece
        info = _plain_info(d.extras, name)
        info["views"] = dict(zip(ids, views))
        info["assumed"] = assumed
        if stds is not None:
            info["estimates"] = {i: {"position": centres[k].tolist(), "std": stds[k]} for k, i in enumerate(ids)
                                 if stds[k] is not None}  # fmt: skip
        pieces = {name.get(j, j) if isinstance(j, int) else j: p for j, p in d.pieces.items()}
        neighbours_out = [name[int(j)] for j in d.neighbours]
        body = me["radius"] + self.options["margin"]
        overlaps = "overlap" in views or any(_overlaps(o, me["centre"], body) for o in obstacles)
        status = OVERLAP if overlaps else d.status  # the robot overlaps something, whatever its share of separating
        if self.kinematics != "unicycle":
            return Command(d.velocity, None, status, pieces, neighbours_out, info)
        v, w = self._wheels(d.velocity, me)
        v, w, info["backs_off"] = self._separate(me, others, views, obstacles, v, w)
        info.update(point=me["point"].tolist(), point_velocity=np.asarray(d.velocity).tolist(),
                    look_ahead=me["look_ahead"])  # fmt: skip
        if "point_goal" in me:
            info["point_goal"] = me["point_goal"].tolist()
        return Command(v * unit(me["heading"]), (v, w), status, pieces, neighbours_out, info)

    def _wheels(self, velocity, me) -> tuple[float, float]:
        """The wheel commands that take the point to where the decision put it, within the wheel limits."""
        args = (np.asarray(velocity, dtype=float).reshape(1, 2), np.array([me["heading"]]),
                np.array([me["look_ahead"]]), self.dt)  # fmt: skip
        v, w = (wheel_commands if self.integration == "arc" else euler_wheel_commands)(*args)
        vm, om = me["v_max"], me["omega_max"]
        return float(np.clip(v[0], -vm, vm)), float(np.clip(w[0], -om, om))

    def _move(self, me, v: float, w: float) -> np.ndarray:
        """The displacement of the robot's centre over the step under ``(v, omega)``, as it executes them."""
        f = integrate if self.integration == "arc" else integrate_euler
        p1, _ = f(me["centre"][None], np.array([me["heading"]]), np.array([v]), np.array([w]), self.dt)
        return p1[0] - me["centre"]

    def _separate(self, me, others, views, obstacles, v: float, w: float) -> tuple[float, float, bool]:
        """A unicycle whose body overlaps others: its commands, or, if they move its centre toward one, a back-off.

        The point's velocity separates the points, but a turning unicycle's centre can still move
        toward what it overlaps. Then the robot moves straight (``omega = 0``), forward or back, away from
        every centre and obstacle it overlaps, as fast as keeps it clear of the others (taken at rest),
        or, when neither way is away from all of them, turns on the spot toward the line it must back
        along. Returns the commands and whether they were replaced.
        """
        m = self.options["margin"]
        p0, r0 = me["centre"], me["radius"]
        away, clear = [], []  # unit directions toward what the body overlaps; (centre, combined radius) of the rest
        for r, view in zip(others, views):
            y = r["centre"] - p0
            if view == "overlap" and math.hypot(*y) > 0:
                away.append(y / math.hypot(*y))
            elif view != "overlap":
                clear.append((r["centre"], r0 + r["radius"] + m))
        for obs in obstacles:
            near = obs.nearest_point(p0)
            dist = math.hypot(*(near - p0))
            if dist < r0 + m and dist > 0:
                away.append((near - p0) / dist)
        if not away:
            return v, w, False
        toward = np.array(away)
        if np.all(toward @ self._move(me, v, w) <= 1e-12):
            return v, w, False
        e = unit(me["heading"])
        best, score = (0.0, 0.0), 0.0
        for sign in (1.0, -1.0):
            if not np.all(toward @ (sign * e) < 0):
                continue
            for frac in (1.0, 0.5, 0.25, 0.125):
                step = sign * frac * me["v_max"]
                end = p0 + self._move(me, step, 0.0)
                if all(math.hypot(*(end - c)) >= rr for c, rr in clear) and all(
                        not _overlaps(obs, end, r0 + m) or math.hypot(*(obs.nearest_point(p0) - p0)) < r0 + m
                        for obs in obstacles):  # fmt: skip
                    gain = -float(np.max(toward @ (end - p0)))
                    if gain > score:
                        best, score = (step, 0.0), gain
                    break
        if score > 0:
            return best[0], best[1], True
        mean = toward.mean(axis=0)  # turn on the spot toward the nearer end of the line to back along
        turn = math.remainder(math.atan2(mean[1], mean[0]) - me["heading"], math.pi)
        return 0.0, float(np.clip(turn / self.dt, -me["omega_max"], me["omega_max"])), True

    def _estimates(self, me, others, ids):
        """The neighbours' (estimated) centres, their std (None: used as given) and the radius added for each."""
        centres = [r["position"] for r in others]
        plain = self.tracker.estimator == "none" and not self.risk and not (self.tracker.noise or self.tracker.sigma)
        if plain or not ids:
            return centres, None, None
        dt = self.options["time_step"]
        # the error that matters: should the neighbour be near enough to touch within the step
        within = [touch_distance(me["radius"] + r["radius"], me["v_max"] + r["v_max"], dt,
                                 self.options["latency"] / dt) for r in others]  # fmt: skip
        est, radii = self.tracker.estimate(ids, me["position"], [r["position"] for r in others],
                                           [r["velocity"] for r in others], within, 0.0, self.risk)  # fmt: skip
        margin = np.zeros((1, len(others) + 1))
        stds: list = [None] * len(others)  # None: beyond the reaction radius, as given (decide ignores it)
        for k in np.flatnonzero(est.seen).tolist():
            centres[k], margin[0, k + 1], stds[k] = est.position[k], radii[k], float(est.std[k])
        return centres, stds, margin

    def _past_positions(self):
        """This robot's position at the last call under one period of latency, else None.

        With option ``latency`` equal to ``dt``, the neighbours' observations were taken there (the decision's
        ``past_positions``).
        """
        if self.kinematics != "holonomic" or not self._past or self.options["clocks"] != "synchronous":
            return None
        if not math.isclose(self.options["latency"], self.dt, rel_tol=1e-9):
            return None
        return np.array(self._past)

    def reset(self) -> None:
        """Forget the pieces kept against the neighbours, the estimator's tracks and the robot's last positions."""
        self.memory.clear()
        self._headings.clear()
        self._past.clear()
        self.tracker.forget()


def _overlaps(obs: Obstacle, at, radius: float) -> bool:
    """Whether a disc of ``radius`` at ``at`` overlaps the obstacle."""
    return obs.contains(at) or math.hypot(*(obs.nearest_point(at) - at)) < radius


def _moved(obs: Obstacle, shift) -> Obstacle:
    """The obstacle translated by ``shift``."""
    if obs.kind == "disc":
        return Obstacle.disc(obs.centre + shift, obs.radius)
    return Obstacle.polygon(obs.vertices + shift)


def _plain_info(extras: dict, name: dict) -> dict:
    """The decision's extras as plain data, with the neighbours' ids in place of the fleet's indices."""

    def src(s):
        if isinstance(s, tuple):
            return tuple(int(x) if isinstance(x, (int, np.integer)) else x for x in s)
        return name.get(int(s), int(s))

    rows = extras["constraints"]
    info = {
        "constraints": {"a": np.asarray(rows["a"]).tolist(), "beta": np.asarray(rows["beta"]).tolist(),
                        "tier": [TIERS[int(t)] for t in rows["tier"]], "source": [src(s) for s in rows["source"]]},
        "levels": {k: float(v) for k, v in extras["levels"].items()},
        "predicted": [name[int(j)] for j in extras["predicted"]],
        "within_reach": [name[int(j)] for j in extras["within_reach"]],
        "pair_gap": float(extras["pair_gap"]),
        "residual": float(extras["residual"]),
        "time": float(extras["time"]),
    }  # fmt: skip
    if "violation" in extras:
        info["violation"] = float(extras["violation"])
        info["kept_beta"] = np.asarray(extras["kept_beta"]).tolist()
    return info


__all__ = ["Command", "Controller", "assumed_objective", "point_goal"]
