"""``cca-opt bench``, the fleet's part: the crowd's programs beside ORCA (pyrvo) and the barrier QP.

The decentralised decision, the joint program and a user's Controller loop on the same states as the
references, and a whole step's time against the crowd's size.

Timed as the pair's part is (:mod:`cca_opt.studies.bench`): each figure beside its reference in the same rounds,
medians of every round, ratios of medians.
"""

from __future__ import annotations

import math
import time

import numpy as np

from ..baselines.orca import RVO2, OrcaFleet
from ..pair.geometry import project_disk, unit
from ..status import STATUSES


def _median_times(fns: dict, repeats: int) -> dict:
    """``name -> median seconds`` of each function, called in turn in every round (a figure and its reference)."""
    for fn in fns.values():
        fn()  # warm-up
    times = {k: [] for k in fns}
    for _ in range(repeats):
        for k, fn in fns.items():
            start = time.perf_counter()
            fn()
            times[k].append(time.perf_counter() - start)
    return {k: float(np.median(v)) for k, v in times.items()}


def _median_time(fn, repeats: int) -> float:
    fn()  # warm-up
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return float(np.median(times))


def _snapshot(n: int, t: float):
    """RVO2's circle of ``n`` robots at time ``t`` of an ORCA run: a crowded state both methods are timed on."""
    from ..sim.fleet_scenarios import get_fleet_scenario
    from ..sim.simulate_fleet import preferred_velocities

    sc = get_fleet_scenario("circle", n=n)
    f = sc.fleet
    orca = OrcaFleet(f, (), sc.dt, sc.neighbour_dist, sc.max_neighbours, sc.horizon)
    pos, vel = f.positions.copy(), f.velocities.copy()
    for _ in range(int(t / sc.dt)):
        fleet = f.replace(positions=pos, velocities=vel)
        vel = project_disk(orca.step(pos, vel, preferred_velocities(fleet)), f.v_max)
        pos = pos + vel * sc.dt
    return sc, f.replace(positions=pos, velocities=vel), orca


