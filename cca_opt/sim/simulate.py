"""The decentralised closed loop of the paper's experiments (``formulations/model.md`` §6): the pair's view.

One simulator runs every closed loop (:func:`cca_opt.sim.simulate_fleet.run`); this is its view
of the paper's pair, with the paper's methods and metrics. At every step each robot decides
alone, with itself as A (:func:`robot_encounter`, then :func:`cca_step` or :func:`orca_step`): it
perceives the other's position with isotropic Gaussian noise ``sigma = noise * l^2`` (``l`` the
true distance), drawn from its own random stream (the simulator's perception, one model for
pairs and fleets); the other's previous velocity and desired direction are known. Beyond the
reaction radius (perceived distance) it takes its own optimum; otherwise it solves the encounter
and executes its own half.
Both robots then move at once, ``p_i += V_i dt``.

With ``estimator="kalman"`` each robot decides from its Kalman estimate of the other
instead of the latest sample, and ``risk=eps`` inflates the combined radius so that the
chosen relative velocity lies in the true CVO with probability at most ``eps``
(:mod:`cca_opt.fleet.estimation`, ``formulations/perception.md``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from .. import _validate
from ..exceptions import ProblemError, SolverError
from ..fleet.estimation import check_estimator, check_risk, check_tracker_options
from ..options import fraction
from ..pair import registry
from ..pair.encounter import Encounter
from ..pair.evaluation import own_optimum
from ..pair.geometry import SIDES, cross, cvo, project_disk
from ..pair.solve import solve
from .fleet_scenarios import pair_scenario
from .records import CONTACT_TOL, METRIC_KEYS, Result, SimResult, Trajectory, metrics
from .scenario import Scenario, get_scenario
from .simulate_fleet import Perception, StepResult, run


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


def _check_arguments(seed, noise, kappa, hysteresis, options):
    seed = _validate.integer("seed", seed, low=0)
    noise = _validate.real("noise", noise, low=0.0, strict=False)
    kappa = _validate.real("kappa", kappa, low=0.0, strict=False)
    hysteresis = fraction("hysteresis", hysteresis)  # a relative cost threshold, as the decision's option
    if hysteresis and ("tie_break" in options or "tie_tol" in options):
        raise ProblemError("hysteresis sets tie_break and tie_tol itself; pass one or the other")
    return int(seed), noise, kappa, hysteresis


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
    step_opts = {**opts, **registry.keep_side(last_side, hysteresis)}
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


class _PairRunner:
    """The pair's methods in the simulator's loop: each robot solves the pair's encounter with itself as A.

    A :class:`~cca_opt.sim.simulate_fleet.Runner`. From its perception of the other (the latest sample or its
    estimate, with the radius it adds for safety): beyond the reaction radius its own optimum, else
    :func:`cca_step` or :func:`orca_step`; it executes its half, clipped to its speed disk. Records what the
    pair's :class:`Trajectory` holds.
    """

    def __init__(self, sc: Scenario, method, backend, opts, orca, hysteresis, perception):
        self.sc, self.method, self.backend, self.opts, self.hysteresis = sc, method, backend, opts, hysteresis
        self.perception = perception
        self.robots = [orca(sc, i, **opts) for i in (0, 1)] if orca else None
        K = sc.steps
        self.perceived, self.estimated = np.zeros((K, 2, 2)), np.full((K, 2, 2), np.nan)
        self.est_std, self.extra = np.full((K, 2), np.nan), np.zeros((K, 2))
        self.sides, self.mode = np.full((K, 2), "", dtype="<U5"), np.full((K, 2), "", dtype="<U6")
        self.status, self.times = np.full((K, 2), "", dtype="<U24"), np.full((K, 2), np.nan)
        self.last_side = [None, None]
        self.k = 0

    def __call__(self, fleet, views, noisy, extra, robots=None, observed=None, past=None) -> StepResult:
        k, sc, seen_by = self.k, self.sc, self.perception
        pos, vel = fleet.positions, fleet.velocities
        out = np.empty((2, 2))
        for i in (0, 1):
            raw = self.perceived[k, i] = seen_by.raw[i, 1 - i]
            est = seen_by.estimates.get((i, 1 - i))  # None: beyond the reaction radius (perceived or estimated)
            x = 0.0 if est is None else float(extra[i, 1 - i])
            if est is not None:
                self.estimated[k, i], self.est_std[k, i], self.extra[k, i] = est.position, est.std, x
            enc = robot_encounter(sc, i, pos, vel, raw if est is None else est.position, x)
            if est is None:
                step = _Step(own_optimum(enc, "a"), "far")
            elif self.robots:
                step = orca_step(self.robots[i], enc, x)
            else:
                step = cca_step(enc, self.method, self.backend, self.opts, self.last_side[i], self.hysteresis)
                if step.side in SIDES:  # a leg: the memory of hysteresis ("apart" and "front" keep it)
                    self.last_side[i] = step.side
            out[i] = project_disk(step.velocity, sc.v_max[i])
            self.mode[k, i], self.sides[k, i], self.status[k, i], self.times[k, i] = (step.mode, step.side,
                                                                                     step.status, step.time)
        self.k += 1
        return StepResult(out, list(self.status[k]), list(self.sides[k]))

    def trajectory(self, ft) -> Trajectory:
        """The pair's record of the loop's trajectory ``ft``."""
        pos = ft.positions
        return Trajectory(t=ft.t, positions=pos, velocities=ft.velocities, perceived=self.perceived,
                          estimated=self.estimated, estimate_std=self.est_std, extra=self.extra,
                          distance=np.hypot(*np.moveaxis(pos[:-1, 1] - pos[:-1, 0], -1, 0)), sides=self.sides,
                          mode=self.mode, status=self.status, solve_time=self.times)  # fmt: skip


def simulate(
    scenario,
    method: str = "fcca",
    backend: str = "auto",
    seed: int = 0,
    noise: float = 0.05,
    kappa: float = 0.0,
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
    kappa : float
        Each robot inflates its radius by ``kappa * N * lhat^2`` of the perceived
        distance ``lhat`` (0: the paper as written).
    hysteresis : float
        Side hysteresis in ``[0, 1)``: a robot keeps the side it chose last unless the other
        side is better by more than this (relative to ``max(1, |value|)``); 0: off.
    estimator : {"none", "kalman"}
        ``none``: each robot decides from its latest sample (the paper); ``kalman``: from its
        constant-velocity Kalman estimate of the other (:class:`cca_opt.fleet.estimation.Tracker`),
        tracked from when it enters the reaction radius.
    risk : float
        ``eps`` in ``[0, 0.5)``: each robot adds ``z_(1-eps)`` standard deviations of its
        estimate to the combined radius, so that its chosen relative velocity lies in the
        true CVO with probability at most ``eps`` (0: off). With ``kappa`` the two add up.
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
    seed, noise, kappa, hysteresis = _check_arguments(seed, noise, kappa, hysteresis, options)
    estimator, risk = check_estimator(estimator), check_risk(risk)
    tracking = check_tracker_options(estimator_options)
    backend_name, opts, orca = _controller(method, backend, options)
    fsc = pair_scenario(sc)
    perception = Perception(fsc, estimator, noise, 0.0, kappa, risk, tracking, keep=True)
    runner = _PairRunner(sc, method, backend_name, opts, orca, hysteresis, perception)
    traj = runner.trajectory(run(fsc, runner, perception, seed, noise))
    config = {
        "method": method,
        "backend": backend_name,
        "seed": seed,
        "noise": noise,
        "kappa": kappa,
        "hysteresis": hysteresis,
        "estimator": estimator,
        "risk": risk,
        "estimator_options": tracking,
        "options": {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in opts.items()},
    }
    return Result(metrics(traj, sc), traj, sc, config)


__all__ = ["CONTACT_TOL", "METRIC_KEYS", "SimResult", "Trajectory", "cca_step", "metrics", "orca_step",
           "robot_encounter", "simulate"]  # fmt: skip
