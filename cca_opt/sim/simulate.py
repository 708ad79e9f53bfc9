"""The decentralised closed loop of the paper's experiments (``formulations/model.md`` §6).

At every step each robot decides alone, with itself as A (:func:`perceive`,
:func:`robot_encounter`, then :func:`cca_step` or :func:`orca_step`): it perceives the
other's position with isotropic Gaussian noise ``sigma = noise * l^2`` (``l`` the true
distance), drawn from its own random stream; the other's previous velocity and
desired direction are known. Beyond the reaction radius (perceived distance) it
takes its own optimum; otherwise it solves the encounter and executes its own half.
Both robots then move at once, ``p_i += V_i dt``.

With ``estimator="kalman"`` each robot decides from its Kalman estimate of the other
instead of the latest sample, and ``risk=eps`` inflates the combined radius so that the
chosen relative velocity lies in the true CVO with probability at most ``eps``
(:mod:`cca_opt.fleet.estimation`, ``formulations/perception.md``).
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import _validate
from .._jsonio import jsonable
from ..exceptions import ProblemError, SolverError
from ..fleet.estimation import Tracker, check_estimator, check_risk, check_tracker_options, noise_std, safety_extra
from ..pair import registry
from ..pair.encounter import Encounter
from ..pair.evaluation import own_optimum
from ..pair.geometry import SIDES, cross, cvo, min_distance, project_disk, unit
from ..pair.solve import solve
from .scenario import Scenario, get_scenario

#: Keys of ``SimResult.metrics``.
METRIC_KEYS = (
    "progress",
    "impulse",
    "min_separation",
    "penetration",
    "collided",
    "inconsistent_steps",
    "unilateral_steps",
    "overlap_steps",
    "solver_failures",
    "steps",
    "decisions",
    "decision_time_mean",
    "decision_time_median",
    "decision_time_p90",
    "decision_time_max",
    "final_speed_a",
    "final_speed_b",
    "final_heading_error_a",
    "final_heading_error_b",
)

#: A closest approach below ``R_A + R_B`` by more than this counts as a collision [m]:
#: the CCA's answers graze the CVO's edge, so a noise-free pass is tangent to contact.
CONTACT_TOL = 1e-6

@dataclass
class Trajectory:
    """Everything that happened in one run; index ``[k, i]`` is step k, robot i (0 = A)."""

    t: np.ndarray  # (K+1,) times [s]
    positions: np.ndarray  # (K+1, 2, 2) true positions
    velocities: np.ndarray  # (K+1, 2, 2) executed velocities; [0] the initial ones
    perceived: np.ndarray  # (K, 2, 2) position of the other robot as robot i perceived it
    distance: np.ndarray  # (K,) true centre distance at each decision
    sides: np.ndarray  # (K, 2) the piece chosen ("left", "right", "front", "apart") or "" (none)
    mode: np.ndarray  # (K, 2) "far", "free", "avoid" or "failed"
    status: np.ndarray  # (K, 2) solve status ("" when no program was solved)
    solve_time: np.ndarray  # (K, 2) decision time [s] (nan when no solve)
    estimated: np.ndarray | None = None  # (K, 2, 2) robot i's estimate of the other's position (nan: far)
    estimate_std: np.ndarray | None = None  # (K, 2) that estimate's largest standard deviation [m] (nan: far)
    extra: np.ndarray | None = None  # (K, 2) the radius robot i added for safety (margin and risk) [m]

    def to_dict(self) -> dict:
        """Lists of plain values (JSON-serialisable)."""
        return {
            k: np.where(np.isnan(v), None, v).tolist()
            if v.dtype.kind == "f" and np.isnan(v).any()
            else v.tolist()
            for k, v in self.__dict__.items()
            if v is not None
        }


@dataclass
class SimResult:
    """A run: its metrics, its trajectory and what produced it."""

    metrics: dict
    trajectory: Trajectory
    scenario: Scenario
    config: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        """Metrics, configuration, scenario and trajectory as plain values."""
        return {
            "metrics": self.metrics,
            "config": self.config,
            "scenario": self.scenario.to_dict(),
            "trajectory": self.trajectory.to_dict(),
        }

    def save(self, path) -> Path:
        """Write the run as ``.npz`` (arrays, with metrics and config as JSON) or ``.json``."""
        path = Path(path)
        if path.suffix == ".json":
            path.write_text(json.dumps(self.to_dict(), indent=1, default=jsonable))
        elif path.suffix == ".npz":
            meta = json.dumps(
                {"metrics": self.metrics, "config": self.config, "scenario": self.scenario.to_dict()},
                default=jsonable,
            )
            np.savez(path, meta=np.array(meta), **{k: v for k, v in self.trajectory.__dict__.items() if v is not None})
        else:
            raise ProblemError(f"save path must end in .npz or .json, got {str(path)!r}")
        return path


def _controller(method, backend, options):
    """Validate the method's configuration up front: ``(backend name, options, ORCA robot class or None)``."""
    if method == "orca":
        from ..baselines.orca import OrcaRobot, check_options

        if backend not in ("auto", "pyrvo"):
            raise ProblemError(f"method 'orca' runs on backend 'pyrvo' (or 'auto'), got {backend!r}")
        return "pyrvo", check_options(options), OrcaRobot
    spec = registry.resolve_backend(method, backend)
    registry.check_options(method, spec.name, options)
    return spec.name, dict(options), None


