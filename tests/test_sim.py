"""Closed-loop simulator (cca_opt.sim, model §6)."""

import json

import numpy as np
import pytest
from conftest import RUNS, run_id

from cca_opt import BackendNotFound, ProblemError
from cca_opt.sim import METRIC_KEYS, PAPER_SCENARIOS, Scenario, get_scenario, simulate
from cca_opt.sim.simulate import CONTACT_TOL

SIM_RUNS = RUNS + [("orca", "auto", {})]


@pytest.mark.parametrize("run", RUNS, ids=run_id)
@pytest.mark.parametrize("scenario", sorted(PAPER_SCENARIOS))
def test_noise_free_paper_runs_avoid_and_recover(run, scenario):
    method, backend, opts = run
    res = simulate(scenario, method, backend, seed=0, noise=0.0, **opts)
    m = res.metrics
    assert m["min_distance"] >= 2.0 - CONTACT_TOL and not m["collided"]
    assert m["solver_failures"] == 0 and m["inconsistent_steps"] == 0 and m["unilateral_steps"] == 0
    # both robots end at full speed along their desired directions
    assert m["final_speed_a"] == pytest.approx(1.0, abs=1e-3)
    assert m["final_speed_b"] == pytest.approx(1.0, abs=1e-3)
    assert m["final_heading_error_a"] < 1e-2 and m["final_heading_error_b"] < 1e-2
    assert (res.trajectory.mode == "avoid").any()  # a collision was predicted and avoided


@pytest.mark.parametrize("scenario", ["orthogonal", "aslant"])
def test_noise_free_orca_runs_avoid(scenario):
    m = simulate(scenario, "orca", seed=0, noise=0.0).metrics
    assert not m["collided"] and m["final_heading_error_a"] < 1e-2


def test_orca_face_to_face_reaches_contact():
    """Measured, not wished: RVO2 at dt = 0.5 s lets the head-on pair touch when their
    centres are exactly R_A + R_B apart (ORCA's legs degenerate at contact)."""
    m = simulate("face_to_face", "orca", seed=0, noise=0.0).metrics
    assert 1.8 < m["min_distance"] <= 2.0 + 1e-6


@pytest.mark.parametrize("run", SIM_RUNS, ids=run_id)
def test_same_seed_same_run_bit_for_bit(run):
    method, backend, opts = run
    a = simulate("aslant", method, backend, seed=7, **opts)
    b = simulate("aslant", method, backend, seed=7, **opts)
    assert np.array_equal(a.trajectory.positions, b.trajectory.positions)
    assert np.array_equal(a.trajectory.perceived, b.trajectory.perceived)
    assert np.array_equal(a.trajectory.sides, b.trajectory.sides)
    keys = [k for k in METRIC_KEYS if not k.startswith("decision_time")]
    assert {k: a.metrics[k] for k in keys} == {k: b.metrics[k] for k in keys}


def test_different_seeds_differ_and_robots_draw_independently():
    a = simulate("orthogonal", "scca", seed=1)
    b = simulate("orthogonal", "scca", seed=2)
    assert not np.array_equal(a.trajectory.perceived, b.trajectory.perceived)
    err = a.trajectory.perceived - a.trajectory.positions[:-1, ::-1]
    assert not np.allclose(err[:, 0], -err[:, 1])


def test_noise_model_sigma_is_n_l_squared():
    res = simulate("face_to_face", "scca", seed=3, noise=0.05)
    tr = res.trajectory
    err = tr.perceived - tr.positions[:-1, ::-1]  # robot i perceives robot 1 - i
    z = err / (0.05 * tr.distance[:, None, None] ** 2)
    assert abs(z.std() - 1.0) < 0.2 and abs(z.mean()) < 0.2


@pytest.mark.parametrize("run", [r for r in SIM_RUNS if r[1] != "ipopt"], ids=run_id)
def test_mirrored_scenario_gives_mirrored_trajectory(run):
    method, backend, opts = run
    flip = np.array([1.0, -1.0])
    sc = get_scenario("aslant")
    extra = {} if method == "orca" else {"tie_break": "left"}
    a = simulate(sc, method, backend, noise=0.0, **opts)
    b = simulate(sc.mirrored(), method, backend, noise=0.0, **opts, **extra)
    # the paper's stage-1 SOCP fixes v*'s direction to ~1e-5 only (formulations/dcca_stage1_paper.md)
    paper_socp = method == "dcca" and backend != "grid" and opts.get("relative", "paper") == "paper"
    tol = 1e-4 if paper_socp else 1e-5
    assert np.allclose(b.trajectory.positions, a.trajectory.positions * flip, atol=tol)
    swap = {"left": "right", "right": "left", "": ""}
    assert [swap[s] for s in a.trajectory.sides.ravel()] == list(b.trajectory.sides.ravel())


