"""Differential-drive robots (cca_opt.fleet.unicycle; formulations/unicycle.md)."""

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cca_opt import Controller, Fleet, ProblemError, decide_many
from cca_opt.fleet import unicycle
from cca_opt.fleet.unicycle import control_points, integrate, point_limits, wheel_commands


def _true_distance(p, h, cmd, i, j, dt, samples=400):
    """The least distance of two unicycles' centres over a step, on their arcs, by dense sampling less its step."""
    t = np.linspace(0.0, dt, samples + 1)
    a = integrate(np.repeat(p[i][None], len(t), 0), np.full(len(t), h[i]), cmd[i, 0], cmd[i, 1], t)[0]
    b = integrate(np.repeat(p[j][None], len(t), 0), np.full(len(t), h[j]), cmd[j, 0], cmd[j, 1], t)[0]
    return np.hypot(*(b - a).T).min() - (abs(cmd[i, 0]) + abs(cmd[j, 0])) * dt / (2 * samples)


@settings(max_examples=200, deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(-np.pi, np.pi), st.floats(0.0, 1.0), st.floats(0.05, 1.0),
       st.floats(0.02, 0.5))  # fmt: skip
def test_the_command_takes_the_point_exactly_to_its_target_within_the_wheel_limits(seed, beta, frac, ahead, dt):
    rng = np.random.default_rng(seed)
    v_max, omega_max = rng.uniform(0.1, 2.0), rng.uniform(0.5, 8.0)
    vp = point_limits(v_max, ahead, omega_max, dt)[0]
    h = rng.uniform(-np.pi, np.pi, 1)
    V = frac * vp * np.array([[np.cos(h[0] + beta), np.sin(h[0] + beta)]])
    v, w = wheel_commands(V, h, np.array([ahead]), dt)
    assert abs(v[0]) <= v_max * (1 + 1e-9) and abs(w[0]) <= omega_max * (1 + 1e-9)
    p = rng.normal(size=(1, 2))
    end, h1 = integrate(p, h, v, w, dt)
    q0, q1 = control_points(p, h, np.array([ahead])), control_points(end, h1, np.array([ahead]))
    assert np.allclose(q1, q0 + V * dt, atol=1e-12 * (1 + np.abs(q0).max()))
    # on the way, the point stays within the sagitta of the chord's point at the same instant
    ts = np.linspace(0, dt, 101)
    pts = np.array([control_points(*integrate(p, h, v, w, s), np.array([ahead]))[0] for s in ts])
    off = np.hypot(*(q0[0] + ts[:, None] * V[0] - pts).T).max()
    assert off <= unicycle.sagitta(np.hypot(*V[0]), ahead, dt) * (1 + 1e-9) + 1e-10 * (1 + np.abs(q0).max())


def _unicycle_scene(seed, grow=True):
    """Unicycles whose points' discs (grown, as the decision sees them, or not) are packed 0-0.3 m apart."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(4, 14))
    radius = rng.uniform(0.1, 0.5, n)
    ahead = rng.uniform(0.3, 0.8) * radius
    v_max = rng.uniform(0.2, 1.5, n)
    dt = float(rng.choice([0.05, 0.1, 0.25]))
    grown = unicycle.grown_radius(radius, point_limits(v_max, ahead, 2 * v_max / radius, dt), ahead, dt)
    grown = grown if grow else radius
    pts = [np.zeros(2)]
    while len(pts) < n:  # the points' grown discs 0-0.3 m apart: the decision's theorem's start
        k = int(rng.integers(len(pts)))
        th = rng.uniform(0, 2 * np.pi)
        q = pts[k] + (grown[k] + grown[len(pts)] + rng.uniform(1e-3, 0.3)) * np.array([np.cos(th), np.sin(th)])
        if all(np.hypot(*(q - r)) > grown[m] + grown[len(pts)] + 1e-3 for m, r in enumerate(pts)):
            pts.append(q)
    heads = rng.uniform(-np.pi, np.pi, n)
    centres = np.array(pts) - ahead[:, None] * np.stack([np.cos(heads), np.sin(heads)], axis=1)
    vp = point_limits(v_max, ahead, 2 * v_max / radius, dt)
    th = rng.uniform(-np.pi, np.pi, n)
    vel = np.stack([np.cos(th), np.sin(th)], 1) * (vp * rng.uniform(0, 1, n))[:, None]
    goals = np.array(pts) + rng.uniform(-5, 5, (n, 2))
    fleet = Fleet(centres, vel, goals=goals, radius=radius, v_max=v_max, kinematics="unicycle", headings=heads,
                  look_ahead=ahead)  # fmt: skip
    return fleet, dt


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_unicycles_never_touch_on_their_arcs(seed):
    """formulations/unicycle.md: from a state where the points' grown discs do not overlap, one step of every
    robot's wheel commands keeps every pair's true discs apart on their arcs (judged by sampling the arcs), within
    the wheel limits."""
    fleet, dt = _unicycle_scene(seed)
    ds = decide_many(fleet, time_step=dt)
    cmd = np.array([d.extras["wheels"] for d in ds])
    assert np.all(np.abs(cmd[:, 0]) <= fleet.v_max * (1 + 1e-9))
    assert np.all(np.abs(cmd[:, 1]) <= fleet.omega_max * (1 + 1e-9))
    for i in range(len(fleet)):
        for j in range(i + 1, len(fleet)):
            rr = fleet.radius[i] + fleet.radius[j]
            assert _true_distance(fleet.positions, fleet.headings, cmd, i, j, dt) >= rr * (1 - 1e-9), (i, j)


def test_a_broken_map_touches():
    """Without the look-ahead and the sagitta in the radius (the points taken as the robots), the same scenes touch:
    the guarantee's test catches it."""
    touched = 0
    for seed in range(30):
        fleet, dt = _unicycle_scene(seed, grow=False)
        broken = unicycle.grown_radius
        try:
            unicycle.grown_radius = lambda radius, v_point, look_ahead, dt: np.asarray(radius, dtype=float)
            ds = decide_many(fleet, time_step=dt)
        finally:
            unicycle.grown_radius = broken
        cmd = np.array([d.extras["wheels"] for d in ds])
        for i in range(len(fleet)):
            for j in range(i + 1, len(fleet)):
                rr = fleet.radius[i] + fleet.radius[j]
                if np.hypot(*(fleet.positions[j] - fleet.positions[i])) <= rr:
                    continue  # apart at the start, touching on the way: the broken map's doing
                touched += _true_distance(fleet.positions, fleet.headings, cmd, i, j, dt, 100) < rr * (1 - 1e-9)
    assert touched > 0


