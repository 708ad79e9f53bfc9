"""What a run records and what is measured on it: trajectories, results and metrics, for pairs and fleets.

One record per kind of run: :class:`Trajectory` and :func:`metrics` are the paper's pair run
(``formulations/model.md`` §6), :class:`FleetTrajectory` and :func:`fleet_metrics` a fleet's
(``formulations/fleet_metrics.md``); :func:`paper_metrics` reads a fleet of two with desired
directions as the paper's pair. Both simulators (:func:`cca_opt.sim.simulate`, the pair's view of
:func:`cca_opt.sim.simulate_fleet`) return a :class:`Result`.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._jsonio import jsonable
from ..exceptions import ProblemError
from ..fleet.neighbours import close_pairs, pair_reach
from ..pair.geometry import min_distance, norm, unit
from ..tolerances import CONTACT_TOL

#: Keys of ``SimResult.metrics``.
METRIC_KEYS = (
    "progress",
    "impulse",
    "min_distance",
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
        return _plain(self)


#: A robot that has not arrived and moved less than one radius in this long is deadlocked [s].
DEADLOCK_WINDOW = 10.0

#: Keys of ``FleetSimResult.metrics``.
FLEET_METRIC_KEYS = (
    "robots", "steps", "time", "success_rate", "arrived", "collisions", "contact_steps", "max_penetration",
    "min_separation", "obstacle_collisions", "obstacle_penetration", "makespan", "makespan_ratio",
    "mean_time_to_goal_ratio", "path_length_ratio", "deadlocked", "smoothness", "relaxed_decisions",
    "decision_time_median", "decision_time_p99",
)  # fmt: skip


@dataclass
class FleetTrajectory:
    """A fleet's run; index ``[k, i]`` is step k, robot i."""

    t: np.ndarray  # (K+1,)
    positions: np.ndarray  # (K+1, N, 2)
    velocities: np.ndarray  # (K+1, N, 2); [0] the initial ones
    arrived: np.ndarray  # (K+1, N) bool
    status: np.ndarray  # (K, N) the decision's status ("" for ORCA and the barrier QP)
    sides: np.ndarray  # (K, N) for a pair: the piece each robot chose when it predicted a collision, else ""
    decision_time: np.ndarray  # (K,) seconds per agent-step of that step's decisions
    headings: np.ndarray | None = None  # (K+1, N) unicycles' headings; velocities are then their points'
    wheels: np.ndarray | None = None  # (K, N, 2) unicycles' wheel commands (v, omega) of each step

    def to_dict(self) -> dict:
        """Lists of plain values (JSON-serialisable)."""
        return _plain(self)


def _plain(traj) -> dict:
    """A trajectory's arrays as lists of plain values (NaN as None: JSON has no NaN)."""
    return {k: np.where(np.isnan(v), None, v).tolist() if v.dtype.kind == "f" and np.isnan(v).any() else v.tolist()
            for k, v in traj.__dict__.items() if v is not None}  # fmt: skip


@dataclass
class Result:
    """A run: its metrics, its trajectory, its scenario and what produced it.

    ``paper_metrics``: for a fleet of two with desired directions, the paper's metrics of the pair.
    """

    metrics: dict
    trajectory: Trajectory | FleetTrajectory
    scenario: object
    config: dict = field(default_factory=dict)
    paper_metrics: dict | None = None

    def _meta(self) -> dict:
        out = {"metrics": self.metrics, "config": self.config, "scenario": self.scenario.to_dict()}
        return out if self.paper_metrics is None else {**out, "paper_metrics": self.paper_metrics}

    def to_dict(self) -> dict:
        """Metrics, configuration, scenario and trajectory as plain values."""
        return {**self._meta(), "trajectory": self.trajectory.to_dict()}

    def save(self, path) -> Path:
        """Write the run as ``.npz`` (arrays, with metrics and config as JSON) or ``.json``."""
        path = Path(path)
        if path.suffix == ".json":
            path.write_text(json.dumps(self.to_dict(), indent=1, default=jsonable))
        elif path.suffix == ".npz":
            meta = json.dumps(self._meta(), default=jsonable)
            np.savez(path, meta=np.array(meta), **{k: v for k, v in self.trajectory.__dict__.items() if v is not None})
        else:
            raise ProblemError(f"save path must end in .npz or .json, got {str(path)!r}")
        return path