def test_reaction_radius_and_far_mode():
    res = simulate("orthogonal", "fcca", "clarabel", noise=0.0)
    tr = res.trajectory
    assert (tr.mode[tr.distance > 7.0] == "far").all()
    assert np.isnan(tr.solve_time[tr.mode == "far"]).all()
    assert res.metrics["decisions"] == int((tr.mode != "far").sum())


def test_metrics_by_hand():
    res = simulate("face_to_face", "scca", noise=0.0)
    tr, m = res.trajectory, res.metrics
    near = tr.distance <= 7.0
    along = np.stack([tr.velocities[1:, 0, 0], -tr.velocities[1:, 1, 0]], axis=1)
    assert m["progress"] == pytest.approx(along[near].mean())
    jumps = np.linalg.norm(np.diff(tr.velocities, axis=0), axis=2).sum(axis=0)
    assert m["impulse"] == pytest.approx(jumps.mean())
    assert m["min_distance"] <= tr.distance.min() + 1e-12
    assert set(m) == set(METRIC_KEYS) and m["steps"] == 40


def test_margin_and_hysteresis_change_the_run():
    base = simulate("face_to_face", "fcca", "clarabel", seed=5)
    wide = simulate("face_to_face", "fcca", "clarabel", seed=5, kappa=2.0)
    assert wide.metrics["min_distance"] > base.metrics["min_distance"]
    base1 = simulate("face_to_face", "fcca", "clarabel", seed=1)
    hyst = simulate("face_to_face", "fcca", "clarabel", seed=1, hysteresis=0.5)
    assert not np.array_equal(hyst.trajectory.sides, base1.trajectory.sides)
    with pytest.raises(ProblemError, match="hysteresis"):
        simulate("face_to_face", "fcca", "clarabel", hysteresis=0.5, tie_break="left")
    with pytest.raises(ProblemError, match=r"hysteresis must be a number in \[0, 1\)"):
        simulate("face_to_face", "fcca", "clarabel", hysteresis=1.0)


def test_a_moderate_hysteresis_still_lets_a_robot_switch_sides():
    """Threshold 0.05: robot A of seed 1 goes right, then left when left is better by more, then right."""
    tr = simulate("face_to_face", "fcca", "clarabel", seed=1, hysteresis=0.05).trajectory
    chosen = [s for s in tr.sides[:, 0] if s in ("left", "right")]
    switches = sum(a != b for a, b in zip(chosen, chosen[1:]))
    assert switches >= 2 and set(chosen) == {"left", "right"}


def test_the_reaction_radius_applies_to_the_perceived_distance():
    """With large noise the perceived distance strays across 7 m: a robot reacts exactly when it perceives
    the other within the reaction radius, whatever the true distance."""
    res = simulate("orthogonal", "fcca", "clarabel", seed=4, noise=0.02)
    tr = res.trajectory
    lhat = np.hypot(*np.moveaxis(tr.perceived - tr.positions[:-1], -1, 0))  # (K, 2)
    assert np.array_equal(tr.mode == "far", lhat > 7.0)
    true_far = tr.distance[:, None] > 7.0
    assert ((tr.mode != "far") & true_far).any() or ((tr.mode == "far") & ~true_far).any()


def test_inconsistent_and_unilateral_steps_on_a_hand_built_trajectory():
    from cca_opt.sim.simulate import Trajectory, metrics

    sc = get_scenario("face_to_face")
    K = 6
    pos = np.zeros((K + 1, 2, 2))
    pos[:, 0, 0], pos[:, 1, 0] = -10.0, 10.0  # far apart, still
    traj = Trajectory(
        t=np.arange(K + 1) * 0.5, positions=pos, velocities=np.zeros((K + 1, 2, 2)),
        perceived=pos[:-1, ::-1], distance=np.full(K, 20.0),
        sides=np.array([["left", "left"], ["left", "right"], ["", "right"], ["right", ""], ["", ""],
                        ["right", "left"]]),
        mode=np.full((K, 2), "avoid"), status=np.full((K, 2), ""), solve_time=np.full((K, 2), np.nan),
    )  # fmt: skip
    m = metrics(traj, sc)
    assert m["inconsistent_steps"] == 2 and m["unilateral_steps"] == 2
    assert m["min_distance"] == 20.0 and not m["collided"] and m["decisions"] == 0