def fleets(repeats: int) -> dict:
    """The fleet layer's decision times beside ORCA's and the barrier certificates', on the same states."""
    from ..baselines.barrier import BarrierCertificates
    from ..fleet.decision import decide_many, neighbours
    from ..fleet.joint import solve_fleet
    from ..fleet.robot_program import solve_tiers
    from ..fleet.robots import Fleet, robot_costs
    from ..sim.simulate_fleet import preferred_velocities

    out = {}
    # one robot with 10 neighbours: a crowded ring, robot 0 at its centre
    rng = np.random.default_rng(5)
    ang = rng.uniform(0, 2 * np.pi, 10)
    ring = (4.0 + rng.uniform(0, 6, 10))[:, None] * unit(ang)
    pos = np.concatenate([[[0.0, 0.0]], ring])
    th = rng.uniform(-np.pi, np.pi, 11)
    ring = Fleet(pos, 1.5 * unit(th), goals=-pos + rng.normal(0, 1, (11, 2)), radius=1.5,
                 v_max=2.0, pref_speed=1.0)  # fmt: skip
    opts = {"reaction_radius": RVO2["neighbour_dist"], "max_neighbours": RVO2["max_neighbours"]}

    orca11 = OrcaFleet(ring, (), RVO2["dt"], RVO2["neighbour_dist"], RVO2["max_neighbours"], RVO2["horizon"])
    pref = preferred_velocities(ring)
    t = _median_times({"decide": lambda: decide_many(ring, [0], **opts),
                       "orca": lambda: orca11.step(ring.positions, ring.velocities, pref)}, 20 * repeats)  # fmt: skip
    one, agent = t["decide"], t["orca"] / 11
    # where a decision's time goes: the neighbours, the rows (the pair programs among them), the robot's program
    costs, own = robot_costs(ring), robot_costs(ring).own_optima()
    from ..fleet.decision import check_decide_options, robot_rows
    from ..fleet.pieces import pair_pieces

    o = check_decide_options(opts)
    nb = neighbours(ring.positions, [0], opts["reaction_radius"], opts["max_neighbours"])
    t_nb = _median_time(lambda: neighbours(ring.positions, [0], opts["reaction_radius"], opts["max_neighbours"]),
                        20 * repeats)  # fmt: skip
    i_idx, j_idx = np.zeros(len(nb[0]), int), nb[0]
    t_pairs = _median_time(lambda: pair_pieces(ring, costs, own, i_idx, j_idx, ring.positions[j_idx], o), 20 * repeats)
    t_rows = _median_time(lambda: robot_rows(ring, np.array([0]), (), o, None, nb), 20 * repeats)
    st = robot_rows(ring, np.array([0]), (), o, None, nb).rows.stack(1)
    t_proj = _median_time(lambda: solve_tiers(costs.c[:1], ring.v_max[:1], st.a, st.beta, st.active, st.tier,
                                              st.weight, 4), 20 * repeats)  # fmt: skip
    t_costs = _median_time(lambda: robot_costs(ring), 20 * repeats)
    out["one_robot"] = {"neighbours": int(len(nb[0])), "decision": one, "orca_agent_step": agent,
                        "ratio_to_orca": one / agent,
                        "parts": {"neighbours (every pair, or a k-d tree)": t_nb, "robot costs": t_costs,
                                  "pair programs (exact dual, every piece)": t_pairs,
                                  "every row, the pair programs included": t_rows,
                                  "the robot's program (exact projection, by tiers)": t_proj}}  # fmt: skip
    # a whole fleet step: RVO2's circle of 250 mid-run (ORCA's state at 100 s)
    sc, crowd, orca = _snapshot(250, 100.0)
    pref = preferred_velocities(crowd)
    t = _median_times({"cca": lambda: decide_many(crowd, None, **opts, time_step=sc.dt),
                       "orca": lambda: orca.step(crowd.positions, crowd.velocities, pref)}, 2 * repeats)  # fmt: skip
    fleet_step, rvo_step = t["cca"], t["orca"]
    ds = decide_many(crowd, None, **opts, time_step=sc.dt)
    out["fleet_step"] = {"robots": 250, "decide_many": fleet_step, "pyrvo_do_step": rvo_step,
                         "ratio_to_orca": fleet_step / rvo_step,
                         "statuses": {s: sum(d.status == s for d in ds) for s in STATUSES},
                         "mean_neighbours": float(np.mean([len(d.neighbours) for d in ds]))}  # fmt: skip
    # the joint program of 20 robots beside the barrier certificates' QP, both with Clarabel
    sc20, f20, _ = _snapshot(20, 4.0)
    from ..pair.backends import _pieces

    qp = BarrierCertificates(f20.radius, f20.v_max)
    kept = _pieces.per_thread("clarabel_fleet", dict)  # the fleet's Clarabel solver, kept while its structure stays

    def fresh():  # a solver built for this fleet, as the barrier QP builds its own every step
        kept.clear()
        return solve_fleet(f20, backend="clarabel")

    t = _median_times({"joint": fresh, "joint_kept": lambda: solve_fleet(f20, backend="clarabel"),
                       "barrier": lambda: qp.step(f20.positions, preferred_velocities(f20))}, 2 * repeats)  # fmt: skip
    joint, barrier = t["joint"], t["barrier"]
    sol = fresh()
    out["joint_20"] = {"robots": 20, "solve_fleet_clarabel": joint, "barrier_qp_clarabel": barrier,
                       "ratio": joint / barrier, "rows": sol.extras["items"], "solve_fleet_kept": t["joint_kept"],
                       "solver_time": float(sum(c["time"] for c in sol.extras["solver_calls"]))}  # fmt: skip
    out["controller"] = controller_loop(repeats)
    out["estimator"] = estimator_cost(**ESTIMATOR_RUN)
    return out


#: The estimator's figure: the circle's size, the seeds and the simulated seconds of each run.
ESTIMATOR_RUN = {"n": 16, "seeds": 3, "duration": 25.0}


