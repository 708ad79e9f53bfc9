"""The fleet simulator, its scenarios, its baselines and the crowd benchmark (cca_opt.sim.simulate_fleet)."""

import json

import numpy as np
import pytest

from cca_opt import BackendNotFound, Fleet, Obstacle, ProblemError
from cca_opt.sim import simulate
from cca_opt.sim.fleet_scenarios import SCENARIOS, FleetScenario, get_fleet_scenario
from cca_opt.sim.simulate_fleet import FLEET_METRIC_KEYS, FleetTrajectory, fleet_metrics, simulate_fleet


@pytest.mark.parametrize("method", ["fcca", "vo", "orca", "barrier"])
@pytest.mark.parametrize("scenario", ["circle_jittered", "crossing"])
def test_small_fleets_end_to_end(method, scenario):
    res = simulate_fleet(scenario, method, n=4)
    m = res.metrics
    assert set(m) == set(FLEET_METRIC_KEYS) and m["robots"] == 4 and res.trajectory.positions.shape[1:] == (4, 2)
    assert 0.0 <= m["success_rate"] <= 1.0 and m["steps"] == len(res.trajectory.t) - 1
    speeds = np.hypot(*np.moveaxis(res.trajectory.velocities[1:], -1, 0))  # CCA's as decided, the baselines' clipped
    assert np.all(speeds <= res.scenario.fleet.v_max * (1 + 1e-6))


def test_cca_gets_every_robot_of_a_small_circle_home():
    sym = simulate_fleet("circle", "fcca", n=8).metrics  # the keep-right rule turns the jam into a roundabout
    assert sym["success_rate"] == 1.0 and sym["collisions"] == 0 and sym["makespan_ratio"] < 1.2
    jit = simulate_fleet("circle_jittered", "fcca", n=8).metrics
    assert jit["success_rate"] == 1.0 and jit["deadlocked"] == 0 and jit["max_penetration"] < 0.05


def steps_beyond_reach(tr, rr=2.0, reach=1.0):
    """The number of leading steps of a pair run at which neither robot saw the other within reach of a step.

    ``reach``: what both robots can cover in one step (the paper's pairs: 2 x 1 m/s x 0.5 s); the robots' views
    (their estimates, when they estimate) and what they add to the radius count."""
    seen = tr.estimated if tr.estimated is not None else tr.perceived
    own = tr.positions[:-1]
    gap = np.hypot(*np.moveaxis(np.nan_to_num(seen, nan=1e9) - own, -1, 0)) - rr
    if tr.extra is not None:
        gap = gap - np.minimum(np.nan_to_num(tr.extra), reach)  # as the decision counts it
    near = np.flatnonzero((gap < 2 * reach).any(axis=1))
    return int(near[0]) if near.size else len(gap)


@pytest.mark.parametrize("name", ["orthogonal", "face_to_face", "aslant"])
@pytest.mark.parametrize("seed", [0, 3])
def test_the_papers_pairs_as_fleets_of_two_equal_simulate_until_they_come_within_reach(name, seed):
    """The fleet simulator's decision of two robots is the pair's FCCA until a robot sees the other within reach of a
    step: then its safety rows may bind (formulations/decentralised.md); noise-free, face to face, never."""
    pair = simulate(name, "fcca", "dual", seed=seed)
    fleet = simulate_fleet(name, "fcca", seed=seed, risk=0.0, clearance=0.0)  # the pair simulator's program
    k = steps_beyond_reach(pair.trajectory)
    assert k >= 1
    assert np.allclose(pair.trajectory.positions[: k + 1], fleet.trajectory.positions[: k + 1], atol=1e-9)
    quiet_pair = simulate(name, "fcca", "dual", noise=0.0)
    quiet_fleet = simulate_fleet(name, "fcca", noise=0.0, clearance=0.0)
    assert not quiet_fleet.paper_metrics["collided"]
    if name == "face_to_face":  # symmetric: each robot's half alone keeps clear, so the safety rows never bind
        assert np.allclose(quiet_pair.trajectory.positions, quiet_fleet.trajectory.positions, atol=1e-9)
        for key in ("progress", "impulse", "min_distance", "collided", "inconsistent_steps", "unilateral_steps",
                    "overlap_steps", "steps"):  # fmt: skip
            assert quiet_fleet.paper_metrics[key] == pytest.approx(quiet_pair.metrics[key], abs=1e-9), key


