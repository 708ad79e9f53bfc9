"""The decentralised closed loop of the paper's experiments (model §6).

At every step each robot decides alone, with itself as A: it perceives the other's
position with isotropic Gaussian noise ``sigma = noise * l^2`` (``l`` the true
distance), drawn from its own random stream; the other's previous velocity and
desired direction are known. Beyond the reaction radius (perceived distance) it
takes its own optimum; otherwise it solves the encounter and executes its own half.
Both robots then move at once, ``p_i += V_i dt``.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import _validate, registry
from .._jsonio import jsonable
from ..encounter import Encounter
from ..evaluation import own_optimum
from ..exceptions import ProblemError, SolverError
from ..geometry import cross, cvo, min_distance, unit
from ..solve import solve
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

#: Per-robot step modes recorded in ``Trajectory.mode``.
MODES = ("far", "free", "avoid", "failed")


@dataclass
class Trajectory:
    """Everything that happened in one run; index ``[k, i]`` is step k, robot i (0 = A)."""

    t: np.ndarray  # (K+1,) times [s]
    positions: np.ndarray  # (K+1, 2, 2) true positions
    velocities: np.ndarray  # (K+1, 2, 2) executed velocities; [0] the initial ones
    perceived: np.ndarray  # (K, 2, 2) position of the other robot as robot i perceived it
    distance: np.ndarray  # (K,) true centre distance at each decision
    sides: np.ndarray  # (K, 2) "left", "right" or "" (no side chosen)
    mode: np.ndarray  # (K, 2) one of MODES
    status: np.ndarray  # (K, 2) solve status ("" when no program was solved)
    solve_time: np.ndarray  # (K, 2) decision time [s] (nan when no solve)

    def to_dict(self) -> dict:
        """Lists of plain values (JSON-serialisable)."""
        return {
            k: np.where(np.isnan(v), None, v).tolist()
            if v.dtype.kind == "f" and np.isnan(v).any()
            else v.tolist()
            for k, v in self.__dict__.items()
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
            np.savez(path, meta=np.array(meta), **self.trajectory.__dict__)
        else:
            raise ProblemError(f"save path must end in .npz or .json, got {str(path)!r}")
        return path


def _controller(method, backend, options):
    """Validate the method's configuration up front and return a per-robot decision function."""
    if method == "orca":
        from .orca import OrcaRobot, check_options

        if backend not in ("auto", "pyrvo"):
            raise ProblemError(f"method 'orca' runs on backend 'pyrvo' (or 'auto'), got {backend!r}")
        orca_opts = check_options(options)
        return "pyrvo", orca_opts, OrcaRobot
    spec = registry.resolve_backend(method, backend)
    registry.check_options(method, spec.name, options)
    return spec.name, dict(options), None