def test_a_unicycle_fleet_runs_through_the_simulator_and_the_controller():
    from cca_opt.sim.simulate_fleet import simulate_fleet

    run = simulate_fleet("robotarium", "fcca", n=8, kinematics="unicycle")
    m = run.metrics
    assert m["collisions"] == 0 and m["success_rate"] == 1.0
    w = run.trajectory.wheels
    assert w.shape[1:] == (8, 2) and np.all(np.abs(w[..., 0]) <= 0.2 + 1e-9) and np.all(np.abs(w[..., 1]) <= 3.6 + 1e-9)
    assert run.trajectory.headings.shape == run.trajectory.positions.shape[:2]
    ctrl = Controller(radius=0.085, v_max=0.2, dt=0.033, kinematics="unicycle", look_ahead=0.05, omega_max=3.6)
    cmd = ctrl.step({"position": [0, 0], "velocity": [0, 0], "heading": 0.0, "goal": [1, 0]},
                    [{"position": [0.4, 0.02], "velocity": [-0.1, 0], "heading": np.pi, "goal": [-1, 0]}])
    v, omega = cmd.wheels  # a neighbour 0.4 m ahead, coming: the robot turns away, and may ease back
    assert abs(v) <= 0.2 and abs(omega) <= 3.6 and cmd.status == "optimal"
    with pytest.raises(ProblemError, match="headings"):
        Fleet([[0, 0]], [[0, 0]], goals=[[1, 0]], kinematics="unicycle")
    with pytest.raises(ProblemError, match="kinematics"):
        Fleet([[0, 0]], [[0, 0]], goals=[[1, 0]], kinematics="car")


def test_the_robotariums_map_is_first_order_exact_and_runs_in_the_simulator():
    """The Robotarium's own unicycle certificates (create_si_to_uni_mapping): the commands give the point the
    velocity asked for at the step's start (``point_velocity``, written independently), within the wheel limits;
    in the simulator its commands are the ones integrated, judged on the arcs."""
    from cca_opt.baselines.barrier import check_options, robotarium_wheels
    from cca_opt.fleet.unicycle import point_velocity
    from cca_opt.sim.simulate_fleet import simulate_fleet

    rng = np.random.default_rng(3)
    h, u, ahead = rng.uniform(-np.pi, np.pi, 50), rng.uniform(-0.1, 0.1, (50, 2)), np.full(50, 0.05)
    cmd = robotarium_wheels(u, h, ahead, 1.0, 100.0)
    assert np.allclose(point_velocity(cmd[:, 0], cmd[:, 1], h, ahead), u, atol=1e-15)
    clipped = robotarium_wheels(10 * u, h, ahead, 0.2, 3.6)
    assert np.abs(clipped[:, 0]).max() <= 0.2 and np.abs(clipped[:, 1]).max() <= 3.6
    with pytest.raises(ProblemError, match="wheel_map.*exact.*robotarium"):
        check_options({"wheel_map": "first-order"})
    theirs = simulate_fleet("robotarium", "barrier", n=8, kinematics="unicycle", form="robotarium",
                            wheel_map="robotarium")  # fmt: skip
    ours = simulate_fleet("robotarium", "barrier", n=8, kinematics="unicycle", form="robotarium")
    tr, f = theirs.trajectory, theirs.scenario.fleet
    k = min(len(tr.positions), len(ours.trajectory.positions)) - 1  # the maps part once the robots turn
    assert theirs.metrics["collisions"] == 0 and not np.allclose(tr.positions[k], ours.trajectory.positions[k])
    assert np.abs(tr.wheels[..., 0]).max() <= f.v_max.max() and np.abs(tr.wheels[..., 1]).max() <= f.omega_max.max()
    p1, h1 = integrate(tr.positions[:-1].reshape(-1, 2), tr.headings[:-1].ravel(), tr.wheels[..., 0].ravel(),
                       tr.wheels[..., 1].ravel(), theirs.scenario.dt)  # fmt: skip
    assert np.allclose(p1, tr.positions[1:].reshape(-1, 2), atol=1e-12) and np.allclose(h1, tr.headings[1:].ravel())
    # the loop integrates a runner's own wheel commands, not the exact map of its velocities
    from cca_opt.sim.simulate_fleet import Perception, StepResult, _with_kinematics, run

    sc = _with_kinematics(theirs.scenario, "unicycle", None, None)
    n = len(sc.fleet)
    own = lambda fleet, views, noisy, extra, robots=None: StepResult(np.zeros((n, 2)), [""] * n, [""] * n,  # noqa: E731
                                                         np.tile([0.1, 1.0], (n, 1)))
    tr = run(dataclasses.replace(sc, duration=0.33), own, Perception(sc, "none", 0.0, 0.0, 0.0, 0.0, {}), 0, 0.0)
    assert np.allclose(tr.wheels, [0.1, 1.0]) and np.allclose(np.diff(tr.headings, axis=0), 1.0 * sc.dt)


