"""Fleet scenarios: the standard multi-robot benchmarks, and the paper's pairs as fleets of two.

Units and parameters are those of RVO2's examples unless a scenario says otherwise:
radius 1.5 m, maximum speed 2 m/s, preferred speed 1 m/s toward the goal (shorter
within 1 m), ``dt`` 0.25 s, neighbour distance 15 m, at most 10 neighbours, time horizon
10 s. ``cca-opt crowd --list`` lists them; :func:`get_fleet_scenario` builds one from
its name (with ``n`` and ``seed``), a dict of fields, or a JSON file.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import _validate
from .._jsonio import read_object
from ..baselines.orca import RVO2
from ..exceptions import ProblemError
from ..fleet.neighbours import close_pairs
from ..fleet.obstacles import Obstacle, check_obstacles
from ..fleet.robots import Fleet
from ..pair.geometry import unit
from .scenario import PAPER_SCENARIOS


@dataclass(frozen=True, eq=False)
class FleetScenario:
    """A fleet's start and what its run is judged by.

    Attributes
    ----------
    fleet : Fleet
        The robots at the start (goals or desired directions, radii, speeds).
    obstacles : tuple of Obstacle
    dt : float
        Sampling period [s].
    duration : float or None
        Simulated time [s]; None: until every robot has arrived, or the timeout
        (``timeout_factor`` times the ideal makespan).
    goal_tolerance : float
        A robot has arrived within this distance of its goal [m].
    neighbour_dist, max_neighbours, horizon : float, int, float
        The decision's reaction radius, neighbour count and time horizon (and ORCA's).
    noise : float
        The default noise coefficient of the runs (the paper's pairs: 0.05).
    roadmap : bool
        Goal robots head for the next point of their shortest path round the obstacles
        (:class:`cca_opt.fleet.roadmap.Roadmap`) instead of straight at their goal.
    name : str
    """

    fleet: Fleet
    obstacles: tuple = ()
    dt: float = RVO2["dt"]
    duration: float | None = None
    goal_tolerance: float = RVO2["radius"]
    neighbour_dist: float = RVO2["neighbour_dist"]
    max_neighbours: int = RVO2["max_neighbours"]
    horizon: float = RVO2["horizon"]
    timeout_factor: float = 4.0
    noise: float = 0.0
    roadmap: bool = False
    name: str = "custom"
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        if not isinstance(self.fleet, Fleet):
            raise ProblemError(f"fleet must be a cca_opt.Fleet, got {type(self.fleet).__name__}")
        setv = object.__setattr__
        setv(self, "obstacles", check_obstacles(self.obstacles))
        setv(self, "dt", _validate.real("dt", self.dt, low=0.0))
        if self.duration is not None:
            setv(self, "duration", _validate.real("duration", self.duration, low=0.0))
        for name in ("goal_tolerance", "neighbour_dist", "timeout_factor"):
            setv(self, name, _validate.real(name, getattr(self, name), low=0.0))
        setv(self, "max_neighbours", _validate.integer("max_neighbours", self.max_neighbours, low=0))
        if not (self.horizon == math.inf):
            setv(self, "horizon", _validate.real("horizon", self.horizon, low=0.0))
        setv(self, "noise", _validate.real("noise", self.noise, low=0.0, strict=False))

    def check_starts(self) -> FleetScenario:
        """Itself, or :class:`ProblemError` naming two robots (or a robot and an obstacle) whose discs overlap.

        The safety guarantee holds from a start where none touches, and a contact counted from step 0
        would be the scenario's, not the method's. ``simulate_fleet`` checks every scenario it runs.
        """
        p, r = self.fleet.positions, self.fleet.radius
        pairs = close_pairs(p, 2.0 * float(r.max()))  # a k-d tree: memory linear in N
        if len(pairs):
            gap = np.linalg.norm(p[pairs[:, 0]] - p[pairs[:, 1]], axis=1) - r[pairs[:, 0]] - r[pairs[:, 1]]
            if gap.min() < 0:
                i, j = pairs[int(np.argmin(gap))]
                raise ProblemError(f"robots {i} and {j} start overlapping (their discs {-gap.min():.3g} m into "
                                   f"each other); starts must be at least the sum of the radii apart")  # fmt: skip
        for k, obs in enumerate(self.obstacles):
            into = r - obs.path_distance(p, p)
            if into.max() > 0:
                raise ProblemError(f"robot {int(np.argmax(into))} starts overlapping obstacle {k} "
                                   f"({into.max():.3g} m into it)")  # fmt: skip
        return self

    @property
    def ideal_times(self) -> np.ndarray:
        """Each goal robot's straight-line time at its preferred speed [s] (NaN for a direction robot)."""
        f = self.fleet
        out = np.full(len(f), np.nan)
        g = f.has_goal
        if g.any():
            out[g] = np.hypot(*(f.goals[g] - f.positions[g]).T) / f.pref_speed[g]
        return out

    @property
    def steps(self) -> int:
        """The number of steps: ``duration / dt``, or the timeout's."""
        if self.duration is not None:
            return max(1, int(round(self.duration / self.dt)))
        ideal = np.nanmax(self.ideal_times) if self.fleet.has_goal.any() else 20.0
        return _timeout_steps(float(ideal), self.dt, self.timeout_factor)

    def to_dict(self) -> dict:
        """Plain-Python view (the form :func:`get_fleet_scenario` reads back)."""
        return {
            "fleet": self.fleet.to_dict(),
            "obstacles": [o.to_dict() for o in self.obstacles],
            "dt": self.dt, "duration": self.duration, "goal_tolerance": self.goal_tolerance,
            "neighbour_dist": self.neighbour_dist, "max_neighbours": self.max_neighbours,
            "horizon": self.horizon if math.isfinite(self.horizon) else "inf", "timeout_factor": self.timeout_factor,
            "noise": self.noise, "roadmap": self.roadmap, "name": self.name,
        }  # fmt: skip


def _timeout_steps(ideal: float, dt: float, timeout_factor: float) -> int:
    """The steps of a run that ends at its timeout: ``timeout_factor`` times the ideal makespan (at least ``dt``)."""
    return max(1, int(math.ceil(timeout_factor * max(ideal, dt) / dt)))


def _goal_fleet(starts, goals, radius=RVO2["radius"], v_max=RVO2["v_max"], pref_speed=RVO2["pref_speed"],
                arrival=1.0) -> Fleet:  # fmt: skip
    starts = np.asarray(starts, dtype=float)
    return Fleet(starts, np.zeros_like(starts), goals=np.asarray(goals, dtype=float), radius=radius, v_max=v_max,
                 pref_speed=pref_speed, arrival=arrival)  # fmt: skip


#: The least gap [m] between two robots' discs at the start of a jittered scenario.
START_GAP = 0.1


def _jittered(exact: np.ndarray, jitter: float, seed: int, apart: float) -> np.ndarray:
    """``exact`` plus a seeded Gaussian of standard deviation ``jitter``, redrawn until the starts keep ``apart``.

    Robot by robot: the later of each pair too close draws again, until every two starts are at least
    ``apart`` from each other.
    """
    rng = np.random.default_rng(seed)
    starts = exact + rng.normal(0.0, jitter, exact.shape)
    for _ in range(1000):
        pairs = close_pairs(starts, apart)
        if not len(pairs):
            return starts
        close = np.zeros(len(starts), dtype=bool)
        close[pairs.max(axis=1)] = True
        starts[close] = exact[close] + rng.normal(0.0, jitter, (int(close.sum()), 2))
    raise ProblemError(f"no jittered start {apart} m apart found for jitter {jitter} m; lower the jitter")


def _circle_radius(n: int) -> float:
    return max(10.0, 0.8 * n)


#: The spacing of the crossing's and the doorway's square blocks [m].
BLOCK_SPACING = 4.0


def _block_side(per: int) -> int:
    """The side of the square block of ``per`` robots (the crossing's groups, the doorway's)."""
    return int(math.ceil(math.sqrt(per)))


def _crossing_dist(side: int) -> float:
    """How far each crossing group starts from the centre (it ends as far beyond) [m]."""
    return 20.0 + side * BLOCK_SPACING


def _doorway_x0(side: int) -> float:
    """How far each doorway group starts from the wall (it ends as far beyond) [m]."""
    return 15.0 + side * BLOCK_SPACING


def _swap_side(n: int) -> float:
    """The side of random_swap's square [m]."""
    return max(20.0, 3.0 * RVO2["radius"] * math.sqrt(n) * 2)


def circle(n: int = 250, seed: int = 0, jitter: float = 0.0) -> FleetScenario:
    """N robots evenly spaced on a circle of radius ``max(10, 0.8 N)`` m, each heading for its antipode.

    ``jitter``: starts perturbed by a seeded Gaussian of this standard deviation [m] (0: symmetric); a robot whose
    draw would put it within :data:`START_GAP` of another's disc draws again, so no crowd starts touching.
    """
    radius = _circle_radius(n)
    ang = 2 * np.pi * np.arange(n) / n
    exact = radius * unit(ang)
    starts = _jittered(exact, jitter, seed, 2 * RVO2["radius"] + START_GAP) if jitter else exact
    name = f"circle_{n}" + (f"_jittered_{seed}" if jitter else "")
    return FleetScenario(_goal_fleet(starts, -exact), name=name, meta={"circle_radius": radius, "jitter": jitter})


def _groups_of(name: str, n: int, groups: int) -> int:
    """``n`` robots in ``groups`` equal groups, or :class:`ProblemError` naming the sizes allowed."""
    if n < groups or n % groups:
        raise ProblemError(f"the {name} scenario has {groups} equal groups: n must be a multiple of {groups} "
                           f"(at least {groups}), got {n}")  # fmt: skip
    return n // groups


def crossing(n: int = 32, seed: int = 0, groups: int = 2) -> FleetScenario:
    """Two or four groups in square blocks crossing at right angles through the centre."""
    if groups not in (2, 4):
        raise ProblemError(f"groups must be 2 or 4, got {groups!r}")
    per = _groups_of("crossing" if groups == 2 else "crossing4", n, groups)
    side = _block_side(per)
    block = np.array([(i, j) for i in range(side) for j in range(side)][:per], dtype=float) * BLOCK_SPACING
    block -= block.mean(axis=0)
    starts, goals = [], []
    dist = _crossing_dist(side)
    for g in range(groups):
        th = 2 * np.pi * g / 4  # 0, 90, 180, 270 degrees
        e = unit(th)
        perp = np.array([-e[1], e[0]])
        for off in block:
            p = -dist * e + off[0] * e + off[1] * perp
            starts.append(p)
            goals.append(p + 2 * dist * e)
    return FleetScenario(_goal_fleet(starts, goals), name=f"crossing_{groups}x{per}")


def random_swap(n: int = 16, seed: int = 0) -> FleetScenario:
    """CrowdNav-style random starts and goals in a square, at least 2 radii + 1 m apart."""
    rng = np.random.default_rng(seed)
    r = RVO2["radius"]
    side = _swap_side(n)

    def sample():
        pts = []
        while len(pts) < n:
            p = rng.uniform(-side / 2, side / 2, 2)
            if all(np.hypot(*(p - q)) > 2 * r + 1.0 for q in pts):
                pts.append(p)
        return np.array(pts)

    return FleetScenario(_goal_fleet(sample(), sample()), name=f"random_swap_{n}_{seed}")


def doorway(n: int = 16, seed: int = 0, gap: float = 6.0) -> FleetScenario:
    """Two groups pass each other through a gap between two polygon walls."""
    per = _groups_of("doorway", n, 2)
    side = _block_side(per)
    block = np.array([(i, j) for i in range(side) for j in range(side)][:per], dtype=float) * BLOCK_SPACING
    block -= block.mean(axis=0)
    x0 = _doorway_x0(side)
    starts = np.concatenate([block + [-x0, 0.0], block + [x0, 0.0]])
    goals = np.concatenate([block + [x0, 0.0], block + [-x0, 0.0]])
    walls = (
        Obstacle.polygon([[-1.0, gap / 2], [1.0, gap / 2], [1.0, 40.0], [-1.0, 40.0]]),
        Obstacle.polygon([[-1.0, -40.0], [1.0, -40.0], [1.0, -gap / 2], [-1.0, -gap / 2]]),
    )
    return FleetScenario(_goal_fleet(starts, goals), walls, roadmap=True, name=f"doorway_{2 * per}", meta={"gap": gap})


def blocks(n: int = 100, seed: int = 0) -> FleetScenario:
    """RVO2's Blocks example: four groups of 25 in the corners, four square obstacles, group goals opposite.

    ``n`` below 100 keeps the first ``n / 4`` robots of each group (a multiple of 4).
    """
    _groups_of("blocks", n, 4)
    if n > 100:
        raise ProblemError(f"the blocks scenario has at most 100 robots (RVO2's), got {n}")
    starts, goals = [], []
    for i in range(5):
        for j in range(5):
            for sx, sy in ((1, 1), (-1, 1), (1, -1), (-1, -1)):
                starts.append((sx * (55.0 + 10 * i), sy * (55.0 + 10 * j)))
                goals.append((-sx * 75.0, -sy * 75.0))
    k = min(n, 100)
    obstacles = tuple(
        Obstacle.polygon([[sx * 10.0, sy * 10.0], [sx * 40.0, sy * 10.0], [sx * 40.0, sy * 40.0],
                          [sx * 10.0, sy * 40.0]])  # fmt: skip
        for sx, sy in ((1, 1), (-1, 1), (1, -1), (-1, -1))
    )
    fleet = _goal_fleet(starts[:k], goals[:k], radius=2.0, v_max=2.0)
    return FleetScenario(fleet, obstacles, goal_tolerance=20.0, horizon=5.0, roadmap=True, name=f"blocks_{k}",
                         meta={"perturbation": 1e-4})  # fmt: skip


#: Robotarium units: GRITSbots of radius 0.085 m (safety distance 0.17 m), 0.2 m/s, dt 0.033 s; the preferred
#: speed falls within 0.06 m of the goal (RVO2's 1 m scaled by the radii, 1.5 m to 0.085 m).
ROBOTARIUM = {"radius": 0.085, "v_max": 0.2, "pref_speed": 0.2, "dt": 0.033, "circle": 0.9, "arrival": 0.06,
              "look_ahead": 0.05, "omega_max": 3.6}  # the unicycle's: rps' projection distance and turn-rate limit


def robotarium(n: int = 8, seed: int = 0) -> FleetScenario:
    """A swap on a circle of radius 0.9 m in Robotarium units, N up to 24, for the barrier certificates."""
    if not 2 <= n <= 24:
        raise ProblemError(f"the robotarium scenario takes n in 2..24, got {n}")
    ang = 2 * np.pi * np.arange(n) / n
    starts = ROBOTARIUM["circle"] * unit(ang)
    fleet = _goal_fleet(starts, -starts, radius=ROBOTARIUM["radius"], v_max=ROBOTARIUM["v_max"],
                        pref_speed=ROBOTARIUM["pref_speed"], arrival=ROBOTARIUM["arrival"])  # fmt: skip
    return FleetScenario(fleet, dt=ROBOTARIUM["dt"], goal_tolerance=ROBOTARIUM["radius"], neighbour_dist=1.0,
                         horizon=2.0, name=f"robotarium_{n}",
                         meta={k: ROBOTARIUM[k] for k in ("look_ahead", "omega_max")})  # fmt: skip


def _pair(name: str, n: int) -> FleetScenario:
    if n != 2:
        raise ProblemError(f"the paper's {name} scenario is a pair: n must be 2 (or left out), got {n}")
    return paper(name)


def paper(name: str) -> FleetScenario:
    """One of the paper's pairs (``orthogonal``, ``face_to_face``, ``aslant``) as a fleet of two."""
    from .scenario import get_scenario

    return pair_scenario(get_scenario(name))


def pair_scenario(sc) -> FleetScenario:
    """A pair's :class:`cca_opt.sim.Scenario` as a fleet of two: its robots, period, duration and reaction radius."""
    fleet = Fleet(sc.positions, sc.velocities, directions=sc.directions, radius=sc.radius, v_max=sc.v_max,
                  w_v=sc.w_v, w_e=sc.w_e)  # fmt: skip
    return FleetScenario(fleet, dt=sc.dt, duration=sc.duration, neighbour_dist=sc.reaction_radius, max_neighbours=1,
                         horizon=math.inf, noise=0.05, name=sc.name)  # fmt: skip


#: The fleet scenarios: name -> (builder, what it is).
SCENARIOS = {
    "circle": (lambda n=250, seed=0: circle(n, seed), "N on a circle of radius max(10, 0.8 N) m, each to its antipode"),
    "circle_jittered": (lambda n=250, seed=0: circle(n, seed, jitter=0.5), "the circle, starts jittered by 0.5 m"),
    "crossing": (lambda n=32, seed=0: crossing(n, seed, 2), "two groups crossing at right angles"),
    "crossing4": (lambda n=32, seed=0: crossing(n, seed, 4), "four groups crossing at right angles"),
    "random_swap": (lambda n=16, seed=0: random_swap(n, seed), "random starts and goals in a square (CrowdNav)"),
    "doorway": (lambda n=16, seed=0: doorway(n, seed), "two groups pass through a gap between two walls"),
    "blocks": (lambda n=100, seed=0: blocks(n, seed), "RVO2's Blocks: 100 robots, 4 square obstacles (reference)"),
    "robotarium": (lambda n=8, seed=0: robotarium(n, seed), "a swap on a 0.9 m circle in Robotarium units, N <= 24"),
    **{k: ((lambda name=k, n=2, seed=0: _pair(name, n)), f"the paper's {k} pair as a fleet of two")
       for k in PAPER_SCENARIOS},
}  # fmt: skip


def _from_dict(data: dict) -> FleetScenario:
    allowed = {"fleet", "obstacles", "dt", "duration", "goal_tolerance", "neighbour_dist", "max_neighbours", "horizon",
               "timeout_factor", "noise", "roadmap", "name"}  # fmt: skip
    unknown = sorted(set(data) - allowed)
    if unknown:
        raise ProblemError(f"unknown fleet scenario field(s) {', '.join(unknown)}; "
                           f"allowed: {', '.join(sorted(allowed))}")  # fmt: skip
    if not isinstance(data.get("fleet"), dict):
        raise ProblemError("a fleet scenario needs 'fleet': a dict of Fleet fields (positions, velocities, goals, ...)")
    fleet_fields = {k: (np.array(v, dtype=float) if k in ("positions", "velocities", "goals", "directions")
                        and v is not None else v) for k, v in data["fleet"].items()}  # fmt: skip
    try:
        fleet = Fleet(**fleet_fields)
    except TypeError as exc:
        raise ProblemError(f"fleet: {exc}") from None
    rest = {k: v for k, v in data.items() if k not in ("fleet", "obstacles")}
    if rest.get("horizon") == "inf":
        rest["horizon"] = math.inf
    return FleetScenario(fleet, tuple(Obstacle.from_dict(o) for o in data.get("obstacles", [])), **rest)


#: The named scenarios whose size has no bound: name -> (the ideal makespan [s] from n alone, whether it has
#: obstacles). The largest straight-line distance over RVO2's preferred speed, as ``FleetScenario.ideal_times``: exact
#: for the circle, the crossings and the doorway; random_swap's square's diagonal, and the jittered circle's diameter
#: plus ten jitters, bound theirs.
_IDEAL = {
    "circle": (lambda n: 2 * _circle_radius(n), False),
    "circle_jittered": (lambda n: 2 * _circle_radius(n) + 10 * 0.5, False),
    "crossing": (lambda n: 2 * _crossing_dist(_block_side(_groups_of("crossing", n, 2))), False),
    "crossing4": (lambda n: 2 * _crossing_dist(_block_side(_groups_of("crossing4", n, 4))), False),
    "random_swap": (lambda n: math.sqrt(2) * _swap_side(n), False),
    "doorway": (lambda n: 2 * _doorway_x0(_block_side(_groups_of("doorway", n, 2))), True),
}


def planned_size(scenario, n: int | None = None, dt: float | None = None) -> tuple[int, int, bool] | None:
    """``(robots, steps, obstacles)`` of a named scenario of unbounded size, from ``n`` alone; else None.

    No array is built: a run's memory and time can be judged before its scenario exists (``cca-opt crowd
    --n 100000000`` is refused at once). ``steps`` runs to the timeout (``FleetScenario.steps``), with the
    control period ``dt`` or the scenario's; the other scenarios are bounded in size (or a file's) and cheap to build.
    """
    if not isinstance(scenario, str) or scenario not in _IDEAL:
        return None
    if n is None:
        import inspect

        n = inspect.signature(SCENARIOS[scenario][0]).parameters["n"].default
    n = _validate.integer("n", n, low=1)
    ideal, obstacles = _IDEAL[scenario]
    period = RVO2["dt"] if dt is None else _validate.real("dt", dt, low=0.0)
    span = ideal(n) / RVO2["pref_speed"] * (1 + 1e-9)  # the built one's rounding (cos, sin, hypot) may add an ulp
    return n, _timeout_steps(span, period, FleetScenario.timeout_factor), obstacles


def get_fleet_scenario(scenario, n: int | None = None, seed: int = 0) -> FleetScenario:
    """A :class:`FleetScenario` from itself, a name of :data:`SCENARIOS`, a dict of fields or a ``.json`` file.

    ``n`` sizes a named scenario; the others have their own robots, and ``n`` with one of them raises.
    """
    if n is not None and isinstance(scenario, str) and scenario not in SCENARIOS and not scenario.endswith(".json"):
        raise ProblemError(f"unknown fleet scenario {scenario!r}; scenarios: {', '.join(SCENARIOS)} (or a .json file)")
    if n is not None and not (isinstance(scenario, str) and scenario in SCENARIOS):
        raise ProblemError(f"n is the number of robots of a named scenario ({', '.join(SCENARIOS)}); a FleetScenario, "
                           "a dict or a .json file has its own: leave n out")  # fmt: skip
    if isinstance(scenario, FleetScenario):
        return scenario
    if isinstance(scenario, dict):
        return _from_dict(scenario)
    if isinstance(scenario, (str, Path)) and str(scenario).endswith(".json"):
        return _from_dict(read_object(scenario, "scenario file"))
    if isinstance(scenario, str) and scenario in SCENARIOS:
        kwargs = {"seed": _validate.integer("seed", seed, low=0)}
        if n is not None:
            kwargs["n"] = _validate.integer("n", n, low=1)
        return SCENARIOS[scenario][0](**kwargs)
    raise ProblemError(f"unknown fleet scenario {scenario!r}; scenarios: {', '.join(SCENARIOS)}, "
                       "a dict or a .json file")  # fmt: skip