def estimator_cost(n: int, seeds: int, duration: float) -> dict:
    """A crowd's step with each robot's Kalman trackers against the same step without them (the paper's noise).

    The circle of ``n`` under the paper's noise (``sigma = 0.05 l^2``), ``seeds`` runs each way, the first
    ``duration`` seconds: the medians over every step of the decision's time per agent-step, the perception
    (the noisy views and the estimators) included; and the noise-free run's, for scale.
    """
    import dataclasses

    from ..sim.fleet_scenarios import get_fleet_scenario
    from ..sim.simulate_fleet import simulate_fleet

    sc = dataclasses.replace(get_fleet_scenario("circle", n=n), duration=duration)
    out = {"robots": n, "seeds": seeds, "duration": duration}
    for key, noise, est in (("none", 0.05, "none"), ("kalman", 0.05, "kalman"), ("noise_free", 0.0, "none")):
        t = [simulate_fleet(sc, "fcca", "dual", seed=s, noise=noise, estimator=est).trajectory.decision_time
             for s in range(seeds)]  # fmt: skip
        out[key] = float(np.nanmedian(np.concatenate(t)))
    out["ratio"] = out["kalman"] / out["none"]
    return out


def controller_loop(repeats: int, n: int = 16, dt: float = RVO2["dt"]) -> dict:
    """``Controller.step`` in a user's loop: ``n`` robots swapping on a circle, each its own Controller.

    Every step each robot's Controller is given its own state and its neighbours as observed (their
    centres, velocities, radii and ids; no goal), and, on the same state, ``decide`` is timed for that
    robot with the fleet as given and one pyrvo ``do_step`` for the fleet (per agent). Holonomic robots
    and differential drive (omega_max 2 rad/s, IR-SIM's); the first step (the caches' warm-up) is not counted.
    """
    from ..fleet.controller import Controller
    from ..fleet.decision import decide
    from ..fleet.robots import Fleet

    steps = max(10, 8 * repeats)
    ang = 2 * np.pi * np.arange(n) / n
    out = {"robots": n, "steps": steps, "dt": dt}
    for kin in ("holonomic", "unicycle"):
        pos = 8.0 * unit(ang)
        goals, head, vel = -pos, ang + np.pi, np.zeros((n, 2))
        kw = {"radius": 0.5, "v_max": 1.0, "dt": dt}
        if kin == "unicycle":
            kw.update(kinematics="unicycle", omega_max=2.0)
        ctrls = [Controller(**kw) for _ in range(n)]
        t_ctrl, t_dec, t_orca = [], [], []
        for k in range(steps + 1):
            fleet = Fleet(pos, vel, goals=goals, radius=0.5, v_max=1.0)
            orca = OrcaFleet(fleet, (), dt, RVO2["neighbour_dist"], RVO2["max_neighbours"], RVO2["horizon"])
            start = time.perf_counter()
            orca.step(fleet.positions, fleet.velocities, fleet.preferred_velocities())
            t_orca.append((time.perf_counter() - start) / n)
            cmds = []
            for i in range(n):
                own = {"position": pos[i], "velocity": vel[i], "goal": goals[i]}
                if kin == "unicycle":
                    own["heading"] = head[i]
                nbrs = [{"position": pos[j], "velocity": vel[j], "radius": 0.5, "id": j} for j in range(n) if j != i]
                if kin == "unicycle":
                    for nb in nbrs:
                        nb["heading"] = head[nb["id"]]
                start = time.perf_counter()
                cmds.append(ctrls[i].step(own, nbrs))
                t_ctrl.append(time.perf_counter() - start)
                start = time.perf_counter()
                decide(fleet, i, time_step=dt)
                t_dec.append(time.perf_counter() - start)
            if k == 0:  # the first step warms the caches
                t_ctrl, t_dec, t_orca = [], [], []
            for i, c in enumerate(cmds):
                if kin == "unicycle":
                    v, w = c.wheels
                    head[i] += w * dt
                    vel[i] = v * unit(head[i])
                else:
                    vel[i] = c.velocity
                pos[i] = pos[i] + vel[i] * dt
        step, dec, agent = (float(np.median(t)) for t in (t_ctrl, t_dec, t_orca))
        out[kin] = {"step": step, "decide": dec, "orca_agent_step": agent, "ratio_to_decide": step / dec,
                    "ratio_to_orca": step / agent}  # fmt: skip
    return out