def test_seeded_noisy_runs_reproduce_exactly():
    a = simulate_fleet("circle_jittered", "fcca", n=6, seed=4, noise=0.01)
    b = simulate_fleet("circle_jittered", "fcca", n=6, seed=4, noise=0.01)
    c = simulate_fleet("circle_jittered", "fcca", n=6, seed=5, noise=0.01)
    assert np.array_equal(a.trajectory.positions, b.trajectory.positions)
    assert not np.array_equal(a.trajectory.positions, c.trajectory.positions)
    keys = [k for k in FLEET_METRIC_KEYS if not k.startswith("decision_time")]
    assert {k: a.metrics[k] for k in keys} == {k: b.metrics[k] for k in keys}


def test_a_fixed_sigma_perturbs_each_view_by_that_sigma():
    from cca_opt.sim.simulate_fleet import _views

    rng = [np.random.default_rng(s) for s in range(3)]
    pos = np.array([[0.0, 0.0], [10.0, 0.0], [0.0, 20.0]])
    views = np.array([_views(rng, pos, 0.0, 0.3) for _ in range(4000)])  # (draws, observer, observed, 2)
    err = views - pos[None, None]
    for i in range(3):
        assert np.array_equal(err[:, i, i], np.zeros((4000, 2)))  # its own position exact
        others = np.delete(err[:, i], i, axis=1).reshape(-1)
        assert np.std(others) == pytest.approx(0.3, rel=0.05)  # the same sigma at 10 m and at 20 m
    a = simulate_fleet("circle_jittered", "fcca", n=6, seed=4, sigma=0.05)
    b = simulate_fleet("circle_jittered", "fcca", n=6, seed=4, sigma=0.05)
    assert np.array_equal(a.trajectory.positions, b.trajectory.positions) and a.config["sigma"] == 0.05


def _hand_built():
    """Three robots: 0 and 1 meet head on and touch at t = 1 (0.5 m deep), 2 stands still far away, never arriving."""
    fleet = Fleet([[-2.0, 0.75], [2.0, 0.0], [50.0, 50.0]], np.zeros((3, 2)), goals=[[2.0, 0.0], [-2.0, 0.0], [80, 50]],
                  radius=1.0, v_max=2.0, pref_speed=1.0)  # fmt: skip
    sc = FleetScenario(fleet, dt=0.5, duration=20.0, goal_tolerance=0.1)
    K = 40
    pos = np.zeros((K + 1, 3, 2))
    vel = np.zeros((K + 1, 3, 2))
    pos[:, 2] = [50.0, 50.0]
    for k in range(K + 1):
        t = k * 0.5
        if t <= 4.0:  # 0 -> +x at 1 m/s for 4 s, 1 -> -x: they pass through each other's place
            pos[k, 0], pos[k, 1] = [-2 + t, 0.75 * (t >= 0)], [2 - t, 0.0]
        else:
            pos[k, 0], pos[k, 1] = [2.0, 0.75], [-2.0, 0.0]
        if k:
            vel[k] = (pos[k] - pos[k - 1]) / 0.5
    arrived = np.zeros((K + 1, 3), dtype=bool)
    arrived[:, 0] = np.hypot(*(pos[:, 0] - [2.0, 0.0]).T) <= 0.1
    arrived[:, 1] = np.hypot(*(pos[:, 1] - [-2.0, 0.0]).T) <= 0.1
    return sc, FleetTrajectory(np.arange(K + 1) * 0.5, pos, vel, arrived, np.full((K, 3), "optimal"),
                               np.full((K, 3), ""), np.full(K, 1e-4))  # fmt: skip


