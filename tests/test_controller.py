"""One robot's Controller in a user's loop: the robot as it is, its defaults, near contact, its Command
(cca_opt.fleet.controller; formulations/unicycle.md, formulations/decentralised.md)."""

import dataclasses
import json
import math

import numpy as np
import pytest

from cca_opt import Command, Controller, Obstacle, ProblemError
from cca_opt.fleet.unicycle import arc_distances, integrate, integrate_euler

R, V_MAX, OMEGA_MAX, DT = 0.2, 1.0, 2.0, 0.1  # IR-SIM's differential-drive robot, at IR-SIM's step


def _unicycle(**kw):
    return Controller(**{"radius": R, "v_max": V_MAX, "omega_max": OMEGA_MAX, "kinematics": "unicycle", "dt": DT, **kw})


def _state(p, h, v, goal=None):
    out = {"position": p, "heading": h, "velocity": v}
    return out if goal is None else {**out, "goal": goal}


def test_a_swap_of_six_unicycles_puts_every_centre_on_its_goal_without_touching():
    """Each robot given as it is (centre, heading, the centre's velocity, a goal for its centre) and each
    neighbour by its centre: every centre ends within 0.1 m of its goal (the point's goal is shifted by the
    look-ahead; with the goal given to the point, every robot stops a look-ahead short), no two bodies touch on
    their arcs, the commands stay within the wheel limits, and the swap takes less than twice the ideal time
    (with the old defaults, l = 0.1 m at 2 rad/s, it did not finish in 25 s)."""
    n, dt = 6, DT
    th = np.linspace(0, 2 * np.pi, n, endpoint=False)
    p, h = 3.0 * np.stack([np.cos(th), np.sin(th)], 1), th + np.pi + 0.3 * np.sin(3 * th + 1)
    goals, vel = -p, np.zeros((n, 2))
    ctrls = [_unicycle() for _ in range(n)]
    least, home = np.inf, np.full(n, np.inf)
    for k in range(200):
        cmd = np.array([ctrls[i].step(_state(p[i], h[i], vel[i], goals[i]),
                                      [{**_state(p[j], h[j], vel[j], goals[j]), "radius": R, "id": j}
                                       for j in range(n) if j != i]).wheels for i in range(n)])  # fmt: skip
        assert np.all(np.abs(cmd[:, 0]) <= V_MAX) and np.all(np.abs(cmd[:, 1]) <= OMEGA_MAX)
        i_, j_ = np.triu_indices(n, 1)
        least = min(least, arc_distances(p, h, cmd[:, 0], cmd[:, 1], i_, j_, dt).min())
        p1, h = integrate(p, h, cmd[:, 0], cmd[:, 1], dt)
        vel, p = (p1 - p) / dt, p1
        err = np.hypot(*(p - goals).T)
        home = np.where((err < 0.1) & np.isinf(home), (k + 1) * dt, home)
        if np.all(err < 0.1) and np.abs(cmd[:, 0]).max() < 1e-3:
            break
    assert np.all(err < 0.1), err
    assert least >= 2 * R and home.max() < 2 * (6.0 / V_MAX)


def test_own_velocity_as_the_centres_vector_or_as_wheel_speeds():
    ctrl = _unicycle()
    h = 0.4
    by_vector = ctrl.step(_state([0, 0], h, 0.6 * np.array([math.cos(h), math.sin(h)]), [5, 1]))
    ctrl.reset()
    by_wheels = ctrl.step({"position": [0, 0], "heading": h, "wheels": (0.6, 0.0), "goal": [5, 1]})
    assert by_vector.wheels == pytest.approx(by_wheels.wheels, abs=1e-12)  # the same robot, given either way
    turning = _unicycle().step({"position": [0, 0], "heading": h, "wheels": (0.6, 1.5), "goal": [5, 1]})
    assert turning.wheels != pytest.approx(by_wheels.wheels)  # the turn counts: the point moves sideways
    for bad, match in [({"position": [0, 0], "heading": 0.0, "goal": [1, 0]}, "exactly one of 'velocity'"),
                       ({"position": [0, 0], "heading": 0.0, "velocity": [0, 0], "wheels": (0, 0), "goal": [1, 0]},
                        "exactly one of 'velocity'"),
                       ({"position": [0, 0], "velocity": [0, 0], "goal": [1, 0]}, "heading"),
                       ({"position": [0, 0], "heading": 0.0, "wheels": (1.0,), "goal": [1, 0]}, "wheels"),
                       ({"position": [0, 0], "heading": 0.0, "velocity": [0, 0]}, "'goal'")]:  # fmt: skip
        with pytest.raises(ProblemError, match=match):
            ctrl.step(bad)
    with pytest.raises(ProblemError, match="'wheels' are"):
        Controller(radius=R).step({"position": [0, 0], "wheels": (0, 0), "goal": [1, 0]})
    with pytest.raises(ProblemError, match="heading"):  # a unicycle neighbour at rest needs its heading
        ctrl.step(_state([0, 0], 0.0, [0, 0], [1, 0]), [{"position": [2, 0], "velocity": [0, 0]}])


