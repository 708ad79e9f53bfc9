"""CCA as an IR-SIM behaviour: ``behavior: {name: cca}`` for differential-drive and omnidirectional robots.

Importing this module registers the behaviour ``cca`` with IR-SIM (``ir-sim`` >= 2.12, ``pip install
'cca_opt[irsim]'``) for its ``diff`` and ``omni`` robots. A world compares CCA with IR-SIM's own RVO by
one line of its YAML: ``behavior: {name: 'rvo'}`` or ``behavior: {name: 'cca'}``::

    import irsim
    import cca_opt.sim.irsim_behaviour  # noqa: F401  (registers 'cca')

    env = irsim.make("world.yaml", display=False)
    for _ in range(300):
        env.step()

Each robot runs its own :class:`~cca_opt.Controller` (built at its first step from its radius, speed
limits and the world's step time), fed only what it can observe of the others: their centres,
velocities, headings and radii. Goals are not observed: a robot takes a neighbour's objective from
its motion (:func:`cca_opt.fleet.controller.assumed_objective`). Robots running ``cca`` are its fleet
(cooperative; their kinematics and limits are the fleet's data); every other moving object (robots
running ``rvo``, moving obstacles) is a non-cooperative agent that keeps its velocity, and every
static obstacle an :class:`~cca_opt.Obstacle` (a circle, or the convex hull of its vertices).

IR-SIM steps its objects one after another, so a robot's behaviour would see the robots before it
already moved. Real robots sense together and then act: every ``cca`` robot perceives the world as it
was at the start of the step, each object's velocity being its displacement over the last step.

A differential-drive robot is commanded ``(v, omega)`` by the Controller's map for an Euler step
(``integration="euler"``: IR-SIM's ``differential_kinematics`` moves the centre along the old heading,
then turns it), within ``min(vel_max, -vel_min)`` of each; an omnidirectional one its velocity in its
own frame, within the largest disc its ``vel_max`` box holds. Options under ``behavior`` are passed to
the Controller (``look_ahead``, ``horizon``, ``margin``, ``max_neighbours``, ``reaction_radius``, ...;
``obstacle_horizon`` is :data:`OBSTACLE_HORIZON` unless given).
Tests: ``tests/test_irsim.py``.
"""

from __future__ import annotations

import math
import weakref

import numpy as np

from ..exceptions import BackendNotFound, ProblemError

try:
    from irsim.lib.behavior.behavior_registry import behaviors_class_map, register_behavior_class
except ImportError as exc:  # pragma: no cover - exercised in a test with ir-sim hidden
    raise BackendNotFound("the IR-SIM behaviour 'cca' needs ir-sim (>= 2.12): pip install 'cca_opt[irsim]'") from exc

from ..fleet.controller import Controller
from ..fleet.obstacles import Obstacle

#: The behaviour's name in a world's YAML: ``behavior: {name: cca}``.
NAME = "cca"
#: IR-SIM's kinematics the behaviour drives, and the Controller's for each.
KINEMATICS = {"diff": "unicycle", "omni": "holonomic"}
#: Keys of IR-SIM's behaviour dict that are not the Controller's: IR-SIM's own, and its ``rvo``'s (ignored, so
#: that a world switches between ``rvo`` and ``cca`` by the name alone).
IRSIM_KEYS = ("name", "target_roles", "vxmax", "vymax", "acce", "factor", "mode", "neighbor_threshold")
#: The obstacles' horizon of the intent [s] unless the world's ``behavior`` gives ``obstacle_horizon``: with the
#: paper's cone, a world's boundary wall, however far, shuts every velocity that would reach it some day.
OBSTACLE_HORIZON = 2.0
#: A polyline obstacle's segments become rectangles this wide [m].
SEGMENT_WIDTH = 1e-3

_SNAPSHOTS: dict = {}  # id(env_param) -> the world at the start of the current step, shared by its cca robots