def test_hysteresis_keeps_each_robots_side():
    """With a threshold larger than any cost difference, a robot never switches side; without it, under the
    paper's noise, some robot of these runs does (so the check has something to catch)."""

    def switches(hysteresis):
        legs, count = 0, 0
        for seed in range(5):
            tr = simulate("face_to_face", "fcca", "clarabel", seed=seed, hysteresis=hysteresis).trajectory
            for i in (0, 1):
                chosen = [s for s in tr.sides[:, i] if s in ("left", "right")]  # "apart": the robots overlap
                legs += len(chosen)
                count += sum(a != b for a, b in zip(chosen, chosen[1:]))
        return legs, count

    legs, count = switches(0.99)
    assert legs > 20 and count == 0
    assert switches(0.0)[1] > 0


def test_crossing_and_custom_scenarios():
    sc = get_scenario("crossing:120")
    assert sc.directions[1] == pytest.approx(np.radians(120))
    res = simulate(sc, "scca", noise=0.0)
    assert not res.metrics["collided"]
    custom = Scenario(
        positions=[[-8, 0], [0, -6]],
        velocities=[[0.5, 0], [0, 0.8]],
        directions=[0, np.pi / 2],
        radius=[0.5, 1.5],
        v_max=[1.0, 1.6],
        duration=12.0,
        name="mine",
    )
    res = simulate(custom, "fcca", "clarabel", noise=0.0)
    assert res.metrics["steps"] == 24 and not res.metrics["collided"]
    again = simulate(custom.to_dict(), "fcca", "clarabel", noise=0.0)
    assert np.array_equal(again.trajectory.positions, res.trajectory.positions)


@pytest.mark.parametrize(
    "bad,field",
    [
        ("square", "scenario"),
        ("crossing:abc", "crossing"),
        (dict(positions=[[0, 0]], velocities=[[0, 0], [0, 0]], directions=[0, 0]), "positions"),
        (dict(positions=[[0, 0], [5, 0]], velocities=[[0, 0], [0, np.nan]], directions=[0, 0]), "velocities"),
        (
            dict(positions=[[0, 0], [5, 0]], velocities=[[0, 0], [0, 0]], directions=[0, 0], radius=-1),
            "radius",
        ),
        (
            dict(positions=[[0, 0], [5, 0]], velocities=[[0, 0], [0, 0]], directions=[0, 0], v_max=[1, 0]),
            "v_max",
        ),
        (dict(positions=[[0, 0], [5, 0]], velocities=[[0, 0], [0, 0]], directions=[0, 0], dt=0), "dt"),
        (
            dict(
                positions=[[0, 0], [5, 0]],
                velocities=[[0, 0], [0, 0]],
                directions=[0, 0],
                reaction_radius=np.inf,
            ),
            "reaction_radius",
        ),
        (dict(positions=[[0, 0], [5, 0]], velocities=[[0, 0], [0, 0]], directions=[0, 0], speed=3), "speed"),
    ],
)
def test_bad_scenario_input(bad, field):
    with pytest.raises(ProblemError) as info:
        simulate(bad, "scca")
    assert field in str(info.value)


def test_bad_simulate_arguments():
    with pytest.raises(ProblemError, match="seed"):
        simulate("orthogonal", "scca", seed=-1)
    with pytest.raises(ProblemError, match="noise"):
        simulate("orthogonal", "scca", noise=-0.1)
    with pytest.raises(BackendNotFound):
        simulate("orthogonal", "xcca")
    with pytest.raises(ProblemError, match="resolution"):
        simulate("orthogonal", "fcca", "grid", resolution=0)
    with pytest.raises(ProblemError, match="time_horizon"):
        simulate("orthogonal", "orca", time_horizont=3)


@pytest.mark.parametrize("run", SIM_RUNS, ids=run_id)
def test_robots_that_start_overlapping_are_reported_not_crashed_on(run):
    method, backend, opts = run
    sc = Scenario(
        positions=[[0, 0], [1.0, 0.2]],
        velocities=[[1, 0], [-1, 0]],
        directions=[0, np.pi],
        duration=5.0,
        name="overlap",
    )
    m = simulate(sc, method, backend, seed=0, **opts).metrics
    assert m["collided"] and m["overlap_steps"] >= 1 and m["penetration"] > 0


def test_orca_extra_radius_and_neighbour_distance():
    """A larger radius deviates more; a neighbour beyond neighbor_dist is not seen at all."""
    from cca_opt.baselines.orca import OrcaRobot

    sc = get_scenario("face_to_face")
    p_a, p_b, v_a, v_b = np.array([-3.0, 0.0]), np.array([3.0, 0.3]), np.array([1.0, 0.0]), np.array([-1.0, 0.0])
    near = OrcaRobot(sc, 0, time_horizon=5.0, neighbor_dist=None)
    plain = near.query(p_a, v_a, p_b, v_b)
    wide = near.query(p_a, v_a, p_b, v_b, extra_radius=1.0)
    assert abs(wide[1]) > abs(plain[1]) > 1e-3  # both swerve, the inflated robot more
    blind = OrcaRobot(sc, 0, time_horizon=5.0, neighbor_dist=5.0)  # the other is 6 m away
    assert np.allclose(blind.query(p_a, v_a, p_b, v_b), [1.0, 0.0])
    m = simulate("face_to_face", "orca", seed=0, noise=0.0, neighbor_dist=1.0).metrics  # sees nobody in time
    assert m["collided"]