def _check_arguments(seed, noise, margin, hysteresis, options):
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ProblemError(f"seed must be a non-negative integer, got {seed!r}")
    noise = _validate.real("noise", noise, low=0.0, strict=False)
    margin = _validate.real("margin", margin, low=0.0, strict=False)
    hysteresis = _validate.real("hysteresis", hysteresis, low=0.0, strict=False)
    if not hysteresis < 1.0:
        raise ProblemError(f"hysteresis must be a number in [0, 1) (a relative cost threshold), got {hysteresis!r}")
    if hysteresis and ("tie_break" in options or "tie_tol" in options):
        raise ProblemError("hysteresis sets tie_break and tie_tol itself; pass one or the other")
    return int(seed), noise, margin, hysteresis


def perceive(rng, own, other, noise):
    """The other robot's position as this robot perceives it: ``sigma = noise * l^2`` (``formulations/model.md`` §6)."""
    sigma = float(noise_std(np.hypot(*(other - own)), noise))
    return other + sigma * rng.standard_normal(2)


def robot_encounter(sc: Scenario, i: int, pos, vel, seen, extra: float) -> Encounter:
    """Robot ``i``'s encounter, with itself as A: the other perceived at ``seen``, its own radius inflated."""
    j = 1 - i
    return Encounter(pos[i], seen, vel[i], vel[j], sc.directions[i], sc.directions[j],
                     radius_a=sc.radius[i] + extra, radius_b=sc.radius[j], v_max_a=sc.v_max[i],
                     v_max_b=sc.v_max[j], w_v=sc.w_v, w_e=sc.w_e)  # fmt: skip


@dataclass
class _Step:
    """What one robot did at one step."""

    velocity: np.ndarray
    mode: str
    side: str = ""
    status: str = ""
    time: float = float("nan")


def cca_step(enc: Encounter, method: str, backend: str, opts: dict, last_side, hysteresis: float) -> _Step:
    """One CCA decision: solve the encounter, execute A's half; on a solver failure, the SCCA rule."""
    step_opts = dict(opts)
    if hysteresis and last_side in SIDES:
        step_opts.update(tie_break=last_side, tie_tol=hysteresis)
    try:
        sol = solve(enc, method, backend, **step_opts)
    except SolverError as exc:
        # record the failure and fall back to the closed-form SCCA, always feasible
        fallback = solve(enc, "scca", "analytic")
        return _Step(fallback.v_a, "failed", status=f"failed:{exc.status or 'error'}"[:24])
    if sol.side is None:
        return _Step(sol.v_a, "free", status=sol.status, time=sol.solve_time)
    return _Step(sol.v_a, "avoid", sol.side, sol.status, sol.solve_time)


def orca_step(robot, enc: Encounter, extra: float) -> _Step:
    """One ORCA query; the side is read off where the new relative velocity passes the CVO."""
    start = time.perf_counter()
    v = robot.query(enc.p_a, enc.v_a, enc.p_b, enc.v_b, extra)
    elapsed = time.perf_counter() - start
    g = cvo(enc)
    if not g.contains(enc.v_a - enc.v_b):
        return _Step(v, "free", time=elapsed)
    return _Step(v, "avoid", "left" if cross(g.axis, v - enc.v_b) > 0 else "right", time=elapsed)