def test_the_defaults_come_from_the_robots_own_limits_and_the_commands_keep_them():
    """look_ahead = v_max / omega_max: IR-SIM's robot (1 m/s, 2 rad/s) gets 0.5 m and drives its point at full
    speed (the old 0.1 m at 2 rad/s: 0.2 m/s); omega_max has no default; in 150 random scenes (near contact,
    overlapping, both integrations) no command exceeds v_max or omega_max, not even by a rounding."""
    assert _unicycle().look_ahead == pytest.approx(V_MAX / OMEGA_MAX)
    with pytest.raises(ProblemError, match="omega_max is required"):
        Controller(radius=R, kinematics="unicycle")
    with pytest.raises(ProblemError, match="for kinematics='unicycle'"):
        Controller(radius=R, omega_max=2.0)
    ctrl, p, h, vel, top = _unicycle(), np.zeros(2), 0.0, np.zeros(2), 0.0
    for _ in range(40):  # alone, toward a goal 8 m ahead
        v, w = ctrl.step(_state(p, h, vel, [8.0, 0.0])).wheels
        p1, (h,) = integrate(p[None], np.array([h]), np.array([v]), np.array([w]), DT)
        vel, p, top = (p1[0] - p) / DT, p1[0], max(top, v)
    assert top > 0.99 * V_MAX
    rng = np.random.default_rng(11)
    for k in range(150):
        vm, om, dt = rng.uniform(0.2, 2.0), rng.uniform(0.5, 6.0), float(rng.choice([0.05, 0.1, 0.5]))
        c = Controller(radius=rng.uniform(0.1, 0.6), v_max=vm, omega_max=om, kinematics="unicycle", dt=dt,
                       integration=("arc", "euler")[k % 2], look_ahead=[None, rng.uniform(0.02, 1.0)][k % 3 == 0])
        nbs = [{"position": rng.uniform(-1.5, 1.5, 2), "velocity": rng.uniform(-1, 1, 2), "heading": rng.uniform(-4, 4),
                "radius": rng.uniform(0.1, 0.6), "v_max": vm, "omega_max": om} for _ in range(3)]  # fmt: skip
        v, w = c.step(_state([0, 0], rng.uniform(-4, 4), rng.uniform(-2, 2, 2), rng.uniform(-5, 5, 2)), nbs,
                      [Obstacle.disc(rng.uniform(-2, 2, 2), 0.3)]).wheels
        assert abs(v) <= vm and abs(w) <= om