#: The pair simulator's result (:func:`cca_opt.sim.simulate`) and the fleet simulator's: one type.
SimResult = FleetSimResult = Result


def metrics(traj: Trajectory, sc) -> dict:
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
        "min_distance": min_sep,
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


def _pair_contacts(pos, vel, radius, dt, obstacles, headings=None, wheels=None):
    """Per step: the pairs' least distances within the step (continuous in time), over combined radii.

    Discs move straight at their velocities; unicycles (``headings``, ``wheels``) along their arcs.
    """
    from scipy.spatial import cKDTree

    K = len(pos) - 1
    n = pos.shape[1]
    if wheels is not None:  # the centres' speeds bound how far each moves in a step
        vel = np.concatenate([vel[:1], np.abs(wheels[..., :1]) * np.ones((1, 1, 2)) / np.sqrt(2)])
    reach = pair_reach(float(np.max(radius)), float(np.max(norm(vel.reshape(-1, 2)))), dt) + 1e-9
    ratio_min, pen_max, touching, steps_in_contact = np.inf, 0.0, set(), 0
    for k in range(K + 1):  # the nearest neighbour of every robot at every step: the least separation between steps
        if n > 1:
            tree = cKDTree(pos[k])
            d, j = tree.query(pos[k], k=2)
            ratio_min = min(ratio_min, float(np.min(d[:, 1] / (radius + radius[j[:, 1]]))))
    for k in range(K):
        pairs = close_pairs(pos[k], reach) if n > 1 else np.zeros((0, 2), int)
        if not len(pairs):
            continue
        i, j = pairs[:, 0], pairs[:, 1]
        if wheels is None:
            d = min_distance(pos[k, i], pos[k, j], vel[k + 1, i], vel[k + 1, j], dt)
        else:
            from ..fleet.unicycle import arc_distances

            d = arc_distances(pos[k], headings[k], wheels[k, :, 0], wheels[k, :, 1], i, j, dt)
        rr = radius[i] + radius[j]
        ratio_min = min(ratio_min, float(np.min(d / rr)))
        hit = d < rr - CONTACT_TOL
        if hit.any():
            steps_in_contact += 1
            pen_max = max(pen_max, float(np.max((rr - d)[hit] / rr[hit])))
            touching.update(zip(i[hit].tolist(), j[hit].tolist()))
    obs_hits, obs_pen = set(), 0.0
    for m, o in enumerate(obstacles):  # exact: each robot's path segment of each step against the obstacle
        if wheels is None:
            start = pos[:-1].reshape(-1, 2)
            gap = o.path_distance(start, start + (vel[1:] * dt).reshape(-1, 2)).reshape(K, n) - radius[None, :]
        else:  # a unicycle's arc by its chords, each within its sagitta of the arc
            from ..fleet.unicycle import arc_obstacle_distances

            arcs = arc_obstacle_distances(o, pos[:-1], headings[:-1], wheels[..., 0], wheels[..., 1], dt)
            gap = arcs - radius[None, :]
        hit = gap < -CONTACT_TOL
        if hit.any():
            # the penetration of a path that enters the obstacle is the whole radius (its centre went in)
            obs_pen = max(obs_pen, float(np.max(-gap[hit] / np.broadcast_to(radius, gap.shape)[hit])))
            obs_hits.update((int(i), m) for i in np.flatnonzero(hit.any(axis=0)))
    return ratio_min, pen_max, len(touching), steps_in_contact, len(obs_hits), obs_pen


def _over_ideal(took: np.ndarray, ideal: np.ndarray) -> np.ndarray:
    """``took / ideal``, elementwise; an ideal of 0 (a robot that starts on its goal) gives 1 for 0 and inf above."""
    zero = ideal == 0
    return np.where(zero, np.where(took > 0, math.inf, 1.0), took / np.where(zero, 1.0, ideal))