def simulate(
    scenario,
    method: str = "fcca",
    backend: str = "auto",
    seed: int = 0,
    noise: float = 0.05,
    margin: float = 0.0,
    hysteresis: float = 0.0,
    estimator: str = "none",
    risk: float = 0.0,
    estimator_options: dict | None = None,
    **options,
) -> SimResult:
    """Run one decentralised two-robot encounter (``formulations/model.md`` §6).

    Parameters
    ----------
    scenario : Scenario, str or dict
        A :class:`Scenario`, a paper name (``"orthogonal"``, ``"face_to_face"``,
        ``"aslant"``), ``"crossing:<degrees>"`` or a dict of Scenario fields.
    method : {"fcca", "dcca", "scca", "orca"}
        A CCA method run through :func:`cca_opt.pair.solve`, or the ORCA baseline.
    backend : str
        Backend of ``solve`` (``"auto"`` by default); ``"pyrvo"`` for ORCA.
    seed : int
        Seed of the two robots' independent perception streams.
    noise : float
        Noise coefficient N of ``sigma = N l^2`` (paper: 0.05; 0 for exact perception).
    margin : float
        ``kappa``: each robot inflates its radius by ``kappa * N * lhat^2`` of the perceived
        distance ``lhat`` (0: the paper as written).
    hysteresis : float
        Side hysteresis in ``[0, 1)``: a robot keeps the side it chose last unless the other
        side is better by more than this (relative to ``max(1, |value|)``); 0: off.
    estimator : {"none", "kalman"}
        ``none``: each robot decides from its latest sample (the paper); ``kalman``: from its
        constant-velocity Kalman estimate of the other (:class:`cca_opt.fleet.estimation.Tracker`),
        tracked from when it enters the reaction radius.
    risk : float
        ``eps`` in ``[0, 1)``: each robot adds ``z_(1-eps)`` standard deviations of its
        estimate to the combined radius, so that its chosen relative velocity lies in the
        true CVO with probability at most ``eps`` (0: off). With ``margin`` the two add up.
    estimator_options : dict, optional
        The tracker's ``process_noise`` and ``velocity_noise``.
    **options
        Passed to :func:`cca_opt.pair.solve` (e.g. ``resolution``, ``relative``, ``tie_break``,
        ``horizon``), or for ORCA ``time_horizon`` and ``neighbor_dist``.

    Returns
    -------
    SimResult
        ``metrics`` (keys :data:`METRIC_KEYS`) and the whole trajectory. Each robot
        executes its velocity clipped to its speed disk (an answer may exceed it by the
        feasibility tolerance).
    """
    sc = get_scenario(scenario)
    seed, noise, margin, hysteresis = _check_arguments(seed, noise, margin, hysteresis, options)
    estimator, risk = check_estimator(estimator), check_risk(risk)
    tracking = check_tracker_options(estimator_options)
    backend_name, opts, orca = _controller(method, backend, options)
    trackers = [Tracker(estimator, dt=sc.dt, noise=noise, reaction_radius=sc.reaction_radius,
                        v_scale=float(sc.v_max[1 - i]), options=tracking) for i in (0, 1)]  # fmt: skip

    rngs = [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(2)]
    robots = [orca(sc, i, **opts) for i in (0, 1)] if orca else None
    K, dt = sc.steps, sc.dt
    pos = np.zeros((K + 1, 2, 2))
    vel = np.zeros((K + 1, 2, 2))
    pos[0], vel[0] = sc.positions, sc.velocities
    perceived = np.zeros((K, 2, 2))
    estimated = np.full((K, 2, 2), np.nan)
    est_std = np.full((K, 2), np.nan)
    extras = np.zeros((K, 2))
    dist = np.zeros(K)
    sides = np.full((K, 2), "", dtype="<U5")
    mode = np.full((K, 2), "", dtype="<U6")
    status = np.full((K, 2), "", dtype="<U24")
    times = np.full((K, 2), np.nan)
    last_side = [None, None]

    for k in range(K):
        dist[k] = np.hypot(*(pos[k, 1] - pos[k, 0]))
        for i in (0, 1):
            raw = perceived[k, i] = perceive(rngs[i], pos[k, i], pos[k, 1 - i], noise)
            est = trackers[i].observe(1 - i, pos[k, i], raw, vel[k, 1 - i])  # None: beyond the reaction radius
            seen = raw if est is None else est.position
            extra = 0.0 if est is None else safety_extra(est, margin, risk)
            if est is not None:
                estimated[k, i], est_std[k, i], extras[k, i] = est.position, est.std, extra
            enc = robot_encounter(sc, i, pos[k], vel[k], seen, extra)
            if est is None:  # the reaction radius applies to the perceived (or estimated) distance
                step = _Step(own_optimum(enc, "a"), "far")
            elif orca:
                step = orca_step(robots[i], enc, extra)
            else:
                step = cca_step(enc, method, backend_name, opts, last_side[i], hysteresis)
                if step.side in SIDES:  # a leg: the memory of hysteresis ("apart" and "front" keep it)
                    last_side[i] = step.side
            vel[k + 1, i] = project_disk(step.velocity, sc.v_max[i])
            mode[k, i], sides[k, i], status[k, i], times[k, i] = step.mode, step.side, step.status, step.time
        pos[k + 1] = pos[k] + vel[k + 1] * dt

    traj = Trajectory(t=np.arange(K + 1) * dt, positions=pos, velocities=vel, perceived=perceived, estimated=estimated,
                      estimate_std=est_std, extra=extras, distance=dist, sides=sides, mode=mode, status=status,
                      solve_time=times)  # fmt: skip
    config = {
        "method": method,
        "backend": backend_name,
        "seed": seed,
        "noise": noise,
        "margin": margin,
        "hysteresis": hysteresis,
        "estimator": estimator,
        "risk": risk,
        "estimator_options": tracking,
        "options": {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in opts.items()},
    }
    return SimResult(metrics(traj, sc), traj, sc, config)