def test_two_unicycles_two_metres_apart_do_not_overlap_and_do_not_reverse():
    """R = 0.2 m and l = 0.5 m: the points' grown discs (0.7 m each) overlap 2 m apart head on, the bodies do not.
    The old controller called that 'overlap' and reversed at full speed; now each sees the other along the centres'
    line, neither status is 'overlap', neither reverses, and they pass without touching."""
    p, h = np.array([[0.0, 0.0], [2.0, 0.05]]), np.array([0.0, np.pi])
    goals, vel = np.array([[6.0, 0.0], [-4.0, 0.05]]), np.zeros((2, 2))
    ctrls, least = [_unicycle(), _unicycle()], np.inf
    for k in range(120):
        cmds = [ctrls[i].step(_state(p[i], h[i], vel[i], goals[i]), [{**_state(p[1 - i], h[1 - i], vel[1 - i]),
                                                                       "radius": R, "id": "other"}])
                for i in (0, 1)]  # fmt: skip
        for c in cmds:
            assert c.status != "overlap"
            if k == 0:
                assert c.info["views"]["other"] != "points" and c.wheels[0] >= 0  # the premise fails; no reverse
        cmd = np.array([c.wheels for c in cmds])
        least = min(least, arc_distances(p, h, cmd[:, 0], cmd[:, 1], np.array([0]), np.array([1]), DT)[0])
        p1, h = integrate(p, h, cmd[:, 0], cmd[:, 1], DT)
        vel, p = (p1 - p) / DT, p1
    assert least > 2 * R and np.hypot(*(p - goals).T).max() < 0.1


@pytest.mark.parametrize("integration", ["arc", "euler"])
def test_overlapping_unicycles_separate_their_bodies(integration):
    """Bodies that already overlap, facing each other with their points crossed (the old controller drove both
    forward at full speed, into each other), and 100 random overlapping pairs: both say 'overlap', and one step of
    their commands never brings the centres closer (each robot's centre moves away from the other's), and does
    separate the facing pair."""
    move = integrate if integration == "arc" else integrate_euler
    rng = np.random.default_rng(5)
    scenes = [(np.array([[0.0, 0.0], [0.3, 0.0]]), np.array([0.0, np.pi]), R)]
    for _ in range(100):
        r = rng.uniform(0.1, 0.5)
        ax = rng.uniform(-np.pi, np.pi)
        d = rng.uniform(0.05, 1.98 * r)
        scenes.append((np.array([[0.0, 0.0], [d * math.cos(ax), d * math.sin(ax)]]), rng.uniform(-np.pi, np.pi, 2), r))
    for k, (p, h, r) in enumerate(scenes):
        goals, vel = p + rng.uniform(-5, 5, (2, 2)), rng.uniform(-0.3, 0.3, (2, 2))
        make = lambda r=r: Controller(radius=r, v_max=V_MAX, omega_max=OMEGA_MAX, kinematics="unicycle",  # noqa: E731
                                      dt=DT, integration=integration)  # fmt: skip
        cmds = [make().step(_state(p[i], h[i], vel[i], goals[i]), [{**_state(p[1 - i], h[1 - i], vel[1 - i]),
                                                                     "radius": r}]) for i in (0, 1)]  # fmt: skip
        assert [c.status for c in cmds] == ["overlap", "overlap"]
        cmd = np.array([c.wheels for c in cmds])
        p1, _ = move(p, h, cmd[:, 0], cmd[:, 1], DT)
        for i in (0, 1):  # each centre moves away from (or keeps its distance to) the other's
            assert np.dot(p1[i] - p[i], p[1 - i] - p[i]) <= 1e-12, (k, i)
        gain = np.hypot(*(p1[1] - p1[0])) - np.hypot(*(p[1] - p[0]))
        assert gain >= -1e-12 and (k or gain > 0.05), (k, gain)


def test_a_unicycle_near_a_wall_is_not_in_overlap_and_one_inside_an_obstacle_backs_out():
    wall = Obstacle.polygon([[1.0, -2.0], [1.5, -2.0], [1.5, 2.0], [1.0, 2.0]])
    near = _unicycle().step(_state([0.5, 0.0], 0.0, [0, 0], [0.5, -3.0]), obstacles=[wall])  # body 0.3 m clear
    assert near.status != "overlap" and near.wheels[0] > -0.25 * V_MAX  # its point is in the wall: no flight
    inside = _unicycle().step(_state([0.9, 0.0], 0.0, [0, 0], [3.0, 0.0]), obstacles=[wall])  # 0.1 m in, facing it
    assert inside.status == "overlap" and inside.wheels[0] < 0  # backs out, though its goal lies beyond