def test_a_unicycle_controller_with_a_kalman_estimator_tracks_the_centres():
    """A user's loop: two differential-drive robots head on, each with its own Controller and Kalman estimator,
    observing the other's centre with noise; the estimates are of the centres, the decision's points are taken
    ahead of them (centre + l e(theta)), and the robots pass without touching, judged on their arcs."""
    from cca_opt.fleet.unicycle import arc_distances

    dt, ahead = 0.1, 0.25
    make = lambda: Controller(radius=0.5, v_max=1.0, dt=dt, kinematics="unicycle", look_ahead=ahead,  # noqa: E731
                              omega_max=4.0, estimator="kalman", sigma=0.02, risk=0.01)  # fmt: skip
    ctrls, rng = [make(), make()], np.random.default_rng(7)
    p, h = np.array([[-5.0, 0.0], [5.0, 0.1]]), np.array([0.0, np.pi])
    goals, vel = np.array([[5.0, 0.0], [-5.0, 0.1]]), np.zeros((2, 2))
    least, tracked = np.inf, 0
    for _ in range(150):
        cmd = np.zeros((2, 2))
        for i in (0, 1):
            j = 1 - i
            seen = p[j] + 0.02 * rng.standard_normal(2)
            c = ctrls[i].step({"position": p[i], "velocity": vel[i], "heading": h[i], "goal": goals[i]},
                              [{"position": seen, "velocity": vel[j], "heading": h[j], "id": "other"}])
            cmd[i] = c.wheels
            if i == 0 and "other" in c.info.get("estimates", {}):
                est = np.array(c.info["estimates"]["other"]["position"])
                assert np.hypot(*(est - p[1])) < 0.1  # the centre's estimate (the point is 0.25 ahead)
                tracked += 1
        least = min(least, arc_distances(p, h, cmd[:, 0], cmd[:, 1], np.array([0]), np.array([1]), dt)[0])
        p1, h = integrate(p, h, cmd[:, 0], cmd[:, 1], dt)
        vel, p = (p1 - p) / dt, p1
    assert tracked > 100 and least >= 1.0 - 1e-9 and np.hypot(*(p - goals).T).max() < 0.1


@settings(max_examples=60, deadline=None)
@given(turn=st.floats(0.5, 6.0), speed=st.floats(0.2, 2.0), side=st.sampled_from([-1.0, 1.0]), dt=st.floats(0.05, 0.5))
def test_the_obstacle_judge_bounds_the_least_distance_on_the_arc(turn, speed, side, dt):
    """Certified from below against a dense sampling of the arc, even where the arc bulges toward the obstacle."""
    from cca_opt.fleet.obstacles import Obstacle
    from cca_opt.fleet.unicycle import ARC_SAMPLES, arc_obstacle_distances

    p, h, v, w = np.zeros((1, 2)), np.zeros(1), np.full(1, speed), np.full(1, side * turn)
    tc = dt * (ARC_SAMPLES // 2 + 0.5) / ARC_SAMPLES  # the middle of a chord
    mid, _ = integrate(p, h, v, w, tc)
    # a disc just outside the turn there: the chord passes farther from it than the arc
    out = -side * np.array([-np.sin(side * turn * tc), np.cos(side * turn * tc)])
    o = Obstacle.disc(mid[0] + 0.3 * out, 0.2)
    t = np.linspace(0.0, dt, 20001)
    dense, _ = integrate(p, h, v, w, t[:, None])
    true = float(np.min(np.hypot(*(dense[:, 0] - o.centre).T)) - o.radius)
    bound = float(arc_obstacle_distances(o, p, h, v, w, dt)[0])
    sagitta = speed * turn * (dt / ARC_SAMPLES) ** 2 / 8
    assert true - sagitta - 1e-12 <= bound <= true + 1e-9