def metrics(traj: Trajectory, sc: Scenario) -> dict:
    """The metrics of a run (``formulations/model.md`` §6), keys :data:`METRIC_KEYS`."""
    pos, vel = traj.positions, traj.velocities
    executed = vel[1:]  # (K, 2, 2): V_i,k
    e_r = unit(sc.directions)  # (2, 2)
    along = np.einsum("kij,ij->ki", executed, e_r)  # V_i,k . e(r_i)
    near = traj.distance <= sc.reaction_radius
    progress = float(along[near].mean()) if near.any() else float("nan")
    impulse = float(np.hypot(*np.moveaxis(np.diff(vel, axis=0), -1, 0)).sum(axis=0).mean())
    sep = min_distance(pos[:-1, 0], pos[:-1, 1], executed[:, 0], executed[:, 1], sc.dt)
    min_sep = float(sep.min())
    contact = float(sc.radius.sum())
    both = (traj.sides[:, 0] != "") & (traj.sides[:, 1] != "")
    one = (traj.sides[:, 0] != "") ^ (traj.sides[:, 1] != "")
    t = traj.solve_time[np.isfinite(traj.solve_time)]
    final = vel[-1]
    heading_err = np.abs((np.arctan2(final[:, 1], final[:, 0]) - sc.directions + np.pi) % (2 * np.pi) - np.pi)
    out = {
        "progress": progress,
        "impulse": impulse,
        "min_separation": min_sep,
        "penetration": max(0.0, contact - min_sep),
        "collided": bool(min_sep < contact - CONTACT_TOL),
        "inconsistent_steps": int((both & (traj.sides[:, 0] != traj.sides[:, 1])).sum()),
        "unilateral_steps": int(one.sum()),
        "overlap_steps": int((traj.distance <= contact).sum()),
        "solver_failures": int((traj.mode == "failed").sum()),
        "steps": int(len(traj.distance)),
        "decisions": int(t.size),
        "decision_time_mean": float(t.mean()) if t.size else float("nan"),
        "decision_time_median": float(np.median(t)) if t.size else float("nan"),
        "decision_time_p90": float(np.percentile(t, 90)) if t.size else float("nan"),
        "decision_time_max": float(t.max()) if t.size else float("nan"),
        "final_speed_a": float(np.hypot(*final[0])),
        "final_speed_b": float(np.hypot(*final[1])),
        "final_heading_error_a": float(heading_err[0]),
        "final_heading_error_b": float(heading_err[1]),
    }
    return out