def test_the_command_is_one_plain_named_result_for_both_kinds():
    holo = Controller(radius=0.5).step({"position": [0, 0], "velocity": [0, 0], "goal": [5, 0]},
                                       [{"position": [3, 0.1], "velocity": [-1, 0], "id": "b"}],
                                       [Obstacle.disc([2, 2], 0.5)])  # fmt: skip
    uni = _unicycle().step(_state([0, 0], 0.0, [0, 0], [5, 0]), [{**_state([3, 0.1], np.pi, [-1, 0]), "id": "b"}])
    for cmd in (holo, uni):
        assert isinstance(cmd, Command) and cmd.velocity.shape == (2,) and not cmd.velocity.flags.writeable
        with pytest.raises(dataclasses.FrozenInstanceError):
            cmd.status = "optimal"
        with pytest.raises(TypeError):
            _, _ = cmd  # one named result, not a tuple
        json.dumps(cmd.info)  # plain data: no NumPy scalars or internal objects
        assert cmd.neighbours == ["b"] and "b" in cmd.pieces and cmd.info["views"] == {"b": "points"}
        assert set(cmd.info["constraints"]) == {"a", "beta", "tier", "source"}
    assert holo.wheels is None and ("obstacle", 0) in holo.pieces
    v, w = uni.wheels
    assert isinstance(v, float) and uni.velocity == pytest.approx([v, 0.0])  # the centre's velocity, v e(theta)
    assert np.hypot(*(np.array(uni.info["point"]) - [0.5, 0.0])) < 1e-12


def test_a_neighbour_without_goal_or_direction_is_taken_from_its_motion():
    ctrl = _unicycle()
    cmd = ctrl.step(_state([0, 0], 0.0, [0, 0], [5, 0]),
                    [{"position": [3, 1], "velocity": [-0.5, 0], "id": "moving"},
                     {"position": [3, -2], "velocity": [0, 0], "heading": 2.0, "id": "resting"},
                     {"position": [-3, 0], "velocity": [0, 0], "kinematics": "holonomic", "id": "omni"},
                     {"position": [0, 3], "velocity": [0, -1], "cooperative": False, "id": "walker"}])  # fmt: skip
    assert cmd.info["assumed"] == {"moving": {"direction": pytest.approx(math.pi)}, "resting": {"direction": 2.0},
                                   "omni": {"goal": [-3.0, 0.0]}}  # fmt: skip


def _noisy_swap(seed=11, **ctrl):
    """Eight robots swapping on a circle, each its own Controller, told of each neighbour only what a sensor gives:
    its position with a 5 cm Gaussian error (a new draw for every observer), its velocity and its radius, never its
    goal. Returns the closest approach over the combined radius, from the true positions in continuous time (the
    discs move straight within a step), and each robot's distance to its goal at the end."""
    from cca_opt.pair.geometry import min_distance

    n, radius, dt, sigma = 8, 0.3, 0.25, 0.05
    rng = np.random.default_rng(seed)
    ang = 2 * np.pi * np.arange(n) / n
    pos = 4.0 * np.stack([np.cos(ang), np.sin(ang)], axis=1)
    goals, vel = -pos, np.zeros((n, 2))
    ctrls = [Controller(radius=radius, v_max=1.0, estimator="kalman", sigma=sigma, dt=dt, **ctrl) for _ in range(n)]
    closest = np.inf
    for _ in range(240):
        new = np.array([ctrls[i].step({"position": pos[i], "velocity": vel[i], "goal": goals[i]},
                                      [{"position": pos[j] + sigma * rng.standard_normal(2), "velocity": vel[j],
                                        "radius": radius, "id": j} for j in range(n) if j != i]).velocity
                        for i in range(n)])  # fmt: skip
        assert np.all(np.hypot(*new.T) <= 1.0 + 1e-9)
        i, j = np.triu_indices(n, 1)
        closest = min(closest, float(np.min(min_distance(pos[i], pos[j], new[i], new[j], dt))))
        pos, vel = pos + new * dt, new
        if np.all(np.hypot(*(pos - goals).T) < 0.1):
            break
    return closest / (2 * radius), np.hypot(*(pos - goals).T)