def fleet_metrics(traj: FleetTrajectory, sc) -> dict:
    """The metrics of a fleet run (keys :data:`FLEET_METRIC_KEYS`, ``formulations/fleet_metrics.md``)."""
    f = sc.fleet
    pos, vel, dt = traj.positions, traj.velocities, sc.dt
    K, N = len(pos) - 1, pos.shape[1]
    has_goal = f.has_goal
    ideal = sc.ideal_times
    first = np.where(traj.arrived.any(axis=0), np.argmax(traj.arrived, axis=0), -1)
    arr_time = np.where(first >= 0, first * dt, np.nan)
    timeout = sc.steps * dt
    arrived_in_time = has_goal & (first >= 0) & (arr_time <= timeout)
    ratio_min, pen_max, collisions, contact_steps, obs_hits, obs_pen = _pair_contacts(
        pos, vel, f.radius, dt, sc.obstacles, traj.headings, traj.wheels)
    steps = norm(np.diff(pos, axis=0))  # (K, N)
    path = steps.sum(axis=0)
    straight = norm(np.nan_to_num(f.goals - f.positions)) if f.goals is not None else np.zeros(N)
    straight = np.where(has_goal, straight, 0.0)
    window = max(1, int(round(DEADLOCK_WINDOW / dt)))
    recent = norm(pos[-1] - pos[max(0, K - window)])
    deadlocked = has_goal & ~arrived_in_time & (recent < f.radius) & (K * dt >= DEADLOCK_WINDOW)
    dv = norm(np.diff(vel, axis=0))
    makespan = float(np.nanmax(arr_time)) if arrived_in_time.all() and has_goal.all() else math.inf
    ideal_span = float(np.nanmax(ideal)) if has_goal.any() else math.nan
    # a robot that starts on its goal has an ideal time of 0 and is home at step 0: it took its ideal time, ratio 1
    # (every robot so: a makespan of 0 over an ideal of 0 is 1, and inf, one never home, stays inf)
    span_ratio = _over_ideal(np.array([makespan]), np.array([ideal_span]))[0] if has_goal.any() else math.nan
    time_ratio = _over_ideal(arr_time[arrived_in_time], ideal[arrived_in_time])
    t = traj.decision_time[np.isfinite(traj.decision_time)]
    g = has_goal & (straight > 0)
    return {
        "robots": int(N),
        "steps": int(K),
        "time": float(K * dt),
        "success_rate": float(arrived_in_time[has_goal].mean()) if has_goal.any() else math.nan,
        "arrived": int(arrived_in_time.sum()),
        "collisions": int(collisions),
        "contact_steps": int(contact_steps),
        "max_penetration": float(pen_max),
        "min_separation": float(ratio_min),
        "obstacle_collisions": int(obs_hits),
        "obstacle_penetration": float(obs_pen),
        "makespan": makespan,
        "makespan_ratio": float(span_ratio),
        "mean_time_to_goal_ratio": float(np.mean(time_ratio)) if time_ratio.size else math.nan,
        "path_length_ratio": float(np.mean(path[g] / straight[g])) if g.any() else math.nan,
        "deadlocked": int(deadlocked.sum()),
        "smoothness": float(dv.mean()) if dv.size else 0.0,
        "relaxed_decisions": int((traj.status == "relaxed").sum()),
        "decision_time_median": float(np.median(t)) if t.size else math.nan,
        "decision_time_p99": float(np.percentile(t, 99)) if t.size else math.nan,
    }  # fmt: skip


def paper_metrics(traj: FleetTrajectory, sc) -> dict:
    """The paper's metrics of a pair run (``cca_opt.sim.simulate``'s), for a fleet of two with desired directions."""
    from .scenario import Scenario

    f = sc.fleet
    pair = Scenario(f.positions, f.velocities, f.directions, f.radius, f.v_max, float(f.w_v[0]), float(f.w_e[0]),
                    sc.duration or traj.t[-1], sc.dt, sc.neighbour_dist)  # fmt: skip
    K = len(traj.positions) - 1
    distance = norm(traj.positions[:-1, 1] - traj.positions[:-1, 0])
    pt = Trajectory(traj.t, traj.positions, traj.velocities, traj.positions[:-1, ::-1], distance, traj.sides,
                    np.full((K, 2), ""), traj.status, np.repeat(traj.decision_time[:, None], 2, 1))  # fmt: skip
    return metrics(pt, pair)


__all__ = ["CONTACT_TOL", "DEADLOCK_WINDOW", "FLEET_METRIC_KEYS", "FleetSimResult", "FleetTrajectory", "METRIC_KEYS",
           "Result", "SimResult", "Trajectory", "fleet_metrics", "metrics", "paper_metrics"]  # fmt: skip