def _limits(robot) -> dict:
    """The robot's Controller parameters from its IR-SIM limits (symmetric about 0), or ProblemError."""
    hi = np.asarray(robot.vel_max, dtype=float).reshape(-1)
    lo = np.asarray(robot.vel_min, dtype=float).reshape(-1)
    sym = np.minimum(hi, -lo)
    if not np.all(sym > 0):
        raise ProblemError(f"{robot.name}: the cca behaviour needs vel_min < 0 < vel_max in every component (it "
                           f"may reverse and turn either way); got vel_min {lo.tolist()}, vel_max {hi.tolist()}")
    if robot.kinematics == "diff":
        return {"kinematics": "unicycle", "v_max": float(sym[0]), "omega_max": float(sym[1])}
    return {"kinematics": "holonomic", "v_max": float(sym[:2].min())}


def _is_peer(obj) -> bool:
    """Whether the object is one of the fleet's robots: it runs ``cca`` too."""
    return obj.role == "robot" and obj.kinematics in KINEMATICS and obj.beh_config.get("name") == NAME


def _history(obj) -> list:
    """The object's states so far: its initial state, then the state after each of its steps."""
    return [obj.init_state, *obj.trajectory]


def _snapshot(ego) -> dict:
    """Every object's pose and velocity at the start of the current step (built by the step's first cca robot).

    IR-SIM steps ``env.objects`` in order, so the objects before the caller that move (not static, not
    stopped) have already stepped: their start is the state before their last one.
    """
    env = ego.env_param
    count = ego.world_param.count
    key = id(env)
    snap = _SNAPSHOTS.get(key)
    if snap is not None and snap["env"]() is env and snap["count"] == count:
        return snap
    for k in [k for k, v in _SNAPSHOTS.items() if v["env"]() is None]:
        del _SNAPSHOTS[k]
    dt = ego.world_param.step_time
    objects = env.objects
    here = next(k for k, obj in enumerate(objects) if obj is ego)
    seen = {}
    for k, obj in enumerate(objects):
        state = np.asarray(obj.state, dtype=float).reshape(-1)
        if obj.static or obj.stop_flag:
            seen[obj.id] = (state[:2].copy(), float(state[2]) if len(state) > 2 else 0.0, np.zeros(2))
            continue
        hist = _history(obj)
        start = len(hist) - (2 if k < here else 1)  # the caller and those after it have not stepped yet
        s = np.asarray(hist[start], dtype=float).reshape(-1)
        if start >= 1:
            vel = (s[:2] - np.asarray(hist[start - 1], dtype=float).reshape(-1)[:2]) / dt
        else:  # no step yet: its velocity as IR-SIM holds it (zero unless the world gives one)
            vel = np.asarray(obj.velocity_xy, dtype=float).reshape(-1) if k >= here else np.zeros(2)
        seen[obj.id] = (s[:2].copy(), float(s[2]) if len(s) > 2 else 0.0, vel)
    old = snap["obstacles"] if snap is not None and snap["env"]() is env else {}
    snap = {"env": weakref.ref(env), "count": count, "seen": seen, "obstacles": old}
    _SNAPSHOTS[key] = snap
    return snap


def _obstacles(obj, cache: dict) -> list:
    """A static object as cca_opt obstacles: a disc, the convex hull of a polygon, thin rectangles along a polyline."""
    if obj.id in cache:
        return cache[obj.id]
    out: list = []
    if obj.shape == "circle":
        c = np.asarray(obj.centroid, dtype=float).reshape(-1)
        out = [Obstacle.disc(c[:2], float(obj.radius))]
    elif obj.shape == "linestring":
        v = np.asarray(obj.vertices, dtype=float).T
        for a, b in zip(v[:-1], v[1:]):
            d = b - a
            n = np.array([-d[1], d[0]]) / max(math.hypot(*d), 1e-12) * SEGMENT_WIDTH / 2
            if math.hypot(*d) > 0:
                out.append(Obstacle.polygon([a - n, b - n, b + n, a + n]))
    elif obj.vertices is not None:
        from scipy.spatial import ConvexHull

        v = np.asarray(obj.vertices, dtype=float).T
        out = [Obstacle.polygon(v[ConvexHull(v).vertices])]
    cache[obj.id] = out
    return out


