"""The fleet simulator: every robot decides alone from its own perception; all move at once.

``simulate_fleet(scenario, method, backend, seed, noise, **options)`` generalises
:func:`cca_opt.sim.simulate` to N robots (``formulations/model.md`` §6-§7):

- each robot perceives the others' positions with isotropic Gaussian noise from its own
  random stream: the paper's ``sigma = noise * l^2`` per observed robot (``l`` the true
  distance), or a fixed ``sigma``; their velocities and objectives are known;
- it takes the robots it perceives within the neighbour distance (at most
  ``max_neighbours``, nearest first) and decides: ``fcca`` the decentralised CCA
  (:func:`cca_opt.decide_many`, backend ``dual``), ``vo`` plain velocity obstacles (every
  other robot taken as non-cooperative), ``orca`` ORCA through ``pyrvo``, ``barrier`` the
  centralised barrier-certificate QP (``barrier.py``);
- every robot executes its velocity (a baseline's clipped to its speed disk), and all move at once,
  ``p += V dt``; a robot within the goal tolerance has arrived (its preferred velocity,
  shorter within 1 m of the goal, is then nearly zero, and it keeps deciding);
- contacts are found in continuous time within each step, for every pair (a k-d tree
  restricts the pairs that can meet) and every robot-obstacle pair.

One loop (:func:`run`) runs every closed loop: the fleet's methods here, and the paper's pair
methods through :func:`cca_opt.sim.simulate`, its pair's view. Records and metrics:
:mod:`cca_opt.sim.records`.
Tests: ``tests/test_simulate_fleet.py``.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from .. import _validate
from ..exceptions import BackendNotFound, ProblemError, SolverError
from ..fleet.constraints import CLOCKS
from ..fleet.decision import check_decide_options, decide_many
from ..fleet.estimation import (
    DEFAULT_RISK,
    Tracker,
    check_estimator,
    check_risk,
    check_tracker_options,
    noise_std,
    touch_distance,
)
from ..fleet.neighbours import perceived_neighbours
from ..fleet.robots import Fleet
from ..pair.geometry import norm, project_disk, unit
from .fleet_scenarios import FleetScenario, get_fleet_scenario, planned_size
from .records import (
    FLEET_METRIC_KEYS,
    FleetSimResult,
    FleetTrajectory,
    fleet_metrics,
    paper_metrics,
)

#: The methods of the fleet simulator and the backend each runs on.
FLEET_METHODS = {"fcca": ("dual",), "vo": ("dual",), "orca": ("pyrvo",), "barrier": ("clarabel",)}
#: Unsynchronised clocks: the period is cut into this many ticks, and each robot decides at one of them.
PHASE_TICKS = 4


def _views(rngs, pos, noise, sigma, robots=None, own=None):
    """Each robot's perceived positions of every robot (N, N, 2) from ``pos``; its own row exact (``own``).

    ``robots``: only these observe (default all; the others' rows are ``pos``); ``own``: where each robot is
    now (default ``pos``: observations without delay).
    """
    n = len(pos)
    out = np.broadcast_to(pos, (n, n, 2)).copy()
    if own is not None:
        out[np.arange(n), np.arange(n)] = own
    if noise == 0 and sigma == 0:
        return out
    for i in (range(n) if robots is None else robots):
        others = np.delete(np.arange(n), i)
        dist = norm(pos[others] - (pos[i] if own is None else own[i]))
        s = noise_std(dist, noise, sigma)
        out[i, others] = pos[others] + s[..., None] * rngs[i].standard_normal((n - 1, 2)) if n > 1 else pos[others]
    return out


def _check(method, backend, seed, noise, sigma, kappa, options, scenario):
    if not isinstance(method, str) or method not in FLEET_METHODS:
        raise BackendNotFound(f"unknown fleet method {method!r}; methods: {', '.join(FLEET_METHODS)}")
    allowed = FLEET_METHODS[method]
    if backend not in ("auto", *allowed):
        raise BackendNotFound(f"method {method!r} runs on backend {allowed[0]!r} (or 'auto'), got {backend!r}")
    seed = _validate.integer("seed", seed, low=0)
    given = noise is not None
    noise = scenario.noise if noise is None else _validate.real("noise", noise, low=0.0, strict=False)
    sigma = _validate.real("sigma", sigma, low=0.0, strict=False)
    if given and noise and sigma:
        raise ProblemError(f"give noise or sigma, not both: noise={noise:g} (sigma = noise l^2) and sigma={sigma:g} "
                           "(fixed) are two noise models, and sigma would replace the other")  # fmt: skip
    kappa = _validate.real("kappa", kappa, low=0.0, strict=False)
    if method in ("fcca", "vo"):
        reserved = {"reaction_radius", "max_neighbours", "time_step", "latency", "clocks"} & set(options)
        if reserved:
            raise ProblemError(f"{', '.join(sorted(reserved))}: set by the scenario; give simulate_fleet(..., "
                               "neighbour_dist=, max_neighbours=, dt=, latency=, clocks=) (cca-opt crowd "
                               "--neighbour-dist, --max-neighbours, --dt) instead of an option")  # fmt: skip
        # the paper's cone by default (the scenario's horizon is ORCA's): the front piece lets crowds freeze
        # the obstacles' horizon is the scenario's (RVO2's timeHorizonObst): a wall beyond it does not bind the intent
        opts = check_decide_options({"time_step": scenario.dt, "obstacle_horizon": scenario.horizon, **options})
    elif method == "orca":
        from ..baselines.orca import FLEET_KEYS, check_options, load_pyrvo

        opts = {k: v for k, v in check_options(options, FLEET_KEYS).items() if v is not None}

        load_pyrvo()
    else:
        from ..baselines.barrier import check_options

        opts = check_options(options)
    return int(seed), noise, sigma, kappa, opts


def simulate_fleet(scenario, method: str = "fcca", backend: str = "auto", seed: int = 0, noise: float | None = None,
                   sigma: float = 0.0, kappa: float = 0.0, n: int | None = None, scenario_seed: int | None = None,
                   estimator: str = "none", risk: float | None = None, estimator_options: dict | None = None,
                   roadmap: bool | None = None, dt: float | None = None, neighbour_dist: float | None = None,
                   max_neighbours: int | None = None, progress: bool = False, kinematics: str | None = None,
                   look_ahead=None, omega_max=None, latency: int = 0, clocks: str = "synchronous",
                   **options) -> FleetSimResult:  # fmt: skip
    """Run one fleet, every robot deciding alone from its own perception.

    Parameters
    ----------
    scenario : FleetScenario, str or dict
        A scenario, a name of :data:`cca_opt.sim.fleet_scenarios.SCENARIOS` (with ``n``), a
        dict of fields or a ``.json`` file.
    method : {"fcca", "vo", "orca", "barrier"}
    backend : str
        ``auto``, or the method's own (``dual``, ``pyrvo``, ``clarabel``).
    seed : int
        Seed of the robots' perception streams (and of a random scenario, unless ``scenario_seed``).
    noise : float, optional
        The noise coefficient N of ``sigma = N l^2``; default the scenario's (0, or the
        paper's 0.05 for its pairs).
    sigma : float
        A fixed noise standard deviation [m] instead of the paper's model.
    kappa : float
        Each robot inflates the combined radius with each robot it perceives by
        ``kappa`` times that estimate's standard deviation (``fcca``, ``vo``, ``orca``).
    n : int, optional
        The number of robots of a named scenario.
    estimator : {"none", "kalman"}
        Each robot's estimator of its neighbours (:class:`cca_opt.fleet.estimation.Tracker`): the
        latest observation, or a Kalman filter per neighbour tracked within the neighbour
        distance (``fcca``, ``vo``, ``orca``; the barrier QP is centralised and sees the truth).
    risk : float, optional
        ``eps`` in ``[0, 0.5)``: the risk-bounded inflation of each combined radius (ORCA: of its own radius, by
        the largest over its neighbours); for ``fcca`` and ``vo`` each robot's estimate of each
        neighbour is taken to be within the radius that holds the truth with probability
        ``1 - eps/2`` (``formulations/decentralised.md``, the chance constraint). Default
        :data:`DEFAULT_RISK` under noise, 0 without.
    estimator_options : dict, optional
        The tracker's ``process_noise`` and ``velocity_noise``.
    roadmap : bool, optional
        Guide the goal robots round the obstacles (:class:`cca_opt.fleet.roadmap.Roadmap`); default the
        scenario's (on in the doorway and Blocks).
    dt, neighbour_dist, max_neighbours : optional
        The scenario's control period [s] (the decision's ``time_step``), the neighbour distance [m]
        (the decision's ``reaction_radius``) and neighbour count, instead of its own.
    progress : bool
        Show a progress bar (``tqdm``, the ``report`` extra) on stderr.
    kinematics, look_ahead, omega_max : optional
        ``"unicycle"``: differential-drive robots, each starting headed for its goal (or along its
        direction), deciding for the point ``look_ahead`` ahead of it (``formulations/unicycle.md``;
        methods ``fcca`` and ``barrier``); integrated exactly along arcs, contacts judged on them.
    latency : int
        The robots perceive the others' positions as they were this many periods before (their own
        exactly); ``fcca`` and ``vo`` are told (the decision's option ``latency``).
    clocks : {"synchronous", "unsynchronised"}
        ``unsynchronised``: each robot decides at its own phase of the period, one of
        :data:`PHASE_TICKS` ticks drawn from the seed, and holds its velocity for a period; the
        trajectory is recorded at every tick.
    **options
        ``fcca``/``vo``: the decision's options (``horizon``, default the paper's cone,
        ``hysteresis``, ``tie_break``, ...); ``orca``: ``time_horizon``, ``time_horizon_obst``
        (default the scenario's horizon), ``perturbation`` (RVO2's Blocks: 1e-4 on each preferred
        velocity; default the scenario's); ``barrier``: ``form``, ``gamma``, ``safety_distance``.
    """
    estimator, risk = check_estimator(estimator), None if risk is None else check_risk(risk)
    kinds = {"estimating": estimator != "none" or bool(risk) or bool(noise) or bool(sigma),
             "unicycle": kinematics == "unicycle"}  # fmt: skip
    planned = planned_size(scenario, n, dt)
    if planned is not None:  # a named scenario's size, judged before its arrays are built
        check_memory(planned[0], planned[1], f"the {scenario} scenario", obstacles=planned[2], **kinds)
    sc = get_fleet_scenario(scenario, n=n, seed=seed if scenario_seed is None else scenario_seed)
    changes = {k: v for k, v in (("roadmap", roadmap), ("dt", dt), ("neighbour_dist", neighbour_dist),
                                 ("max_neighbours", max_neighbours)) if v is not None}  # fmt: skip
    if changes:
        sc = dataclasses.replace(sc, **changes)  # checked by the scenario
    kinds["unicycle"] = kinds["unicycle"] or (kinematics is None and sc.fleet.kinematics == "unicycle")
    check_memory(len(sc.fleet), sc.steps, sc.name, obstacles=bool(sc.obstacles), **kinds)
    if dt is not None:
        check_dt(sc)
    sc.check_starts()
    if kinematics is not None:
        sc = _with_kinematics(sc, kinematics, look_ahead, omega_max)
    latency = _validate.integer("latency", latency, low=0)
    clocks = _validate.choice("clocks", clocks, CLOCKS)
    if clocks != "synchronous" and sc.fleet.kinematics == "unicycle":
        raise ProblemError("clocks='unsynchronised' runs holonomic robots only (kinematics='holonomic')")
    seed, noise, sigma, kappa, opts = _check(method, backend, seed, noise, sigma, kappa, options, sc)
    if method in ("fcca", "vo"):  # the decision is told how old its observations are, and how its clocks run
        opts = {**opts, "latency": latency * sc.dt, "clocks": clocks}
    if risk is None:  # the chance constraint's default under noise
        risk = DEFAULT_RISK if (noise or sigma) else 0.0
    tracking = check_tracker_options(estimator_options)
    if sc.fleet.kinematics == "unicycle" and method not in ("fcca", "barrier"):
        raise ProblemError(f"unicycles run with method 'fcca' or 'barrier', got {method!r}")
    runner = _runner(method, sc, opts)
    perception = Perception(sc, estimator, noise, sigma, kappa, risk, tracking,
                            bound="disc" if method in ("fcca", "vo") or opts.get("scope") == "decentralised" else
                            "cone", latency=latency, track_all=True)  # fmt: skip
    ticks, phases = 1, None
    if clocks == "unsynchronised":  # each robot's phase from its own stream of the seed
        ticks = PHASE_TICKS
        phases = np.random.default_rng(np.random.SeedSequence([seed, 7919])).integers(0, ticks, len(sc.fleet))
    # a baseline that decides from the truth when nothing hides it (noise, delay) reads its views otherwise
    traj = run(sc, runner, perception, seed, noise or sigma or latency, progress, latency, phases, ticks)
    has_goal, N = sc.fleet.has_goal, len(sc.fleet)
    shown = {k: (v if not isinstance(v, float) or math.isfinite(v) else "inf") for k, v in opts.items()}
    config = {"method": method, "backend": FLEET_METHODS[method][0], "seed": seed, "noise": noise, "sigma": sigma,
              "kappa": kappa, "roadmap": sc.roadmap, "estimator": estimator, "risk": risk,
              "estimator_options": tracking, "latency": latency, "clocks": clocks, "options": shown}  # fmt: skip
    framed = sc if ticks == 1 else dataclasses.replace(sc, dt=sc.dt / ticks)  # the frames' spacing
    paper = paper_metrics(traj, framed) if not has_goal.any() and N == 2 else None
    return FleetSimResult(fleet_metrics(traj, framed), traj, sc, config, paper)


@dataclass(frozen=True)
class StepResult:
    """What a method decided at one step for the deciding robots (what a :class:`Runner` returns).

    Attributes
    ----------
    velocities : ndarray, shape (R, 2)
        Each deciding robot's velocity, within its speed limit (a unicycle's: its point's).
    statuses, sides : sequence of str
        Each one's status and, for a pair, the piece it chose ("" where the method has none).
    wheels : ndarray, shape (R, 2), optional
        A unicycle's own wheel commands ``(v, omega)``; None: the loop turns the point velocities into those that
        end the point's arc there.
    """

    velocities: np.ndarray
    statuses: Sequence[str]
    sides: Sequence[str]
    wheels: np.ndarray | None = None


class Runner(Protocol):
    """A method in the simulator's loop (:func:`run`): ``runner(fleet, views, noisy, extra, robots) -> StepResult``."""

    def __call__(self, fleet: Fleet, views: np.ndarray, noisy, extra, robots=None, observed=None,
                 past=None) -> StepResult:  # fmt: skip
        """The deciding ``robots``' step (None: all), each from its row of ``views`` and its ``extra`` radii.

        ``noisy``: whether anything hides the truth from the robots (noise, delay); ``extra`` (N, N) or None: the
        radius each robot adds for each other robot (:class:`Perception`); ``observed`` (N, 2) or None (the
        fleet's): the robots' velocities as the others observe them (under latency, as they were then), each
        robot's own being ``fleet``'s; ``past`` (N, 2) or None: under latency, each robot's own position in the
        frame its observations come from (the decision's ``past_positions``). The
        loop passes these two by keyword, and only under latency: a runner that takes neither runs without it.
        """


def run(sc: FleetScenario, runner: Runner, perception, seed: int, noisy: float, progress: bool = False,
        latency: int = 0, phases=None, ticks: int = 1) -> FleetTrajectory:  # fmt: skip
    """The simulator's loop: the trajectory of ``sc`` with the method ``runner``.

    At every step each robot perceives the others (from its own random stream), estimates them
    (``perception``) and decides (``runner``); every robot executes its velocity and all move at once.

    ``runner`` (a :class:`Runner`) is the method, its :class:`StepResult` for the deciding ``robots`` (None:
    all), its velocities within the robots' speed limits (a unicycle's: its point's, turned into wheel commands
    that end the point's arc there, unless the runner returns its own wheel commands); ``perception`` a
    :class:`Perception`.
    ``latency``: the robots perceive the others as they were this many periods before (their own
    state exact). ``ticks`` > 1 with ``phases`` (one tick in ``0..ticks-1`` per robot): unsynchronised
    clocks, the period cut into ``ticks`` ticks, each robot deciding at its own tick of every period and
    holding its velocity for a period; the trajectory is then recorded at every tick.
    Both simulators run this loop: :func:`simulate_fleet` with a fleet method's runner, and
    :func:`cca_opt.sim.simulate`, the pair's view, with each robot solving the pair's program.
    """
    f0 = sc.fleet
    N, dt = len(f0), sc.dt
    h = dt / ticks  # the time between two frames
    K = sc.steps * ticks
    phases = np.zeros(N, dtype=int) if phases is None else np.asarray(phases, dtype=int)
    everyone = ticks == 1
    rngs = [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(N)]
    pos = np.zeros((K + 1, N, 2))
    vel = np.zeros((K + 1, N, 2))
    arrived = np.zeros((K + 1, N), dtype=bool)
    status = np.full((K, N), "", dtype="<U8")
    sides = np.full((K, N), "", dtype="<U5")
    dtime = np.full(K, np.nan)
    pos[0], vel[0] = f0.positions, f0.velocities
    goals = f0.goals if f0.goals is not None else np.full((N, 2), np.nan)
    has_goal = f0.has_goal
    arrived[0] = has_goal & (norm(np.nan_to_num(goals - pos[0])) <= sc.goal_tolerance)
    uni = f0.kinematics == "unicycle"
    if uni:
        from ..fleet.unicycle import control_points, integrate, wheel_commands

        heads = np.zeros((K + 1, N))
        heads[0] = f0.headings
        wheels = np.zeros((K, N, 2))
    k_end = K
    guide = _guidance(sc)
    bar = _progress(K, sc.name) if progress else None
    for k in range(K):
        if bar is not None:
            bar.update(1)
        deciding = None if everyone else np.flatnonzero(phases == k % ticks)
        if deciding is not None and not deciding.size:  # nobody decides at this tick: everyone holds
            vel[k + 1], pos[k + 1] = vel[k], pos[k] + vel[k] * h
            arrived[k + 1] = arrived[k] | (has_goal & (norm(np.nan_to_num(goals - pos[k + 1])) <= sc.goal_tolerance))
            continue
        here = control_points(pos[k], heads[k], f0.look_ahead) if uni else pos[k]  # what the robots perceive
        seen_at = max(0, k - latency * ticks)  # the frame the robots' observations come from
        seen = here if seen_at == k else (control_points(pos[seen_at], heads[seen_at], f0.look_ahead) if uni else
                                          pos[seen_at])  # fmt: skip
        fleet = f0.replace(positions=pos[k], velocities=vel[k], waypoints=guide(here) if guide else None,
                           **({"headings": heads[k]} if uni else {}))  # fmt: skip
        views = _views(rngs, seen, perception.noise, perception.sigma, deciding, None if seen_at == k else here)
        start = time.perf_counter()
        views, extra = perception(views, here, vel[seen_at], deciding)
        late = {}  # under latency: the others' velocities as observed, and each robot's own position where it was
        if seen_at < k:  # seen (a unicycle's point moves with its heading: none)
            late["observed"] = vel[seen_at]
            if not uni:
                late["past"] = pos[seen_at]
        res = runner(fleet, views, noisy, extra, deciding, **late)
        who = slice(None) if deciding is None else deciding
        dtime[k] = (time.perf_counter() - start) / (N if deciding is None else len(deciding))
        sides[k, who] = res.sides
        vel[k + 1] = vel[k]
        vel[k + 1, who] = np.where(f0.cooperative[who, None], res.velocities, vel[k, who])
        status[k, who] = res.statuses
        own = res.wheels is not None  # the runner's own wheel commands
        if uni:
            vw, om = res.wheels.T if own else wheel_commands(vel[k + 1], heads[k], f0.look_ahead, dt)
            wheels[k] = np.stack([vw, om], axis=1)
            pos[k + 1], heads[k + 1] = integrate(pos[k], heads[k], vw, om, dt)
            if own:  # the points' velocities are their chords over the step
                vel[k + 1] = (control_points(pos[k + 1], heads[k + 1], f0.look_ahead) - here) / dt
        else:
            pos[k + 1] = pos[k] + vel[k + 1] * h
        arrived[k + 1] = arrived[k] | (has_goal & (norm(np.nan_to_num(goals - pos[k + 1])) <= sc.goal_tolerance))
        if sc.duration is None and has_goal.all() and arrived[k + 1].all():
            k_end = k + 1
            break
    if bar is not None:
        bar.close()
    return FleetTrajectory(np.arange(k_end + 1) * h, pos[: k_end + 1], vel[: k_end + 1], arrived[: k_end + 1],
                           status[:k_end], sides[:k_end], dtime[:k_end], heads[: k_end + 1] if uni else None,
                           wheels[:k_end] if uni else None)  # fmt: skip


def _with_kinematics(sc: FleetScenario, kinematics, look_ahead, omega_max) -> FleetScenario:
    """The scenario with its robots as unicycles (each headed for its goal, or along its direction) or discs."""
    from ..fleet.robots import KINEMATICS

    kinematics = _validate.choice("kinematics", kinematics, KINEMATICS)
    f = sc.fleet
    if kinematics == "holonomic":
        return sc if f.kinematics == "holonomic" else dataclasses.replace(
            sc, fleet=f.replace(kinematics="holonomic", headings=None, look_ahead=None, omega_max=None))
    to_goal = np.nan_to_num(f.goals - f.positions) if f.goals is not None else np.zeros((len(f), 2))
    dirs = np.nan_to_num(f.directions) if f.directions is not None else np.zeros(len(f))
    heads = np.where(f.has_goal, np.arctan2(to_goal[:, 1], to_goal[:, 0]), dirs)
    ahead = sc.meta.get("look_ahead") if look_ahead is None else look_ahead
    omega = sc.meta.get("omega_max") if omega_max is None else omega_max
    return dataclasses.replace(sc, fleet=f.replace(kinematics="unicycle", headings=heads, look_ahead=ahead,
                                                   omega_max=omega))  # fmt: skip


def _guidance(sc: FleetScenario):
    """``positions -> waypoints`` when the scenario guides its goal robots round its obstacles, else None.

    One roadmap per radius of the goal robots.
    """
    f = sc.fleet
    if not sc.roadmap or not sc.obstacles or not f.has_goal.any():
        return None
    from ..fleet.roadmap import Roadmap

    groups = [(np.flatnonzero(f.has_goal & (f.radius == r)), r) for r in np.unique(f.radius[f.has_goal])]
    maps = [(idx, Roadmap(sc.obstacles, float(r), f.goals[idx])) for idx, r in groups]

    def waypoints(positions):
        out = np.full((len(f), 2), np.nan)
        for idx, rm in maps:
            out[idx] = rm.waypoints(positions[idx], f.goals[idx])
        return out

    return waypoints


#: The memory model of a run [bytes]: the process (Python, NumPy, SciPy, the compiled kernels), per robot, per
#: robot and step (the trajectory and its metrics), per robot and step more with obstacles (a unicycle's: its arcs
#: by 16 chords), per unicycle and step, and per pair of robots (every robot's view of every robot at a step, the
#: decision's arrays over them; with an estimator or a risk, the perception's too). Upper bounds of the peaks measured
#: (see :func:`memory_needed`).
MEMORY = {"process": 256 * 2**20, "robot": 128 * 2**10, "robot_step": 128, "obstacle_step": 64,
          "unicycle_obstacle_step": 576, "unicycle_step": 32, "pair": 96, "estimating_pair": 640}  # fmt: skip


def memory_needed(robots: int, steps: int, *, estimating: bool = False, unicycle: bool = False,
                  obstacles: bool = False) -> int:  # fmt: skip
    """The bytes a run of ``robots`` over ``steps`` steps holds at its peak: an upper bound (:data:`MEMORY`).

    ``process + robot N + (robot_step [+ unicycle_step] [+ (unicycle_)obstacle_step]) N K + pair N^2`` (the
    ``estimating_pair`` bytes with an estimator or a risk). The trajectory is allocated for the whole timeout (a run
    that ends earlier touches less of it).

    Measured as the peak resident memory (``VmHWM`` of ``/proc/self/status``) of fresh processes, each importing
    cca_opt and running one ``simulate_fleet`` (Linux x86-64, Python 3.11, NumPy 2), 25 runs: robots out of each
    other's reach with every step run (``fcca``: N = 100 over K = 2000, 4000 and 8000, N = 400 over 2000; ``orca``:
    400 over 6000) give 117 bytes a robot-step, 175 with an obstacle, 142 as unicycles and 705 as unicycles with an
    obstacle (their arcs' chords); the circles over 3 steps (``fcca`` N = 1000 to 4000; ``vo``, ``orca``,
    ``barrier`` up to 4000) at most ``65 N^2 + 70 KiB N`` above the process's 185 MiB, and with the Kalman estimator
    and a risk (40 steps, N = 500 to 2000) about ``570 N^2 + 110 KiB N``. The constants round these up: every run
    measured is below its estimate, by 1.2 to 1.8 times for ``fcca`` (up to 4.5 for ``orca``, the lightest). Not
    counted: ``--save`` to ``.json`` (the trajectory as lists of numbers), ``--plot`` and ``--animate``.
    """
    m = MEMORY
    per_step = m["robot_step"] + (m["unicycle_step"] if unicycle else 0)
    if obstacles:
        per_step += m["unicycle_obstacle_step"] if unicycle else m["obstacle_step"]
    pair = m["estimating_pair"] if estimating else m["pair"]
    return int(m["process"] + m["robot"] * robots + per_step * robots * steps + pair * robots * robots)


def _memory_available() -> tuple[int, int] | None:
    """``(available, total)`` bytes of this machine's memory (``MemAvailable`` of ``/proc/meminfo``), or None."""
    import os

    try:
        total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (AttributeError, ValueError, OSError):  # pragma: no cover - not Linux
        return None
    try:
        with open("/proc/meminfo") as f:
            info = {line.split(":")[0]: int(line.split()[1]) * 1024 for line in f if line.split()[1:2]}
        return min(info.get("MemAvailable", total), total), total
    except (OSError, ValueError):  # pragma: no cover - no /proc
        return int(0.8 * total), total


def check_memory(robots: int, steps: int, name: str = "the scenario", **kinds) -> None:
    """:class:`ProblemError` before any work when a run would need more memory than this machine has available.

    ``kinds``: :func:`memory_needed`'s ``estimating``, ``unicycle`` and ``obstacles``.
    """
    need = memory_needed(robots, steps, **kinds)
    have = _memory_available()
    if have is not None and need > have[0]:
        raise ProblemError(f"{name} with {robots} robots over {steps} steps needs about {_size(need)} of memory; "
                           f"this machine has {_size(have[0])} available of {_size(have[1])} (use fewer robots or "
                           "steps)")  # fmt: skip


#: The least time a robot's decision takes in a step, per method [s]: about half the fastest measured (robots out of
#: each other's reach, after the kernels' compilation; 2-core x86-64 VM: fcca 54 us, vo 48, barrier 54, orca 9.1), so
#: that a machine twice as fast is still not refused wrongly.
ROBOT_STEP_TIME = {"fcca": 25e-6, "vo": 20e-6, "barrier": 25e-6, "orca": 4e-6}
#: The least time a pair of robots takes in a step [s] (every robot's view of every robot, the neighbour search
#: over them; measured: 7 ns with orca, 200 ns with fcca, N = 2000 to 4000).
PAIR_STEP_TIME = 4e-9
#: ``cca-opt crowd`` refuses a run that would take longer than this even at those least times [s].
TIME_LIMIT = 3600.0


def time_needed(method: str, robots: int, steps: int) -> float:
    """A lower bound of the seconds a run of ``steps`` steps takes: ``K (N t_robot + N^2 t_pair)``.

    :data:`ROBOT_STEP_TIME` and :data:`PAIR_STEP_TIME`, about half the least measured: the run takes longer
    (every robot is near others, an estimator runs, the machine is no faster than twice the one measured on).
    """
    return steps * (robots * ROBOT_STEP_TIME.get(method, min(ROBOT_STEP_TIME.values()))
                    + robots * robots * PAIR_STEP_TIME)  # fmt: skip


def check_time(method: str, robots: int, steps: int, name: str = "the scenario", limit: float = TIME_LIMIT) -> None:
    """:class:`ProblemError` when a run would take more than ``limit`` seconds even at :func:`time_needed`'s rate."""
    need = time_needed(method, robots, steps)
    if need > limit:
        raise ProblemError(f"{name} with {robots} robots over {steps} steps would take at least {need / 3600:.3g} h "
                           f"with method {method!r} (at least {ROBOT_STEP_TIME.get(method, 0) * 1e6:g} us a robot "
                           f"and step); the limit is {limit / 3600:g} h (use fewer robots or steps)")  # fmt: skip


def max_dt(sc: FleetScenario) -> float:
    """The longest control period a scenario's robots are judged with [s] (inf: no bound).

    Two rules, the least of them: two robots at full speed must not close from beyond the neighbour
    distance to contact within one step (``(neighbour_dist - 2 R_max) / (2 Vmax_max)``: the decision keeps
    apart the robots it perceives, over the step), and a goal robot's step at its preferred speed must not be
    longer than its goal's tolerance disc (``2 goal_tolerance / pref_speed_max``: else it can step over its goal
    without ever being within it at a step). Every named scenario's own period is within both.
    """
    f = sc.fleet
    out = math.inf
    reach = sc.neighbour_dist - 2.0 * float(np.max(f.radius))
    if reach > 0:
        out = reach / (2.0 * float(np.max(f.v_max)))
    if f.has_goal.any():
        out = min(out, 2.0 * sc.goal_tolerance / float(np.max(f.pref_speed[f.has_goal])))
    return out


def check_dt(sc: FleetScenario, option: str = "dt") -> None:
    """:class:`ProblemError` naming ``option`` when the scenario's period is longer than :func:`max_dt`."""
    most = max_dt(sc)
    if sc.dt > most:
        f = sc.fleet
        reach = sc.neighbour_dist - 2.0 * float(np.max(f.radius))
        by_reach = reach > 0 and math.isclose(most, reach / (2.0 * float(np.max(f.v_max))))
        why = (f"two robots at full speed ({float(np.max(f.v_max)):g} m/s) would close from beyond the neighbour "
               f"distance ({sc.neighbour_dist:g} m) to contact within a step, unseen" if by_reach else
               f"a robot at its preferred speed would step over its goal's tolerance ({sc.goal_tolerance:g} m)")
        raise ProblemError(f"{option} must be at most {most:.3g} s for {sc.name}: {why}; got {sc.dt:g}")


def _size(b: float) -> str:
    for prefix in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if b < 1024 or prefix == "PiB":
            return f"{b:.3g} {prefix}"
        b /= 1024
    return f"{b:.3g} PiB"  # pragma: no cover


def _progress(steps: int, name: str):
    """A progress bar on stderr (tqdm), or None without it."""
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover - the report extra
        return None
    return tqdm(total=steps, desc=name, unit="step", leave=False)


class Perception:
    """Every robot's estimates of the others from its views, and the radius each adds for safety.

    ``perception(views, positions, velocities) -> (estimated views, extra)``: ``extra[i, j]``
    is what robot i adds to its combined radius with robot j (None when nothing is added).
    The paper's path (no estimator, no risk) computes the margin from the views directly, unless
    ``keep``: then every step's raw ``views`` and its ``estimates`` (``(i, j) -> Estimate``, the
    neighbours each robot perceives within reach) are kept for the runner and the record.

    Each robot's neighbours (those it observes within reach, and those it tracks beyond) are fused in one call,
    :meth:`cca_opt.fleet.estimation.Tracker.observe_many` (the known-velocity filter compiled), and their radii
    taken at once (:meth:`~cca_opt.fleet.estimation.Tracker.estimate`, the Controller's perception too).
    """

    def __init__(self, sc, estimator, noise, sigma, kappa, risk, tracking, keep: bool = False, bound: str = "cone",
                 latency: int = 0, track_all: bool = False):  # fmt: skip
        self.plain = estimator == "none" and not risk and not keep
        self.keep, self.raw, self.estimates = keep, None, {}
        self.noise, self.sigma, self.kappa, self.risk = noise, sigma, kappa, risk
        # "cone": the radius that bounds the risk of a chosen relative velocity in the true CVO (the pair's programs,
        # ORCA); "disc": the radius within which the true position lies but with the risk (the fleet's safety rows)
        self.bound = bound
        # only a neighbour that could touch within the step needs its error bounded: within the pair's radii and
        # what both cover in a step (and in the observations' delay)
        f = sc.fleet
        self.within = touch_distance(f.radius[:, None] + f.radius[None, :], f.v_max[:, None] + f.v_max[None, :],
                                     sc.dt, latency)  # fmt: skip
        # ``track_all``: every robot tracks every other (a fleet knows its members), so that no track starts again from
        # one observation: under the paper's noise a far robot's observation that lands near would start a track there,
        # with the small variance of the distance it was seen at (a phantom neighbour)
        self.reach = math.inf if track_all and estimator == "kalman" else sc.neighbour_dist
        n = len(sc.fleet)
        self.trackers = [Tracker(estimator, dt=sc.dt, noise=noise, sigma=sigma, reaction_radius=self.reach,
                                 v_scale=float(np.max(sc.fleet.v_max)), options=tracking)
                         for _ in range(n)]  # fmt: skip

    def __call__(self, views, pos, vel, robots=None):
        if self.plain:
            if not self.kappa:
                return views, None
            d = norm(views - pos[:, None, :])
            return views, self.kappa * noise_std(d, self.noise, self.sigma)
        n = len(pos)
        out = views.copy()
        extra = np.zeros((n, n))
        d = norm(views - pos[:, None, :])
        if self.keep:
            self.raw, self.estimates = views, {}
        disc, reach = self.bound == "disc", self.reach
        for i in range(n) if robots is None else robots.tolist():
            tr = self.trackers[i]
            row = d[i].tolist()
            # the neighbours observed within reach, and those tracked beyond it: each fused once (in one call)
            js = [j for j, x in enumerate(row) if x <= reach and j != i] + [j for j in tr.tracks if row[j] > reach]
            if not js:
                continue
            at = np.array(js, dtype=np.int64)
            est, radii = tr.estimate(js, pos[i], views[i, at], vel[at], self.within[i, at] if disc else None,
                                     self.kappa, self.risk, disc)  # fmt: skip
            ok = est.seen
            seen = at[ok]
            out[i, seen] = est.position[ok]
            extra[i, seen] = radii[ok]
            if self.keep:
                for t in np.flatnonzero(ok).tolist():
                    self.estimates[i, js[t]] = est[t]
        return out, extra


def _runner(method, sc: FleetScenario, opts) -> Runner:
    """The :class:`Runner` of ``method`` on ``sc``: the decentralised decision, ORCA or the barrier certificates.

    The decisions are checked within their speed limits; the baselines' answers are clipped to them.
    """
    if method in ("fcca", "vo"):
        return _decision_runner(sc, opts, reciprocal=method == "fcca")
    if method == "orca":
        return _orca_runner(sc, opts)
    return _barrier_runner(sc, opts)


def _decision_runner(sc: FleetScenario, opts, reciprocal: bool) -> Runner:
    """Every deciding robot's decentralised decision from its own view (``fcca``; ``vo``: not ``reciprocal``)."""

    def decide(fleet, views, noisy, extra, robots=None, observed=None, past=None) -> StepResult:
        nbrs = perceived_neighbours(views, sc.neighbour_dist, sc.max_neighbours, fleet.cooperative)
        if robots is not None:
            nbrs, views = [nbrs[r] for r in robots.tolist()], views[robots]
            extra = None if extra is None else extra[robots]
            past = None if past is None else past[robots]
        # nothing hides the fleet (no noise, no delay): every view is the fleet as it is, read once
        ds = decide_many(fleet, robots, sc.obstacles, perceived=views if noisy else None, neighbour_lists=nbrs,
                         pair_margin=extra, reciprocal=reciprocal, observed_velocities=observed,
                         past_positions=past, **opts)  # fmt: skip
        pair = len(fleet) == 2
        sides = [d.pieces[d.extras["predicted"][0]] if pair and d.extras["predicted"] else "" for d in ds]
        return StepResult(np.array([d.velocity for d in ds]), [d.status for d in ds], sides)

    return decide


def _orca_runner(sc: FleetScenario, opts) -> Runner:
    """ORCA through RVO2: one simulator for the fleet, or one query per robot from its own noisy view."""
    from ..baselines.orca import RVO2, OrcaFleet

    t_h = opts.get("time_horizon", sc.horizon if math.isfinite(sc.horizon) else RVO2["horizon"])
    orca = OrcaFleet(sc.fleet, sc.obstacles, sc.dt, sc.neighbour_dist, sc.max_neighbours, t_h,
                     opts.get("time_horizon_obst", t_h))  # fmt: skip

    # RVO2's Blocks example perturbs each preferred velocity by up to 1e-4 "to avoid deadlocks due to perfect
    # symmetry" (a random angle and magnitude); its Circle example does not
    shake = opts.get("perturbation", sc.meta.get("perturbation", 0.0))
    rng = np.random.default_rng(0)

    def orca_step(fleet, views, noisy, extra, robots=None, observed=None, past=None) -> StepResult:
        who = slice(None) if robots is None else robots
        pref = preferred_velocities(fleet)
        if shake:
            ang, mag = rng.uniform(0, 2 * np.pi, len(fleet)), rng.uniform(0, shake, len(fleet))
            pref = pref + mag[:, None] * unit(ang)
        blank = np.array([""] * len(fleet))
        if not noisy:
            v = project_disk(orca.step(fleet.positions, fleet.velocities, pref), fleet.v_max)
            return StepResult(v[who], blank[who], blank[who])
        out = np.empty((len(fleet), 2))
        grow = np.zeros(len(fleet)) if extra is None else np.max(extra, axis=1)
        seen_v = fleet.velocities if observed is None else np.array(observed)
        for i in range(len(fleet)):  # each robot's own noisy view (its own velocity exact): one ORCA query per robot
            if observed is not None:
                seen_v[i] = fleet.velocities[i]
            out[i] = orca.step(views[i], seen_v, pref, {i: float(grow[i])} if grow[i] else None)[i]
            if observed is not None:
                seen_v[i] = observed[i]
        return StepResult(project_disk(out, fleet.v_max)[who], blank[who], blank[who])

    return orca_step


def _barrier_runner(sc: FleetScenario, opts) -> Runner:
    """The barrier certificates: one centralised QP from the truth, or every robot its own from its own view."""
    from ..baselines.barrier import BarrierCertificates, DecentralisedBarrier, robotarium_wheels

    uni = sc.fleet.kinematics == "unicycle"
    if opts["scope"] == "decentralised":
        if uni:
            raise ProblemError("the decentralised barrier runs holonomic robots only")
        qp_i = DecentralisedBarrier(sc.fleet.radius, sc.fleet.v_max, opts["gamma"], opts["safety_distance"],
                                    opts["form"], sc.dt)  # fmt: skip

        def barrier_each(fleet, views, noisy, extra, robots=None, **late) -> StepResult:  # every robot its own QP
            who = np.arange(len(fleet)) if robots is None else robots
            blank = np.full(len(who), "")
            v = qp_i.step(views[who], preferred_velocities(fleet), None if extra is None else extra[who], who)
            return StepResult(v, blank, blank)

        return barrier_each
    if uni:  # the certificates on the points ahead, with their radii and speed limits
        from ..fleet.unicycle import as_points
    points = (lambda fleet: as_points(fleet, sc.dt)) if uni else (lambda fleet: fleet)  # noqa: E731
    f0 = points(sc.fleet)
    theirs = uni and opts["wheel_map"] == "robotarium"  # their map, their points' separation R_i + R_j + 2 l
    radius = sc.fleet.radius + sc.fleet.look_ahead if theirs else f0.radius
    qp = BarrierCertificates(radius, f0.v_max, opts["gamma"], opts["safety_distance"], opts["form"], sc.dt)

    def barrier_all(fleet, views, noisy, extra, robots=None, **late) -> StepResult:  # one QP for the fleet
        who = slice(None) if robots is None else robots
        blank = np.full(len(fleet), "")
        pts = points(fleet)
        u = qp.step(pts.positions, preferred_velocities(pts))  # within the points' speed limits
        if not theirs:
            return StepResult(u[who], blank[who], blank[who])
        wheels = robotarium_wheels(u, fleet.headings, fleet.look_ahead, fleet.v_max, fleet.omega_max)
        return StepResult(u[who], blank[who], blank[who], wheels[who])

    return barrier_all


def preferred_velocities(fleet: Fleet) -> np.ndarray:
    """Each robot's preferred velocity: toward its goal, or at full speed along its desired direction."""
    pref = fleet.preferred_velocities()
    d = ~fleet.has_goal & fleet.has_objective  # a robot whose objective is not given keeps its velocity
    if d.any():
        th = fleet.directions[d]
        pref[d] = fleet.v_max[d, None] * unit(th)
    return pref


__all__ = ["FLEET_METHODS", "FLEET_METRIC_KEYS", "FleetSimResult", "FleetTrajectory", "Runner", "SolverError",
           "StepResult", "fleet_metrics", "simulate_fleet"]  # fmt: skip