def _late_ring(n=10, steps=150, **ctrl):
    """``n`` robots swapping on a circle, each its own Controller told ``latency=dt``, fed each neighbour as it was one
    call before (its position and its velocity then): the closest approach over the combined radius (true positions,
    continuous time), the steps taken, and whether every robot arrived."""
    from cca_opt.pair.geometry import min_distance

    radius, dt = 0.3, 0.25
    ang = 2 * np.pi * np.arange(n) / n
    pos = 3.0 * np.stack([np.cos(ang), np.sin(ang)], axis=1)
    goals, vel = -pos, np.zeros((n, 2))
    before, vel_before = pos.copy(), vel.copy()
    ctrls = [Controller(radius=radius, v_max=1.0, dt=dt, latency=dt, **ctrl) for _ in range(n)]
    closest, k = np.inf, 0
    for k in range(1, steps + 1):  # noqa: B007 (the steps taken, returned)
        new = np.array([ctrls[i].step({"position": pos[i], "velocity": vel[i], "goal": goals[i]},
                                      [{"position": before[j], "velocity": vel_before[j], "radius": radius, "id": j}
                                       for j in range(n) if j != i]).velocity for i in range(n)])  # fmt: skip
        i, j = np.triu_indices(n, 1)
        closest = min(closest, float(np.min(min_distance(pos[i], pos[j], new[i], new[j], dt))))
        before, vel_before = pos, vel
        pos, vel = pos + new * dt, new
        if np.all(np.hypot(*(pos - goals).T) < 0.05):
            break
    return closest / (2 * radius), k, bool(np.all(np.hypot(*(pos - goals).T) < 0.05))


def test_controllers_one_call_late_keep_apart_and_pass_their_last_positions(monkeypatch):
    """Observations one call old (``latency=dt``): each holonomic Controller gives the decision its own position at
    its last call (``past_positions``, from its second call on), and a ring of 10 keeps apart, judged from the truth,
    and arrives (in 80 steps); with the reach alone (the decision's ``_kept`` off: every neighbour anywhere within
    its reach since observed) it is not home after 90."""
    import sys

    ctl = sys.modules["cca_opt.fleet.controller"]
    real, seen = ctl.decide_many, []

    def spy(*a, **kw):
        seen.append(kw.get("past_positions"))
        return real(*a, **kw)

    monkeypatch.setattr(ctl, "decide_many", spy)
    c = Controller(radius=0.3, v_max=1.0, dt=0.25, latency=0.25)
    for x in (0.0, 0.1, 0.25):
        c.step({"position": [x, 0.0], "velocity": [0.4, 0.0], "goal": [5, 0]},
               [{"position": [3, 0], "velocity": [0, 0]}])
    assert seen[0] is None
    np.testing.assert_array_equal(seen[1], [[0.0, 0.0]])
    np.testing.assert_array_equal(seen[2], [[0.1, 0.0]])
    c.reset()
    c.step({"position": [0.3, 0.0], "velocity": [0.4, 0.0], "goal": [5, 0]})
    assert seen[3] is None
    monkeypatch.undo()
    closest, _, home = _late_ring()
    assert closest >= 1.0 - 1e-9 and home, (closest, home)
    import cca_opt.fleet.decision as decision

    monkeypatch.setattr(decision, "_kept", lambda *a, **k: None)
    closest, _, home = _late_ring(steps=90)
    assert closest >= 1.0 - 1e-9 and not home


def test_controllers_fed_only_noisy_observations_keep_apart_judged_from_the_truth():
    """A user's loop under noise, with the Controller's default risk (0.01 per pair and step): no two robots touch,
    judged from the truth, and every robot arrives. Without the chance constraint (risk 0: each estimate taken as
    the truth) the same loop touches, once its robots meet in the middle (without the roundabout, which by default
    turns them aside before they meet)."""
    closest, left = _noisy_swap()
    assert closest >= 1.0 and np.all(left < 0.1), (closest, left)
    met, left = _noisy_swap(roundabout=0.0)
    assert met >= 1.0 and np.all(left < 0.1), (met, left)
    assert _noisy_swap(risk=0.0, roundabout=0.0)[0] < 1.0  # the inflation is what keeps them apart