def test_each_metric_on_a_hand_built_trajectory():
    sc, tr = _hand_built()
    m = fleet_metrics(tr, sc)
    # robot 0 at y = 0.75 passes robot 1 at y = 0: closest 0.75 m against 2 m, penetration 62.5 %
    assert m["collisions"] == 1 and m["max_penetration"] == pytest.approx(0.625)
    assert m["min_separation"] == pytest.approx(0.375)
    assert m["arrived"] == 1 and m["success_rate"] == pytest.approx(1 / 3)  # robot 0 ends 0.75 m off its goal
    assert m["deadlocked"] == 2  # robots 0 and 2: not at the goal, still for the last 10 s
    assert m["makespan"] == np.inf and m["makespan_ratio"] == np.inf
    assert m["mean_time_to_goal_ratio"] == pytest.approx(4.0 / 4.0)  # robot 1: 4 s against 4 m at 1 m/s
    assert m["path_length_ratio"] == pytest.approx(np.mean([4.0 / np.hypot(4.0, 0.75), 1.0, 0.0 / 30.0]))
    assert m["decision_time_median"] == pytest.approx(1e-4) and m["relaxed_decisions"] == 0
    assert m["contact_steps"] >= 1 and m["obstacle_collisions"] == 0


@pytest.mark.parametrize("method", ["fcca", "vo", "orca", "barrier"])
def test_a_fleet_that_starts_at_its_goals_is_home_at_step_0(method):
    """Its ideal makespan is 0: a makespan of 0 is the ideal one (ratio 1), not a division by zero."""
    home = Fleet([[0.0, 0.0], [5.0, 0.0]], np.zeros((2, 2)), goals=[[0.0, 0.0], [5.0, 0.0]], radius=1.0)
    m = simulate_fleet(FleetScenario(home), method).metrics
    assert m["success_rate"] == 1.0 and m["arrived"] == 2 and m["collisions"] == 0
    assert m["makespan"] == 0.0 and m["makespan_ratio"] == 1.0 and m["mean_time_to_goal_ratio"] == 1.0


def test_a_robot_that_starts_at_its_goal_takes_its_ideal_time():
    """One robot at its goal, one 4 m from it at 1 m/s: the first's time over its ideal (0 over 0) is 1."""
    import dataclasses
    import warnings

    sc, tr = _hand_built()
    home = dataclasses.replace(sc, fleet=sc.fleet.replace(goals=np.array([[2.0, 0.0], [-2.0, 0.0], [50.0, 50.0]])))
    tr.positions[:, 2] = [50.0, 50.0]
    tr.arrived[:, 2] = True
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no 0 / 0 on the way
        m = fleet_metrics(tr, home)
    assert m["arrived"] == 2 and m["mean_time_to_goal_ratio"] == pytest.approx((4.0 / 4.0 + 1.0) / 2)


def test_the_crowd_cli_runs_a_fleet_that_starts_at_its_goals(tmp_path, capsys):
    from cca_opt.cli import main

    path = tmp_path / "at_goal.json"
    path.write_text(json.dumps({"fleet": {"positions": [[0, 0], [5, 0]], "velocities": [[0, 0], [0, 0]],
                                          "goals": [[0, 0], [5, 0]], "radius": 1.0}}))  # fmt: skip
    assert main(["crowd", "--scenario", str(path)]) == 0
    out = capsys.readouterr().out
    assert "makespan_ratio           1" in out and "success_rate             1" in out


def test_obstacle_contacts_are_counted():
    sc = FleetScenario(Fleet([[0.0, 0.0]], [[0.0, 0.0]], goals=[[10.0, 0.0]]), (Obstacle.disc([5.0, 0.0], 1.0),),
                       dt=0.5, duration=5.0)  # fmt: skip
    K = 10
    pos = np.array([[[t, 0.0]] for t in np.arange(K + 1) * 0.5 * 2])
    vel = np.concatenate([[[[0.0, 0.0]]], np.full((K, 1, 2), [2.0, 0.0])])
    tr = FleetTrajectory(np.arange(K + 1) * 0.5, pos, vel, np.zeros((K + 1, 1), bool), np.full((K, 1), ""),
                         np.full((K, 1), ""), np.full(K, np.nan))  # fmt: skip
    m = fleet_metrics(tr, sc)
    assert m["obstacle_collisions"] == 1 and m["obstacle_penetration"] == pytest.approx(1.0)