class CCABehaviour:
    """The ``cca`` behaviour of one IR-SIM robot: its own :class:`~cca_opt.Controller`, fed what it observes.

    IR-SIM builds one per robot from the robot's ``behavior`` dict and calls it every step with the
    robot and the other objects; it returns the robot's command (``[[v], [omega]]`` for ``diff``, the
    body-frame ``[[vx], [vy]]`` for ``omni``). The Controller is built at the first call, so that a bad
    option raises from ``env.step()`` (``ProblemError``) instead of IR-SIM's log.

    Parameters
    ----------
    object_info : irsim ObjectInfo
        The robot's information (unused: its limits are read from the robot at the first call).
    **behaviour
        The YAML ``behavior`` dict: ``name`` (``cca``) and options of :class:`~cca_opt.Controller`
        (``look_ahead``, ``w_v``, ``w_e``, ``pref_speed``, ``arrival``, ``estimator``, ``risk``, ``sigma``,
        and the decision's ``horizon``, ``margin``, ``max_neighbours``, ``reaction_radius``, ...); the
        keys of :data:`IRSIM_KEYS` are ignored.
    """

    def __init__(self, object_info=None, **behaviour):
        self.options = {k: v for k, v in behaviour.items() if k not in IRSIM_KEYS}
        self.controller: Controller | None = None
        self.last = None  # the last Command, for a user who wants to look

    def _make(self, robot) -> Controller:
        lim = _limits(robot)
        opts = {"integration": "euler", "obstacle_horizon": OBSTACLE_HORIZON, **self.options}
        return Controller(radius=float(robot.radius), dt=float(robot.world_param.step_time), **lim, **opts)

    def __call__(self, ego_object=None, external_objects=(), **kwargs) -> np.ndarray:
        """The robot's command for this step."""
        robot = ego_object
        if robot.goal is None:
            return np.zeros((2, 1))
        if self.controller is None:
            self.controller = self._make(robot)
        snap = _snapshot(robot)
        seen = snap["seen"]
        p, heading, vel = seen[robot.id]
        own = {"position": p, "velocity": vel, "goal": np.asarray(robot.goal, dtype=float).reshape(-1)[:2]}
        if robot.kinematics == "diff":
            own["heading"] = heading
        neighbours, obstacles = [], []
        for obj in external_objects:
            if obj.id == robot.id or obj.id not in seen or obj.unobstructed:
                continue
            if obj.static:
                obstacles.extend(_obstacles(obj, snap["obstacles"]))
                continue
            q, h, v = seen[obj.id]
            nb = {"position": q, "velocity": v, "radius": float(obj.radius), "id": obj.name}
            if _is_peer(obj):
                nb.update(_limits(obj), cooperative=True)
                if "look_ahead" in obj.beh_config:
                    nb["look_ahead"] = obj.beh_config["look_ahead"]
                if obj.kinematics == "diff":
                    nb["heading"] = h
            else:
                nb.update(kinematics="holonomic", cooperative=False, v_max=max(math.hypot(*v), 1e-9))
            neighbours.append(nb)
        cmd = self.controller.step(own, neighbours, obstacles)
        self.last = cmd
        if cmd.wheels is not None:
            return np.array([[cmd.wheels[0]], [cmd.wheels[1]]])
        c, s = math.cos(heading), math.sin(heading)
        vx, vy = cmd.velocity
        return np.array([[c * vx + s * vy], [-s * vx + c * vy]])