def test_save_npz_and_json(tmp_path):
    res = simulate("orthogonal", "fcca", "clarabel", seed=1)
    js = json.loads(res.save(tmp_path / "run.json").read_text())
    assert js["metrics"]["steps"] == 40 and len(js["trajectory"]["positions"]) == 41
    assert js["config"]["backend"] == "clarabel"
    data = np.load(res.save(tmp_path / "run.npz"))
    assert np.array_equal(data["positions"], res.trajectory.positions)
    assert json.loads(str(data["meta"]))["metrics"]["min_distance"] == res.metrics["min_distance"]
    with pytest.raises(ProblemError, match="npz"):
        res.save(tmp_path / "run.csv")


def test_cli_simulate_prints_metrics_and_writes_plot(tmp_path, capsys):
    from cca_opt.cli import main

    png, npz = tmp_path / "traj.png", tmp_path / "run.npz"
    assert (
        main(
            [
                "simulate",
                "--scenario",
                "orthogonal",
                "--method",
                "fcca",
                "--backend",
                "clarabel",
                "--seed",
                "0",
                "--plot",
                str(png),
                "--save",
                str(npz),
            ]
        )
        == 0
    )
    out = capsys.readouterr().out
    assert "min_distance" in out and "inconsistent_steps" in out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
    assert npz.exists()
    assert main(["simulate", "--method", "orca", "--scenario", "aslant"]) == 0
    assert main(["simulate", "--scenario", "nowhere"]) == 2
    assert "scenario" in capsys.readouterr().err


def test_solver_failure_in_the_loop_is_recorded_and_falls_back():
    res = simulate("face_to_face", "fcca", "clarabel", seed=0, noise=0.0, settings={"max_iter": 1})
    m, tr = res.metrics, res.trajectory
    assert m["solver_failures"] > 0 and (tr.mode == "failed").any()
    assert all(s.startswith("failed:") for s in tr.status[tr.mode == "failed"])
    assert not m["collided"]


def test_importing_cca_opt_loads_no_solver_or_plotting_package():
    import subprocess
    import sys

    code = ("import sys, cca_opt; heavy = {'clarabel', 'cvxpy', 'casadi', 'matplotlib', 'pyrvo', 'scipy'};"
            "print(sorted(heavy & set(sys.modules)))")  # fmt: skip
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


@pytest.mark.parametrize("method, backend", [("scca", "analytic"), ("fcca", "clarabel")])
def test_the_pair_view_is_the_papers_loop_written_out(method, backend):
    """The paper's closed loop (model.md §6) written out here by hand, independent of the simulator's loop:
    each robot samples the other from its own stream (``sigma = N l^2``), solves the pair with itself as A
    (its own optimum beyond the reaction radius), executes its half within its speed disk; both move at once."""
    from cca_opt import Encounter, solve
    from cca_opt.pair.evaluation import own_optimum

    sc, seed, noise = get_scenario("aslant"), 3, 0.05
    res = simulate(sc, method, backend, seed=seed, noise=noise)
    rngs = [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(2)]
    pos, vel = np.array(sc.positions, float), np.array(sc.velocities, float)
    for k in range(sc.steps):
        new = np.zeros((2, 2))
        for i in (0, 1):
            j = 1 - i
            seen = pos[j] + noise * np.hypot(*(pos[j] - pos[i])) ** 2 * rngs[i].standard_normal(2)
            enc = Encounter(pos[i], seen, vel[i], vel[j], sc.directions[i], sc.directions[j], radius_a=sc.radius[i],
                            radius_b=sc.radius[j], v_max_a=sc.v_max[i], v_max_b=sc.v_max[j])  # fmt: skip
            far = np.hypot(*(seen - pos[i])) > sc.reaction_radius
            v = own_optimum(enc, "a") if far else solve(enc, method, backend).v_a
            s = np.hypot(*v)
            new[i] = v * min(1.0, sc.v_max[i] / s) if s > 0 else v
            assert res.trajectory.perceived[k, i] == pytest.approx(seen, abs=1e-12)
        vel = new
        pos = pos + vel * sc.dt
        assert res.trajectory.velocities[k + 1] == pytest.approx(vel, abs=1e-9)
        assert res.trajectory.positions[k + 1] == pytest.approx(pos, abs=1e-9)