def test_save_npz_and_json(tmp_path):
    res = simulate_fleet("crossing", "fcca", n=4)
    js = json.loads(res.save(tmp_path / "r.json").read_text())
    assert js["metrics"] == json.loads(json.dumps(res.metrics, default=float))
    assert np.allclose(js["trajectory"]["positions"], res.trajectory.positions, rtol=0, atol=0)
    assert js["config"]["method"] == "fcca" and js["scenario"]["name"] == res.scenario.name
    data = np.load(res.save(tmp_path / "r.npz"))
    for key in ("positions", "velocities", "arrived", "status"):
        assert np.array_equal(data[key], getattr(res.trajectory, key))
    assert json.loads(str(data["meta"]))["metrics"]["collisions"] == res.metrics["collisions"]
    with pytest.raises(ProblemError, match="npz"):
        res.save(tmp_path / "r.csv")


def test_the_animation_and_the_picture(tmp_path):
    from cca_opt.sim.animate import animate_fleet, plot_fleet

    res = simulate_fleet("doorway", "fcca", n=4)
    gif = animate_fleet(res, tmp_path / "d.gif", max_frames=12)
    assert gif.read_bytes()[:6] in (b"GIF89a", b"GIF87a") and gif.stat().st_size > 5_000
    png = plot_fleet(res, tmp_path / "d.png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_scenarios_listed_built_and_read_back(tmp_path):
    from cca_opt.sim import PAPER_SCENARIOS

    for name in SCENARIOS:  # a named scenario runs exactly the robots asked for, or refuses
        pair = name in PAPER_SCENARIOS
        sc = get_fleet_scenario(name, n=None if pair else 8)
        assert isinstance(sc, FleetScenario) and len(sc.fleet) == (2 if pair else 8)
        if pair:
            with pytest.raises(ProblemError, match="n must be 2"):
                get_fleet_scenario(name, n=8)
    c = get_fleet_scenario("circle", n=250)
    assert c.meta["circle_radius"] == 200.0 and np.allclose(c.fleet.goals, -c.fleet.positions)
    j = get_fleet_scenario("circle_jittered", n=16, seed=3)
    assert not np.allclose(j.fleet.goals, -j.fleet.positions)
    assert len(get_fleet_scenario("blocks").obstacles) == 4 and len(get_fleet_scenario("doorway").obstacles) == 2
    path = tmp_path / "s.json"
    path.write_text(json.dumps(get_fleet_scenario("doorway", n=4).to_dict()))
    back = get_fleet_scenario(str(path))
    assert np.array_equal(back.fleet.positions, get_fleet_scenario("doorway", n=4).fleet.positions)
    assert len(back.obstacles) == 2


@pytest.mark.parametrize("n,seed", [(128, 6), (250, 1), (250, 6), (250, 9), (1000, 0)])
def test_no_jittered_crowd_starts_touching(n, seed):
    """The draws these seeds made touched at step 0 before each robot too close drew again: a contact that was the
    scenario's, counted against the method."""
    from cca_opt.sim.fleet_scenarios import START_GAP

    sc = get_fleet_scenario("circle_jittered", n=n, seed=seed)
    p = sc.fleet.positions
    gaps = [np.sort(np.hypot(*(p - p[i]).T))[1] - 2 * sc.fleet.radius[i] for i in range(len(p))]
    assert min(gaps) >= START_GAP - 1e-12
    assert not np.allclose(p, get_fleet_scenario("circle", n=n).fleet.positions, atol=1e-3)  # still jittered


def test_a_scenario_that_starts_in_overlap_is_refused():
    two = Fleet([[0.0, 0.0], [2.9, 0.0]], np.zeros((2, 2)), goals=[[9.0, 0.0], [-9.0, 0.0]], radius=1.5)
    with pytest.raises(ProblemError, match="robots 0 and 1 start overlapping"):
        simulate_fleet(FleetScenario(two), "orca")
    FleetScenario(two.replace(positions=[[0.0, 0.0], [3.0, 0.0]])).check_starts()
    one = Fleet([[0.0, 0.0]], np.zeros((1, 2)), goals=[[9.0, 0.0]], radius=1.0)
    with pytest.raises(ProblemError, match="robot 0 starts overlapping obstacle 0"):
        FleetScenario(one, (Obstacle.disc([1.5, 0.0], 1.0),)).check_starts()


@pytest.mark.parametrize(
    "call,error,match",
    [(lambda: simulate_fleet("pentagon"), ProblemError, "unknown fleet scenario"),
     (lambda: simulate_fleet("circle", "rvo"), BackendNotFound, "unknown fleet method"),
     (lambda: simulate_fleet("circle", "orca", "dual"), BackendNotFound, "pyrvo"),
     (lambda: simulate_fleet("circle", n=0), ProblemError, "n must be"),
     (lambda: simulate_fleet("robotarium", n=30), ProblemError, "2..24"),
     (lambda: simulate_fleet("circle", seed=-1), ProblemError, "seed"),
     (lambda: simulate_fleet("circle", noise=-1), ProblemError, "noise"),
     (lambda: simulate_fleet("circle", reaction_radius=3), ProblemError, "set by the scenario"),
     (lambda: simulate_fleet("circle", "barrier", gamma=0), ProblemError, "gamma"),
     (lambda: simulate_fleet("circle", "orca", tau=3), ProblemError, "unknown option"),
     (lambda: simulate_fleet({"fleet": {"positions": [[0, 0]]}}), ProblemError, "fleet"),
     (lambda: simulate_fleet({"flet": {}}), ProblemError, "unknown fleet scenario field"),
     (lambda: simulate_fleet(get_fleet_scenario("circle", n=4), n=8), ProblemError, "n is the number of robots of a"),
     (lambda: simulate_fleet("circle", n=4, noise=0.05, sigma=0.1), ProblemError, "noise or sigma"),
     (lambda: simulate_fleet("circle", n=4, dt=1e6), ProblemError, "dt must be at most 3 s"),
     (lambda: simulate_fleet("orthogonal", dt=3), ProblemError, "dt must be at most 2.5 s")],
)  # fmt: skip
def test_bad_scenarios_and_parameters(call, error, match):
    with pytest.raises(error, match=match):
        call()


def test_crowd_cli(tmp_path, capsys):
    from cca_opt.cli import main

    assert main(["crowd", "--list"]) == 0 and "robotarium" in capsys.readouterr().out
    gif, png = tmp_path / "c.gif", tmp_path / "c.png"
    assert main(["crowd", "--scenario", "circle", "--n", "4", "--animate", str(gif), "--plot", str(png)]) == 0
    out = capsys.readouterr().out
    assert f"animation: {gif}" in out and "success_rate" in out and gif.stat().st_size > 5_000
    for argv, field in ([["crowd", "--scenario", "hexagon"], "scenario"], [["crowd", "--method", "rvo"], "--method"],
                        [["crowd", "--animate", "x.mp4"], "--animate"], [["crowd", "--n", "0"], "--n"]):  # fmt: skip
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and field in err


def test_crowd_bench_tables_and_targets_on_a_tiny_preset():
    from cca_opt.studies import crowd
    from cca_opt.studies.executor import Executor

    with Executor(workers=2) as ex:
        res = crowd.run("tiny", ex)
    text = crowd.format_tables(res)
    assert "Targets" in text and "robotarium" in text and "fit t ~ N^b" in text and "Parameters" in text
    names = {t["target"].split(":")[0] for t in res["targets"]}
    assert {"every CCA run", "circles", "every unicycle CCA run (Robotarium swap, circles)"} <= names
    assert any(n.startswith("every CCA run that starts farther apart") for n in names)  # the clearance target
    contacts = next(t for t in res["targets"] if t["target"].startswith("every CCA run: contacts"))
    assert contacts["measured"] == sum(r["collisions"] + r["obstacle_collisions"] for r in res["rows"]
                                       if r["label"] == crowd.CCA) and contacts["met"] == (contacts["measured"] == 0)
    labels = {r["label"] for r in res["rows"]}
    assert labels == set(crowd.METHODS)
    assert all(isinstance(t["met"], bool) for t in res["targets"])
    json.dumps(res, default=float)


def test_a_named_crowd_too_large_is_refused_before_its_scenario_is_built():
    import time

    start = time.perf_counter()
    with pytest.raises(ProblemError, match="the circle scenario with 100000000 robots .* of memory"):
        simulate_fleet("circle", n=10**8)
    assert time.perf_counter() - start < 1.0  # building it alone takes a minute and 1.7 GB


@pytest.mark.parametrize("name", ["circle", "circle_jittered", "crossing", "crossing4", "random_swap", "doorway"])
def test_the_planned_size_of_a_named_scenario_is_that_of_the_built_one(name):
    """From n alone: the robots, the obstacles, and the steps (to the timeout) at least the built one's, an ulp's step
    more for the exact ones; random_swap's and the jittered circle's are bounds."""
    import dataclasses

    from cca_opt.sim.fleet_scenarios import planned_size

    bound = name in ("random_swap", "circle_jittered")
    for n in (4, 16, 64, 200):
        for dt in (None, 0.1, 0.3, 1.0):
            sc = get_fleet_scenario(name, n=n, seed=3)
            sc = sc if dt is None else dataclasses.replace(sc, dt=dt)
            robots, steps, obstacles = planned_size(name, n, dt)
            assert robots == len(sc.fleet) and obstacles == bool(sc.obstacles)
            assert sc.steps <= steps <= (2 * sc.steps if bound else sc.steps + 1), (n, dt, steps, sc.steps)
    assert planned_size(name) == planned_size(name, SCENARIOS[name][0].__defaults__[0])
    assert planned_size("blocks", 100) is None and planned_size({"fleet": {}}) is None


_PEAK = """
import json, sys
import numpy as np
from cca_opt import Fleet
from cca_opt.sim.fleet_scenarios import FleetScenario
from cca_opt.sim.simulate_fleet import simulate_fleet
n, k, method = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3]
pos = np.stack([np.arange(n) * 40.0, np.zeros(n)], 1)  # out of each other's reach, each to a far goal: every step run
far = Fleet(pos, np.zeros((n, 2)), goals=pos + [0.0, 1e6], radius=1.5, v_max=2.0, pref_speed=1.0)
res = simulate_fleet(FleetScenario(far, duration=k * 0.25), method)
peak = [line for line in open("/proc/self/status") if line.startswith("VmHWM")][0].split()[1]
print(json.dumps({"steps": res.metrics["steps"], "peak": int(peak) * 1024}))
"""


def test_the_memory_estimate_bounds_a_runs_measured_peak():
    """In a fresh process, a run of 100 robots over 8000 steps (800 000 robot-steps): its peak resident memory is
    below the estimate, and the estimate within three times it."""
    import subprocess
    import sys

    from cca_opt.sim.simulate_fleet import memory_needed

    out = subprocess.run([sys.executable, "-c", _PEAK, "100", "8000", "orca"], capture_output=True, text=True,
                         timeout=300, check=True)  # fmt: skip
    run = json.loads(out.stdout)
    need = memory_needed(100, run["steps"])
    assert run["steps"] == 8000 and run["peak"] <= need <= 3 * run["peak"], (run, need)


def test_a_run_that_would_take_hours_is_refused():
    from cca_opt.sim.simulate_fleet import TIME_LIMIT, check_time, time_needed

    assert time_needed("fcca", 3000, 76801) > 2 * TIME_LIMIT  # the circle of 3000 to its timeout: hours
    with pytest.raises(ProblemError, match="would take at least 2.37 h with method 'fcca'.*limit is 1 h"):
        check_time("fcca", 3000, 76801, "circle_3000")
    check_time("fcca", 250, 6400)  # the benchmark's largest circle: minutes
    assert time_needed("orca", 250, 6400) < time_needed("fcca", 250, 6400) < 60


def test_every_named_scenarios_own_period_is_within_its_longest():
    from cca_opt.sim.simulate_fleet import check_dt, max_dt

    for name in SCENARIOS:
        sc = get_fleet_scenario(name)
        check_dt(sc)
        assert sc.dt < max_dt(sc) < 100 * sc.dt, name


def _timed_rows(times: dict) -> list[dict]:
    return [{"label": "fcca/dual", "family": "circle" if k == 0 else "circle_jittered", "n": n, "seed": k,
             "step_time_mean": t, "step_time_median": t} for n, ts in times.items() for k, t in enumerate(ts)]


def test_the_scaling_fit_takes_no_single_slow_sample():
    """The report's preset: circles of 4, 8 and 16, three runs each, t = 0.1 ms N with 2 % noise; its first run of 8
    robots 50 times slower (a fresh process compiling its kernels): b = -4.47 came from such a sample."""
    from cca_opt.studies import crowd

    rng = np.random.default_rng(1)
    times = {n: list(1e-4 * n * (1 + 0.02 * rng.standard_normal(3))) for n in (4, 8, 16)}
    times[8][0] *= 50.0
    fit = crowd.scaling(_timed_rows(times))["fcca/dual"]
    assert fit["exponent"] == pytest.approx(1.0, abs=0.1) and fit["fitted_from"] == 4 and fit["fitted_sizes"] == 3
    assert fit["residual"] < 0.05 and fit["exponent_se"] < 0.1 and fit["runs"] == [3, 3, 3]
    assert "b = 1.0" in crowd.fit_text(fit) and "residual" in crowd.fit_text(fit)
    # the crowd bench's quick preset fits from N = 8: the sizes below do not move it
    times = {n: [1e-4 * n ** 1.5] * 4 for n in (2, 4, 8, 16, 32, 64)}
    times[2], times[4] = [1.0] * 4, [1.0] * 4
    fit = crowd.scaling(_timed_rows(times))["fcca/dual"]
    assert fit["exponent"] == pytest.approx(1.5) and fit["fitted_from"] == 8 and fit["residual"] == pytest.approx(0)
    two = crowd.scaling(_timed_rows({4: [1e-3], 8: [2e-3]}))["fcca/dual"]  # a line through two points: no residual
    assert two["exponent"] == pytest.approx(1.0) and two["residual"] is None and "no residual" in crowd.fit_text(two)


def test_a_runs_step_time_leaves_out_its_warm_up_step():
    from cca_opt.studies.tasks import step_time

    per_agent = [0.25, 1e-3, 1.2e-3, 0.9e-3, np.nan, 50e-3]  # compiling at step 0, one slow step, one undecided
    assert step_time(per_agent, robots=4) == pytest.approx(4 * 1.1e-3)
    assert step_time([0.25], robots=2) == pytest.approx(0.5) and np.isnan(step_time([], robots=2))


def test_the_contact_judge_takes_each_steps_own_velocity():
    """Two robots that swap places within one step pass through each other in the middle of it: a contact, judged
    from the velocity executed over that step (velocities[k + 1] over [t_k, t_k+1]), not from the one before (0)."""
    dt = 1.0
    fleet = Fleet([[0.0, 0.0], [3.0, 0.0]], np.zeros((2, 2)), goals=[[3.0, 0.0], [0.0, 0.0]], radius=0.5)
    sc = FleetScenario(fleet, (), dt=dt, duration=2.0)
    pos = np.array([[[0.0, 0.0], [3.0, 0.0]], [[3.0, 0.0], [0.0, 0.0]], [[3.0, 0.0], [0.0, 0.0]]])
    vel = np.array([[[0.0, 0.0], [0.0, 0.0]], [[3.0, 0.0], [-3.0, 0.0]], [[0.0, 0.0], [0.0, 0.0]]])
    traj = FleetTrajectory(np.arange(3) * dt, pos, vel, np.array([[False] * 2, [True] * 2, [True] * 2]),
                           np.full((2, 2), ""), np.full((2, 2), ""), np.zeros(2))  # fmt: skip
    m = fleet_metrics(traj, sc)
    assert m["collisions"] == 1 and m["max_penetration"] == pytest.approx(1.0) and m["min_separation"] == 0.0


def test_a_benchmark_task_runs_the_simulation_it_names():
    """The benchmarks' task passes every field to the simulator (the sensor's sigma included: its runs once ran
    noise-free), and refuses a field that no simulation reads before any work."""
    from cca_opt.studies.tasks import fleet_task

    args = {"scenario": "circle", "n": 4, "method": "fcca", "sigma": 0.05, "estimator": "kalman"}
    direct = simulate_fleet("circle", "fcca", n=4, sigma=0.05, estimator="kalman").metrics
    plain = simulate_fleet("circle", "fcca", n=4).metrics
    got = fleet_task(args)["metrics"]
    assert got["steps"] == direct["steps"] and got["min_separation"] == direct["min_separation"]
    assert (direct["steps"], direct["min_separation"]) != (plain["steps"], plain["min_separation"])
    with pytest.raises(ProblemError, match="unknown field"):
        fleet_task({**args, "sigmaa": 0.05})


def test_keep_clearance_passes_a_crossing_with_room():
    """The room tier in a whole run (formulations/decentralised.md, measured): the crossing of 16 passes with every
    pair at least 1.05 of its combined radius apart (continuous time, true positions); without it, at contact."""
    from cca_opt.fleet.decision import CLEARANCE

    kept = simulate_fleet("crossing", "fcca", n=16, keep_clearance=True).metrics
    plain = simulate_fleet("crossing", "fcca", n=16).metrics
    assert kept["collisions"] == plain["collisions"] == 0 and kept["success_rate"] == 1.0
    assert kept["min_separation"] >= (1 + CLEARANCE) * (1 - 1e-9) > plain["min_separation"]


def test_kappa_counts_standard_deviations_and_margin_metres():
    """One name, one unit: ``kappa`` grows each combined radius by that many standard deviations of the estimate,
    the decision's option ``margin`` by that many metres (told to ``simulate_fleet`` as an option)."""
    base = simulate("face_to_face", "fcca", "dual", seed=1, noise=0.05)
    wide = simulate("face_to_face", "fcca", "dual", seed=1, noise=0.05, kappa=1.0)
    assert not np.array_equal(wide.trajectory.positions, base.trajectory.positions)
    metres = simulate_fleet("circle", n=4, margin=0.3)
    plain = simulate_fleet("circle", n=4)
    assert metres.config["options"]["margin"] == 0.3 and metres.config["kappa"] == 0.0
    # 0.3 m on a combined radius of 2 R: every pair at least that far beyond it, where the plain run came closer
    rr = 2 * float(plain.scenario.fleet.radius[0])
    assert metres.metrics["min_separation"] >= (rr + 0.3) / rr * (1 - 1e-9) > plain.metrics["min_separation"]
    with pytest.raises(ProblemError, match="unknown option 'margin'"):
        simulate("face_to_face", "fcca", margin=1.0)  # the pair's simulator takes kappa


def test_the_roundabout_brings_crowds_home_sooner_and_the_unicycles_home():
    """formulations/decentralised.md, the roundabout (measured): a jittered circle of 16 arrives within 1.6x its
    ideal time with it and beyond 2x without; a circle of 16 unicycles, every robot home with it (the unicycles'
    angle) and not without."""
    with_it = simulate_fleet("circle_jittered", "fcca", n=16, seed=1).metrics
    without = simulate_fleet("circle_jittered", "fcca", n=16, seed=1, roundabout=0.0).metrics
    assert with_it["collisions"] == without["collisions"] == 0
    assert with_it["makespan_ratio"] <= 1.6 < 2.0 <= without["makespan_ratio"]
    uni = simulate_fleet("circle", "fcca", n=16, kinematics="unicycle").metrics
    flat = simulate_fleet("circle", "fcca", n=16, kinematics="unicycle", roundabout=0.0).metrics
    assert uni["collisions"] == flat["collisions"] == 0
    assert uni["success_rate"] == 1.0 > flat["success_rate"]


def test_under_latency_the_robots_read_the_others_velocities_and_their_own_past_as_observed(monkeypatch):
    """``latency=1``: every decision reads the others' velocities as they were one period before
    (``observed_velocities``), and each robot's own position one period before (``past_positions``),
    from the simulator's own record of the run (the rows the neighbours kept, formulations/decentralised.md,
    latency: ``tests/test_controller.py`` shows a ring that stops without them and arrives with them)."""
    import sys

    sf = sys.modules["cca_opt.sim.simulate_fleet"]
    real, calls = sf.decide_many, []

    def spy(fleet, robots, obstacles, **kw):
        calls.append((fleet.velocities.copy(), kw.get("observed_velocities"), kw.get("past_positions")))
        return real(fleet, robots, obstacles, **kw)

    monkeypatch.setattr(sf, "decide_many", spy)
    res = simulate_fleet("circle", "fcca", n=8, latency=1)
    monkeypatch.undo()
    pos, vel = res.trajectory.positions, res.trajectory.velocities
    assert calls[0][1] is None and calls[0][2] is None  # the first step's observations are current
    for k, (own, seen, past) in enumerate(calls[1:], start=1):
        np.testing.assert_array_equal(own, vel[k])
        np.testing.assert_array_equal(seen, vel[k - 1])
        np.testing.assert_array_equal(past, pos[k - 1])
    assert res.metrics["success_rate"] == 1.0 and res.metrics["collisions"] == 0