#: The crowd sizes of the scaling figure, and the crowd's spacing [m] (robots of radius 1.5 m, 15 m neighbour distance).
SCALING_SIZES, SCALING_SPACING = (16, 32, 64, 128, 250, 500, 1000), 4.0


def uniform_crowd(n: int, seed: int = 0):
    """``n`` robots on a jittered square grid at a fixed density, each moving at a random velocity toward a far goal.

    Every robot has about the same neighbours whatever ``n`` (the grid's spacing is fixed), so a step's
    time over N is the per-robot cost times N: the shape the scaling figure compares.
    """
    from ..fleet.robots import Fleet

    rng = np.random.default_rng(seed)
    side = int(math.ceil(math.sqrt(n)))
    grid = np.stack(np.meshgrid(np.arange(side), np.arange(side)), -1).reshape(-1, 2)[:n] * SCALING_SPACING
    pos = grid + rng.uniform(-0.4, 0.4, grid.shape)
    th, speed = rng.uniform(-np.pi, np.pi, n), rng.uniform(0.0, 1.0, n)
    vel = speed[:, None] * unit(th)
    goal_th = rng.uniform(-np.pi, np.pi, n)
    goals = pos + 50.0 * unit(goal_th)
    return Fleet(pos, vel, goals=goals, radius=1.5, v_max=2.0, pref_speed=1.0)


def scaling(repeats: int, sizes=SCALING_SIZES) -> dict:
    """One crowd step's time against N: CCA's ``decide_many`` beside pyrvo's ``do_step`` on the same states.

    The fitted exponent ``b`` of ``t ~ N^b`` (least squares on the logs, N >= 64) of each.
    """
    from ..fleet.decision import decide_many
    from ..sim.simulate_fleet import preferred_velocities

    def time_both(n):
        f = uniform_crowd(n)
        orca = OrcaFleet(f, (), RVO2["dt"], RVO2["neighbour_dist"], RVO2["max_neighbours"], RVO2["horizon"])
        pref = preferred_velocities(f)
        reps = repeats if n <= 250 else max(2, repeats // 2)
        t = _median_times({"cca": lambda: decide_many(f, None, reaction_radius=RVO2["neighbour_dist"],
                                                      max_neighbours=RVO2["max_neighbours"], time_step=RVO2["dt"]),
                           "orca": lambda: orca.step(f.positions, f.velocities, pref)}, 2 * reps)  # fmt: skip
        cca, rvo = t["cca"], t["orca"]
        return {"robots": n, "decide_many": cca, "pyrvo_do_step": rvo, "ratio": cca / rvo}

    rows = [time_both(n) for n in sizes]
    big = [r for r in rows if r["robots"] >= 64]
    fit = {k: float(np.polyfit(np.log([r["robots"] for r in big]), np.log([r[k] for r in big]), 1)[0])
           for k in ("decide_many", "pyrvo_do_step")}  # fmt: skip
    return {"rows": rows, "exponents": fit, "spacing": SCALING_SPACING}


def plot_scaling(sc: dict, path) -> str:
    """The scaling figure: a crowd step's time against N, log-log, CCA beside pyrvo, with the fitted exponents."""
    from .plots import pyplot, save

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    n = np.array([r["robots"] for r in sc["rows"]])
    for key, label, mark in (("decide_many", "CCA: decide_many (every robot's decision)", "o-"),
                             ("pyrvo_do_step", "ORCA: pyrvo do_step (RVO2 2.0, C++)", "s-")):  # fmt: skip
        t = np.array([r[key] for r in sc["rows"]]) * 1e3
        ax.loglog(n, t, mark, label=f"{label}, b = {sc['exponents'][key]:.2f}")
    ref = n / n[0]
    t0 = sc["rows"][0]["pyrvo_do_step"] * 1e3
    ax.loglog(n, t0 * ref, ":", color="grey", label="linear in N (slope 1)")
    ax.set_xlabel("robots N")
    ax.set_ylabel("one crowd step [ms]")
    ax.set_title(f"A crowd step's time against N (fixed density: {sc['spacing']:g} m grid, 10 neighbours)\n"
                 "fit t ~ N^b from N = 64; both methods on the same states", fontsize=10)  # fmt: skip
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    return save(fig, path)