def test_neighbours_read_at_once_are_what_the_one_at_a_time_reading_gives_and_bad_ones_are_named():
    """Controller._observed, the common case read in one pass (holonomic neighbours as a sensor gives them), gives
    exactly the fields _robot gives one at a time; anything else falls to _robot, which names the field."""
    from cca_opt.fleet.controller import NEIGHBOUR_FIELDS

    rng = np.random.default_rng(3)
    ctrl = Controller(radius=0.4, v_max=1.2, dt=0.1)
    nbrs = [{"position": rng.normal(size=2).tolist(), "velocity": tuple(rng.normal(size=2)), "id": k}
            for k in range(5)]  # fmt: skip
    nbrs[1]["radius"], nbrs[2]["v_max"], nbrs[3]["position"] = 0.3, 2, np.array([1.0, 2.0])
    fast = ctrl._observed(nbrs)
    slow = [ctrl._robot(f"neighbours[{k}]", nb, NEIGHBOUR_FIELDS, own=False) for k, nb in enumerate(nbrs)]
    assert fast is not None and len(fast) == len(slow)
    for f, s in zip(fast, slow):
        assert f.keys() == s.keys()
        for key in f:
            assert np.array_equal(f[key], s[key]) and type(f[key]) is type(s[key]), key
    uni = Controller(radius=0.4, v_max=1.2, dt=0.1, kinematics="unicycle", omega_max=2.0)
    headed = [{**nb, "heading": np.float64(k) - 2.5 if k % 2 else float(k)} for k, nb in enumerate(nbrs)]
    fast = uni._observed(headed)
    slow = [uni._robot(f"neighbours[{k}]", nb, NEIGHBOUR_FIELDS, own=False) for k, nb in enumerate(headed)]
    assert fast is not None and uni._observed(nbrs) is None  # a unicycle's heading is needed: else _robot's rule
    for f, s in zip(fast, slow):
        assert f.keys() == s.keys()
        for key in f:
            assert np.array_equal(f[key], s[key]) and type(f[key]) is type(s[key]), key
    own = {"position": [0.0, -3.0], "velocity": [0.0, 0.0], "goal": [0.0, 3.0]}
    for bad, field in (({"radius": True}, "radius"), ({"radius": np.bool_(True)}, "radius"),
                       ({"radius": -1.0}, "radius"), ({"v_max": "1"}, "v_max"),
                       ({"position": [np.nan, 0.0]}, "position"), ({"velocity": [1.0, 2.0, 3.0]}, "velocity"),
                       ({"colour": "red"}, "colour")):  # fmt: skip
        given = [dict(nbrs[0]), {**nbrs[4], **bad}]
        assert ctrl._observed(given) is None
        with pytest.raises(ProblemError, match=rf"neighbours\[1\].*{field}"):
            ctrl.step(own, given)


def test_the_controller_refuses_a_neighbour_list_that_is_not_one_an_unhashable_id_and_two_noise_models():
    own = {"position": [0.0, 0.0], "velocity": [0.0, 0.0], "goal": [5.0, 0.0]}
    for make, match in [(lambda: Controller().step(own, None), "neighbours must be a sequence of dicts"),
                        (lambda: Controller().step(own, [{"position": [2, 0], "velocity": [0, 0], "id": ["b"]}]),
                         r"neighbours\[0\]\['id'\] must be a hashable"),
                        (lambda: Controller().step(own, [], 5), "obstacles must be a sequence"),
                        (lambda: Controller(sigma=0.05, noise=0.05), "give noise or sigma, not both"),
                        (lambda: Controller(estimator="kalman", sigma=0.05).step(own, [{"position": [2, 0],
                         "velocity": [0, 0]}]), r"neighbours\[0\] needs an 'id' with estimator='kalman'")]:  # fmt: skip
        with pytest.raises(ProblemError, match=match):
            make()
    seen = Controller().step(own, ({"position": [2.0, 0.0], "velocity": [0.0, 0.0]} for _ in range(1)))
    assert seen.neighbours == [0]  # any iterable of observations, its index standing for a missing id