def simulate(
    scenario,
    method: str = "fcca",
    backend: str = "auto",
    seed: int = 0,
    noise: float = 0.05,
    margin: float = 0.0,
    hysteresis: float = 0.0,
    **options,
) -> SimResult:
    """Run one decentralised two-robot encounter (model §6).

    Parameters
    ----------
    scenario : Scenario, str or dict
        A :class:`Scenario`, a paper name (``"orthogonal"``, ``"face_to_face"``,
        ``"aslant"``), ``"crossing:<degrees>"`` or a dict of Scenario fields.
    method : {"fcca", "dcca", "scca", "orca"}
        A CCA method run through :func:`cca_opt.solve`, or the ORCA baseline.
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
        Side hysteresis: a robot keeps the side it chose last unless the other side is
        better by more than this (relative to ``max(1, |value|)``); 0: off.
    **options
        Passed to :func:`cca_opt.solve` (e.g. ``resolution``, ``relative``, ``tie_break``,
        ``starts``), or for ORCA ``time_horizon`` and ``neighbor_dist``.

    Returns
    -------
    SimResult
        ``metrics`` (keys :data:`METRIC_KEYS`) and the whole trajectory.
    """
    sc = get_scenario(scenario)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ProblemError(f"seed must be a non-negative integer, got {seed!r}")
    noise = _validate.real("noise", noise, low=0.0, strict=False)
    margin = _validate.real("margin", margin, low=0.0, strict=False)
    hysteresis = _validate.real("hysteresis", hysteresis, low=0.0, strict=False)
    if hysteresis and ("tie_break" in options or "tie_tol" in options):
        raise ProblemError("hysteresis sets tie_break and tie_tol itself; pass one or the other")
    backend_name, opts, orca = _controller(method, backend, options)

    rngs = [np.random.default_rng(s) for s in np.random.SeedSequence(int(seed)).spawn(2)]
    robots = [orca(sc, i, **opts) for i in (0, 1)] if orca else None
    K, dt = sc.steps, sc.dt
    pos = np.zeros((K + 1, 2, 2))
    vel = np.zeros((K + 1, 2, 2))
    pos[0], vel[0] = sc.positions, sc.velocities
    perceived = np.zeros((K, 2, 2))
    dist = np.zeros(K)
    sides = np.full((K, 2), "", dtype="<U5")
    mode = np.full((K, 2), "", dtype="<U6")
    status = np.full((K, 2), "", dtype="<U24")
    times = np.full((K, 2), np.nan)
    last_side = [None, None]

    for k in range(K):
        dist[k] = np.hypot(*(pos[k, 1] - pos[k, 0]))
        for i in (0, 1):
            j = 1 - i
            sigma = noise * dist[k] ** 2
            seen = pos[k, j] + sigma * rngs[i].standard_normal(2)
            perceived[k, i] = seen
            lhat = float(np.hypot(*(seen - pos[k, i])))
            extra = margin * noise * lhat**2
            enc = Encounter(
                pos[k, i],
                seen,
                vel[k, i],
                vel[k, j],
                sc.directions[i],
                sc.directions[j],
                radius_a=sc.radius[i] + extra,
                radius_b=sc.radius[j],
                v_max_a=sc.v_max[i],
                v_max_b=sc.v_max[j],
                w_v=sc.w_v,
                w_e=sc.w_e,
            )
            if lhat > sc.reaction_radius:
                vel[k + 1, i] = own_optimum(enc, "a")
                mode[k, i] = "far"
                continue
            if orca:
                start = time.perf_counter()
                vel[k + 1, i] = robots[i].query(pos[k, i], vel[k, i], seen, vel[k, j], extra)
                times[k, i] = time.perf_counter() - start
                rel = vel[k + 1, i] - vel[k, j]
                g = cvo(enc)
                collide = bool(g.contains(vel[k, i] - vel[k, j]))
                mode[k, i] = "avoid" if collide else "free"
                if collide:
                    sides[k, i] = "left" if cross(g.axis, rel) > 0 else "right"
                continue
            step_opts = dict(opts)
            if hysteresis and last_side[i] is not None:
                step_opts.update(tie_break=last_side[i], tie_tol=hysteresis)
            try:
                sol = solve(enc, method, backend_name, **step_opts)
            except SolverError as exc:
                # record the failure and fall back to the closed-form SCCA, always feasible
                fallback = solve(enc, "scca", "analytic")
                vel[k + 1, i] = fallback.v_a
                mode[k, i], status[k, i] = "failed", f"failed:{exc.status or 'error'}"[:24]
                continue
            vel[k + 1, i] = sol.v_a
            times[k, i] = sol.solve_time
            status[k, i] = sol.status
            if sol.side is None:
                mode[k, i] = "free"
            else:
                mode[k, i], sides[k, i] = "avoid", sol.side
                last_side[i] = sol.side
        pos[k + 1] = pos[k] + vel[k + 1] * dt

    traj = Trajectory(
        t=np.arange(K + 1) * dt,
        positions=pos,
        velocities=vel,
        perceived=perceived,
        distance=dist,
        sides=sides,
        mode=mode,
        status=status,
        solve_time=times,
    )
    config = {
        "method": method,
        "backend": backend_name,
        "seed": int(seed),
        "noise": noise,
        "margin": margin,
        "hysteresis": hysteresis,
        "options": {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in opts.items()},
    }
    return SimResult(metrics(traj, sc), traj, sc, config)


def metrics(traj: Trajectory, sc: Scenario) -> dict:
    """The metrics of a run (model §6), keys :data:`METRIC_KEYS`."""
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