def swap_world(n: int, behaviour="cca", kinds=("diff", "omni"), radius: float = 0.2, circle: float = 4.0,
               step_time: float = 0.1) -> dict:  # fmt: skip
    """An IR-SIM world (its YAML as a dict): ``n`` robots on a circle, each bound for the opposite point.

    Robot ``k`` has kinematics ``kinds[k % len(kinds)]`` (``diff``: 1 m/s and 2 rad/s either way;
    ``omni``: 1 m/s along each axis) and the behaviour ``behaviour`` (a name, or names taken in
    turn), headed for the centre; IR-SIM judges arrival within 0.1 m and flags every contact
    (``collision_mode: unobstructed``: robots that touch go on). ``yaml.safe_dump`` it to a file for
    ``irsim.make``.
    """
    names = [behaviour] if isinstance(behaviour, str) else list(behaviour)
    robots = []
    for k in range(n):
        th = 2 * math.pi * k / n
        diff = kinds[k % len(kinds)] == "diff"
        x, y = circle * math.cos(th), circle * math.sin(th)
        robots.append({"kinematics": {"name": "diff" if diff else "omni"},
                       "shape": {"name": "circle", "radius": radius},
                       "state": [x, y, th + math.pi], "goal": [-x, -y, 0.0],
                       "vel_max": [1.0, 2.0] if diff else [1.0, 1.0], "vel_min": [-1.0, -2.0] if diff else [-1.0, -1.0],
                       "behavior": {"name": names[k % len(names)], "vxmax": 1.0, "vymax": 1.0},
                       "goal_threshold": 0.1, "arrive_mode": "position"})  # fmt: skip
    half = circle + 1.0
    return {"world": {"height": 2 * half, "width": 2 * half, "offset": [-half, -half], "step_time": step_time,
                      "collision_mode": "unobstructed"}, "robot": robots}  # fmt: skip


def run_world(path, steps: int = 300) -> dict:
    """Run an IR-SIM world headless until every robot has arrived or ``steps``; what IR-SIM reports.

    Returns ``arrived`` (each robot's arrival time [s], inf: never), ``collided`` (the names of the
    robots IR-SIM ever flagged in collision), ``kinematics`` (of the robots) and ``least_gap`` (the
    least distance between two robots' circles over the run, from their states [m]).
    """
    import irsim

    env = irsim.make(str(path), display=False, log_level="ERROR")
    robots = env.robot_list
    dt = env.step_time
    arrived, collided, least = np.full(len(robots), np.inf), set(), math.inf
    radii = np.array([float(r.radius) for r in robots])
    for k in range(steps):
        env.step()
        for i, r in enumerate(robots):
            if r.arrive and np.isinf(arrived[i]):
                arrived[i] = (k + 1) * dt
            if r.collision:
                collided.add(r.name)
        p = np.array([np.asarray(r.state, dtype=float)[:2, 0] for r in robots])
        gap = np.hypot(*(p[:, None] - p[None]).transpose(2, 0, 1)) - radii[:, None] - radii[None]
        np.fill_diagonal(gap, np.inf)
        least = min(least, float(gap.min()))
        if np.isfinite(arrived).all():
            break
    out = {"arrived": arrived, "collided": collided, "kinematics": [r.kinematics for r in robots], "least_gap": least}
    env.end(0)
    return out


def register() -> None:
    """Register ``cca`` for IR-SIM's ``diff`` and ``omni`` robots (done on import; again, or after a reload, a no-op).

    IR-SIM's registry refuses a name taken by another behaviour (``ValueError``).
    """
    for kin in KINEMATICS:
        there = behaviors_class_map.get((kin, NAME))
        if there is not None and getattr(there, "__module__", None) == __name__:
            del behaviors_class_map[(kin, NAME)]  # this module's, from before a reload
        if behaviors_class_map.get((kin, NAME)) is None:
            register_behavior_class(kin, NAME)(CCABehaviour)


register()

__all__ = ["KINEMATICS", "NAME", "OBSTACLE_HORIZON", "CCABehaviour", "register", "run_world", "swap_world"]
